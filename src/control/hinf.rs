//! Nonlinear H∞ control (chapter §8.2.4–8.2.6, §8.3.3, §8.4.4).
//!
//! At every control step the design model is linearized at `(x̂(t), u(t − T_s))`,
//! the Riccati equation (8.53)
//!
//! ```text
//! Aᵀ P + P A + Q − P ( 2 B R⁻¹ Bᵀ − ρ⁻² L Lᵀ ) P = 0,   R = r·diag(w)
//! ```
//!
//! is solved for its stabilizing solution ([`crate::math::riccati`], warm-started from
//! the previous step's `P`), and
//!
//! ```text
//! u = u_d − R⁻¹ Bᵀ P (x̂ − x_d)        (ControlLaw::FeedForward, default)
//! u =     − R⁻¹ Bᵀ P (x̂ − x_d)        (ControlLaw::Literal, the chapter's (8.54))
//! ```
//!
//! with angle components of the error wrapped to `[-π, π)`. This is the (8.53)/(8.54)
//! pair whose Lyapunov proof (8.55)–(8.63) is self-consistent; (8.45) with `1/r` and
//! `1/(2ρ²)` is the same family with rescaled `r`, `ρ`. The chapter's gain `R⁻¹BᵀP` is
//! half of the gain that is optimal for this equation (`2R⁻¹BᵀP`,
//! [`GainConvention::Optimal`]); both make `A − B K` Hurwitz.
//!
//! On a solver failure the controller keeps the last good gain and counts the event;
//! before any success it applies the feed-forward alone and says so.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::InputLimits;
use crate::math::angle::wrap_components;
use crate::math::linalg;
use crate::math::riccati::{CareError, CareMethod, CareOptions, CareProblem, solve_care};
use crate::model::DynamicModel;

/// How the feed-forward enters the law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControlLaw {
    /// `u = u_d − K e` (tracks references that need a nonzero input).
    #[default]
    FeedForward,
    /// `u = −K e`, the chapter's (8.54) as printed.
    Literal,
}

/// Which multiple of `R⁻¹BᵀP` is the gain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GainConvention {
    /// `K = R⁻¹ Bᵀ P` (the chapter's (8.44)/(8.54)).
    #[default]
    Chapter,
    /// `K = 2 R⁻¹ Bᵀ P`, the minimizer of the game for the equation with `2 B R⁻¹ Bᵀ`.
    Optimal,
}

/// The disturbance input matrix `L`.
#[derive(Debug, Clone, PartialEq)]
pub enum DisturbanceInput {
    /// `L = I` (the chapter's choice): disturbances on every state.
    Identity,
    /// `L = diag(l)`: per-state disturbance channels (0 removes a channel).
    Diagonal(Vec<f64>),
    /// A general `n×k` matrix.
    Matrix(DMatrix<f64>),
}

/// The weights at one forward speed of a [`Schedule`].
#[derive(Debug, Clone, PartialEq)]
pub struct SchedulePoint {
    /// Forward speed, m/s.
    pub speed_mps: f64,
    /// Diagonal of `Q` at this speed.
    pub q_diag: Vec<f64>,
    /// Per-input weights `w` at this speed (`R = r·diag(w)`).
    pub r_weights: Vec<f64>,
    /// Attenuation level at this speed (ignored by LQR, whose ρ is ∞).
    pub rho: f64,
}

/// Speed-scheduled weights: `Q`, `w` and `ρ` as functions of the forward speed `V_x`
/// of the estimate, so that the loop's bandwidth can follow the vehicle's.
///
/// Between two points every weight is interpolated geometrically (linearly in its
/// logarithm, as weights span decades; linearly where one of the two is 0), in `|V_x|`;
/// below the first point and above the last the end point's weights hold.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// The design state that is `V_x`.
    pub speed_state: usize,
    /// The points, in increasing speed (at least one).
    pub points: Vec<SchedulePoint>,
}

