//! Allocation-light dense kernels for the per-control-step hot path (matrices of order
//! ≤ 100 stored column-major in flat slices): LU with partial pivoting, solves, and
//! in-place inversion with the log-determinant. Generic `DMatrix` code spends most of
//! its time on bounds checks and temporaries at these sizes.

/// Partial pivoting: the row `i ≥ k` with the largest `|a[i, k]|`; `None` when that
/// is zero or not finite (singular to working precision).
fn pivot_row(a: &[f64], n: usize, k: usize) -> Option<usize> {
    let col = &a[k * n + k..k * n + n];
    let (offset, best) = col
        .iter()
        .map(|v| v.abs())
        .enumerate()
        .fold(
            (0, -1.0),
            |acc, (i, v)| if v > acc.1 { (i, v) } else { acc },
        );
    (best > 0.0 && best.is_finite()).then_some(k + offset)
}

/// LU factorization with partial pivoting, in place: `a` (n×n, column-major) becomes
/// `L\U` (unit lower `L`), `perm[i]` is the row swapped with `i` at step `i`.
/// Returns `(ln|det|, sign det)`, or `None` if a pivot is exactly zero or not finite.
pub fn lu_in_place(a: &mut [f64], n: usize, perm: &mut [usize]) -> Option<(f64, f64)> {
    debug_assert!(a.len() >= n * n && perm.len() >= n);
    let mut log_det = 0.0;
    let mut sign = 1.0;
    for k in 0..n {
        let p = pivot_row(a, n, k)?;
        perm[k] = p;
        if p != k {
            sign = -sign;
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
        }
        let pivot = a[k * n + k];
        log_det += pivot.abs().ln();
        if pivot < 0.0 {
            sign = -sign;
        }
        let inv = 1.0 / pivot;
        for v in &mut a[k * n + k + 1..k * n + n] {
            *v *= inv;
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let col_k = &left[k * n + k + 1..k * n + n];
        for col_j in right.chunks_exact_mut(n) {
            let akj = col_j[k];
            if akj != 0.0 {
                for (x, &l) in col_j[k + 1..].iter_mut().zip(col_k) {
                    *x -= l * akj;
                }
            }
        }
    }
    Some((log_det, sign))
}

/// Solves `A x = b` in place with the factors from [`lu_in_place`].
pub fn lu_solve_in_place(lu: &[f64], n: usize, perm: &[usize], b: &mut [f64]) {
    for (k, &p) in perm.iter().enumerate().take(n) {
        b.swap(k, p);
    }
    // L y = b (unit lower), column-oriented.
    for k in 0..n {
        let bk = b[k];
        if bk != 0.0 {
            let (head, tail) = b.split_at_mut(k + 1);
            let _ = head;
            for (x, &l) in tail.iter_mut().zip(&lu[k * n + k + 1..k * n + n]) {
                *x -= l * bk;
            }
        }
    }
    // U x = y.
    for k in (0..n).rev() {
        b[k] /= lu[k * n + k];
        let bk = b[k];
        if bk != 0.0 {
            for (x, &u) in b[..k].iter_mut().zip(&lu[k * n..k * n + k]) {
                *x -= u * bk;
            }
        }
    }
}

/// Inverts `a` (n×n, column-major) in place by Gauss–Jordan elimination with partial
/// pivoting (every inner loop runs over a whole contiguous column); returns
/// `(ln|det|, sign det)` of the original, or `None` if a pivot vanishes or the result is
/// not finite. `perm` is scratch space.
pub fn invert_in_place(a: &mut [f64], n: usize, perm: &mut Vec<usize>) -> Option<(f64, f64)> {
    perm.clear();
    perm.resize(n, 0);
    let mut log_det = 0.0;
    let mut sign = 1.0;
    for k in 0..n {
        let p = pivot_row(a, n, k)?;
        perm[k] = p;
        if p != k {
            sign = -sign;
            for col in a.chunks_exact_mut(n) {
                col.swap(k, p);
            }
        }
        let pivot = a[k * n + k];
        log_det += pivot.abs().ln();
        if pivot < 0.0 {
            sign = -sign;
        }
        let inv = 1.0 / pivot;
        // Column k becomes the multipliers −a_ik/a_kk (and 1/a_kk at k).
        let mut mult = [0.0_f64; 128];
        let use_stack = n <= mult.len();
        let mut heap;
        let m: &mut [f64] = if use_stack {
            &mut mult[..n]
        } else {
            heap = vec![0.0; n];
            &mut heap
        };
        for (mi, &v) in m.iter_mut().zip(&a[k * n..k * n + n]) {
            *mi = -v * inv;
        }
        m[k] = inv;
        for (j, col) in a.chunks_exact_mut(n).enumerate() {
            if j == k {
                col.copy_from_slice(m);
                continue;
            }
            let akj = col[k];
            if akj != 0.0 {
                col[k] = 0.0;
                for (x, &mi) in col.iter_mut().zip(m.iter()) {
                    *x += mi * akj;
                }
            }
        }
    }
    // Undo the row interchanges as column interchanges, in reverse.
    for k in (0..n).rev() {
        let p = perm[k];
        if p != k {
            for i in 0..n {
                a.swap(k * n + i, p * n + i);
            }
        }
    }
    if a[..n * n].iter().all(|v| v.is_finite()) {
        Some((log_det, sign))
    } else {
        None
    }
}

/// Padded column stride of the fast path of [`mul`] and [`mul_tn`].
const PAD: usize = 8;

/// `C = A B` with all dimensions ≤ 8, in 8-row padded column-major buffers: the inner
/// loop has a fixed length of 8, which the compiler turns into two full-width SIMD
/// multiply-adds.
fn mul_padded(
    a: &[f64; PAD * PAD],
    b: &nalgebra::DMatrix<f64>,
    k: usize,
    n: usize,
) -> [f64; PAD * PAD] {
    let mut out = [0.0; PAD * PAD];
    let bv = b.as_slice();
    for j in 0..n {
        let mut col = [0.0; PAD];
        for p in 0..k {
            let bpj = bv[j * k + p];
            let acol: &[f64; PAD] = a[p * PAD..(p + 1) * PAD].try_into().unwrap_or(&[0.0; PAD]);
            for i in 0..PAD {
                col[i] += acol[i] * bpj;
            }
        }
        out[j * PAD..(j + 1) * PAD].copy_from_slice(&col);
    }
    out
}

fn unpad(buf: &[f64; PAD * PAD], m: usize, n: usize) -> nalgebra::DMatrix<f64> {
    nalgebra::DMatrix::from_fn(m, n, |i, j| buf[j * PAD + i])
}

/// `A B` for small dynamic matrices. Up to 8×8 it runs a fixed-width SIMD kernel;
/// larger products use a plain column-major loop (for the orders of this crate both beat
/// the packed GEMM kernels, whose packing dominates at these sizes).
#[must_use]
pub fn mul(a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>) -> nalgebra::DMatrix<f64> {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    debug_assert_eq!(k, b.nrows());
    if m <= PAD && k <= PAD && n <= PAD {
        let mut ap = [0.0; PAD * PAD];
        for (p, col) in a.as_slice().chunks_exact(m).enumerate() {
            ap[p * PAD..p * PAD + m].copy_from_slice(col);
        }
        return unpad(&mul_padded(&ap, b, k, n), m, n);
    }
    let (av, bv) = (a.as_slice(), b.as_slice());
    let mut out = vec![0.0; m * n];
    for j in 0..n {
        let col = &mut out[j * m..(j + 1) * m];
        for p in 0..k {
            let bpj = bv[j * k + p];
            for (o, &aip) in col.iter_mut().zip(&av[p * m..(p + 1) * m]) {
                *o += aip * bpj;
            }
        }
    }
    nalgebra::DMatrix::from_vec(m, n, out)
}

/// `Aᵀ B` for small dynamic matrices (same kernels as [`mul`]).
#[must_use]
pub fn mul_tn(a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>) -> nalgebra::DMatrix<f64> {
    let (k, m, n) = (a.nrows(), a.ncols(), b.ncols());
    debug_assert_eq!(k, b.nrows());
    if m <= PAD && k <= PAD && n <= PAD {
        // Aᵀ into the padded buffer: column p of Aᵀ is row p of A.
        let mut ap = [0.0; PAD * PAD];
        for (i, col) in a.as_slice().chunks_exact(k).enumerate() {
            for (p, &v) in col.iter().enumerate() {
                ap[p * PAD + i] = v;
            }
        }
        return unpad(&mul_padded(&ap, b, k, n), m, n);
    }
    mul(&a.transpose(), b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn inverse_and_determinant_match_nalgebra() {
        let m = DMatrix::from_fn(7, 7, |i, j| {
            ((i * 5 + j * 3) % 7) as f64 - 2.5 + if i == j { 4.0 } else { 0.0 }
        });
        let mut flat = m.as_slice().to_vec();
        let mut perm = Vec::new();
        let (log_det, sign) = invert_in_place(&mut flat, 7, &mut perm).expect("regular");
        let inv = DMatrix::from_column_slice(7, 7, &flat);
        assert!((&m * inv - DMatrix::identity(7, 7)).amax() < 1e-12);
        let det = m.determinant();
        assert!((sign * log_det.exp() - det).abs() < 1e-10 * det.abs());
    }

    #[test]
    fn products_match_nalgebra_at_every_size() {
        for (m, k, n) in [
            (1, 1, 1),
            (3, 5, 2),
            (6, 6, 6),
            (8, 8, 8),
            (8, 3, 7),
            (9, 4, 6),
            (12, 12, 12),
        ] {
            let a = DMatrix::from_fn(m, k, |i, j| (i as f64 + 1.0) * 0.3 - (j as f64) * 0.7);
            let b = DMatrix::from_fn(k, n, |i, j| (i * j) as f64 * 0.1 + 1.0);
            assert!((mul(&a, &b) - &a * &b).amax() < 1e-12, "mul {m}x{k}x{n}");
            let at = a.transpose();
            assert!(
                (mul_tn(&at, &b) - &a * &b).amax() < 1e-12,
                "mul_tn {m}x{k}x{n}"
            );
        }
    }

    #[test]
    fn singular_is_none() {
        let mut flat = vec![1.0, 2.0, 2.0, 4.0];
        let mut perm = Vec::new();
        assert!(invert_in_place(&mut flat, 2, &mut perm).is_none());
    }
}
