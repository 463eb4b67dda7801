//! Observability of linearized models: which states a sensor set can reconstruct.

use nalgebra::DMatrix;

use crate::math::linalg::{self, SpectrumError};

/// The observability matrix `[C; CA; …; CA^{n−1}]`.
#[must_use]
pub fn observability_matrix(a: &DMatrix<f64>, c: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let p = c.nrows();
    let mut o = DMatrix::<f64>::zeros(p * n, n);
    let mut block = c.clone();
    for k in 0..n {
        o.view_mut((k * p, 0), (p, n)).copy_from(&block);
        block = &block * a;
    }
    o
}

/// Rank of the observability matrix (relative tolerance `1e-9`); `n` means observable.
///
/// # Errors
/// [`SpectrumError`] if the matrices are not finite.
pub fn observability_rank(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<usize, SpectrumError> {
    linalg::rank(&observability_matrix(a, c), 1e-9)
}

/// A basis of the unobservable subspace (right singular vectors of the observability
/// matrix with singular values below `1e-9·σ_max`), as columns.
#[must_use]
pub fn unobservable_directions(a: &DMatrix<f64>, c: &DMatrix<f64>) -> DMatrix<f64> {
    let o = observability_matrix(a, c);
    let n = a.nrows();
    let svd = o.svd(false, true);
    let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let Some(vt) = svd.v_t else {
        return DMatrix::zeros(n, 0);
    };
    let mut cols = Vec::new();
    for i in 0..n {
        let s = svd.singular_values.get(i).copied().unwrap_or(0.0);
        if s <= 1e-9 * smax {
            cols.push(vt.row(i).transpose());
        }
    }
    // nalgebra's thin SVD of a tall matrix gives n singular values; wide cases cannot
    // occur here (p·n ≥ n).
    if cols.is_empty() {
        DMatrix::zeros(n, 0)
    } else {
        DMatrix::from_columns(&cols)
    }
}

/// Rank of the output-trajectory sensitivity `S = ∂(y(t₀), y(t₁), …, y(t_N))/∂x(0)` of
/// the *nonlinear* model under a held input `u` (central differences of RK4-simulated
/// outputs; relative tolerance `1e-6`).
///
/// This is local observability of the nonlinear system over the horizon. The frozen
/// test [`observability_rank`] on `(A(x), C(x))` can overstate it when `h` is
/// nonlinear: it drops the `(∂C/∂x)·f` terms of the Lie derivatives. Example: truck
/// position `(x_i + L_i cos ψ, y_i + L_i sin ψ)` on the trailer-axle model has frozen
/// rank 4, yet the truck's motion does not depend on the trailer, so the trailer angle
/// cannot be recovered (sensitivity rank 3).
///
/// # Errors
/// [`SpectrumError`] if the simulation leaves the finite range.
pub fn output_sensitivity_rank<M: crate::model::DynamicModel>(
    model: &M,
    sensors: &dyn crate::estimate::MeasurementModel,
    x0: &nalgebra::DVector<f64>,
    u: &nalgebra::DVector<f64>,
    dt_secs: f64,
    samples: usize,
) -> Result<usize, SpectrumError> {
    let n = x0.len();
    let ny = sensors.ny();
    let simulate = |x: &nalgebra::DVector<f64>| {
        let mut out = Vec::with_capacity(ny * (samples + 1));
        let mut state = x.clone();
        for k in 0..=samples {
            if k > 0 {
                state = crate::math::integrate::rk4(model, &state, u, dt_secs, 4);
            }
            out.extend(sensors.h(&state).iter().copied());
        }
        out
    };
    let mut s = DMatrix::<f64>::zeros(ny * (samples + 1), n);
    for j in 0..n {
        let h = 1e-5 * x0[j].abs().max(1.0);
        let (mut xp, mut xm) = (x0.clone(), x0.clone());
        xp[j] += h;
        xm[j] -= h;
        let (yp, ym) = (simulate(&xp), simulate(&xm));
        for (i, (a, b)) in yp.iter().zip(&ym).enumerate() {
            s[(i, j)] = (a - b) / (2.0 * h);
        }
    }
    linalg::rank(&s, 1e-6)
}
