//! [`RateSteered`]: a truth plant driven by steering *rates*, for the actuator-aware
//! design model ([`crate::model::actuated::ActuatedModel`]).
//!
//! The wrapper integrates each steering rate `ν` into the steering command `δ_c` at the
//! physics rate and hands the plant its usual input with `δ_c` in place of `ν`: a
//! steer-by-wire interface that takes rate commands. Its truth is the plant's, followed
//! per steering channel by `δ_c` and the road-wheel angle `δ`: the plant's own servo
//! angle when it models its servos (the Rapier plant), else the first-order servo lag
//! `δ̇ = (δ_c − δ)/τ` the wrapper applies itself (the design-model plant), with `δ_c`
//! clamped to the steering's angle limit as its target. `δ_c` is a pure integrator
//! and is not clamped: a command beyond the stop holds the wheels at the stop.

use nalgebra::DVector;

use super::{Plant, PlantFault, PlantVisual};
use crate::model::DynamicModel;
use crate::model::actuated::ActuatedModel;

/// A plant steered by rates (see the module documentation).
pub struct RateSteered {
    inner: Box<dyn Plant>,
    model: ActuatedModel,
    /// Angle limit per channel, rad (the wrapper's own servo).
    max_steer: Vec<f64>,
    command: Vec<f64>,
    servo: Vec<f64>,
    truth: DVector<f64>,
}

impl RateSteered {
    /// `inner` (in the base model's coordinates) behind rate-commanded steering of
    /// `model`'s channels, the commands and servo angles starting at `initial`, angle
    /// limits `max_steer` (rad, per channel).
    #[must_use]
    pub fn new(
        inner: Box<dyn Plant>,
        model: ActuatedModel,
        max_steer: Vec<f64>,
        initial: &[f64],
    ) -> Self {
        let mut p = Self {
            command: initial.to_vec(),
            servo: initial.to_vec(),
            truth: DVector::zeros(model.nx()),
            inner,
            model,
            max_steer,
        };
        p.refresh();
        p
    }

    fn refresh(&mut self) {
        let nb = self.model.nx_base();
        let base = self.inner.truth();
        self.truth.rows_mut(0, nb).copy_from(&base.rows(0, nb));
        let servos = self.inner.steer_servos();
        for j in 0..self.command.len() {
            let i = self.model.command_state(j);
            self.truth[i] = self.command[j];
            self.truth[i + 1] = servos.map_or(self.servo[j], |(a, _)| a[j]);
        }
    }

    /// The plant's input for the design input `u`: each rate replaced by the command
    /// (plants with servos) or the wrapper's servo angle (plants without).
    fn base_input(&self, u: &DVector<f64>) -> DVector<f64> {
        let own = self.inner.steer_servos().is_none();
        let mut ub = u.clone();
        for (j, &ch) in self.model.channels().iter().enumerate() {
            ub[ch] = if own { self.servo[j] } else { self.command[j] };
        }
        ub
    }
}

impl Plant for RateSteered {
    fn truth(&self) -> &DVector<f64> {
        &self.truth
    }

    fn step(&mut self, u: &DVector<f64>, dt_secs: f64) -> Result<(), PlantFault> {
        let own = self.inner.steer_servos().is_none();
        let decay = 1.0 - (-dt_secs / self.model.servo_s).exp();
        for (j, &ch) in self.model.channels().iter().enumerate() {
            self.command[j] += u[ch] * dt_secs;
            if own {
                // Exact for the command held over the step, clamped at the stops.
                let m = self.max_steer[j];
                let target = if self.command[j].is_nan() {
                    f64::NAN
                } else {
                    self.command[j].clamp(-m, m)
                };
                self.servo[j] += (target - self.servo[j]) * decay;
            }
        }
        let ub = self.base_input(u);
        let result = self.inner.step(&ub, dt_secs);
        self.refresh();
        if result.is_ok() && !self.truth.iter().all(|v| v.is_finite()) {
            return Err(PlantFault::NonFinite);
        }
        result
    }

    fn derivative(&self, u: &DVector<f64>) -> DVector<f64> {
        let nb = self.model.nx_base();
        let db = self.inner.derivative(&self.base_input(u));
        let mut out = DVector::zeros(self.model.nx());
        out.rows_mut(0, nb).copy_from(&db.rows(0, nb));
        let servos = self.inner.steer_servos();
        for (j, &ch) in self.model.channels().iter().enumerate() {
            let i = self.model.command_state(j);
            out[i] = u[ch];
            out[i + 1] = servos.map_or_else(
                || {
                    let m = self.max_steer[j];
                    (self.command[j].clamp(-m, m) - self.servo[j]) / self.model.servo_s
                },
                |(_, r)| r[j],
            );
        }
        out
    }

    fn name(&self) -> &str {
        self.inner.name()
    }

    fn visual(&self) -> PlantVisual {
        self.inner.visual()
    }

    fn steer_servos(&self) -> Option<([f64; 2], [f64; 2])> {
        self.inner.steer_servos()
    }

    fn diagnostic_names(&self) -> Vec<String> {
        self.inner.diagnostic_names()
    }

    fn diagnostics(&self) -> Vec<f64> {
        self.inner.diagnostics()
    }

    fn motion(&self) -> Option<super::BodyMotion> {
        self.inner.motion()
    }

    fn rigid_velocity(&self) -> Option<[f64; 3]> {
        self.inner.rigid_velocity()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelForm;
    use crate::model::actuated::ActuatedBase;
    use crate::model::any::AnyModel;
    use crate::model::car::{CarModel, CarParams};
    use crate::plant::ModelPlant;

    #[test]
    fn rates_integrate_into_the_command_and_the_servo_lags_behind() {
        let car = CarModel::new(CarParams::mid_size_car(), ModelForm::Full);
        let model = ActuatedModel::new(ActuatedBase::Car(car), 0.05);
        let x0 = DVector::from_column_slice(&[0.0, 0.0, 10.0, 0.0, 0.0, 0.0]);
        let inner = Box::new(ModelPlant::new(AnyModel::Car(car), x0));
        let mut p = RateSteered::new(inner, model, vec![0.5], &[0.0]);
        assert_eq!(p.truth().len(), 8);
        let u = DVector::from_column_slice(&[0.0, 0.1]);
        let h = 1e-3;
        for _ in 0..1000 {
            p.step(&u, h).expect("finite");
        }
        let x = p.truth();
        // δ_c = ν t; δ the lag of the ramp: ν (t − τ (1 − e^{−t/τ})).
        assert!((x[6] - 0.1).abs() < 1e-12, "{}", x[6]);
        let tau: f64 = 0.05;
        let exact = 0.1 * (1.0 - tau * (1.0 - (-1.0 / tau).exp()));
        assert!((x[7] - exact).abs() < 2e-4, "{} vs {exact}", x[7]);
        // The car turns left with the servo's angle, and the derivative says so.
        assert!(x[5] > 0.0);
        let d = p.derivative(&u);
        assert!((d[6] - 0.1).abs() < 1e-15);
        assert!((d[7] - (x[6] - x[7]) / tau).abs() < 1e-12);
        // The command winds past the stop; the servo stays at it.
        let fast = DVector::from_column_slice(&[0.0, 1.0]);
        for _ in 0..2000 {
            p.step(&fast, h).expect("finite");
        }
        assert!(p.truth()[6] > 0.5 && (p.truth()[7] - 0.5).abs() < 1e-6);
    }
}
