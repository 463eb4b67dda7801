//! Run metrics: RMSE and maximum errors as in Tables 8.1–8.4, control effort, Riccati
//! statistics, the H∞ performance inequality (8.63) from logged data, estimation RMSE.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::Outcome;
use super::scenario::Scenario;
use crate::control::hinf::RiccatiStats;
use crate::model::DynamicModel;
use crate::model::any::AnyModel;
use crate::spec::vehicle::VehicleKind;

/// Errors of the table metrics: position, heading (and the truck's hitch angle).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseErrors {
    /// X (car, 4WS: CoG; truck: trailer axle), m.
    pub x_m: f64,
    /// Y, m.
    pub y_m: f64,
    /// Heading (car, 4WS: ψ/θ; truck: truck heading θ), rad.
    pub heading_rad: f64,
    /// Hitch angle θ − ψ (truck only), rad.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hitch_rad: Option<f64>,
}

/// Riccati statistics of the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RiccatiSummary {
    /// Solves attempted.
    pub solves: u64,
    /// Failed solves (the last good gain was kept).
    pub failures: u64,
    /// Solves served by the warm start.
    pub warm_starts: u64,
    /// Largest scaled residual of an accepted solution.
    pub residual_max: f64,
}

/// The H∞ performance inequality (8.63): `2V(T) + ∫eᵀQe ≤ 2V(0) + ρ²∫‖d̃‖²`, with
/// `d̃ = ė − (A e + B ũ)` measured from the truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HinfBound {
    /// Left-hand side.
    pub lhs: f64,
    /// Right-hand side.
    pub rhs: f64,
    /// Whether the inequality held.
    pub holds: bool,
}

/// `summary.json` (deterministic: no wall-clock figures).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Vehicle name (`[vehicle] name`).
    pub vehicle: String,
    /// Vehicle kind.
    pub vehicle_kind: String,
    /// World name.
    pub world: String,
    /// Controller.
    pub controller: String,
    /// Estimator.
    pub estimator: String,
    /// Plant.
    pub plant: String,
    /// Seed.
    pub seed: u64,
    /// How the run ended.
    pub outcome: Outcome,
    /// Simulated time, s.
    pub sim_s: f64,
    /// RMSE of truth vs reference.
    pub rmse: PoseErrors,
    /// Maximum absolute error of truth vs reference.
    pub max_abs_error: PoseErrors,
    /// RMS of each applied input (units of the input).
    pub control_effort: BTreeMap<String, f64>,
    /// Riccati statistics.
    pub riccati: RiccatiSummary,
    /// The H∞ inequality (null for LQR, whose ρ is infinite).
    pub hinf_bound: Option<HinfBound>,
    /// RMSE of the estimate vs the truth, per design state.
    pub estimation_rmse: BTreeMap<String, f64>,
    /// Filter updates where the θ bound failed (θ = 0 was used).
    pub theta_bound_violations: u64,
    /// RMS of the model–plant gap `d̃ = ẋ_truth − f_design(x_truth, u)` per design state
    /// (state unit per second): what the design model leaves out of this plant.
    pub model_plant_gap_rms: BTreeMap<String, f64>,
    /// RMS distance of the tracked point (CoG; truck: trailer axle) to the reference
    /// *path*, whatever the timing (m): what a path follower is judged by, beside the
    /// RMSEs against the timed reference.
    pub cross_track_rmse_m: f64,
    /// Values that are legal but make the run less than it seems (also on stderr).
    pub warnings: Vec<String>,
}

/// `timing.json`: wall-clock figures, kept apart so that `summary.json` is deterministic.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timing {
    /// Wall time of the whole run, s.
    pub wall_s: f64,
    /// Median controller step (linearize + Riccati + gain), s.
    pub riccati_solve_median_s: f64,
    /// Slowest controller step, s.
    pub riccati_solve_max_s: f64,
    /// Sum of controller steps, s.
    pub riccati_solve_total_s: f64,
}

