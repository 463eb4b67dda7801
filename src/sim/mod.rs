//! The closed loop: Reference → Controller → Actuators → Plant → Sensors → Estimator.
//!
//! [`run`] is the loop. At each control instant `t_k`: sensors read the truth (those due
//! at `k`), the estimator corrects with them; the controller maps `(x̂, x_d, u_d)` to a
//! command; the actuators apply rate and box limits; the plant advances over the
//! control period at the physics rate with the applied input held; the estimator
//! predicts to `t_{k+1}` with the applied input. The estimator never sees the truth.

pub mod guard;
pub mod metrics;
pub mod output;
pub mod scenario;
pub mod velocity;

use std::time::Instant;

use nalgebra::DVector;
use serde::Serialize;

use crate::actuators::Actuators;
use crate::control::geometric::{GeometricController, LateralLaw, Platform};
use crate::control::hinf::HinfController;
use crate::estimate::hinf_kf::HinfKalmanFilter;
use crate::math::angle::state_difference;
use crate::model::DynamicModel;
use crate::model::any::AnyModel;
use crate::plant::rapier::{PlantWorld, RapierPlant};
use crate::plant::{ModelPlant, Plant, PlantFault};
use crate::sensors::SensorSuite;
use metrics::{Metrics, Summary, Timing};
use scenario::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario, ScenarioError, Setup};

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    /// Ran to the end.
    Completed,
    /// A truth, estimate or command became NaN or infinite.
    NonFiniteState {
        /// Simulated time of the event, s.
        t_s: f64,
    },
    /// A chassis tilted past 60° from upright (Rapier plant).
    Rollover {
        /// Simulated time of the event, s.
        t_s: f64,
    },
    /// The vehicle made under 10 % of the reference's progress over the last 3 s while
    /// the reference moved at least 3 m (bogged down, or spinning its wheels).
    Stuck {
        /// Simulated time of the event, s.
        t_s: f64,
        /// Distance covered in the window, m.
        moved_m: f64,
    },
    /// The flatness law could not be evaluated (`V_x` below the model's minimum, or
    /// `det Δ ≈ 0`).
    FlatnessSingular {
        /// Simulated time of the event, s.
        t_s: f64,
    },
    /// The Riccati equation had no stabilizing solution for a whole second (the
    /// controller held its last good gain meanwhile). Like `EstimatorInconsistent`, this
    /// does not stop the run: it is the outcome of a run that otherwise completed; a
    /// physical failure that follows (rollover, divergence) is the outcome instead.
    RiccatiInfeasible {
        /// Simulated time of the event, s.
        t_s: f64,
    },
    /// The filter's estimation error was inconsistent with its own covariance for a
    /// whole second: the mean normalized estimation error squared `eᵀP⁻¹e` over the
    /// window exceeded `NEES_LIMIT` per state (errors beyond about ten standard
    /// deviations: the filter is lost, e.g. after a sensor bias or dropout).
    EstimatorInconsistent {
        /// Simulated time of the event, s.
        t_s: f64,
        /// The window's mean NEES.
        mean_nees: f64,
    },
    /// Tracking error beyond 25 m: the loop has lost the vehicle (runaway).
    Diverged {
        /// Simulated time of the event, s.
        t_s: f64,
        /// Position error at that time, m.
        error_m: f64,
    },
    /// A panic inside the run: a bug in agvlab, never a property of the input. The
    /// rows up to the failing step are kept; `internal_error.txt` has the backtrace.
    InternalError {
        /// Simulated time of the failing step, s.
        t_s: f64,
        /// The panic message and location.
        message: String,
    },
}

impl Outcome {
    /// The `kind` written in `summary.json` (`completed`, `diverged`, …).
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::NonFiniteState { .. } => "non_finite_state",
            Self::Rollover { .. } => "rollover",
            Self::Stuck { .. } => "stuck",
            Self::FlatnessSingular { .. } => "flatness_singular",
            Self::RiccatiInfeasible { .. } => "riccati_infeasible",
            Self::EstimatorInconsistent { .. } => "estimator_inconsistent",
            Self::Diverged { .. } => "diverged",
            Self::InternalError { .. } => "internal_error",
        }
    }
}