impl Schedule {
    /// `(Q diagonal, w, ρ)` at forward speed `v`.
    #[must_use]
    pub fn at(&self, v: f64) -> (Vec<f64>, Vec<f64>, f64) {
        let v = if v.is_finite() { v.abs() } else { 0.0 };
        let pts = &self.points;
        let last = pts.len() - 1;
        let hi = pts.iter().position(|p| p.speed_mps >= v).unwrap_or(last);
        if hi == 0 || pts[hi].speed_mps <= v {
            let p = &pts[hi];
            return (p.q_diag.clone(), p.r_weights.clone(), p.rho);
        }
        let (a, b) = (&pts[hi - 1], &pts[hi]);
        let s = (v - a.speed_mps) / (b.speed_mps - a.speed_mps);
        let mix = |x: f64, y: f64| {
            if x > 0.0 && y > 0.0 {
                (x.ln() + s * (y.ln() - x.ln())).exp()
            } else {
                x + s * (y - x)
            }
        };
        let lerp = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(x, y)| mix(*x, *y)).collect();
        (
            lerp(&a.q_diag, &b.q_diag),
            lerp(&a.r_weights, &b.r_weights),
            mix(a.rho, b.rho),
        )
    }
}

/// Tuning of the H∞ (and LQR) controller.
#[derive(Debug, Clone, PartialEq)]
pub struct HinfTuning {
    /// Diagonal of the state weight `Q` (one per state, ≥ 0). Larger → tighter tracking
    /// of that state.
    pub q_diag: Vec<f64>,
    /// The chapter's scalar input weight `r` (> 0). Larger → gentler inputs.
    pub r: f64,
    /// Per-input weights `w` (`R = r·diag(w)`); empty means all ones. Use them to bring
    /// inputs of different units (N·m and rad) to comparable cost.
    pub r_weights: Vec<f64>,
    /// Attenuation level `ρ` (> 0; `f64::INFINITY` = LQR). Smaller → more robustness
    /// demanded; below the feasibility limit `ρ*` there is no solution.
    pub rho: f64,
    /// Disturbance input matrix `L`.
    pub disturbance_input: DisturbanceInput,
    /// Feed-forward or the chapter's literal law.
    pub law: ControlLaw,
    /// Chapter's or optimal gain multiple.
    pub gain: GainConvention,
    /// Speed-scheduled weights: when set, `q_diag`, `r_weights` and `rho` are those of
    /// the schedule at the estimate's forward speed, at every step (`rho` stays ∞ for
    /// LQR).
    pub schedule: Option<Schedule>,
}

impl HinfTuning {
    /// The chapter's structure: `Q = diag(q)`, `R = r·diag(w)`, `L = I`, the given `ρ`.
    #[must_use]
    pub fn new(q_diag: Vec<f64>, r: f64, r_weights: Vec<f64>, rho: f64) -> Self {
        Self {
            q_diag,
            r,
            r_weights,
            rho,
            disturbance_input: DisturbanceInput::Identity,
            law: ControlLaw::FeedForward,
            gain: GainConvention::Chapter,
            schedule: None,
        }
    }

    /// The schedule's `(Q diagonal, w, ρ)` at design state `x`'s forward speed (`ρ` stays
    /// ∞ for LQR); `None` for a fixed tuning.
    #[must_use]
    pub fn weights_at(&self, x: &DVector<f64>) -> Option<(Vec<f64>, Vec<f64>, f64)> {
        let s = self.schedule.as_ref()?;
        Some(self.weights_at_speed(s, x.get(s.speed_state).copied().unwrap_or(0.0)))
    }

    fn weights_at_speed(&self, s: &Schedule, v: f64) -> (Vec<f64>, Vec<f64>, f64) {
        let (q, w, rho) = s.at(v);
        (q, w, if self.rho.is_finite() { rho } else { self.rho })
    }

