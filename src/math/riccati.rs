//! Continuous algebraic Riccati equation with an indefinite quadratic term.
//!
//! The nonlinear H∞ controller of the chapter solves, at every control step,
//!
//! ```text
//! Aᵀ P + P A + Q − P ( 2 B R⁻¹ Bᵀ − ρ⁻² L Lᵀ ) P = 0            (8.53), R = r·diag(w)
//! ```
//!
//! for the *stabilizing* solution `P = Pᵀ ≥ 0` (the one that makes `A − S P` Hurwitz,
//! `S = 2 B R⁻¹ Bᵀ − ρ⁻² L Lᵀ`). Because `S` is indefinite, Newton–Kleinman from a
//! stabilizing gain does not apply on its own; the cold solve is Hamiltonian:
//!
//! 1. the matrix sign function of `H = [[A, −S], [−Q, −Aᵀ]]` by the scaled Newton
//!    iteration `Z ← (cZ + (cZ)⁻¹)/2` (determinant scaling `c = |det Z|^{−1/2n}`);
//! 2. the stable invariant subspace `ker(sign H + I)` is the graph of `P`: solve
//!    `[W₁₂; W₂₂ + I] P = −[W₁₁ + I; W₂₁]` in the least-squares sense (QR);
//! 3. Newton refinement: `P⁺` solves `(A − SP)ᵀ P⁺ + P⁺ (A − SP) + Q + P S P = 0`
//!    (quadratically convergent near the solution; the same step is the warm start from
//!    the previous control step's `P`).
//!
//! Every returned solution is *verified*: finite, residual below tolerance, `P ⪰ 0`, and
//! `A − SP` Hurwitz (certified cheaply by the Lyapunov identity
//! `(A−SP)ᵀP + P(A−SP) = −(Q + PSP)` when `P ≻ 0` and `Q + PSP ≻ 0`, otherwise by its
//! eigenvalues). A failure is classified by PBH rank tests into a [`CareError`]: the
//! solver never returns a wrong `P`.
//!
//! With `ρ = ∞` the equation is the LQR equation with input weight `R/2`.

use std::fmt;

use nalgebra::DMatrix;

use crate::math::linalg::{self, SpectrumError};
use crate::math::lyapunov::LyapunovOperator;
use crate::math::small;

/// One instance of the H∞ Riccati equation (8.53).
#[derive(Debug, Clone)]
pub struct CareProblem {
    /// State matrix `A` (n×n).
    pub a: DMatrix<f64>,
    /// Input matrix `B` (n×m).
    pub b: DMatrix<f64>,
    /// State weight `Q` (n×n, symmetric, `Q ⪰ 0`; the chapter takes `Q ≻ 0`).
    pub q: DMatrix<f64>,
    /// Input weight `R` (m×m, symmetric positive definite; the chapter's scalar `r` is
    /// `R = r·I`). Larger `R` → smaller gain, gentler inputs.
    pub r: DMatrix<f64>,
    /// Disturbance input matrix `L` (n×k; the chapter's `L = I`).
    pub l: DMatrix<f64>,
    /// Attenuation level `ρ > 0`; `f64::INFINITY` gives LQR. Smaller `ρ` → more
    /// robustness demanded, until no stabilizing solution exists (`ρ < ρ*`).
    pub rho: f64,
}

impl CareProblem {
    /// The quadratic-term matrix `S = 2 B R⁻¹ Bᵀ − ρ⁻² L Lᵀ`.
    ///
    /// # Errors
    /// [`CareError::InvalidInput`] when `R` is not positive definite.
    pub fn quadratic_term(&self) -> Result<DMatrix<f64>, CareError> {
        let invalid = CareError::InvalidInput {
            what: "input weight R is not symmetric positive definite",
        };
        let m = self.r.nrows();
        let is_diagonal = (0..m).all(|j| (0..m).all(|i| i == j || self.r[(i, j)] == 0.0));
        let rinv_bt = if is_diagonal {
            // The usual case (R = r·diag(w)): scale the rows of Bᵀ.
            if !(0..m).all(|i| self.r[(i, i)] > 0.0) {
                return Err(invalid);
            }
            let mut bt = self.b.transpose();
            for (i, mut row) in bt.row_iter_mut().enumerate() {
                row /= self.r[(i, i)];
            }
            bt
        } else {
            self.r
                .clone()
                .cholesky()
                .ok_or(invalid)?
                .solve(&self.b.transpose())
        };
        let mut s = small::mul(&self.b, &rinv_bt) * 2.0;
        if self.rho.is_finite() {
            s -= small::mul(&self.l, &self.l.transpose()) / (self.rho * self.rho);
        }
        linalg::symmetrize(&mut s);
        Ok(s)
    }

