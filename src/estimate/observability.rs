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
    let Some(vt) = svd.v_t else { return DMatrix::zeros(n, 0) };
    let mut cols = Vec::new();
    for i in 0..n {
        let s = svd.singular_values.get(i).copied().unwrap_or(0.0);
        if s <= 1e-9 * smax {
            cols.push(vt.row(i).transpose());
        }
    }
    // nalgebra's thin SVD of a tall matrix gives n singular values; wide cases cannot
    // occur here (p·n ≥ n).
    if cols.is_empty() { DMatrix::zeros(n, 0) } else { DMatrix::from_columns(&cols) }
}