    /// The fixed tuning in force at forward speed `v`: this one, or the schedule's
    /// weights there.
    #[must_use]
    pub fn at_speed(&self, v: f64) -> Self {
        let Some(s) = &self.schedule else {
            return self.clone();
        };
        let (q_diag, r_weights, rho) = self.weights_at_speed(s, v);
        Self {
            q_diag,
            r: self.r,
            r_weights,
            rho,
            disturbance_input: self.disturbance_input.clone(),
            law: self.law,
            gain: self.gain,
            schedule: None,
        }
    }

    /// The Riccati problem (8.53) of this tuning for a linearization `(A, B)`:
    /// `Q = diag(q)`, `R = r·diag(w)` (`w = 1` when empty), `L` per
    /// [`Self::disturbance_input`]. Dimension mismatches surface as
    /// [`crate::math::riccati::CareError::InvalidInput`] from the solver.
    #[must_use]
    pub fn care_problem(&self, a: DMatrix<f64>, b: DMatrix<f64>) -> CareProblem {
        let (n, m) = (a.nrows(), b.ncols());
        let weights = if self.r_weights.is_empty() {
            vec![1.0; m]
        } else {
            self.r_weights.clone()
        };
        let r: Vec<f64> = weights.iter().map(|w| w * self.r).collect();
        let l = match &self.disturbance_input {
            DisturbanceInput::Identity => DMatrix::identity(n, n),
            DisturbanceInput::Diagonal(d) => linalg::diag(d),
            DisturbanceInput::Matrix(mat) => mat.clone(),
        };
        CareProblem {
            a,
            b,
            q: linalg::diag(&self.q_diag),
            r: linalg::diag(&r),
            l,
            rho: self.rho,
        }
    }

    /// The same weights with `ρ = ∞`: the LQR baseline.
    #[must_use]
    pub fn lqr(mut self) -> Self {
        self.rho = f64::INFINITY;
        self
    }
}

/// Errors in a tuning that make a controller impossible to build.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TuningError {
    /// A dimension does not match the model.
    #[error("{what}: expected {expected} entries, got {got}")]
    Dimension {
        /// Which quantity.
        what: &'static str,
        /// Entries the model needs.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A weight is negative, zero where it must be positive, or not finite.
    #[error("{what} must be {requirement}, got {value}")]
    Value {
        /// Which quantity.
        what: &'static str,
        /// What it must be.
        requirement: &'static str,
        /// The offending value.
        value: f64,
    },
}

/// Checks one set of weights against an `n`-state, `m`-input model.
fn check_weights(
    q_diag: &[f64],
    r: f64,
    r_weights: &[f64],
    rho: f64,
    n: usize,
    m: usize,
) -> Result<(), TuningError> {
    if q_diag.len() != n {
        return Err(TuningError::Dimension {
            what: "q_diag",
            expected: n,
            got: q_diag.len(),
        });
    }
    if let Some(&bad) = q_diag.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
        return Err(TuningError::Value {
            what: "q_diag",
            requirement: "finite and >= 0",
            value: bad,
        });
    }
    if !(r.is_finite() && r > 0.0) {
        return Err(TuningError::Value {
            what: "r",
            requirement: "finite and > 0",
            value: r,
        });
    }
    if !r_weights.is_empty() && r_weights.len() != m {
        return Err(TuningError::Dimension {
            what: "r_weights",
            expected: m,
            got: r_weights.len(),
        });
    }
    if let Some(&bad) = r_weights.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return Err(TuningError::Value {
            what: "r_weights",
            requirement: "finite and > 0",
            value: bad,
        });
    }
    if rho.is_nan() || rho <= 0.0 {
        return Err(TuningError::Value {
            what: "rho",
            requirement: "> 0 (inf for LQR)",
            value: rho,
        });
    }
    Ok(())
}

/// Running Riccati statistics of one controller.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RiccatiStats {
    /// Solves attempted.
    pub solves: u64,
    /// Solves that returned an error (the last good gain was kept).
    pub failures: u64,
    /// Solves that succeeded from the warm start.
    pub warm_starts: u64,
    /// Largest relative residual of an accepted solution.
    pub residual_max: f64,
    /// The most recent error, if any.
    pub last_error: Option<CareError>,
}