    fn validate(&self) -> Result<(), CareError> {
        let n = self.a.nrows();
        let bad = |what| Err(CareError::InvalidInput { what });
        if n == 0 || self.a.ncols() != n {
            return bad("A must be square and non-empty");
        }
        if self.b.nrows() != n || self.b.ncols() == 0 {
            return bad("B must have as many rows as A and at least one column");
        }
        if self.q.shape() != (n, n) {
            return bad("Q must be n×n");
        }
        let m = self.b.ncols();
        if self.r.shape() != (m, m) {
            return bad("R must be m×m (m = columns of B)");
        }
        if self.l.nrows() != n {
            return bad("L must have as many rows as A");
        }
        if self.rho.is_nan() || self.rho <= 0.0 {
            return bad("rho must be positive (use infinity for LQR)");
        }
        let finite = |m: &DMatrix<f64>| m.iter().all(|v| v.is_finite());
        if !(finite(&self.a)
            && finite(&self.b)
            && finite(&self.q)
            && finite(&self.r)
            && finite(&self.l))
        {
            return bad("A, B, Q, R and L must be finite");
        }
        let tol = 1e-12 * self.q.amax().max(1.0);
        if (0..n).any(|j| (0..j).any(|i| (self.q[(i, j)] - self.q[(j, i)]).abs() > tol)) {
            return bad("Q must be symmetric");
        }
        Ok(())
    }
}

/// Solver settings. The defaults are what the controllers use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CareOptions {
    /// Relative step `‖Z⁺ − Z‖₁/‖Z⁺‖₁` at which the sign iteration stops.
    pub sign_tol: f64,
    /// Iteration cap of the sign function (imaginary-axis eigenvalues never converge).
    pub max_sign_iterations: usize,
    /// Newton refinement steps after the sign function (0 disables refinement).
    pub refine_steps: usize,
    /// Newton steps tried from a warm start before falling back to a cold solve.
    pub warm_newton_steps: usize,
    /// Relative residual below which refinement stops early.
    pub target_residual: f64,
    /// Relative residual above which a solution is rejected as unreliable.
    pub accept_residual: f64,
}

impl Default for CareOptions {
    fn default() -> Self {
        Self {
            sign_tol: 1e-10,
            max_sign_iterations: 100,
            refine_steps: 3,
            warm_newton_steps: 8,
            target_residual: 1e-12,
            accept_residual: 1e-9,
        }
    }
}

/// How a solution was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CareMethod {
    /// Matrix sign function of the Hamiltonian, then Newton refinement.
    SignFunction,
    /// Newton iteration from the caller's previous solution.
    WarmNewton,
}

/// A verified stabilizing solution.
#[derive(Debug, Clone)]
pub struct CareSolution {
    /// The stabilizing solution `P = Pᵀ ⪰ 0`.
    pub p: DMatrix<f64>,
    /// Scaled residual (see [`relative_residual`]).
    pub residual: f64,
    /// Iterations of the sign function (0 for a warm start).
    pub sign_iterations: usize,
    /// Newton steps taken (refinement or warm start).
    pub newton_steps: usize,
    /// Which path produced `P`.
    pub method: CareMethod,
    /// Spectral abscissa of `A − SP` when it was computed (it is skipped when the
    /// Lyapunov certificate already proves stability).
    pub closed_loop_abscissa: Option<f64>,
}