/// One row of the time series (control rate).
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Time, s.
    pub t_s: f64,
    /// Truth in design coordinates.
    pub truth: DVector<f64>,
    /// Reference state.
    pub reference: DVector<f64>,
    /// Estimate.
    pub estimate: DVector<f64>,
    /// Applied input.
    pub input: DVector<f64>,
    /// `V = ½ eᵀPe` (NaN before the first gain).
    pub lyapunov_v: f64,
    /// Riccati residual of this step (NaN on failure).
    pub riccati_residual: f64,
    /// The H∞ inequality's left side so far, `2V(t) + ∫eᵀQe` (NaN for LQR).
    pub hinf_lhs: f64,
    /// Its right side so far, `2V(0) + ρ²∫‖d̃‖²` (NaN for LQR).
    pub hinf_rhs: f64,
}

/// A read-only observer of the loop (telemetry): it sees each control step's row and
/// the plant, and cannot change either.
pub trait Observer {
    /// Called once per control step at time `t_s`, after the step's row is recorded
    /// and before the plant advances.
    fn step(&mut self, t_s: f64, plant: &dyn Plant);
}

/// The observer that observes nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn step(&mut self, _t_s: f64, _plant: &dyn Plant) {}
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The deterministic summary (`summary.json`).
    pub summary: Summary,
    /// Wall-clock figures (`timing.json`).
    pub timing: Timing,
    /// Design-model state names (CSV columns).
    pub state_names: Vec<String>,
    /// Input names.
    pub input_names: Vec<String>,
    /// Indices of the angle states (continuous in `rows`; their errors are wrapped).
    pub angle_states: Vec<usize>,
    /// The time series.
    pub rows: Vec<Row>,
    /// Wall-clock time of each controller step, s (telemetry; not in the deterministic
    /// outputs).
    pub solve_times_s: Vec<f64>,
    /// The caught panic of an `internal_error` outcome (`internal_error.txt`).
    pub internal_error: Option<guard::Caught>,
}

/// The controller of a path-tracking run: the model-based block (H∞, its literal law,
/// LQR) or a geometric baseline.
enum ControllerBlock {
    /// Linearize, solve the Riccati equation, `u = u_d − K e`.
    Model(Box<HinfController<AnyModel>>),
    /// Pure pursuit or Stanley with a speed loop.
    Geometric(GeometricController),
}

/// One controller step's command and diagnostics (NaN / `None` where a controller has
/// no such quantity).
struct ControlStep {
    u: DVector<f64>,
    solve_time_s: Option<f64>,
    lyapunov_v: f64,
    residual: f64,
}

impl ControllerBlock {
    fn new(
        scenario: &Scenario,
        setup: &Setup,
        tuning: crate::control::hinf::HinfTuning,
        limits: &crate::control::InputLimits,
    ) -> Result<Self, ScenarioError> {
        let law = match scenario.run.controller {
            ControllerChoice::PurePursuit => Some(LateralLaw::pure_pursuit()),
            ControllerChoice::Stanley => Some(LateralLaw::stanley()),
            _ => None,
        };
        let (_, u0) = setup.reference.at(0);
        match law {
            Some(law) => {
                let platform = Platform::of(&setup.design).ok_or_else(|| {
                    ScenarioError::Unavailable(
                        "geometric baselines need a path-tracking design model".to_owned(),
                    )
                })?;
                Ok(Self::Geometric(GeometricController::new(
                    platform,
                    law,
                    Some(limits.clone()),
                )))
            }
            None => {
                let mut c = HinfController::new(setup.design, tuning, Some(limits.clone()))
                    .map_err(|e| ScenarioError::Unavailable(format!("controller tuning: {e}")))?;
                c.reset(u0.clone());
                Ok(Self::Model(Box::new(c)))
            }
        }
    }

