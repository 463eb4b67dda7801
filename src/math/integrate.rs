//! Fixed-step integration of `ẋ = f(x, u)` with a zero-order-held input.

use nalgebra::DVector;

use crate::model::DynamicModel;

/// One classical Runge–Kutta (RK4) step of length `dt_secs` with `u` held constant.
#[must_use]
pub fn rk4_step<M: DynamicModel + ?Sized>(
    model: &M,
    x: &DVector<f64>,
    u: &DVector<f64>,
    dt_secs: f64,
) -> DVector<f64> {
    let k1 = model.f(x, u);
    let k2 = model.f(&(x + &k1 * (0.5 * dt_secs)), u);
    let k3 = model.f(&(x + &k2 * (0.5 * dt_secs)), u);
    let k4 = model.f(&(x + &k3 * dt_secs), u);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt_secs / 6.0)
}

/// Integrates over `duration_secs` with `substeps` equal RK4 steps (at least one).
#[must_use]
pub fn rk4<M: DynamicModel + ?Sized>(
    model: &M,
    x: &DVector<f64>,
    u: &DVector<f64>,
    duration_secs: f64,
    substeps: usize,
) -> DVector<f64> {
    let n = substeps.max(1);
    #[allow(clippy::cast_precision_loss)] // substep counts are small
    let h = duration_secs / n as f64;
    let mut state = x.clone();
    for _ in 0..n {
        state = rk4_step(model, &state, u, h);
    }
    state
}