/// Why no solution was returned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CareError {
    /// Inputs of the wrong shape, non-finite, or `R` not positive definite.
    #[error("invalid Riccati problem: {what}")]
    InvalidInput {
        /// What is wrong.
        what: &'static str,
    },
    /// `(A, B)` has an uncontrollable mode with `Re λ ≥ 0`: no feedback can stabilize
    /// it, so no stabilizing solution exists for any `ρ`, `Q`, `R`.
    #[error("(A, B) is not stabilizable: uncontrollable mode at λ = {re:.6e} {im:+.6e}i")]
    NotStabilizable {
        /// Real part of the uncontrollable eigenvalue.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// `(Q, A)` has an unobservable mode with `Re λ ≥ 0` (only possible for singular Q).
    #[error("(Q, A) is not detectable: unobservable mode at λ = {re:.6e} {im:+.6e}i")]
    NotDetectable {
        /// Real part of the unobservable eigenvalue.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// The problem is stabilizable and detectable but the attenuation level is not
    /// achievable: `ρ` is below the feasibility limit `ρ*`.
    #[error(
        "no stabilizing solution for rho = {rho}: {reason} (rho is below the feasibility limit)"
    )]
    NoStabilizingSolution {
        /// The attenuation level asked for.
        rho: f64,
        /// Which check failed.
        reason: FailureReason,
    },
    /// A candidate was found but could not be verified to working precision.
    #[error("Riccati solution numerically unreliable: {reason} (relative residual {residual:.3e})")]
    NumericallyUnreliable {
        /// Relative residual of the best candidate (NaN if none).
        residual: f64,
        /// Which check failed.
        reason: FailureReason,
    },
}

/// The check of the solver that failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailureReason {
    /// The Hamiltonian (or an iterate) was singular.
    SingularIterate,
    /// The sign iteration did not converge (eigenvalues on or near the imaginary axis).
    SignNotConverged,
    /// The stable invariant subspace is not the graph of a matrix.
    SubspaceNotAGraph,
    /// The candidate `P` is not positive semi-definite.
    NotPositiveSemidefinite,
    /// `A − SP` is not Hurwitz.
    ClosedLoopUnstable,
    /// The residual stayed above the acceptance tolerance.
    ResidualTooLarge,
    /// An eigenvalue computation failed.
    SpectrumFailed,
    /// The Hamiltonian has eigenvalues on the imaginary axis (for finite ρ: the
    /// attenuation level is not achievable).
    ImaginaryAxisEigenvalues,
}

impl fmt::Display for FailureReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Self::SingularIterate => "Hamiltonian iterate is singular",
            Self::SignNotConverged => "sign iteration did not converge",
            Self::SubspaceNotAGraph => "stable invariant subspace is not a graph",
            Self::NotPositiveSemidefinite => "candidate P is not positive semi-definite",
            Self::ClosedLoopUnstable => "A - S P is not Hurwitz",
            Self::ResidualTooLarge => "residual above tolerance",
            Self::SpectrumFailed => "eigenvalue computation failed",
            Self::ImaginaryAxisEigenvalues => "Hamiltonian has eigenvalues on the imaginary axis",
        };
        f.write_str(s)
    }
}

/// Solves the H∞ CARE of `problem` for its stabilizing solution.
///
/// `warm` is the previous control step's `P`: when given (and of the right size), up to
/// [`CareOptions::warm_newton_steps`] Newton steps are tried from it first, falling
/// back to the cold Hamiltonian solve if they do not produce a verified solution.
///
/// # Errors
/// A classified [`CareError`]; see the module docs.
pub fn solve_care(
    problem: &CareProblem,
    options: &CareOptions,
    warm: Option<&DMatrix<f64>>,
) -> Result<CareSolution, CareError> {
    problem.validate()?;
    let s = problem.quadratic_term()?;
    let n = problem.a.nrows();

    if let Some(p0) = warm.filter(|p| p.shape() == (n, n) && p.iter().all(|v| v.is_finite()))
        && let Ok(sol) = warm_newton(&problem.a, &s, &problem.q, p0, options)
    {
        return Ok(sol);
    }
    match cold_solve(&problem.a, &s, &problem.q, options) {
        Ok(sol) => Ok(sol),
        Err(fail) => Err(classify(problem, fail)),
    }
}

