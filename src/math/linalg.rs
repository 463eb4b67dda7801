//! Small dense linear-algebra helpers shared by the Riccati solver, the filters and the
//! tests: eigenvalues (through faer, whose non-symmetric eigensolver is robust on the
//! defective and nearly defective matrices that vehicle linearizations produce), rank
//! tests, definiteness tests and symmetric parts.

use faer::c64;
use nalgebra::{Complex, DMatrix};

/// Why an eigenvalue or singular-value computation could not be done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SpectrumError {
    /// The matrix held NaN or infinite entries.
    #[error("matrix has non-finite entries")]
    NonFinite,
    /// The iterative eigen/SVD algorithm did not converge.
    #[error("eigenvalue or singular value iteration did not converge")]
    NoConvergence,
}

fn to_faer(m: &DMatrix<f64>) -> faer::Mat<f64> {
    faer::Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

fn all_finite(m: &DMatrix<f64>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// Eigenvalues of a real square matrix.
///
/// # Errors
/// [`SpectrumError`] if the matrix is not finite or the QR iteration fails.
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, SpectrumError> {
    if !all_finite(m) {
        return Err(SpectrumError::NonFinite);
    }
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    let ev = to_faer(m)
        .eigenvalues()
        .map_err(|_| SpectrumError::NoConvergence)?;
    Ok(ev.into_iter().map(|z| Complex::new(z.re, z.im)).collect())
}

/// Spectral abscissa `max Re λ(m)`: negative if and only if `m` is Hurwitz.
///
/// # Errors
/// As [`eigenvalues`].
pub fn spectral_abscissa(m: &DMatrix<f64>) -> Result<f64, SpectrumError> {
    Ok(eigenvalues(m)?
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max))
}

/// Singular values (descending) of a complex matrix given by its real and imaginary
/// parts.
///
/// # Errors
/// As [`eigenvalues`].
pub fn complex_singular_values(
    re: &DMatrix<f64>,
    im: &DMatrix<f64>,
) -> Result<Vec<f64>, SpectrumError> {
    if !all_finite(re) || !all_finite(im) {
        return Err(SpectrumError::NonFinite);
    }
    let m = faer::Mat::<c64>::from_fn(re.nrows(), re.ncols(), |i, j| {
        c64::new(re[(i, j)], im[(i, j)])
    });
    m.singular_values()
        .map_err(|_| SpectrumError::NoConvergence)
}

/// Singular values (descending) of a real matrix.
///
/// # Errors
/// As [`eigenvalues`].
pub fn singular_values(m: &DMatrix<f64>) -> Result<Vec<f64>, SpectrumError> {
    if !all_finite(m) {
        return Err(SpectrumError::NonFinite);
    }
    to_faer(m)
        .singular_values()
        .map_err(|_| SpectrumError::NoConvergence)
}

/// Numerical rank: the number of singular values above `rel_tol · σ_max`.
///
/// # Errors
/// As [`eigenvalues`].
pub fn rank(m: &DMatrix<f64>, rel_tol: f64) -> Result<usize, SpectrumError> {
    let s = singular_values(m)?;
    let smax = s.first().copied().unwrap_or(0.0);
    if smax == 0.0 {
        return Ok(0);
    }
    Ok(s.iter().filter(|&&v| v > rel_tol * smax).count())
}

/// `(m + mᵀ)/2`.
#[must_use]
pub fn symmetric_part(m: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = m.clone();
    symmetrize(&mut out);
    out
}

/// Replaces the square matrix `m` by `(m + mᵀ)/2` in place.
pub fn symmetrize(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for j in 0..n {
        for i in 0..j {
            let v = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

/// True when the symmetric matrix `m` is positive definite (Cholesky succeeds).
#[must_use]
pub fn is_positive_definite(m: &DMatrix<f64>) -> bool {
    all_finite(m) && m.nrows() == m.ncols() && m.clone().cholesky().is_some()
}

/// A square matrix with `diag` on its diagonal.
#[must_use]
pub fn diag(diag: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(diag))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_eigenvalues_are_imaginary_pair() {
        let m = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 2.0, 0.0]);
        let mut ev = eigenvalues(&m).expect("finite");
        ev.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert!((ev[0].im + 2.0).abs() < 1e-12 && ev[0].re.abs() < 1e-12);
        assert!((ev[1].im - 2.0).abs() < 1e-12 && ev[1].re.abs() < 1e-12);
    }

    #[test]
    fn rank_of_outer_product_is_one() {
        let u = nalgebra::DVector::from_column_slice(&[1.0, 2.0, 3.0]);
        let m = &u * u.transpose();
        assert_eq!(rank(&m, 1e-10).expect("finite"), 1);
        assert_eq!(rank(&DMatrix::identity(4, 4), 1e-10).expect("finite"), 4);
    }

    #[test]
    fn non_finite_input_is_an_error() {
        let m = DMatrix::from_element(2, 2, f64::NAN);
        assert_eq!(eigenvalues(&m), Err(SpectrumError::NonFinite));
        assert!(!is_positive_definite(&m));
    }
}