    fn step(
        &mut self,
        x_hat: &DVector<f64>,
        reference: &crate::reference::Reference,
        k: usize,
        dt: f64,
    ) -> ControlStep {
        match self {
            Self::Model(c) => {
                let (x_d, u_d) = reference.at(k);
                let s = c.step(x_hat, x_d, u_d);
                ControlStep {
                    u: s.u,
                    solve_time_s: Some(s.solve_time_s),
                    lyapunov_v: s.lyapunov_v,
                    residual: s.residual,
                }
            }
            Self::Geometric(g) => ControlStep {
                u: g.step(x_hat, reference, k, dt).0,
                solve_time_s: None,
                lyapunov_v: f64::NAN,
                residual: f64::NAN,
            },
        }
    }

    fn set_applied_input(&mut self, u: &DVector<f64>) {
        if let Self::Model(c) = self {
            c.set_applied_input(u.clone());
        }
    }

    fn riccati_solution(&self) -> Option<&nalgebra::DMatrix<f64>> {
        match self {
            Self::Model(c) => c.riccati_solution(),
            Self::Geometric(_) => None,
        }
    }

    fn stats(&self) -> crate::control::hinf::RiccatiStats {
        match self {
            Self::Model(c) => c.stats().clone(),
            Self::Geometric(_) => crate::control::hinf::RiccatiStats::default(),
        }
    }
}

enum EstimatorBlock {
    Filter(Box<HinfKalmanFilter<AnyModel>>),
    Truth,
}

/// Advances `plant` over one control period: `sub` physics steps of `h` with `u` held.
/// Returns the classified outcome (at `t_next`) if the plant faulted.
pub(crate) fn advance_plant(
    plant: &mut dyn Plant,
    u: &DVector<f64>,
    h: f64,
    sub: usize,
    t_next: f64,
) -> Option<Outcome> {
    for _ in 0..sub {
        if let Err(e) = plant.step(u, h) {
            return Some(match e {
                PlantFault::NonFinite => Outcome::NonFiniteState { t_s: t_next },
                PlantFault::Rollover => Outcome::Rollover { t_s: t_next },
            });
        }
    }
    None
}

/// Window of the stuck check, s.
const STUCK_WINDOW_S: f64 = 3.0;
/// Window of the Riccati-infeasibility and estimator-consistency checks, s.
const FAILURE_WINDOW_S: f64 = 1.0;
/// Mean NEES per state above which a filter counts as inconsistent.
pub const NEES_LIMIT: f64 = 100.0;

/// Progress of truth and reference over a sliding window of control steps.
struct StuckDetector {
    window: usize,
    history: std::collections::VecDeque<([f64; 2], [f64; 2])>,
}

impl StuckDetector {
    fn new(window: usize) -> Self {
        Self {
            window: window.max(1),
            history: std::collections::VecDeque::new(),
        }
    }

    /// Records positions (design states 0 and 1); the distance moved when stuck.
    fn update(&mut self, truth: &DVector<f64>, reference: &DVector<f64>) -> Option<f64> {
        self.history
            .push_back(([truth[0], truth[1]], [reference[0], reference[1]]));
        if self.history.len() <= self.window {
            return None;
        }
        let (t0, r0) = self.history.pop_front()?;
        let (t1, r1) = *self.history.back()?;
        let moved = (t1[0] - t0[0]).hypot(t1[1] - t0[1]);
        let wanted = (r1[0] - r0[0]).hypot(r1[1] - r0[1]);
        (wanted >= 3.0 && moved < 0.1 * wanted).then_some(moved)
    }
}

/// Position error (m) of design-state error `e` for the divergence check.
fn position_error(e: &DVector<f64>) -> f64 {
    e[0].hypot(e[1])
}

/// Mean over a sliding window of the last `n` values (`None` until it is full).
struct WindowMean {
    values: std::collections::VecDeque<f64>,
    n: usize,
}

impl WindowMean {
    fn new(n: usize) -> Self {
        Self {
            values: std::collections::VecDeque::with_capacity(n + 1),
            n,
        }
    }