/// What one control step did.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlStep {
    /// The command after saturation.
    pub u: DVector<f64>,
    /// The command before saturation.
    pub u_unsaturated: DVector<f64>,
    /// Whether saturation clipped any input.
    pub saturated: bool,
    /// Tracking error `e = x̂ − x_d` (angles wrapped).
    pub error: DVector<f64>,
    /// `V = ½ eᵀ P e` with the `P` in use (NaN before the first success).
    pub lyapunov_v: f64,
    /// Wall-clock time of linearization + Riccati solve + gain, seconds (not
    /// deterministic; keep it out of deterministic outputs).
    pub solve_time_s: f64,
    /// Relative residual of this step's solution (NaN on failure).
    pub residual: f64,
    /// How this step's `P` was obtained; `None` on failure.
    pub method: Option<CareMethod>,
    /// The error of this step's solve, if it failed.
    pub care_error: Option<CareError>,
    /// True when no gain has ever been available, so only `u_d` was applied.
    pub feedforward_only: bool,
}

/// The nonlinear H∞ controller on design model `M`.
#[derive(Debug, Clone)]
pub struct HinfController<M: DynamicModel> {
    model: M,
    tuning: HinfTuning,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    r_inv_diag: DVector<f64>,
    /// ρ in force (the schedule's at the last step's speed, when scheduled).
    rho: f64,
    l: DMatrix<f64>,
    limits: Option<InputLimits>,
    options: CareOptions,
    p: Option<DMatrix<f64>>,
    gain: Option<DMatrix<f64>>,
    u_prev: DVector<f64>,
    stats: RiccatiStats,
}

impl<M: DynamicModel> HinfController<M> {
    /// Builds the controller.
    ///
    /// # Errors
    /// [`TuningError`] when weights do not match the model or are not positive.
    pub fn new(
        model: M,
        tuning: HinfTuning,
        limits: Option<InputLimits>,
    ) -> Result<Self, TuningError> {
        let (n, m) = (model.nx(), model.nu());
        check_weights(
            &tuning.q_diag,
            tuning.r,
            &tuning.r_weights,
            tuning.rho,
            n,
            m,
        )?;
        if let Some(s) = &tuning.schedule {
            if s.points.is_empty() || s.speed_state >= n {
                return Err(TuningError::Dimension {
                    what: "schedule points",
                    expected: 1,
                    got: s.points.len(),
                });
            }
            for p in &s.points {
                check_weights(&p.q_diag, tuning.r, &p.r_weights, p.rho, n, m)?;
            }
        }
        let weights = if tuning.r_weights.is_empty() {
            vec![1.0; m]
        } else {
            tuning.r_weights.clone()
        };
        let l = match &tuning.disturbance_input {
            DisturbanceInput::Identity => DMatrix::identity(n, n),
            DisturbanceInput::Diagonal(d) if d.len() == n => linalg::diag(d),
            DisturbanceInput::Diagonal(d) => {
                return Err(TuningError::Dimension {
                    what: "disturbance_input",
                    expected: n,
                    got: d.len(),
                });
            }
            DisturbanceInput::Matrix(mat) if mat.nrows() == n => mat.clone(),
            DisturbanceInput::Matrix(mat) => {
                return Err(TuningError::Dimension {
                    what: "disturbance_input rows",
                    expected: n,
                    got: mat.nrows(),
                });
            }
        };
        if let Some(lim) = &limits
            && (lim.lower.len() != m || lim.upper.len() != m)
        {
            return Err(TuningError::Dimension {
                what: "input limits",
                expected: m,
                got: lim.lower.len(),
            });
        }
        let r_diag: Vec<f64> = weights.iter().map(|w| w * tuning.r).collect();
        let r_inv_diag = DVector::from_iterator(m, r_diag.iter().map(|v| 1.0 / v));
        Ok(Self {
            q: linalg::diag(&tuning.q_diag),
            r: linalg::diag(&r_diag),
            r_inv_diag,
            rho: tuning.rho,
            l,
            limits,
            options: CareOptions::default(),
            p: None,
            gain: None,
            u_prev: DVector::zeros(m),
            stats: RiccatiStats::default(),
            model,
            tuning,
        })
    }