/// The feasibility limit `ρ*` of `problem` (its own `rho` is ignored): the smallest
/// attenuation level with a verified stabilizing solution, by bisection between `lo`
/// (expanded downwards while it still succeeds) and `hi`, to a relative bracket of
/// `rel_tol`. `None` if `hi` itself has no solution; `Some(0.0)` if even `ρ → 0⁺` down
/// to 1e-12 succeeds.
#[must_use]
pub fn feasibility_limit(
    problem: &CareProblem,
    mut lo: f64,
    mut hi: f64,
    rel_tol: f64,
    options: &CareOptions,
) -> Option<f64> {
    let works = |rho: f64| {
        let mut p = problem.clone();
        p.rho = rho;
        solve_care(&p, options, None).is_ok()
    };
    if !works(hi) {
        return None;
    }
    while works(lo) {
        lo *= 0.5;
        if lo < 1e-12 {
            return Some(0.0);
        }
    }
    while hi - lo > rel_tol * hi {
        let mid = 0.5 * (lo + hi);
        if works(mid) { hi = mid } else { lo = mid }
    }
    Some(hi)
}

/// Internal failure before classification.
#[derive(Debug, Clone, Copy)]
struct Failure {
    reason: FailureReason,
    residual: f64,
}

impl Failure {
    fn new(reason: FailureReason) -> Self {
        Self {
            reason,
            residual: f64::NAN,
        }
    }
}

/// Scaled residual of `Aᵀ P + P A + Q − P S P`:
///
/// ```text
/// ‖AᵀP + PA + Q − PSP‖_F / (‖Q‖_F + 2‖A‖_F‖P‖_F + ‖S‖_F‖P‖_F²)
/// ```
///
/// the normwise backward-error scaling of the equation (the measure in which a
/// backward-stable solver reaches rounding level). A ratio of the residual to the norms
/// of the computed terms would instead floor at `ε‖P‖²‖S‖/‖PSP‖`, which exceeds 1e-9 on
/// ill-conditioned problems (‖P‖ ≈ 10⁸ with a non-normal closed loop) even for the
/// correctly rounded solution.
#[must_use]
pub fn relative_residual(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let res = riccati_residual(a, s, q, p).norm();
    let pn = p.norm();
    let scale = q.norm() + 2.0 * a.norm() * pn + s.norm() * pn * pn;
    if scale > 0.0 { res / scale } else { res }
}

/// `R(P) = AᵀP + PA + Q − PSP`.
fn riccati_residual(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> DMatrix<f64> {
    let atp = small::mul_tn(a, p);
    let sp = small::mul(s, p);
    let psp = small::mul_tn(&sp, p); // (SP)ᵀP = PSP (P, S symmetric)
    let n = p.nrows();
    DMatrix::from_fn(n, n, |i, j| {
        atp[(i, j)] + atp[(j, i)] + q[(i, j)] - psp[(i, j)]
    })
}

/// The equation `AᵀP + PA + Q − PSP = 0` with the norms of its data, for residuals.
struct Equation<'a> {
    a: &'a DMatrix<f64>,
    s: &'a DMatrix<f64>,
    q: &'a DMatrix<f64>,
    a_norm: f64,
    s_norm: f64,
    q_norm: f64,
}

impl<'a> Equation<'a> {
    fn new(a: &'a DMatrix<f64>, s: &'a DMatrix<f64>, q: &'a DMatrix<f64>) -> Self {
        Self {
            a,
            s,
            q,
            a_norm: a.norm(),
            s_norm: s.norm(),
            q_norm: q.norm(),
        }
    }

