//! Run metrics: RMSE and maximum errors as in Tables 8.1–8.4, control effort, Riccati
//! statistics, the H∞ performance inequality (8.63) from logged data, estimation RMSE.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::outcome::Outcome;
use super::record::StepRecord;
use crate::control::hinf::RiccatiStats;
use crate::files::vehicle::VehicleKind;
use crate::model::DynamicModel;
use crate::model::any::AnyModel;
use crate::sim::setup::Scenario;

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

/// What one sensor's readings did in a time-ordered filter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorConsistency {
    /// Readings applied.
    pub used: u64,
    /// Readings the innovation gate rejected.
    pub rejected: u64,
    /// Readings that arrived after their instant of validity.
    pub delayed: u64,
    /// Readings older than the filter's history (dropped).
    pub late: u64,
    /// Mean NIS `νᵀS⁻¹ν` of the readings gated (its expectation is the sensor's
    /// output count; null without readings).
    pub nis_mean: Option<f64>,
    /// 95 % band of the mean of that many independent χ² values.
    pub nis_band: Option<[f64; 2]>,
}

/// How consistent the estimate was with its own covariance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Consistency {
    /// Mean NEES `eᵀP⁻¹e` over the control steps (its expectation is the state count;
    /// null without a step).
    pub nees_mean: Option<f64>,
    /// 95 % band of the mean of that many independent χ²(n) values (the steps are
    /// correlated: a filter inside it is consistent, one far outside it is not).
    pub nees_band: Option<[f64; 2]>,
    /// Per sensor (`sensors[i]:kind`), for a filter that reports them.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub sensors: BTreeMap<String, SensorConsistency>,
}

/// `summary.json` of a path run (deterministic: no wall-clock figures).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathSummary {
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
    /// A road world: lane departures, left and right (a front wheel's outer side
    /// beyond the lane's edge; absent elsewhere).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lane_departures: Option<u64>,
    /// A road world: the largest offset of the tracked point from the lane centre, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_lane_offset_m: Option<f64>,
    /// A road world: the lane figures ([`super::lane::LaneSummary`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lane: Option<super::lane::LaneSummary>,
    /// The estimate against its covariance (null for an estimator without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub consistency: Option<Consistency>,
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
    // NEES of the steps with a covariance: sum and count.
    nees_sum: f64,
    nees_n: usize,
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
            nees_sum: 0.0,
            nees_n: 0,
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

    /// Records a control step: the tracking error `e` (truth − reference) and the
    /// estimation error (estimate − truth), both with angles wrapped; the applied input
    /// against the feed-forward, the controller's `P` in use and the point `(x̂, u_prev)`
    /// it linearized at. Returns the two sides of the H∞ inequality so far (NaN when not
    /// tracked).
    pub(crate) fn record(&mut self, step: &StepRecord<'_>) -> (f64, f64) {
        let (e, est_err, u) = (&step.sensed.e, &step.sensed.est_err, &step.command.u);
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
        if let Some(nees) = step.sensed.nees.filter(|v| v.is_finite()) {
            self.nees_sum += nees;
            self.nees_n += 1;
        }
        if let Some(model) = self.hinf_model {
            let (x_hat, u_prev) = (&step.sensed.x_hat, step.linearized_input);
            if let Some((q, _, rho)) = self.schedule.as_ref().and_then(|t| t.weights_at(x_hat)) {
                self.q = DVector::from_vec(q);
                self.rho_now = rho;
            }
            let (a, b) = model.ab(x_hat, u_prev);
            let p = step.controller.lyapunov_matrix();
            self.record_hinf(e, u, step.u_d, p, &a, &b, step.dt_s);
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
    ) -> PathSummary {
        let stats: RiccatiStats = controller.riccati_stats().unwrap_or_default();
        let theta_violations = estimator
            .counters()
            .iter()
            .find(|(n, _)| *n == "theta_bound_violations")
            .map_or(0, |(_, v)| *v);
        let rms = |i: usize| self.err[i].rms();
        let pose_idx = s.vehicle.vehicle.kind.pose_states();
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
        let consistency = self.consistency(estimator);
        PathSummary {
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
            lane_departures: None,
            max_lane_offset_m: None,
            lane: None,
            consistency,
            warnings: s.warnings(),
            model_plant_gap_rms: named_rms(state_names, &self.gap),
        }
    }
}

impl Metrics {
    /// The NEES average of the run and the estimator's per-sensor figures (`None`:
    /// the estimator has no covariance).
    fn consistency(&self, estimator: &dyn crate::estimate::Estimator) -> Option<Consistency> {
        use crate::math::chi2::average_band;
        estimator.covariance()?;
        #[allow(clippy::cast_precision_loss)]
        let mean = |sum: f64, n: usize| (n > 0).then(|| sum / n as f64).filter(|v| v.is_finite());
        let band = |dof: f64, n: usize| {
            Some(average_band(0.95, dof, n)).filter(|b| b.iter().all(|v| v.is_finite()))
        };
        #[allow(clippy::cast_precision_loss)]
        let nx = self.n as f64;
        let sensors = estimator
            .fusion()
            .into_iter()
            .map(|f| {
                #[allow(clippy::cast_possible_truncation)]
                let n = f.nis_count as usize;
                #[allow(clippy::cast_precision_loss)]
                let ny = f.ny as f64;
                (
                    f.name,
                    SensorConsistency {
                        used: f.used,
                        rejected: f.rejected,
                        delayed: f.delayed,
                        late: f.late,
                        nis_mean: mean(f.nis_sum, n),
                        nis_band: band(ny, n),
                    },
                )
            })
            .collect();
        Some(Consistency {
            nees_mean: mean(self.nees_sum, self.nees_n),
            nees_band: band(nx, self.nees_n),
            sensors,
        })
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