    /// Replaces the Riccati solver options.
    #[must_use]
    pub fn with_care_options(mut self, options: CareOptions) -> Self {
        self.options = options;
        self
    }

    /// Forgets the gain and sets the input used for the first linearization.
    pub fn reset(&mut self, u0: DVector<f64>) {
        self.p = None;
        self.gain = None;
        self.u_prev = u0;
        self.stats = RiccatiStats::default();
    }

    /// Tells the controller the input actually applied (e.g. after actuator rate
    /// limits); the next linearization uses it.
    pub fn set_applied_input(&mut self, u: DVector<f64>) {
        self.u_prev = u;
    }

    /// The design model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The tuning.
    pub fn tuning(&self) -> &HinfTuning {
        &self.tuning
    }

    /// The Riccati solution in use, if any.
    pub fn riccati_solution(&self) -> Option<&DMatrix<f64>> {
        self.p.as_ref()
    }

    /// The gain `K` in use, if any.
    pub fn gain(&self) -> Option<&DMatrix<f64>> {
        self.gain.as_ref()
    }

    /// Running Riccati statistics.
    pub fn stats(&self) -> &RiccatiStats {
        &self.stats
    }

    /// The Riccati problem at `(x, u)`.
    pub fn care_problem(&self, x: &DVector<f64>, u: &DVector<f64>) -> CareProblem {
        let jac = self.model.jacobians(x, u);
        CareProblem {
            a: jac.a,
            b: jac.b,
            q: self.q.clone(),
            r: self.r.clone(),
            l: self.l.clone(),
            rho: self.rho,
        }
    }

    /// Puts the schedule's weights at `x`'s forward speed in force (no-op when the
    /// tuning is fixed).
    fn schedule_at(&mut self, x: &DVector<f64>) {
        let Some((q, w, rho)) = self.tuning.weights_at(x) else {
            return;
        };
        let r: Vec<f64> = w.iter().map(|w| w * self.tuning.r).collect();
        self.q = linalg::diag(&q);
        self.r = linalg::diag(&r);
        self.r_inv_diag = DVector::from_iterator(r.len(), r.iter().map(|v| 1.0 / v));
        self.rho = rho;
    }

    /// One control step: linearize at `(x̂, u_prev)`, solve, apply the law, saturate.
    pub fn step(
        &mut self,
        x_hat: &DVector<f64>,
        x_d: &DVector<f64>,
        u_d: &DVector<f64>,
    ) -> ControlStep {
        let started = Instant::now();
        self.schedule_at(x_hat);
        let problem = self.care_problem(x_hat, &self.u_prev);
        self.stats.solves += 1;
        let (residual, method, care_error) =
            match solve_care(&problem, &self.options, self.p.as_ref()) {
                Ok(sol) => {
                    if sol.method == CareMethod::WarmNewton {
                        self.stats.warm_starts += 1;
                    }
                    self.stats.residual_max = self.stats.residual_max.max(sol.residual);
                    let mut k = &problem.b.transpose() * &sol.p;
                    for (i, mut row) in k.row_iter_mut().enumerate() {
                        row *= self.r_inv_diag[i];
                    }
                    if self.tuning.gain == GainConvention::Optimal {
                        k *= 2.0;
                    }
                    self.gain = Some(k);
                    self.p = Some(sol.p);
                    (sol.residual, Some(sol.method), None)
                }
                Err(err) => {
                    self.stats.failures += 1;
                    self.stats.last_error = Some(err.clone());
                    (f64::NAN, None, Some(err))
                }
            };
        let mut error = x_hat - x_d;
        wrap_components(&mut error, self.model.angle_states());
        let base = match self.tuning.law {
            ControlLaw::FeedForward => u_d.clone(),
            ControlLaw::Literal => DVector::zeros(u_d.len()),
        };
        let (u_unsaturated, lyapunov_v, feedforward_only) = match (&self.gain, &self.p) {
            (Some(k), Some(p)) => (base - k * &error, 0.5 * error.dot(&(p * &error)), false),
            _ => (base, f64::NAN, true),
        };
        let (u, saturated) = match &self.limits {
            Some(lim) => lim.saturate(&u_unsaturated),
            None => (u_unsaturated.clone(), false),
        };
        self.u_prev = u.clone();
        ControlStep {
            u,
            u_unsaturated,
            saturated,
            error,
            lyapunov_v,
            solve_time_s: started.elapsed().as_secs_f64(),
            residual,
            method,
            care_error,
            feedforward_only,
        }
    }
}