    /// `R(P)` and its scaled norm (see [`relative_residual`]).
    fn residual(&self, p: &DMatrix<f64>) -> (DMatrix<f64>, f64) {
        let r = riccati_residual(self.a, self.s, self.q, p);
        let pn = p.norm();
        let scale = self.q_norm + 2.0 * self.a_norm * pn + self.s_norm * pn * pn;
        let rn = r.norm();
        (r, if scale > 0.0 { rn / scale } else { rn })
    }
}

/// Newton's method in correction form from `p0`: `Δ` solves
/// `(A − SP)ᵀ Δ + Δ (A − SP) + R(P) = 0`, `P ← P + Δ`. Solving for the correction (not
/// for the next iterate) keeps the Lyapunov solve's rounding relative to `Δ`.
///
/// The factored Lyapunov operator is reused while it keeps reducing the residual a hundred-fold
/// per step (chord steps: one factorization, several cheap solves — a warm start moves
/// `P` by ~10⁻³ per control step, so the chord converges in two or three solves) and is
/// refactored at the current iterate when a step gains less than a factor 100 (a true Newton step). Returns the best
/// iterate, its residual and the number of solves.
fn newton_refine(
    eq: &Equation<'_>,
    p0: DMatrix<f64>,
    max_steps: usize,
    target: f64,
) -> (DMatrix<f64>, f64, usize) {
    let mut p = p0;
    let (mut r, mut res) = eq.residual(&p);
    let mut op: Option<LyapunovOperator> = None;
    let mut fresh = false;
    let mut steps = 0;
    while res > target && steps < max_steps {
        if op.is_none() {
            op = LyapunovOperator::new(&(eq.a - small::mul(eq.s, &p)));
            fresh = true;
        }
        let Some(delta) = op.as_ref().and_then(|o| o.solve(&r)) else {
            break;
        };
        steps += 1;
        // Both terms are exactly symmetric, so their sum is too.
        let next = &p + delta;
        let (r_next, res_next) = eq.residual(&next);
        if !(res_next < res) {
            if fresh {
                break; // a true Newton step no longer helps: rounding level
            }
            op = None; // the chord went stale; refactor at the current iterate
            continue;
        }
        if res_next > 1e-2 * res {
            op = None;
        }
        fresh = false;
        p = next;
        r = r_next;
        res = res_next;
    }
    (p, res, steps)
}

fn warm_newton(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p0: &DMatrix<f64>,
    options: &CareOptions,
) -> Result<CareSolution, Failure> {
    let eq = Equation::new(a, s, q);
    let (p, residual, steps) = newton_refine(
        &eq,
        linalg::symmetric_part(p0),
        options.warm_newton_steps,
        options.target_residual,
    );
    accept(
        a,
        s,
        q,
        p,
        residual,
        (0, steps),
        CareMethod::WarmNewton,
        options,
    )
}