impl Timing {
    /// From the run's wall time and per-step solve times.
    #[must_use]
    pub fn new(wall_s: f64, solve_times: &[f64]) -> Self {
        let mut t = solve_times.to_vec();
        t.sort_by(f64::total_cmp);
        let median = if t.is_empty() { 0.0 } else { t[t.len() / 2] };
        Self {
            wall_s,
            riccati_solve_median_s: median,
            riccati_solve_max_s: t.last().copied().unwrap_or(0.0),
            riccati_solve_total_s: t.iter().sum(),
        }
    }
}

/// A root-mean-square accumulator over the finite samples it is given: a sample whose
/// square is not finite (NaN, or beyond 1e154 in magnitude) is left out, so a metric is
/// never NaN or infinite once it has one sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rms {
    sum: f64,
    n: f64,
    max: f64,
}

impl Rms {
    /// Adds a sample (left out when its square is not finite).
    pub fn add(&mut self, x: f64) {
        let sq = x * x;
        if (self.sum + sq).is_finite() {
            self.sum += sq;
            self.n += 1.0;
            self.max = self.max.max(x.abs());
        }
    }

    /// The RMS of the samples so far (NaN with none).
    #[must_use]
    pub fn rms(&self) -> f64 {
        if self.n > 0.0 {
            (self.sum / self.n).sqrt()
        } else {
            f64::NAN
        }
    }

    /// The largest magnitude so far (0 with none).
    #[must_use]
    pub fn max(&self) -> f64 {
        self.max
    }

    /// Samples kept.
    #[must_use]
    pub fn count(&self) -> f64 {
        self.n
    }
}

/// Adds `x` to `acc` when the sum stays finite.
fn add_finite(acc: &mut f64, x: f64) {
    if (*acc + x).is_finite() {
        *acc += x;
    }
}

/// Accumulators over a run.
#[derive(Debug, Clone)]
pub struct Metrics {
    n: usize,
    err: Vec<Rms>,
    est: Vec<Rms>,
    effort: Vec<Rms>,
    q: DVector<f64>,
    rho: f64,
    // H∞ inequality terms.
    v0: Option<f64>,
    v_last: f64,
    int_eqe: f64,
    int_d2: f64,
    prev: Option<(DVector<f64>, DVector<f64>)>, // (A e + B ũ, e) of the previous step
    // Truck: hitch-angle error e_θ − e_ψ (design coordinates [x_i, y_i, θ, ψ]).
    hitch: bool,
    hitch_err: Rms,
    gap: Vec<Rms>,
    // Indices of the angle states (differences of errors are wrapped there).
    angles: Vec<usize>,
    // The design model the H∞ inequality linearizes (None: not tracked).
    hinf_model: Option<AnyModel>,
    // A speed-scheduled tuning: `Q` and `ρ` of each step are the schedule's at the
    // linearization point, and `int_d2` accumulates `ρ(t)²‖d̃‖²`.
    schedule: Option<crate::control::hinf::HinfTuning>,
    rho_now: f64,
}

impl Metrics {
    /// Accumulators for an `n`-state, `m`-input design model whose states at
    /// `angles` are angles.
    #[must_use]
    pub fn new(
        n: usize,
        m: usize,
        q_diag: &[f64],
        rho: f64,
        hitch: bool,
        angles: &[usize],
    ) -> Self {
        Self {
            n,
            err: vec![Rms::default(); n],
            est: vec![Rms::default(); n],
            effort: vec![Rms::default(); m],
            q: DVector::from_column_slice(q_diag),
            rho,
            v0: None,
            v_last: 0.0,
            int_eqe: 0.0,
            int_d2: 0.0,
            prev: None,
            hitch,
            hitch_err: Rms::default(),
            gap: vec![Rms::default(); n],
            angles: angles.to_vec(),
            hinf_model: None,
            schedule: None,
            rho_now: rho,
        }
    }

