//! Shipped nominal vehicles and controller tunings (what the CLI, the benchmarks and
//! the tests use until the vehicle files of `vehicles/*.toml` carry them).
//!
//! Tunings follow Bryson's rule, `Q_ii = 1/e_max²`, `R_jj = 1/u_max²`, with the chapter's
//! scalar `r = 1` and per-input weights. The chapter's own `Q = I`, `r = 0.01` asks for
//! 70 rad of steering per metre of lateral error on this car and diverges under
//! saturation; it is available through [`HinfTuning::new`].

use crate::control::InputLimits;
use crate::control::hinf::HinfTuning;

/// Car: errors of 0.5 m (X), 0.1 m (Y), 0.5 m/s (V_x, V_y), 0.05 rad (ψ), 0.2 rad/s
/// (r); inputs of 1000 N·m and 0.1 rad. Feasible for ρ above ≈ 8 at typical points.
#[must_use]
pub fn car_tuning(rho: f64) -> HinfTuning {
    HinfTuning::new(
        vec![4.0, 100.0, 4.0, 4.0, 400.0, 25.0],
        1.0,
        vec![1e-6, 100.0],
        rho,
    )
}

/// Car actuator limits: ±3000 N·m, ±0.5 rad.
#[must_use]
pub fn car_limits() -> InputLimits {
    InputLimits::symmetric(&[3000.0, 0.5])
}

/// 4WS: the car's state weights; inputs of 2000 N per axle and 0.1 rad on each axle.
#[must_use]
pub fn ws4_tuning(rho: f64) -> HinfTuning {
    HinfTuning::new(
        vec![4.0, 100.0, 4.0, 4.0, 400.0, 25.0],
        1.0,
        vec![2.5e-7, 100.0, 100.0],
        rho,
    )
}

/// 4WS actuator limits: ±4000 N per axle, ±0.5 rad front, ±0.3 rad rear.
#[must_use]
pub fn ws4_limits() -> InputLimits {
    InputLimits::symmetric(&[4000.0, 0.5, 0.3])
}

/// Truck–trailer on the trailer-axle model `[x_i, y_i, θ, ψ]`: errors of 1 m (x_i),
/// 0.3 m (y_i), 1 rad (θ, ψ); inputs of 1 m/s and 1 rad/s.
#[must_use]
pub fn truck_tuning(rho: f64) -> HinfTuning {
    HinfTuning::new(vec![1.0, 10.0, 1.0, 1.0], 1.0, vec![1.0, 1.0], rho)
}

/// Truck limits: ±8 m/s, ±0.6 rad/s.
#[must_use]
pub fn truck_limits() -> InputLimits {
    InputLimits::symmetric(&[8.0, 0.6])
}