/// Largest absolute column sum of an `n×n` column-major buffer.
fn norm1_flat(m: &[f64], n: usize) -> f64 {
    m.chunks_exact(n)
        .map(|col| col.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `sign(H)` by the determinant-scaled Newton iteration `Z ← (cZ + (cZ)⁻¹)/2`,
/// `c = |det Z|^{−1/dim}`, on flat buffers; returns it and the iteration count.
fn sign_function(
    h: &DMatrix<f64>,
    options: &CareOptions,
) -> Result<(DMatrix<f64>, usize), Failure> {
    let dim = h.nrows();
    #[allow(clippy::cast_precision_loss)]
    let inv_dim = 1.0 / dim as f64;
    let mut z = h.as_slice().to_vec();
    let mut zinv = z.clone();
    let mut perm = Vec::with_capacity(dim);
    let mut scaling = true;
    for it in 1..=options.max_sign_iterations {
        zinv.copy_from_slice(&z);
        let (log_det, _) = small::invert_in_place(&mut zinv, dim, &mut perm)
            .ok_or(Failure::new(FailureReason::SingularIterate))?;
        let c = if scaling {
            (-log_det * inv_dim).exp()
        } else {
            1.0
        };
        if !c.is_finite() || c == 0.0 {
            return Err(Failure::new(FailureReason::SingularIterate));
        }
        let (half_c, half_inv_c) = (0.5 * c, 0.5 / c);
        let mut diff_norm = 0.0_f64;
        let mut next_norm = 0.0_f64;
        for (zc, ic) in z.chunks_exact_mut(dim).zip(zinv.chunks_exact(dim)) {
            let (mut dcol, mut ncol) = (0.0, 0.0);
            for (zv, iv) in zc.iter_mut().zip(ic) {
                let next = half_c * *zv + half_inv_c * iv;
                dcol += (next - *zv).abs();
                ncol += next.abs();
                *zv = next;
            }
            diff_norm = diff_norm.max(dcol);
            next_norm = next_norm.max(ncol);
        }
        let step = diff_norm / next_norm.max(f64::MIN_POSITIVE);
        if !step.is_finite() {
            return Err(Failure::new(FailureReason::SingularIterate));
        }
        if step < 1e-2 {
            // Close to convergence the scaling only slows the quadratic phase down.
            scaling = false;
        }
        if step <= options.sign_tol {
            debug_assert!(norm1_flat(&z, dim).is_finite());
            return Ok((DMatrix::from_vec(dim, dim, z), it));
        }
    }
    Err(Failure::new(FailureReason::SignNotConverged))
}

/// `H = [[A, −S], [−Q, −Aᵀ]]`.
fn hamiltonian(a: &DMatrix<f64>, s: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-s));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    h
}

fn cold_solve(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
    options: &CareOptions,
) -> Result<CareSolution, Failure> {
    let n = a.nrows();
    let h = hamiltonian(a, s, q);
    let (w, iterations) = sign_function(&h, options)?;

    // (W + I) [I; P] = 0  ⇒  [W12; W22 + I] P = −[W11 + I; W21].
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&w.view((n, n), (n, n)));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, 0), (n, n)));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&w.view((n, 0), (n, n)));
    for i in 0..n {
        lhs[(n + i, i)] += 1.0;
        rhs[(i, i)] += 1.0;
    }
    let rhs = -rhs;
    let qr = lhs.qr();
    let r = qr.r();
    // A rank-deficient R means the stable subspace has no graph form [I; P].
    let rdiag_max = r.diagonal().amax();
    let rdiag_min = r
        .diagonal()
        .iter()
        .fold(f64::INFINITY, |m, v| m.min(v.abs()));
    if !(rdiag_max > 0.0) || rdiag_min <= 1e-13 * rdiag_max {
        return Err(Failure::new(FailureReason::SubspaceNotAGraph));
    }
    let qt_rhs = qr.q().transpose() * rhs;
    let p = r
        .solve_upper_triangular(&qt_rhs)
        .ok_or(Failure::new(FailureReason::SubspaceNotAGraph))?;
    if !p.iter().all(|v| v.is_finite()) {
        return Err(Failure::new(FailureReason::SubspaceNotAGraph));
    }
    let eq = Equation::new(a, s, q);
    let (p, residual, steps) = newton_refine(
        &eq,
        linalg::symmetric_part(&p),
        options.refine_steps,
        options.target_residual,
    );
    accept(
        a,
        s,
        q,
        p,
        residual,
        (iterations, steps),
        CareMethod::SignFunction,
        options,
    )
}

/// The acceptance test shared by both paths: residual, then [`verify`].
#[allow(clippy::too_many_arguments)]
fn accept(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: DMatrix<f64>,
    residual: f64,
    (sign_iterations, newton_steps): (usize, usize),
    method: CareMethod,
    options: &CareOptions,
) -> Result<CareSolution, Failure> {
    if !(residual <= options.accept_residual) {
        return Err(Failure {
            reason: FailureReason::ResidualTooLarge,
            residual,
        });
    }
    let closed_loop_abscissa = verify(a, s, q, &p, residual)?;
    Ok(CareSolution {
        p,
        residual,
        sign_iterations,
        newton_steps,
        method,
        closed_loop_abscissa,
    })
}