    /// The accumulators of a run of `scenario` on design model `design` with
    /// `controller`: the H∞ inequality (8.63) is tracked for the controllers that solve
    /// Riccati equations at a finite ρ (H∞ and its literal law; not LQR, not the
    /// geometric baselines).
    #[must_use]
    pub fn for_scenario(
        scenario: &Scenario,
        design: &AnyModel,
        controller: &dyn crate::control::Controller,
    ) -> Self {
        let tuning = scenario.tuning();
        let truck = scenario.vehicle.vehicle.kind == VehicleKind::TruckTrailer;
        let mut m = Self::new(
            design.nx(),
            design.nu(),
            &tuning.q_diag,
            tuning.rho,
            truck,
            design.angle_states(),
        );
        if tuning.rho.is_finite() && controller.riccati_stats().is_some() {
            m.hinf_model = Some(*design);
        }
        if tuning.schedule.is_some() {
            m.schedule = Some(tuning);
        }
        m
    }

    /// Records control step: tracking error `e` (truth − reference) and estimation
    /// error (estimate − truth), both with angles wrapped; applied input and
    /// feed-forward, the controller's `P` in use, the point `(x̂, u_prev)` the controller
    /// linearized at, over period `dt`. Returns the two sides of the H∞ inequality so
    /// far (NaN when not tracked).
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &mut self,
        e: &DVector<f64>,
        est_err: &DVector<f64>,
        u: &DVector<f64>,
        u_d: &DVector<f64>,
        p: Option<&DMatrix<f64>>,
        linearized_at: (&DVector<f64>, &DVector<f64>),
        dt: f64,
    ) -> (f64, f64) {
        for i in 0..self.n {
            self.err[i].add(e[i]);
            self.est[i].add(est_err[i]);
        }
        if self.hitch {
            self.hitch_err.add(crate::math::angle::wrap_pi(e[2] - e[3]));
        }
        for (acc, v) in self.effort.iter_mut().zip(u.iter()) {
            acc.add(*v);
        }
        if let Some(model) = self.hinf_model {
            if let Some((q, _, rho)) = self
                .schedule
                .as_ref()
                .and_then(|t| t.weights_at(linearized_at.0))
            {
                self.q = DVector::from_vec(q);
                self.rho_now = rho;
            }
            let (a, b) = model.ab(linearized_at.0, linearized_at.1);
            self.record_hinf(e, u, u_d, p, &a, &b, dt);
        }
        self.hinf_terms().unwrap_or((f64::NAN, f64::NAN))
    }

    #[allow(clippy::too_many_arguments)]
    fn record_hinf(
        &mut self,
        e: &DVector<f64>,
        u: &DVector<f64>,
        u_d: &DVector<f64>,
        p: Option<&DMatrix<f64>>,
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        dt: f64,
    ) {
        if let Some(p) = p {
            let v = 0.5 * e.dot(&(p * e));
            if v.is_finite() {
                if self.v0.is_none() {
                    self.v0 = Some(v);
                }
                self.v_last = v;
            }
        }
        // ∫eᵀQe and ∫‖d̃‖² with d̃ = ė − (A e + B ũ), ė by the forward difference of
        // the truth's error over the control period (non-finite terms left out).
        add_finite(
            &mut self.int_eqe,
            e.iter()
                .zip(self.q.iter())
                .map(|(x, q)| q * x * x)
                .sum::<f64>()
                * dt,
        );
        if let Some((pred, e_prev)) = self.prev.take() {
            let e_dot = crate::math::angle::state_difference(e, &e_prev, &self.angles) / dt;
            let d = e_dot - pred;
            let weight = if self.schedule.is_some() {
                self.rho_now * self.rho_now
            } else {
                1.0
            };
            add_finite(&mut self.int_d2, weight * d.norm_squared() * dt);
        }
        let u_tilde = u - u_d;
        self.prev = Some((a * e + b * u_tilde, e.clone()));
    }

    /// The two sides of the H∞ inequality (8.63) so far, `(2V(t) + ∫eᵀQe,
    /// 2V(0) + ρ²∫‖d̃‖²)`; `None` when not tracked (LQR, ρ = ∞; controllers without a
    /// Riccati equation).
    #[must_use]
    pub fn hinf_terms(&self) -> Option<(f64, f64)> {
        (self.rho.is_finite() && self.hinf_model.is_some()).then(|| {
            (
                2.0 * self.v_last + self.int_eqe,
                2.0 * self.v0.unwrap_or(0.0)
                    + if self.schedule.is_some() {
                        self.int_d2
                    } else {
                        self.rho * self.rho * self.int_d2
                    },
            )
        })
    }

    /// Records one sample of the model–plant gap `ẋ_truth − f_design(x_truth, u)`.
    pub fn record_gap(&mut self, gap: &DVector<f64>) {
        for (acc, g) in self.gap.iter_mut().zip(gap.iter()) {
            acc.add(*g);
        }
    }

    /// The summary.
    #[must_use]
    #[allow(clippy::too_many_arguments)]
    pub fn summary(
        &self,
        s: &Scenario,
        plant: &str,
        outcome: Outcome,
        sim_s: f64,
        controller: &dyn crate::control::Controller,
        estimator: &dyn crate::estimate::Estimator,
        state_names: &[String],
        input_names: &[String],
    ) -> Summary {
        let stats: RiccatiStats = controller.riccati_stats().unwrap_or_default();
        let theta_violations = estimator
            .counters()
            .iter()
            .find(|(n, _)| *n == "theta_bound_violations")
            .map_or(0, |(_, v)| *v);
        let rms = |i: usize| self.err[i].rms();
        let pose_idx: [usize; 3] = match s.vehicle.vehicle.kind {
            VehicleKind::Car | VehicleKind::Ws4 => [0, 1, 4],
            VehicleKind::TruckTrailer => [0, 1, 2],
        };
        let hitch = self.hitch;
        let rmse = PoseErrors {
            x_m: rms(pose_idx[0]),
            y_m: rms(pose_idx[1]),
            heading_rad: rms(pose_idx[2]),
            hitch_rad: hitch.then(|| self.hitch_err.rms()),
        };
        let max_abs_error = PoseErrors {
            x_m: self.err[pose_idx[0]].max(),
            y_m: self.err[pose_idx[1]].max(),
            heading_rad: self.err[pose_idx[2]].max(),
            hitch_rad: hitch.then_some(self.hitch_err.max()),
        };
        let hinf_bound = self.hinf_terms().map(|(lhs, rhs)| HinfBound {
            lhs,
            rhs,
            holds: lhs <= rhs,
        });
        Summary {
            vehicle: s.vehicle.vehicle.name.clone(),
            vehicle_kind: s.vehicle.vehicle.kind.as_str().to_owned(),
            world: s.world.world.name.clone(),
            controller: controller.name().to_owned(),
            estimator: estimator.name().to_owned(),
            plant: plant.to_owned(),
            seed: s.run.seed,
            outcome,
            sim_s,
            rmse,
            max_abs_error,
            // Per-quantity maps list what has samples (a run that ended at its first
            // step has no model–plant gap; a non-finite input has no effort).
            control_effort: named_rms(input_names, &self.effort),
            riccati: RiccatiSummary {
                solves: stats.solves,
                failures: stats.failures,
                warm_starts: stats.warm_starts,
                residual_max: stats.residual_max,
            },
            hinf_bound,
            estimation_rmse: named_rms(state_names, &self.est),
            theta_bound_violations: theta_violations,
            cross_track_rmse_m: f64::NAN,
            warnings: s.warnings(),
            model_plant_gap_rms: named_rms(state_names, &self.gap),
        }
    }
}

