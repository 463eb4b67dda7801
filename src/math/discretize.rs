//! Exact (zero-order-hold) discretization of linear time-invariant models.

use nalgebra::DMatrix;

/// Matrix exponential `e^M` by scaling and squaring with a degree-12 Taylor polynomial.
///
/// `M` is scaled by `2⁻ˢ` until `‖M‖₁ ≤ 1/4`; the truncation error of the polynomial is
/// then below `(1/4)¹³/13! ≈ 2·10⁻¹⁸` relative, i.e. at rounding level, and `s` squarings
/// restore the exponential. Exact for nilpotent matrices of index ≤ 13.
#[must_use]
pub fn expm(m: &DMatrix<f64>) -> DMatrix<f64> {
    let n = m.nrows();
    let norm1 = (0..m.ncols())
        .map(|j| m.column(j).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut squarings = 0_i32;
    let mut scale = 1.0;
    while norm1 * scale > 0.25 && squarings < 1000 {
        scale *= 0.5;
        squarings += 1;
    }
    let ms = m * scale;
    // Horner: I + M(I + M/2(I + M/3(…)))
    let eye = DMatrix::<f64>::identity(n, n);
    let mut acc = eye.clone();
    for k in (1..=12).rev() {
        acc = &eye + (&ms * acc) / f64::from(k);
    }
    for _ in 0..squarings {
        acc = &acc * &acc;
    }
    acc
}

/// ZOH discretization of `ẋ = A x + w`, `E[w wᵀ] = Q_c δ(t−s)` over `dt_secs`:
/// returns `(A_d, Q_d)` with `A_d = e^{A dt}` and `Q_d = ∫₀^dt e^{As} Q_c e^{Aᵀs} ds`,
/// computed exactly by Van Loan's block exponential.
#[must_use]
pub fn discretize_with_noise(
    a: &DMatrix<f64>,
    q_c: &DMatrix<f64>,
    dt_secs: f64,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    // Van Loan (1978): M = [[−A, Q_c], [0, Aᵀ]]·dt, e^M = [[·, F12], [0, F22]],
    // A_d = F22ᵀ, Q_d = A_d · F12.
    let mut big = DMatrix::<f64>::zeros(2 * n, 2 * n);
    big.view_mut((0, 0), (n, n)).copy_from(&(-a * dt_secs));
    big.view_mut((0, n), (n, n)).copy_from(&(q_c * dt_secs));
    big.view_mut((n, n), (n, n))
        .copy_from(&(a.transpose() * dt_secs));
    let e = expm(&big);
    let ad = e.view((n, n), (n, n)).transpose();
    let f12 = e.view((0, n), (n, n)).into_owned();
    let qd = &ad * f12;
    let qd = (&qd + qd.transpose()) * 0.5;
    (ad, qd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_of_rotation_generator() {
        let w = 1.3;
        let t = 0.7;
        let m = DMatrix::from_row_slice(2, 2, &[0.0, -w * t, w * t, 0.0]);
        let e = expm(&m);
        let (c, s) = ((w * t).cos(), (w * t).sin());
        let want = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
        assert!((e - want).norm() < 1e-14);
    }

    #[test]
    fn exponential_of_large_diagonal() {
        let m = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&[-30.0, 2.0, 0.0]));
        let e = expm(&m);
        assert!(((e[(0, 0)] - (-30f64).exp()) / (-30f64).exp()).abs() < 1e-12);
        assert!(((e[(1, 1)] - 2f64.exp()) / 2f64.exp()).abs() < 1e-14);
        assert!((e[(2, 2)] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn van_loan_matches_double_integrator_closed_form() {
        // ẋ = [0 1; 0 0] x + w, Q_c = diag(0, q): Q_d = q [dt³/3 dt²/2; dt²/2 dt].
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let q = 2.5;
        let qc = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, q]);
        let dt = 0.1;
        let (ad, qd) = discretize_with_noise(&a, &qc, dt);
        let want_ad = DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]);
        let want_qd = DMatrix::from_row_slice(
            2,
            2,
            &[
                q * dt.powi(3) / 3.0,
                q * dt * dt / 2.0,
                q * dt * dt / 2.0,
                q * dt,
            ],
        );
        assert!((ad - want_ad).norm() < 1e-15);
        assert!((qd - want_qd).norm() < 1e-15);
    }
}