/// Checks `P ⪰ 0` and `A − SP` Hurwitz. Returns the closed-loop spectral abscissa when
/// it had to be computed.
fn verify(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
    residual: f64,
) -> Result<Option<f64>, Failure> {
    let n = p.nrows();
    let p_definite = linalg::is_positive_definite(p);
    if !p_definite {
        // Semi-definite is allowed (singular Q): test P + δI with δ at rounding level.
        #[allow(clippy::cast_precision_loss)]
        let shift = 1e-10 * p.norm().max(f64::MIN_POSITIVE) / (n as f64).sqrt();
        if !linalg::is_positive_definite(&(p + DMatrix::<f64>::identity(n, n) * shift)) {
            return Err(Failure {
                reason: FailureReason::NotPositiveSemidefinite,
                residual,
            });
        }
    }
    // Lyapunov certificate: P ≻ 0 and Q + PSP ≻ 0 ⇒ A − SP Hurwitz (exact identity at a
    // solution; the residual is at rounding level here).
    let sp = small::mul(s, p);
    if p_definite && linalg::is_positive_definite(&(q + small::mul_tn(&sp, p))) {
        return Ok(None);
    }
    let acl = a - sp;
    let abscissa = linalg::spectral_abscissa(&acl).map_err(|_: SpectrumError| Failure {
        reason: FailureReason::SpectrumFailed,
        residual,
    })?;
    let scale = linalg::singular_values(&acl)
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(1.0);
    if abscissa < -1e-10 * scale.max(1e-300) {
        Ok(Some(abscissa))
    } else {
        Err(Failure {
            reason: FailureReason::ClosedLoopUnstable,
            residual,
        })
    }
}

/// An eigenvalue `λ` of `a` in the closed right half-plane (or, with
/// `imaginary_axis_only`, on the imaginary axis) for which the PBH matrix
/// `[A − λI, M]` (columns, `by_rows = false`) or `[A − λI; M]` (rows) loses rank.
fn pbh_defect(
    a: &DMatrix<f64>,
    m: &DMatrix<f64>,
    by_rows: bool,
    imaginary_axis_only: bool,
) -> Option<(f64, f64)> {
    let n = a.nrows();
    let eigs = linalg::eigenvalues(a).ok()?;
    let scale = a.norm().max(m.norm()).max(f64::MIN_POSITIVE);
    let margin = 1e-9 * scale;
    let candidate = |z: &nalgebra::Complex<f64>| {
        if imaginary_axis_only {
            z.re.abs() <= margin
        } else {
            z.re >= -margin
        }
    };
    for lam in eigs.into_iter().filter(candidate) {
        let (re, im) = if by_rows {
            let mut re = DMatrix::<f64>::zeros(n + m.nrows(), n);
            let mut im = DMatrix::<f64>::zeros(n + m.nrows(), n);
            re.view_mut((0, 0), (n, n)).copy_from(a);
            re.view_mut((n, 0), (m.nrows(), n)).copy_from(m);
            for i in 0..n {
                re[(i, i)] -= lam.re;
                im[(i, i)] = -lam.im;
            }
            (re, im)
        } else {
            let mut re = DMatrix::<f64>::zeros(n, n + m.ncols());
            let mut im = DMatrix::<f64>::zeros(n, n + m.ncols());
            re.view_mut((0, 0), (n, n)).copy_from(a);
            re.view_mut((0, n), (n, m.ncols())).copy_from(m);
            for i in 0..n {
                re[(i, i)] -= lam.re;
                im[(i, i)] = -lam.im;
            }
            (re, im)
        };
        let sv = linalg::complex_singular_values(&re, &im).ok()?;
        let smin = sv.get(n - 1).copied().unwrap_or(0.0);
        if smin <= 1e-8 * scale {
            return Some((lam.re, lam.im));
        }
    }
    None
}