/// `name → RMS` for the accumulators that have samples.
fn named_rms(names: &[String], acc: &[Rms]) -> BTreeMap<String, f64> {
    names
        .iter()
        .zip(acc)
        .filter(|(_, a)| a.count() > 0.0)
        .map(|(n, a)| (n.clone(), a.rms()))
        .collect()
}

/// Cross-track RMS of `truth` (one point per control step) from the polyline `path`
/// (the reference positions, one per step): each point's distance to the nearest
/// segment within `window` steps of its own instant, so timing errors do not count.
#[must_use]
pub fn cross_track_rms(truth: &[[f64; 2]], path: &[[f64; 2]], window: usize) -> f64 {
    if truth.is_empty() || path.is_empty() {
        return f64::NAN;
    }
    let arc = arc_lengths(path.len(), |i| path[i]);
    let mut acc = Rms::default();
    for (k, p) in truth.iter().enumerate() {
        acc.add(cross_track_distance(*p, k, |i| path[i], &arc, window));
    }
    acc.rms()
}

/// Cumulative arc lengths of the polyline `point(i)`, `i < len`: `arc[i]` is its length
/// from point 0 to point `i` (for [`cross_track_distance`]).
#[must_use]
pub fn arc_lengths(len: usize, point: impl Fn(usize) -> [f64; 2]) -> Vec<f64> {
    let mut arc = Vec::with_capacity(len);
    let mut s = 0.0;
    for i in 0..len {
        if i > 0 {
            let (a, b) = (point(i - 1), point(i));
            s += (b[0] - a[0]).hypot(b[1] - a[1]);
        }
        arc.push(s);
    }
    arc
}

