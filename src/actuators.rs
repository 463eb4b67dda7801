//! Actuators: what stands between a controller's command and the plant — rate limits
//! (steering motors) and box limits (torque, force, angle), applied at the control rate
//! and held (zero-order hold) over the control period.

use nalgebra::DVector;

use crate::control::InputLimits;

/// The actuator block.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuators {
    limits: InputLimits,
    rate_limits: Vec<Option<f64>>,
    applied: DVector<f64>,
}

impl Actuators {
    /// Box `limits`, per-input rate limits (units/s, `None` = unlimited), and the input
    /// held before the first command.
    #[must_use]
    pub fn new(limits: InputLimits, rate_limits: Vec<Option<f64>>, initial: DVector<f64>) -> Self {
        Self {
            limits,
            rate_limits,
            applied: initial,
        }
    }

    /// The input currently applied.
    #[must_use]
    pub fn applied(&self) -> &DVector<f64> {
        &self.applied
    }

    /// Applies `command` for a period of `dt_secs`: each rate-limited input moves at
    /// most `rate·dt` from the held value, then every input is clamped to its box.
    /// Returns the applied input (also held until the next call).
    pub fn apply(&mut self, command: &DVector<f64>, dt_secs: f64) -> &DVector<f64> {
        let mut u = command.clone();
        for (i, lim) in self.rate_limits.iter().enumerate() {
            if let Some(rate) = lim {
                let step = rate * dt_secs;
                let (lo, hi) = (self.applied[i] - step, self.applied[i] + step);
                // A non-finite held value leaves no interval: the command becomes NaN
                // and the loop classifies the run (`non_finite_state`), never a panic.
                u[i] = if lo <= hi {
                    u[i].clamp(lo, hi)
                } else {
                    f64::NAN
                };
            }
        }
        let mut applied = self.limits.saturate(&u).0;
        // A NaN command is a failure to report, not a zero to apply: it stays NaN and
        // the loop ends the run as `non_finite_state`.
        for (a, c) in applied.iter_mut().zip(u.iter()) {
            if c.is_nan() {
                *a = f64::NAN;
            }
        }
        self.applied = applied;
        &self.applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_then_box_limits() {
        let mut a = Actuators::new(
            InputLimits::symmetric(&[100.0, 0.5]),
            vec![None, Some(1.0)],
            DVector::zeros(2),
        );
        let u = a
            .apply(&DVector::from_column_slice(&[250.0, 0.4]), 0.1)
            .clone();
        assert_eq!(u, DVector::from_column_slice(&[100.0, 0.1]));
        let u = a
            .apply(&DVector::from_column_slice(&[-50.0, -0.4]), 0.1)
            .clone();
        assert!((u[1] - 0.0).abs() < 1e-15 && u[0] == -50.0);
    }

    #[test]
    fn a_non_finite_held_value_gives_nan_not_a_panic() {
        let mut a = Actuators::new(
            InputLimits::symmetric(&[100.0, 0.5]),
            vec![None, Some(1.0)],
            DVector::from_column_slice(&[0.0, f64::NAN]),
        );
        let u = a
            .apply(&DVector::from_column_slice(&[1.0, 0.1]), 0.1)
            .clone();
        assert!(u[1].is_nan() && u[0] == 1.0, "{u}");
    }
}
