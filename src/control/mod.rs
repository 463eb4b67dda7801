//! Controllers: each turns an estimate `x̂` and a reference sample `(x_d, u_d)` into an
//! input `u`, plus per-step diagnostics.
//!
//! - [`hinf::HinfController`]: the chapter's nonlinear H∞ controller (Jacobian
//!   linearization at `(x̂, u_prev)` and a Riccati solve at every step); with
//!   `ρ = ∞` it is the LQR baseline ([`hinf::HinfTuning::lqr`]).
//! - [`flatness::FlatnessController`]: flatness-based velocity control of the 3-DOF
//!   model (§8.5.3), with the disturbance observer's compensation.
//! - [`geometric::GeometricController`]: the pure-pursuit and Stanley baselines with a
//!   PI speed loop (not yet wired into the loop; issue 7).

pub mod flatness;
pub mod geometric;
pub mod hinf;

use nalgebra::DVector;

/// Box limits on the inputs (saturation), in the model's input units.
#[derive(Debug, Clone, PartialEq)]
pub struct InputLimits {
    /// Lower bound per input.
    pub lower: DVector<f64>,
    /// Upper bound per input.
    pub upper: DVector<f64>,
}

impl InputLimits {
    /// Symmetric limits `[-max, max]`.
    #[must_use]
    pub fn symmetric(max: &[f64]) -> Self {
        let upper = DVector::from_column_slice(max);
        Self {
            lower: -&upper,
            upper,
        }
    }

    /// Clamps `u` into the box; returns whether any component was clipped. NaN inputs
    /// are mapped to the nearest bound of zero's side (a controller never emits NaN).
    #[must_use]
    pub fn saturate(&self, u: &DVector<f64>) -> (DVector<f64>, bool) {
        let mut clipped = false;
        let out = DVector::from_iterator(
            u.len(),
            u.iter().enumerate().map(|(i, &v)| {
                let (lo, hi) = (self.lower[i], self.upper[i]);
                let c = if v.is_nan() {
                    0.0_f64.clamp(lo, hi)
                } else {
                    v.clamp(lo, hi)
                };
                if c != v {
                    clipped = true;
                }
                c
            }),
        );
        (out, clipped)
    }
}