/// One term of [`cross_track_rms`]: the distance of `p`, the truth at step `k`, from
/// the path's segments within `window` steps of `k` (`point(i)` gives the path, `arc`
/// its [`arc_lengths`], one per point; not empty).
///
/// The result is the plain minimum over the window, found without visiting every
/// segment: every point of the segments after vertex `j` lies within their arc length
/// of `a_j`, so by the triangle inequality none of them is nearer to `p` than
/// `|p − a_j| − (arc[m + 1] − arc[j])` up to segment `m`. The scan skips the segments
/// that bound puts at least the distance of a segment already known (plus a rounding
/// margin) away; they could not have won, so the winner and its bits are the full
/// scan's.
pub fn cross_track_distance(
    p: [f64; 2],
    k: usize,
    point: impl Fn(usize) -> [f64; 2],
    arc: &[f64],
    window: usize,
) -> f64 {
    let len = arc.len();
    // The residual from the nearest point of segment (a, b).
    let residual = |a: [f64; 2], b: [f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p[0] - a[0] - t * dx, p[1] - a[1] - t * dy)
    };
    let lo = k.saturating_sub(window).min(len - 1);
    let hi = (k + window).min(len - 1);
    if lo == hi {
        let q = point(lo);
        (p[0] - q[0]).hypot(p[1] - q[1])
    } else {
        // The nearest segment by the squared distance, its distance by `hypot`; a
        // square root per visited segment only for the skip bound. The margin covers
        // the rounding of the arc lengths' differences (sums of up to `len` terms) and
        // of the distances, far below it.
        let margin = 1e-9 * (1.0 + arc[len - 1].abs());
        // The bound starts from the segment at the point's own instant (near it when
        // the vehicle tracks): it is in the window, so no segment it rules out could
        // have won, and the scan still takes the first nearest as the full scan does.
        let seed = k.clamp(lo, hi - 1);
        let (sx, sy) = residual(point(seed), point(seed + 1));
        let mut bound = sx * sx + sy * sy;
        let (mut best, mut at) = (f64::INFINITY, (f64::INFINITY, 0.0));
        let mut i = lo;
        while i < hi {
            let b = point(i + 1);
            let (ex, ey) = residual(point(i), b);
            let d2 = ex * ex + ey * ey;
            if d2 < best {
                best = d2;
                at = (ex, ey);
            }
            bound = bound.min(best);
            i += 1;
            // Skip the segments m ≥ i with arc[m + 1] − arc[i] ≤ |p − a_i| − bound − margin.
            let reach = (p[0] - b[0]).hypot(p[1] - b[1]) - bound.sqrt() - margin;
            if i < hi && reach > 0.0 {
                let limit = arc[i] + reach;
                i += arc[i + 1..=hi].partition_point(|&s| s <= limit);
            }
        }
        at.0.hypot(at.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The residual to the nearest segment in the window by visiting every one of
    /// them (the scan [`cross_track_distance`] prunes).
    fn full_scan(p: [f64; 2], k: usize, path: &[[f64; 2]], window: usize) -> (f64, f64) {
        let (lo, hi) = (k.saturating_sub(window), (k + window).min(path.len() - 1));
        let (mut best, mut at) = (f64::INFINITY, (f64::INFINITY, 0.0));
        for i in lo..hi {
            let (a, b) = (path[i], path[i + 1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t =
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            let (ex, ey) = (p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
            if ex * ex + ey * ey < best {
                best = ex * ex + ey * ey;
                at = (ex, ey);
            }
        }
        at
    }

    #[test]
    fn the_pruned_scan_finds_the_plain_minimum_bit_for_bit() {
        // A figure eight sampled coarsely, a spiral of many turns sampled finely (the
        // window spans several turns, so far segments come back near the point) and a
        // straight line with a repeated vertex; points all around them; windows from a
        // few segments to the whole path.
        let eight: Vec<[f64; 2]> = (0..400)
            .map(|i| {
                let t = f64::from(i) * 0.05;
                [30.0 * t.sin(), 15.0 * (2.0 * t).sin()]
            })
            .collect();
        let spiral: Vec<[f64; 2]> = (0..4000)
            .map(|i| {
                let t = f64::from(i) * 0.01;
                let r = 20.0 + 0.2 * t;
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        let mut line: Vec<[f64; 2]> = (0..300).map(|i| [0.1 * f64::from(i), 0.0]).collect();
        line.insert(150, line[150]);
        for path in [&eight, &spiral, &line] {
            let arc = arc_lengths(path.len(), |i| path[i]);
            for window in [3, 60, 400, path.len()] {
                for j in 0..500_u32 {
                    let a = f64::from(j) * 0.37;
                    let p = [35.0 * a.cos() * (a * 0.1).sin(), 20.0 * a.sin()];
                    let k = (j as usize * 7) % path.len();
                    let got = cross_track_distance(p, k, |i| path[i], &arc, window);
                    let (ex, ey) = full_scan(p, k, path, window);
                    assert_eq!(
                        got.to_bits(),
                        ex.hypot(ey).to_bits(),
                        "{j}, window {window}"
                    );
                    // The plain minimum of the distances, not only of their squares.
                    let (lo, hi) = (k.saturating_sub(window), (k + window).min(path.len() - 1));
                    let want = (lo..hi)
                        .map(|i| {
                            let (a, b) = (path[i], path[i + 1]);
                            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy)
                                / (dx * dx + dy * dy))
                                .clamp(0.0, 1.0);
                            (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
                        })
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        (got - want).abs() <= 1e-12 * want.max(1.0),
                        "{got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn cross_track_ignores_timing_and_measures_the_offset() {
        // A straight path along X sampled every 0.1 m; the vehicle runs 0.3 m to the
        // left and 2 m behind its reference instant: cross-track 0.3 m.
        let path: Vec<[f64; 2]> = (0..1000).map(|k| [0.1 * f64::from(k), 0.0]).collect();
        let truth: Vec<[f64; 2]> = (0..1000)
            .map(|k| [(0.1 * f64::from(k) - 2.0).max(0.0), 0.3])
            .collect();
        let e = cross_track_rms(&truth, &path, 100);
        assert!((e - 0.3).abs() < 1e-12, "{e}");
        // A quarter circle of radius 10 followed at radius 10.5: 0.5 m (to the chord
        // error of 0.01 rad segments, 1.25e-4 m).
        let arc = |r: f64| -> Vec<[f64; 2]> {
            (0..158)
                .map(|k| {
                    let a = 0.01 * f64::from(k);
                    [r * a.sin(), r * (1.0 - a.cos()) - (r - 10.0)]
                })
                .collect()
        };
        let e = cross_track_rms(&arc(10.5), &arc(10.0), 50);
        assert!((e - 0.5).abs() < 2e-4, "{e}");
    }
}