/// PBH test: an uncontrollable eigenvalue of `(A, B)` with `Re λ ≥ 0`, if any.
#[must_use]
pub fn uncontrollable_unstable_mode(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<(f64, f64)> {
    pbh_defect(a, b, false, false)
}

/// PBH test: an unobservable eigenvalue of `(C, A)` on the imaginary axis, if any. Such
/// a mode (only possible for a singular weight `C = Q`) makes a stabilizing solution
/// impossible; unobservable modes off the axis do not.
#[must_use]
pub fn unobservable_imaginary_axis_mode(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<(f64, f64)> {
    pbh_defect(a, c, true, true)
}

/// True when the Hamiltonian of the equation has an eigenvalue within
/// `1e-7·‖H‖_F` of the imaginary axis.
fn hamiltonian_has_imaginary_eigenvalues(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> bool {
    let h = hamiltonian(a, s, q);
    let scale = h.norm();
    linalg::eigenvalues(&h).is_ok_and(|ev| ev.iter().any(|z| z.re.abs() <= 1e-7 * scale))
}

fn classify(problem: &CareProblem, fail: Failure) -> CareError {
    if let Some((re, im)) = uncontrollable_unstable_mode(&problem.a, &problem.b) {
        return CareError::NotStabilizable { re, im };
    }
    if let Some((re, im)) = unobservable_imaginary_axis_mode(&problem.a, &problem.q) {
        return CareError::NotDetectable { re, im };
    }
    if problem.rho.is_finite()
        && let Ok(s) = problem.quadratic_term()
        && hamiltonian_has_imaginary_eigenvalues(&problem.a, &s, &problem.q)
    {
        return CareError::NoStabilizingSolution {
            rho: problem.rho,
            reason: FailureReason::ImaginaryAxisEigenvalues,
        };
    }
    match fail.reason {
        FailureReason::ResidualTooLarge | FailureReason::SpectrumFailed => {
            CareError::NumericallyUnreliable {
                residual: fail.residual,
                reason: fail.reason,
            }
        }
        reason if problem.rho.is_finite() => CareError::NoStabilizingSolution {
            rho: problem.rho,
            reason,
        },
        reason => CareError::NumericallyUnreliable {
            residual: fail.residual,
            reason,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(a: f64, b: f64, q: f64, r: f64, rho: f64) -> CareProblem {
        CareProblem {
            a: DMatrix::from_element(1, 1, a),
            b: DMatrix::from_element(1, 1, b),
            q: DMatrix::from_element(1, 1, q),
            r: DMatrix::from_element(1, 1, r),
            l: DMatrix::from_element(1, 1, 1.0),
            rho,
        }
    }

    #[test]
    fn scalar_closed_form() {
        // s p² − 2 a p − q = 0, s = 2b²/r − 1/ρ², stabilizing root p = (a + √(a² + s q))/s.
        for &(a, b, q, r, rho) in &[
            (1.0, 1.0, 1.0, 1.0, 10.0),
            (-2.0, 0.5, 3.0, 0.1, 2.0),
            (0.3, 2.0, 0.5, 4.0, f64::INFINITY),
        ] {
            let s = 2.0 * b * b / r
                - if rho.is_finite() {
                    1.0 / (rho * rho)
                } else {
                    0.0
                };
            let want = (a + (a * a + s * q).sqrt()) / s;
            let sol = solve_care(&scalar(a, b, q, r, rho), &CareOptions::default(), None)
                .expect("solvable");
            assert!(
                (sol.p[(0, 0)] - want).abs() <= 1e-12 * want.abs(),
                "{} vs {want}",
                sol.p[(0, 0)]
            );
        }
    }

    #[test]
    fn warm_start_reaches_the_same_solution() {
        let p = scalar(1.0, 1.0, 1.0, 1.0, 10.0);
        let cold = solve_care(&p, &CareOptions::default(), None).expect("solvable");
        let guess = &cold.p * 1.01;
        let warm = solve_care(&p, &CareOptions::default(), Some(&guess)).expect("solvable");
        assert_eq!(warm.method, CareMethod::WarmNewton);
        assert!((warm.p[(0, 0)] - cold.p[(0, 0)]).abs() < 1e-10 * cold.p[(0, 0)]);
    }
}
