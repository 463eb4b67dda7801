//! Continuous Lyapunov equation `Aᵀ X + X A + C = 0` for symmetric `X`.
//!
//! Solved as a linear system in the `n(n+1)/2` unknowns of the upper triangle of `X`
//! (Kronecker form restricted to symmetric matrices). For the state dimensions of this
//! crate (n ≤ 12: at most 78 unknowns) this is both exact to rounding and faster than a
//! Schur-based Bartels–Stewart solver would be to write and run. It is the inner step of
//! the Newton refinement and warm start of [`crate::math::riccati`].

use nalgebra::DMatrix;

/// Index of `X[(i, j)]`, `i ≤ j`, in the packed upper triangle.
fn packed(i: usize, j: usize, n: usize) -> usize {
    let (a, b) = if i <= j { (i, j) } else { (j, i) };
    // Rows 0..a of the upper triangle hold n + (n-1) + … + (n-a+1) entries.
    a * n - a * a.saturating_sub(1) / 2 + (b - a)
}

/// The factored operator `X ↦ AᵀX + XA` on symmetric matrices, reusable for several
/// right-hand sides (the chord steps of the Riccati warm start).
#[derive(Debug, Clone)]
pub struct LyapunovOperator {
    n: usize,
    lu: Vec<f64>,
    perm: Vec<usize>,
}

impl LyapunovOperator {
    /// Factors the operator for `A`; `None` when it is singular to working precision,
    /// i.e. when `A` has eigenvalues with `λᵢ + λⱼ = 0`.
    #[must_use]
    pub fn new(a: &DMatrix<f64>) -> Option<Self> {
        let n = a.nrows();
        if a.ncols() != n {
            return None;
        }
        let m = n * (n + 1) / 2;
        let mut op = vec![0.0; m * m];
        for i in 0..n {
            for j in i..n {
                let row = packed(i, j, n);
                // (AᵀX)_ij = Σ_k A_ki X_kj ;  (XA)_ij = Σ_k X_ik A_kj   (column-major op)
                for k in 0..n {
                    op[packed(k, j, n) * m + row] += a[(k, i)];
                    op[packed(i, k, n) * m + row] += a[(k, j)];
                }
            }
        }
        let mut perm = vec![0; m];
        crate::math::small::lu_in_place(&mut op, m, &mut perm)?;
        Some(Self { n, lu: op, perm })
    }

    /// Solves `Aᵀ X + X A + C = 0` for symmetric `X` (`C` symmetrized).
    #[must_use]
    pub fn solve(&self, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        let n = self.n;
        if c.shape() != (n, n) {
            return None;
        }
        let m = n * (n + 1) / 2;
        let mut rhs = vec![0.0; m];
        for i in 0..n {
            for j in i..n {
                rhs[packed(i, j, n)] = -0.5 * (c[(i, j)] + c[(j, i)]);
            }
        }
        crate::math::small::lu_solve_in_place(&self.lu, m, &self.perm, &mut rhs);
        if rhs.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut x = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            for j in i..n {
                let v = rhs[packed(i, j, n)];
                x[(i, j)] = v;
                x[(j, i)] = v;
            }
        }
        Some(x)
    }
}

/// Solves `Aᵀ X + X A + C = 0` (with `C` symmetric) for symmetric `X`.
///
/// Returns `None` when the operator `X ↦ AᵀX + XA` is singular to working precision,
/// i.e. when `A` has eigenvalues `λᵢ + λⱼ = 0`.
#[must_use]
pub fn solve_lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    LyapunovOperator::new(a)?.solve(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_indices_are_a_bijection() {
        for n in 1..13 {
            let mut seen = vec![false; n * (n + 1) / 2];
            for i in 0..n {
                for j in i..n {
                    let k = packed(i, j, n);
                    assert!(!seen[k], "n={n} duplicate at ({i},{j})");
                    seen[k] = true;
                    assert_eq!(k, packed(j, i, n));
                }
            }
            assert!(seen.iter().all(|&s| s));
        }
    }

    #[test]
    fn solves_a_stable_system() {
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, 0.0, -3.0, 1.0, 0.5, 0.0, -2.0]);
        let c = DMatrix::from_row_slice(3, 3, &[2.0, 0.3, 0.1, 0.3, 1.0, 0.0, 0.1, 0.0, 4.0]);
        let x = solve_lyapunov(&a, &c).expect("stable A");
        let res = a.transpose() * &x + &x * &a + &c;
        assert!(res.norm() < 1e-12, "residual {}", res.norm());
    }

    #[test]
    fn singular_operator_is_none() {
        // λ = 0 makes λ + λ = 0.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, -1.0]);
        assert!(solve_lyapunov(&a, &DMatrix::identity(2, 2)).is_none());
    }
}