/// The H∞ controller as a loop block (`hinf`, `hinf-literal`, and `lqr` with ρ = ∞).
/// Diagnostics: `lyapunov_v` (`V = ½ eᵀPe`) and `riccati_residual` (NaN when the solve
/// failed and the last good gain was used).
impl<M: DynamicModel> super::Controller for HinfController<M> {
    fn name(&self) -> &str {
        if !self.tuning.rho.is_finite() {
            "lqr"
        } else if self.tuning.law == ControlLaw::Literal {
            "hinf-literal"
        } else {
            "hinf"
        }
    }
    fn step(&mut self, c: &super::ControlContext<'_>) -> super::Command {
        let s = HinfController::step(self, c.x_hat, c.x_d, c.u_d);
        super::Command {
            solve_time_s: Some(s.solve_time_s),
            solve_failed: s.residual.is_nan(),
            ..super::Command::new(s.u).with_diagnostics(vec![s.lyapunov_v, s.residual])
        }
    }
    fn set_applied_input(&mut self, u: &DVector<f64>) {
        HinfController::set_applied_input(self, u.clone());
    }
    fn diagnostic_names(&self) -> Vec<String> {
        vec!["lyapunov_v".to_owned(), "riccati_residual".to_owned()]
    }
    fn lyapunov_matrix(&self) -> Option<&DMatrix<f64>> {
        self.riccati_solution()
    }
    fn riccati_stats(&self) -> Option<RiccatiStats> {
        Some(self.stats().clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(v: f64, q: f64, w: f64, rho: f64) -> SchedulePoint {
        SchedulePoint {
            speed_mps: v,
            q_diag: vec![q, 0.0],
            r_weights: vec![w],
            rho,
        }
    }

    #[test]
    fn a_schedule_interpolates_geometrically_and_holds_its_ends() {
        let s = Schedule {
            speed_state: 0,
            points: vec![point(10.0, 100.0, 1.0, 10.0), point(20.0, 1.0, 100.0, 40.0)],
        };
        let (q, w, rho) = s.at(15.0);
        assert!(
            (q[0] - 10.0).abs() < 1e-12 && (w[0] - 10.0).abs() < 1e-12,
            "{q:?} {w:?}"
        );
        assert!((rho - 20.0).abs() < 1e-12 && q[1] == 0.0, "{rho}");
        assert_eq!(s.at(3.0), s.at(10.0));
        assert_eq!(s.at(-30.0), s.at(20.0));
        assert_eq!(s.at(f64::NAN), s.at(10.0));
        let (q, ..) = s.at(20.0);
        assert!((q[0] - 1.0).abs() < 1e-15);
        // LQR keeps ρ = ∞ whatever the schedule says.
        let mut t = HinfTuning::new(vec![1.0, 1.0], 1.0, vec![1.0], f64::INFINITY);
        t.schedule = Some(s);
        let at = t.at_speed(15.0);
        assert!(at.rho.is_infinite() && at.schedule.is_none());
        assert!((at.q_diag[0] - 10.0).abs() < 1e-12);
    }
}