    fn push(&mut self, v: f64) -> Option<f64> {
        let v = if v.is_finite() { v } else { f64::MAX / 1e3 };
        self.values.push_back(v);
        if self.values.len() > self.n {
            self.values.pop_front();
        }
        #[allow(clippy::cast_precision_loss)]
        (self.values.len() == self.n).then(|| self.values.iter().sum::<f64>() / self.n as f64)
    }
}

/// Runs a scenario.
///
/// # Errors
/// [`ScenarioError::Unavailable`] when the vehicle's tuning does not fit its design
/// model (validated files never do this).
pub fn run(scenario: &Scenario) -> Result<RunResult, ScenarioError> {
    run_observed(scenario, &mut NoObserver)
}

/// Runs a scenario with `observer` watching every control step.
///
/// # Errors
/// As [`run`].
#[allow(clippy::too_many_lines)]
pub fn run_observed(
    scenario: &Scenario,
    observer: &mut dyn Observer,
) -> Result<RunResult, ScenarioError> {
    let wall = Instant::now();
    let setup = Setup::new(scenario);
    let w = &scenario.world;
    let dt = 1.0 / w.rates.control_hz;
    let sub = w.substeps();
    let h = dt / f64::from(u32::try_from(sub).unwrap_or(u32::MAX));
    let steps = w.control_steps();

    let design = setup.design;
    let tuning = scenario.tuning();
    let rho = tuning.rho;
    let q_diag = tuning.q_diag.clone();
    let limits = scenario.limits();
    let mut controller = ControllerBlock::new(scenario, &setup, tuning, &limits)?;
    let mut plant: Box<dyn Plant> = match scenario.run.plant {
        PlantChoice::Model => Box::new(ModelPlant::new(setup.truth, setup.x0_truth.clone())),
        PlantChoice::Rapier => {
            let world = PlantWorld {
                ground: w.ground.clone(),
                actuators: w.actuators.clone(),
                seed: scenario.run.seed,
                disturbances: w.disturbances.clone(),
                events: w.events.clone(),
            };
            // The truck's kinematic state has no speed: it starts rolling at v_d(0).
            let v0 = setup.reference.at(0).1.get(0).copied().unwrap_or(0.0);
            Box::new(RapierPlant::with_world(
                &scenario.vehicle,
                &world,
                &setup.x0_truth,
                v0,
                h,
            ))
        }
    };
    let mut sensors = SensorSuite::new(
        &w.sensors,
        setup.coords,
        w.rates.control_hz,
        scenario.run.seed,
    );
    let x0_design = setup.design_state(plant.truth());
    let mut estimator = match scenario.run.estimator {
        EstimatorChoice::Truth => EstimatorBlock::Truth,
        EstimatorChoice::Dfkf => {
            return Err(ScenarioError::Unavailable(
                "the dfkf observer runs in the velocity loop (--controller flatness)".to_owned(),
            ));
        }
        EstimatorChoice::HinfKf | EstimatorChoice::Ekf => EstimatorBlock::Filter(Box::new(
            HinfKalmanFilter::new(design, x0_design, scenario.filter_config()),
        )),
    };
    let (_, u0) = setup.reference.at(0);
    let mut actuators = Actuators::new(limits.clone(), scenario.vehicle.rate_limits(), u0.clone());

    let is_truck = matches!(setup.coords, crate::sensors::Coordinates::Truck { .. });
    let mut metrics = Metrics::new(
        design.nx(),
        design.nu(),
        &q_diag,
        rho,
        is_truck,
        design.angle_states(),
    );
    let mut rows = Vec::with_capacity(steps + 1);
    let mut solve_times = Vec::with_capacity(steps);
    let mut outcome = Outcome::Completed;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let mut stuck = StuckDetector::new((STUCK_WINDOW_S / dt).round() as usize);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let window = ((FAILURE_WINDOW_S / dt).round() as usize).max(1);
    let mut nees_window = WindowMean::new(window);
    let mut riccati_failing = 0usize;
    // Algorithmic failures do not stop the run (a physical failure may follow, and is
    // the outcome then); they classify a run that otherwise completes.
    let mut infeasible: Option<Outcome> = None;
    let mut inconsistent: Option<Outcome> = None;

    // The panic boundary: a panic in a step (a bug) ends the run as `internal_error`
    // with the rows so far.
    let inject = guard::injected_panic_time();
    let mut t_now = 0.0;
    let looped = guard::catch(|| {
        for k in 0..=steps {
            #[allow(clippy::cast_precision_loss)]
            let t = k as f64 * dt;
            t_now = t;
            guard::maybe_inject(inject, t);
            let truth = setup.design_state(plant.truth());
            // Model–plant gap d̃ = ẋ_truth − f_design(x_truth, u) with the input held over the
            // last period (the truth's own rate of change, in design coordinates).
            if k > 0 {
                let gap = setup.design_state(&plant.derivative(actuators.applied()))
                    - design.f(&truth, actuators.applied());
                metrics.record_gap(&gap);
            }
            // Sensors and estimator correction.
            let x_hat = match &mut estimator {
                EstimatorBlock::Truth => truth.clone(),
                EstimatorBlock::Filter(kf) => {
                    for reading in sensors.sample(k, plant.truth()) {
                        let model = &sensors.sensors()[reading.sensor].model;
                        // A rejected update (non-finite reading, singular) keeps the estimate;
                        // θ-bound failures are counted in the filter's stats.
                        let _ = kf.correct(model, &reading.y, sensors.covariance(reading.sensor));
                    }
                    kf.estimate().clone()
                }
            };
            // Estimation error, angles wrapped (the one error every estimator metric uses).
            let est_err = state_difference(&x_hat, &truth, design.angle_states());
            if let EstimatorBlock::Filter(kf) = &estimator {
                let e = &est_err;
                let nees = kf
                    .covariance()
                    .clone()
                    .cholesky()
                    .map_or(f64::INFINITY, |c| e.dot(&c.solve(e)));
                if let Some(mean) = nees_window.push(nees) {
                    #[allow(clippy::cast_precision_loss)]
                    if mean > NEES_LIMIT * design.nx() as f64 && inconsistent.is_none() {
                        inconsistent = Some(Outcome::EstimatorInconsistent {
                            t_s: t,
                            mean_nees: mean,
                        });
                    }
                }
            }
            let (x_d, u_d) = setup.reference.at(k);
            let e_truth = state_difference(&truth, x_d, design.angle_states());
            if !x_hat.iter().chain(truth.iter()).all(|v| v.is_finite()) {
                outcome = Outcome::NonFiniteState { t_s: t };
                break;
            }
            // The step that ends a run (divergence, a non-finite command) is still a
            // row, so every run has its first row and every metric a sample.
            let err_m = position_error(&e_truth);
            let mut ended = (err_m > 25.0).then_some(Outcome::Diverged {
                t_s: t,
                error_m: err_m,
            });
            // Controller (linearizes at (x̂, u_prev)), then actuators; a lost vehicle
            // keeps the input it had.
            let (a, b) = design.ab(&x_hat, actuators.applied());
            let step = if ended.is_some() {
                ControlStep {
                    u: actuators.applied().clone(),
                    solve_time_s: None,
                    lyapunov_v: f64::NAN,
                    residual: f64::NAN,
                }
            } else {
                controller.step(&x_hat, &setup.reference, k, dt)
            };
            if let Some(s) = step.solve_time_s {
                solve_times.push(s);
                riccati_failing = if step.residual.is_nan() {
                    riccati_failing + 1
                } else {
                    0
                };
                if riccati_failing >= window && infeasible.is_none() {
                    infeasible = Some(Outcome::RiccatiInfeasible { t_s: t });
                }
            }
            let u = if ended.is_some() {
                step.u.clone()
            } else {
                let u = actuators.apply(&step.u, dt).clone();
                controller.set_applied_input(&u);
                u
            };
            if ended.is_none() && !u.iter().all(|v| v.is_finite()) {
                ended = Some(Outcome::NonFiniteState { t_s: t });
            }
            let p = controller.riccati_solution().cloned();
            metrics.record(&e_truth, &est_err, &u, u_d, p.as_ref(), &a, &b, dt);
            let (hinf_lhs, hinf_rhs) = metrics.hinf_terms().unwrap_or((f64::NAN, f64::NAN));
            rows.push(Row {
                t_s: t,
                truth: truth.clone(),
                reference: x_d.clone(),
                estimate: x_hat,
                input: u,
                lyapunov_v: step.lyapunov_v,
                riccati_residual: step.residual,
                hinf_lhs,
                hinf_rhs,
            });
            if let Some(row) = rows.last() {
                observer.step(row.t_s, plant.as_ref());
            }
            if let Some(o) = ended {
                outcome = o;
                break;
            }
            if k == steps {
                break;
            }
            // Plant over one control period, then the estimator's prediction.
            #[allow(clippy::cast_precision_loss)]
            let t_next = (k + 1) as f64 * dt;
            if let Some(o) = advance_plant(plant.as_mut(), actuators.applied(), h, sub, t_next) {
                outcome = o;
                break;
            }
            if let Some(moved_m) = stuck.update(&truth, x_d) {
                outcome = Outcome::Stuck { t_s: t, moved_m };
                break;
            }
            if let EstimatorBlock::Filter(kf) = &mut estimator {
                kf.predict(actuators.applied(), dt);
            }
        }
    });
    let internal_error = looped.err();
    if let Some(c) = &internal_error {
        outcome = Outcome::InternalError {
            t_s: t_now,
            message: c.message.clone(),
        };
    }
    if outcome == Outcome::Completed
        && let Some(o) = infeasible.or(inconsistent)
    {
        outcome = o;
    }
    let stats = controller.stats();
    let theta_violations = match &estimator {
        EstimatorBlock::Filter(kf) => kf.stats().theta_bound_violations,
        EstimatorBlock::Truth => 0,
    };
    let names = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
    let state_names = names(design.state_names());
    let input_names = names(design.input_names());
    let sim_s = rows.last().map_or(0.0, |r| r.t_s);
    let summary = metrics.summary(
        scenario,
        plant.name(),
        outcome,
        sim_s,
        &stats,
        theta_violations,
        &state_names,
        &input_names,
    );
    let mut summary = summary;
    // Path following whatever the timing: ±10 s of reference around each instant.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let window = (10.0 / dt).round() as usize;
    let xy = |v: &DVector<f64>| [v[0], v[1]];
    summary.cross_track_rmse_m = metrics::cross_track_rms(
        &rows.iter().map(|r| xy(&r.truth)).collect::<Vec<_>>(),
        &setup.reference.x.iter().map(xy).collect::<Vec<_>>(),
        window,
    );
    let timing = Timing::new(wall.elapsed().as_secs_f64(), &solve_times);
    Ok(RunResult {
        summary,
        timing,
        state_names,
        input_names,
        angle_states: design.angle_states().to_vec(),
        rows,
        solve_times_s: solve_times,
        internal_error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stuck_means_little_progress_while_the_reference_moves() {
        let v = |x: f64| DVector::from_column_slice(&[x, 0.0, 0.0, 0.0]);
        // Reference at 2 m/s, vehicle at 0.1 m/s: stuck once the 3 s window is full.
        let mut d = StuckDetector::new(300);
        let mut hit = None;
        for k in 0..400 {
            let t = f64::from(k) * 0.01;
            if let Some(m) = d.update(&v(0.1 * t), &v(2.0 * t)) {
                hit = Some((k, m));
                break;
            }
        }
        let (k, moved) = hit.expect("stuck");
        assert_eq!(k, 300);
        assert!((moved - 0.3).abs() < 1e-9, "{moved}");
        // Following the reference, or a reference standing still: never stuck.
        let mut d = StuckDetector::new(300);
        assert!((0..1000).all(|k| {
            let t = f64::from(k) * 0.01;
            d.update(&v(1.9 * t), &v(2.0 * t)).is_none()
        }));
        let mut d = StuckDetector::new(300);
        assert!((0..1000).all(|_| d.update(&v(0.0), &v(1.0)).is_none()));
    }
}
