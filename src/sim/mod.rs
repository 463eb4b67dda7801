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
pub mod registry;
pub mod scenario;
mod series;
mod stepper;
pub mod velocity;

use series::Rows;
pub use series::{StreamedSeries, tmp_path as series_tmp_path};
pub use stepper::{External, StepState, Stepper};

use std::time::Instant;

use nalgebra::DVector;
use serde::Serialize;

use nalgebra::DMatrix;

use crate::actuators::Actuators;
use crate::control::exec::{ExecController, Hello, Named};
use crate::control::flatness::{FlatnessController, FlatnessGains, SetpointController};
use crate::control::geometric::{GeometricController, LateralLaw, Platform};
use crate::control::hinf::HinfController;
use crate::control::{Command, ControlContext, Controller};
use crate::estimate::dfkf::DfkfEstimator;
use crate::estimate::exec::ExecEstimator;
use crate::estimate::hinf_kf::HinfKalmanFilter;
use crate::estimate::measurement::LinearMeasurement;
use crate::estimate::{Estimator, FullState, Measurement, Source};
use crate::math::angle::state_difference;
use crate::model::DynamicModel;
use crate::model::any::AnyModel;
use crate::plant::actuated::RateSteered;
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
    /// The controller could not go on (an external controller exited, timed out or
    /// answered garbage); the message names the step and what was wrong.
    ControllerFailed {
        /// Simulated time of the step, s.
        t_s: f64,
        /// What was wrong.
        message: String,
    },
    /// The estimator could not go on (an external estimator exited, timed out or
    /// answered garbage); the message names the step and what was wrong.
    EstimatorFailed {
        /// Simulated time of the step, s.
        t_s: f64,
        /// What was wrong.
        message: String,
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
            Self::ControllerFailed { .. } => "controller_failed",
            Self::EstimatorFailed { .. } => "estimator_failed",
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
    /// The controller's diagnostics ([`RunResult::diagnostic_names`]; H∞: `V = ½ eᵀPe`,
    /// NaN before the first gain, and the Riccati residual, NaN on failure).
    pub diagnostics: Vec<f64>,
    /// The H∞ inequality's left side so far, `2V(t) + ∫eᵀQe` (NaN for LQR).
    pub hinf_lhs: f64,
    /// Its right side so far, `2V(0) + ρ²∫‖d̃‖²` (NaN for LQR).
    pub hinf_rhs: f64,
}

/// A read-only observer of the loop (telemetry): it sees each control step's row and
/// the plant, and cannot change either.
pub trait Observer {
    /// Called once before the first step with the design model's state and input names
    /// and the reference states per control step (their first two coordinates are the
    /// path's `X, Y`), when the run tracks a position.
    fn start(&mut self, _states: &[&str], _inputs: &[&str], _reference: Option<&[DVector<f64>]>) {}

    /// Called once per control step with the step's row, just before [`Self::step`].
    fn row(&mut self, _row: &Row) {}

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
    /// Names of the controller's per-step diagnostics (`series.csv` columns).
    pub diagnostic_names: Vec<String>,
    /// Indices of the angle states (continuous in `rows`; their errors are wrapped).
    pub angle_states: Vec<usize>,
    /// The time series (when streamed, only its last row).
    pub rows: Vec<Row>,
    /// The series streamed to disk as the loop ran ([`run_streamed`]), to be renamed
    /// `series.csv` by [`output::write_run`].
    pub streamed: Option<StreamedSeries>,
    /// Wall-clock time of each controller step, s (telemetry; not in the deterministic
    /// outputs).
    pub solve_times_s: Vec<f64>,
    /// The caught panic of an `internal_error` outcome (`internal_error.txt`).
    pub internal_error: Option<guard::Caught>,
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

/// The controller and estimator of a run: the blocks a user can replace. The plant,
/// the sensors, the actuators and the reference come from the scenario's files.
pub struct Blocks {
    /// Maps the estimate and the reference to a command.
    pub controller: Box<dyn Controller>,
    /// Maps the measurements and the applied input to the estimate.
    pub estimator: Box<dyn Estimator>,
}

impl Blocks {
    /// The blocks the scenario's choices name: H∞ (its literal law, LQR), pure pursuit,
    /// Stanley or flatness; the H∞ Kalman filter (EKF), the DFKF, or perfect state
    /// feedback; an external process or a registered controller.
    ///
    /// # Errors
    /// [`ScenarioError::Unavailable`] when the tuning does not fit the design model, or
    /// a block does not fit `setup` (flatness and the DFKF need the velocity loop's
    /// [`Setup::velocity`]).
    pub fn of(scenario: &Scenario, setup: &Setup) -> Result<Self, ScenarioError> {
        let limits = scenario.limits();
        let (_, u0) = setup.reference.at(0);
        let geometric = match scenario.run.controller {
            ControllerChoice::PurePursuit => Some(LateralLaw::pure_pursuit()),
            ControllerChoice::Stanley => Some(LateralLaw::stanley()),
            _ => None,
        };
        // A controller registered by name (`lib:NAME`) comes first.
        let library = match &scenario.run.controller_lib {
            Some(name) => {
                let factory = registry::lookup(name).ok_or_else(|| {
                    ScenarioError::Unavailable(format!(
                        "no controller is registered as {name:?} (registered: {})",
                        registry::names().join(", ")
                    ))
                })?;
                Some(factory(scenario, setup))
            }
            None => None,
        };
        let controller: Box<dyn Controller> =
            match (library, &scenario.run.controller_exec, geometric) {
                (Some(c), _, _) => c,
                (None, Some(command), _) => Box::new(ExecController::start(
                    command,
                    &hello(scenario, setup, "controller"),
                    u0,
                    std::time::Duration::from_secs_f64(
                        scenario.run.exec_timeout_s.clamp(0.001, 1e6),
                    ),
                )),
                (None, None, Some(law)) => {
                    let platform = Platform::of(&setup.design).ok_or_else(|| {
                        ScenarioError::Unavailable(
                            "geometric baselines need a path-tracking design model".to_owned(),
                        )
                    })?;
                    let c = GeometricController::new(
                        platform,
                        law,
                        Some(scenario.vehicle.base_input_limits()),
                    );
                    Box::new(match setup.design {
                        AnyModel::Actuated(m) => c.with_steer_rates(m),
                        _ => c,
                    })
                }
                (None, None, None) if scenario.run.controller == ControllerChoice::Flatness => {
                    let refs = setup.flat_reference.as_ref().ok_or_else(|| {
                        ScenarioError::Unavailable(
                            "flatness control runs in the velocity loop (sim::velocity::run)"
                                .to_owned(),
                        )
                    })?;
                    let AnyModel::Velocity3(model) = setup.design else {
                        return Err(ScenarioError::Unavailable(
                            "flatness control needs the 3-DOF velocity model".to_owned(),
                        ));
                    };
                    let f = &scenario.vehicle.flatness;
                    Box::new(SetpointController::new(
                        FlatnessController::new(
                            model,
                            FlatnessGains::from_poles(f.poles[0], f.poles[1]),
                            Some(limits),
                        ),
                        refs.flat.clone(),
                        scenario.run.compensate,
                        f.unmatched_filter_s,
                        1.0 / scenario.world.rates.control_hz,
                    ))
                }
                (None, None, None) => {
                    let mut c = HinfController::new(setup.design, scenario.tuning(), Some(limits))
                        .map_err(|e| {
                            ScenarioError::Unavailable(format!("controller tuning: {e}"))
                        })?;
                    c.reset(u0.clone());
                    Box::new(c)
                }
            };
        let estimator = Self::estimator_of(scenario, setup)?;
        Ok(Self {
            controller,
            estimator,
        })
    }

    /// The estimator the scenario's choice names (as [`Blocks::of`] builds it).
    ///
    /// # Errors
    /// [`ScenarioError::Unavailable`] when it does not fit `setup` (the DFKF outside
    /// the velocity loop).
    pub fn estimator_of(
        scenario: &Scenario,
        setup: &Setup,
    ) -> Result<Box<dyn Estimator>, ScenarioError> {
        let estimator: Box<dyn Estimator> =
            match (&scenario.run.estimator_exec, scenario.run.estimator) {
                (Some(command), _) => Box::new(ExecEstimator::start(
                    command,
                    &hello(scenario, setup, "estimator"),
                    &setup.x0_design(),
                    1.0 / scenario.world.rates.control_hz,
                    std::time::Duration::from_secs_f64(
                        scenario.run.exec_timeout_s.clamp(0.001, 1e6),
                    ),
                )),
                (None, EstimatorChoice::Truth) => Box::new(FullState::new(setup.x0_design())),
                (None, EstimatorChoice::Dfkf) => {
                    let AnyModel::Velocity3(model) = setup.design else {
                        return Err(ScenarioError::Unavailable(
                            "the dfkf observer runs in the velocity loop (--controller flatness)"
                                .to_owned(),
                        ));
                    };
                    Box::new(DfkfEstimator::new(
                        model,
                        velocity::observer_config(scenario, &model),
                    ))
                }
                (None, EstimatorChoice::HinfKf | EstimatorChoice::Ekf) => Box::new(
                    HinfKalmanFilter::new(
                        setup.design,
                        setup.x0_design(),
                        scenario.filter_config(),
                    )
                    .with_label(scenario.run.estimator.as_str()),
                ),
            };
        Ok(estimator)
    }
}

/// The first message to an external block: what it controls or estimates.
fn hello(scenario: &Scenario, setup: &Setup, role: &'static str) -> Hello {
    let design = &setup.design;
    let limits = scenario.limits();
    let w = &scenario.world;
    Hello {
        kind: "hello",
        protocol: crate::control::exec::PROTOCOL,
        role,
        vehicle_kind: scenario.vehicle.vehicle.kind.as_str().to_owned(),
        vehicle: serde_json::to_value(&scenario.vehicle).unwrap_or_default(),
        world: w.world.name.clone(),
        states: design.state_names().iter().map(|n| Named::of(n)).collect(),
        angle_states: design.angle_states().to_vec(),
        inputs: design.input_names().iter().map(|n| Named::of(n)).collect(),
        sensors: w
            .sensors
            .iter()
            .enumerate()
            .map(|(i, s)| format!("sensors[{i}]:{}", s.kind.as_str()))
            .collect(),
        control_hz: w.rates.control_hz,
        physics_hz: w.rates.physics_hz,
        input_limits: [
            limits.lower.iter().copied().collect(),
            limits.upper.iter().copied().collect(),
        ],
        seed: scenario.run.seed,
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
pub fn run_observed(
    scenario: &Scenario,
    observer: &mut dyn Observer,
) -> Result<RunResult, ScenarioError> {
    let setup = Setup::new(scenario);
    let blocks = Blocks::of(scenario, &setup)?;
    let trace = run_loop(scenario, setup, blocks, None, observer);
    Ok(finish_path(scenario, trace))
}

/// [`run`] with the series streamed to a temporary file in `dir` (created if missing)
/// as the loop runs, rather than held: memory does not grow with the run's duration.
/// [`output::write_run`] into the same `dir` gives it its name; the bytes are those of
/// [`run`]'s `series.csv`.
///
/// # Errors
/// As [`run`]. A directory or file that cannot be written is reported by
/// [`output::write_run`].
pub fn run_streamed(
    scenario: &Scenario,
    dir: &std::path::Path,
) -> Result<RunResult, ScenarioError> {
    let setup = Setup::new(scenario);
    let blocks = Blocks::of(scenario, &setup)?;
    let mut l = Loop::new(scenario, setup, blocks, None);
    l.rows = Rows::Streamed(Box::new(series::Stream::create(dir)));
    Ok(finish_path(scenario, drive(scenario, l, &mut NoObserver)))
}

/// Runs a scenario with your own controller and estimator (see [`Blocks`]): the plant,
/// sensors, actuators, reference, metrics and outputs are the scenario's, as for
/// `agvlab run`.
#[must_use]
pub fn run_blocks(scenario: &Scenario, blocks: Blocks, observer: &mut dyn Observer) -> RunResult {
    let setup = Setup::new(scenario);
    let trace = run_loop(scenario, setup, blocks, None, observer);
    finish_path(scenario, trace)
}

/// [`run_blocks`] on your own truth plant: any [`Plant`] (another simulator, a
/// hardware-in-the-loop bridge, a variant of a shipped one). It must start at
/// [`Setup::x0_truth`] of `Setup::new(scenario)` in plant coordinates (car and 4WS:
/// `[X, Y, V_x, V_y, ψ, r]`; truck: the raw model's `[x_t, y_t, θ, x_i, y_i, ψ]`) and
/// is stepped at the world's physics rate with the applied input held over each
/// control period; the sensors read its `truth()`, the model–plant gap uses its
/// `derivative`, and `summary.json` names it.
#[must_use]
pub fn run_on_plant(
    scenario: &Scenario,
    blocks: Blocks,
    plant: Box<dyn Plant>,
    observer: &mut dyn Observer,
) -> RunResult {
    let setup = Setup::new(scenario);
    let trace = run_loop(scenario, setup, blocks, Some(plant), observer);
    finish_path(scenario, trace)
}

/// The truth plant the scenario names, at physics step `h`.
pub(crate) fn build_plant(
    scenario: &Scenario,
    x0_truth: &DVector<f64>,
    truth_model: AnyModel,
    v0: f64,
    h: f64,
) -> Box<dyn Plant> {
    let w = &scenario.world;
    match scenario.run.plant {
        PlantChoice::Model => Box::new(ModelPlant::new(truth_model, x0_truth.clone())),
        PlantChoice::Rapier => Box::new(RapierPlant::with_world(
            &scenario.vehicle,
            &PlantWorld {
                ground: w.ground.clone(),
                actuators: w.actuators.clone(),
                seed: scenario.run.seed,
                disturbances: w.disturbances.clone(),
                events: w.events.clone(),
            },
            x0_truth,
            v0,
            h,
        )),
    }
}

/// The measurements due at step `k`: the world's sensors, or the true design state for
/// an estimator that asks for it.
struct Measurements {
    sensors: SensorSuite,
    names: Vec<String>,
    full_state: LinearMeasurement,
    zero: DMatrix<f64>,
}

impl Measurements {
    fn new(scenario: &Scenario, setup: &Setup) -> Self {
        let w = &scenario.world;
        let design = &setup.design;
        let nx = design.nx();
        let all: Vec<usize> = (0..nx).collect();
        Self {
            sensors: SensorSuite::new(
                &w.sensors,
                setup.coords,
                w.rates.control_hz,
                scenario.run.seed,
            ),
            names: w
                .sensors
                .iter()
                .enumerate()
                .map(|(i, s)| format!("sensors[{i}]:{}", s.kind.as_str()))
                .collect(),
            full_state: LinearMeasurement::select(
                nx,
                &all,
                design.state_names(),
                design.angle_states(),
            ),
            zero: DMatrix::zeros(nx, nx),
        }
    }

    /// Hands the estimator what is due at step `k` (`truth`: plant coordinates;
    /// `design_truth`: design coordinates).
    fn correct(
        &mut self,
        estimator: &mut dyn Estimator,
        k: usize,
        truth: &DVector<f64>,
        design_truth: &DVector<f64>,
    ) {
        if estimator.wants_full_state() {
            estimator.correct(&[Measurement {
                source: Source::FullState,
                name: "full_state",
                model: &self.full_state,
                y: design_truth,
                covariance: &self.zero,
            }]);
            return;
        }
        let readings = self.sensors.sample(k, truth);
        let sensors = self.sensors.sensors();
        let due: Vec<Measurement<'_>> = readings
            .iter()
            .map(|r| Measurement {
                source: Source::Sensor(sensors[r.sensor].model.kind()),
                name: &self.names[r.sensor],
                model: &sensors[r.sensor].model,
                y: &r.y,
                covariance: self.sensors.covariance(r.sensor),
            })
            .collect();
        estimator.correct(&due);
    }
}

/// The loop's failure checks: stuck, estimator consistency, Riccati feasibility. The
/// algorithmic ones do not stop the run (a physical failure may follow, and is the
/// outcome then); they classify a run that otherwise completes.
struct Judge {
    /// Whether design states 0 and 1 are a position (the divergence and stuck
    /// checks; not the velocity loop's).
    positions: bool,
    progress: StuckDetector,
    window: usize,
    nees: WindowMean,
    solve_failing: usize,
    infeasible: Option<Outcome>,
    inconsistent: Option<Outcome>,
    nx: usize,
}

impl Judge {
    fn new(dt: f64, nx: usize, positions: bool) -> Self {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let window = ((FAILURE_WINDOW_S / dt).round() as usize).max(1);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let stuck = StuckDetector::new((STUCK_WINDOW_S / dt).round() as usize);
        Self {
            positions,
            progress: stuck,
            window,
            nees: WindowMean::new(window),
            solve_failing: 0,
            infeasible: None,
            inconsistent: None,
            nx,
        }
    }

    /// Tracking error `e` beyond 25 m: the loop has lost the vehicle.
    fn lost(&self, t: f64, e: &DVector<f64>) -> Option<Outcome> {
        let error_m = e[0].hypot(e[1]);
        (self.positions && error_m > 25.0).then_some(Outcome::Diverged { t_s: t, error_m })
    }

    /// Progress of the truth and the reference over the last 3 s: `stuck`.
    fn stuck(&mut self, t: f64, truth: &DVector<f64>, reference: &DVector<f64>) -> Option<Outcome> {
        if !self.positions {
            return None;
        }
        self.progress
            .update(truth, reference)
            .map(|moved_m| Outcome::Stuck { t_s: t, moved_m })
    }

    /// The estimation error against the estimator's covariance (mean NEES over 1 s).
    fn estimate(&mut self, t: f64, est_err: &DVector<f64>, covariance: Option<&DMatrix<f64>>) {
        let Some(p) = covariance else {
            return;
        };
        let nees = p
            .clone()
            .cholesky()
            .map_or(f64::INFINITY, |c| est_err.dot(&c.solve(est_err)));
        if let Some(mean) = self.nees.push(nees) {
            #[allow(clippy::cast_precision_loss)]
            if mean > NEES_LIMIT * self.nx as f64 && self.inconsistent.is_none() {
                self.inconsistent = Some(Outcome::EstimatorInconsistent {
                    t_s: t,
                    mean_nees: mean,
                });
            }
        }
    }

    /// A controller step: a second of failed solves is `riccati_infeasible`.
    fn control(&mut self, t: f64, cmd: &Command) {
        if cmd.solve_time_s.is_none() {
            return;
        }
        self.solve_failing = if cmd.solve_failed {
            self.solve_failing + 1
        } else {
            0
        };
        if self.solve_failing >= self.window && self.infeasible.is_none() {
            self.infeasible = Some(Outcome::RiccatiInfeasible { t_s: t });
        }
    }

    /// The outcome of a run that ended as `outcome`.
    fn verdict(&self, outcome: Outcome) -> Outcome {
        match (&outcome, &self.infeasible, &self.inconsistent) {
            (Outcome::Completed, Some(o), _) | (Outcome::Completed, None, Some(o)) => o.clone(),
            _ => outcome,
        }
    }
}

/// What the loop produced, before a mode's summary (the path loop's
/// [`finish_path`], the velocity loop's [`velocity`] metrics).
pub(crate) struct Trace {
    /// The rows (when streamed, the last).
    pub(crate) rows: Vec<Row>,
    /// The streamed series, if the rows were streamed.
    pub(crate) streamed: Option<StreamedSeries>,
    /// Cross-track RMS of the truth from the reference path (path loops; NaN else).
    pub(crate) cross_track: f64,
    /// How the run ended (after the judge's verdict).
    pub(crate) outcome: Outcome,
    /// The in-loop accumulators.
    pub(crate) metrics: Metrics,
    /// Wall-clock time of each controller step, s.
    pub(crate) solve_times: Vec<f64>,
    /// Control steps where the controller clipped its command.
    pub(crate) saturated_steps: u64,
    /// The caught panic of an `internal_error` outcome.
    pub(crate) internal_error: Option<guard::Caught>,
    /// The plant's name.
    pub(crate) plant: String,
    /// The blocks, finished.
    pub(crate) blocks: Blocks,
    /// Names of `Row::diagnostics`: the controller's, the estimator's, the plant's.
    pub(crate) diagnostic_names: Vec<String>,
    /// When the run started.
    pub(crate) wall: Instant,
    /// The models and reference the loop ran on.
    pub(crate) setup: Setup,
}

/// One control instant's truth, estimate and errors (design coordinates, angles
/// wrapped in the errors).
struct Sensed {
    truth: DVector<f64>,
    x_hat: DVector<f64>,
    /// `x̂ − x`.
    est_err: DVector<f64>,
    /// `x − x_d`.
    e: DVector<f64>,
}

/// The loop's blocks and state between two control instants.
struct Loop {
    setup: Setup,
    dt: f64,
    h: f64,
    sub: usize,
    t: f64,
    plant: Box<dyn Plant>,
    measurements: Measurements,
    actuators: Actuators,
    blocks: Blocks,
    metrics: Metrics,
    judge: Judge,
    rows: Rows,
    /// Cross-track RMS so far (path loops), and its window of reference steps.
    cross_track: metrics::Rms,
    cross_track_window: usize,
    /// The reference path's arc lengths (path loops; empty else).
    cross_track_arc: Vec<f64>,
    solve_times: Vec<f64>,
    saturated_steps: u64,
}

/// The loop: at each control instant sensors → estimator → reference → controller →
/// actuators → row and observers → plant over the control period → estimator
/// prediction. One loop for every mode: what differs (the design model, the
/// reference, the blocks) is in `setup` and `blocks`; what a mode reports is built
/// from the trace.
fn run_loop(
    scenario: &Scenario,
    setup: Setup,
    blocks: Blocks,
    plant: Option<Box<dyn Plant>>,
    observer: &mut dyn Observer,
) -> Trace {
    drive(
        scenario,
        Loop::new(scenario, setup, blocks, plant),
        observer,
    )
}

/// [`run_loop`] on a loop already built.
fn drive(scenario: &Scenario, mut l: Loop, observer: &mut dyn Observer) -> Trace {
    let wall = Instant::now();
    let steps = scenario.world.control_steps();
    let mut outcome = Outcome::Completed;
    // The panic boundary: a panic in a step (a bug) ends the run as `internal_error`
    // with the rows so far.
    let inject = guard::injected_panic_time();
    let design = &l.setup.design;
    let reference = l
        .setup
        .tracks_position()
        .then_some(l.setup.reference.x.as_slice());
    observer.start(design.state_names(), design.input_names(), reference);
    let looped = guard::catch(|| {
        for k in 0..=steps {
            #[allow(clippy::cast_precision_loss)]
            let t = k as f64 * l.dt;
            l.t = t;
            guard::maybe_inject(inject, t);
            // Sensors → estimator.
            let sensed = match l.sense(k) {
                Ok(s) => s,
                Err(o) => {
                    outcome = o;
                    break;
                }
            };
            // Reference → controller → actuators; the row (the step that ends a run is
            // still a row, so every run has its first row and every metric a sample).
            let ended = l.control(k, sensed, None);
            if let Some(row) = l.rows.last() {
                observer.row(row);
            }
            observer.step(t, l.plant.as_ref());
            if let Some(o) = ended {
                outcome = o;
                break;
            }
            if k == steps {
                break;
            }
            // Plant over the control period → estimator prediction.
            if let Some(o) = l.advance(k) {
                outcome = o;
                break;
            }
        }
    });
    l.finish(looped, outcome, wall)
}

impl Loop {
    /// The loop of `scenario` on `setup` with `blocks`, on `plant` (else the one the
    /// scenario names).
    fn new(
        scenario: &Scenario,
        setup: Setup,
        mut blocks: Blocks,
        plant: Option<Box<dyn Plant>>,
    ) -> Self {
        let w = &scenario.world;
        let dt = 1.0 / w.rates.control_hz;
        let sub = w.substeps();
        let h = dt / f64::from(u32::try_from(sub).unwrap_or(u32::MAX));
        let steps = w.control_steps();
        let u0 = setup.reference.at(0).1.clone();
        // The truck's kinematic state has no speed: it starts rolling at v_d(0).
        let v0 = u0.get(0).copied().unwrap_or(0.0);
        let plant =
            plant.unwrap_or_else(|| build_plant(scenario, &setup.x0_truth, setup.truth, v0, h));
        // The actuator-aware design steers by rates: the plant behind their integrators.
        let plant: Box<dyn Plant> = match setup.design {
            AnyModel::Actuated(m) => {
                let x0 = setup.design_state(&setup.x0_truth);
                let start: Vec<f64> = (0..m.channels().len())
                    .map(|j| x0[m.command_state(j) + 1])
                    .collect();
                let base = scenario.vehicle.base_input_limits();
                let max_steer = m.channels().iter().map(|&ch| base.upper[ch]).collect();
                Box::new(RateSteered::new(plant, m, max_steer, &start))
            }
            _ => plant,
        };
        // The estimator starts at the true initial state (X, Y are unobservable from
        // the car's sensors, so an initial position error would never be corrected).
        blocks.estimator.start(&setup.design_state(plant.truth()));
        let metrics = Metrics::for_scenario(scenario, &setup.design, blocks.controller.as_ref());
        let judge = Judge::new(dt, setup.design.nx(), setup.tracks_position());
        let path = &setup.reference.x;
        let cross_track_arc = if setup.tracks_position() {
            metrics::arc_lengths(path.len(), |i| [path[i][0], path[i][1]])
        } else {
            Vec::new()
        };
        Self {
            measurements: Measurements::new(scenario, &setup),
            setup,
            dt,
            h,
            sub,
            t: 0.0,
            actuators: Actuators::new(scenario.limits(), scenario.vehicle.rate_limits(), u0),
            plant,
            blocks,
            metrics,
            judge,
            rows: Rows::Held(Vec::with_capacity(steps + 1)),
            cross_track: metrics::Rms::default(),
            // Path following whatever the timing: ±10 s of reference around each instant.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            cross_track_window: (10.0 / dt).round() as usize,
            cross_track_arc,
            solve_times: Vec::with_capacity(steps),
            saturated_steps: 0,
        }
    }

    /// Sensors → estimator at step `k`: the truth, the corrected estimate and their
    /// errors; `Err`: the run ends here, without a row.
    fn sense(&mut self, k: usize) -> Result<Sensed, Outcome> {
        let (t, angles) = (self.t, self.setup.design.angle_states());
        let estimator = self.blocks.estimator.as_mut();
        let truth = self.setup.design_state(self.plant.truth());
        if k > 0 {
            // Model–plant gap ẋ_truth − f_design(x_truth, u), the input held over the
            // last period.
            let u = self.actuators.applied();
            let gap =
                self.setup.design_state(&self.plant.derivative(u)) - self.setup.design.f(&truth, u);
            self.metrics.record_gap(&gap);
        }
        self.measurements
            .correct(estimator, k, self.plant.truth(), &truth);
        if let Some(message) = estimator.failure() {
            return Err(Outcome::EstimatorFailed { t_s: t, message });
        }
        let x_hat = estimator.estimate().clone();
        let est_err = state_difference(&x_hat, &truth, angles);
        self.judge.estimate(t, &est_err, estimator.covariance());
        if !x_hat.iter().chain(truth.iter()).all(|v| v.is_finite()) {
            return Err(Outcome::NonFiniteState { t_s: t });
        }
        let e = state_difference(&truth, self.setup.reference.at(k).0, angles);
        Ok(Sensed {
            truth,
            x_hat,
            est_err,
            e,
        })
    }

    /// Reference → controller → actuators at step `k`, and the step's row; the outcome
    /// when the run ends with this step.
    fn control(&mut self, k: usize, s: Sensed, action: Option<&DVector<f64>>) -> Option<Outcome> {
        let t = self.t;
        let Blocks {
            controller,
            estimator,
        } = &mut self.blocks;
        let (x_d, u_d) = self.setup.reference.at(k);
        let mut ended = self.judge.lost(t, &s.e);
        let u_prev = self.actuators.applied().clone();
        let cmd = if ended.is_some() {
            // A lost vehicle keeps the input it had.
            let n = controller.diagnostic_names().len();
            Command::new(u_prev.clone()).with_diagnostics(vec![f64::NAN; n])
        } else {
            let cmd = match action {
                // The input given from outside ([`Stepper`]) takes the controller's place.
                Some(u) => Command::new(u.clone()),
                None => controller.step(&ControlContext {
                    t_s: t,
                    k,
                    dt_s: self.dt,
                    x_hat: &s.x_hat,
                    covariance: estimator.covariance(),
                    x_d,
                    u_d,
                    reference: &self.setup.reference,
                    disturbance: estimator.disturbance(),
                }),
            };
            if let Some(message) = &cmd.failure {
                // A controller that cannot go on, or a law that cannot be evaluated:
                // the input stays as it was.
                ended = Some(Outcome::ControllerFailed {
                    t_s: t,
                    message: message.clone(),
                });
                Command {
                    u: u_prev.clone(),
                    ..cmd
                }
            } else if cmd.singular {
                ended = Some(Outcome::FlatnessSingular { t_s: t });
                Command {
                    u: u_prev.clone(),
                    ..cmd
                }
            } else {
                let u = self.actuators.apply(&cmd.u, self.dt).clone();
                controller.set_applied_input(&u);
                Command { u, ..cmd }
            }
        };
        self.solve_times.extend(cmd.solve_time_s);
        self.saturated_steps += u64::from(cmd.saturated);
        self.judge.control(t, &cmd);
        if ended.is_none() && !cmd.u.iter().all(|v| v.is_finite()) {
            ended = Some(Outcome::NonFiniteState { t_s: t });
        }
        let (hinf_lhs, hinf_rhs) = self.metrics.record(
            &s.e,
            &s.est_err,
            &cmd.u,
            u_d,
            controller.lyapunov_matrix(),
            (&s.x_hat, &u_prev),
            self.dt,
        );
        let mut diagnostics = cmd.diagnostics;
        diagnostics.extend(estimator.diagnostics());
        diagnostics.extend(self.plant.diagnostics());
        if self.rows.wants_header() {
            let mut names = controller.diagnostic_names();
            names.extend(estimator.diagnostic_names());
            names.extend(self.plant.diagnostic_names());
            let design = &self.setup.design;
            self.rows
                .header(design.state_names(), design.input_names(), &names);
        }
        if self.setup.tracks_position() {
            let path = &self.setup.reference.x;
            self.cross_track.add(metrics::cross_track_distance(
                [s.truth[0], s.truth[1]],
                k,
                |i| [path[i][0], path[i][1]],
                &self.cross_track_arc,
                self.cross_track_window,
            ));
        }
        self.rows.push(Row {
            t_s: t,
            truth: s.truth,
            reference: x_d.clone(),
            estimate: s.x_hat,
            input: cmd.u,
            diagnostics,
            hinf_lhs,
            hinf_rhs,
        });
        ended
    }

    /// The plant over the control period after step `k` with the applied input held,
    /// then the estimator's prediction; the outcome when the run ends here.
    fn advance(&mut self, k: usize) -> Option<Outcome> {
        #[allow(clippy::cast_precision_loss)]
        let t_next = (k + 1) as f64 * self.dt;
        let u = self.actuators.applied();
        if let Some(o) = advance_plant(self.plant.as_mut(), u, self.h, self.sub, t_next) {
            return Some(o);
        }
        if let Some(row) = self.rows.last()
            && let Some(o) = self.judge.stuck(self.t, &row.truth, &row.reference)
        {
            return Some(o);
        }
        self.blocks.estimator.predict(u, self.dt);
        None
    }

    fn finish(
        mut self,
        looped: Result<(), guard::Caught>,
        outcome: Outcome,
        wall: Instant,
    ) -> Trace {
        let internal_error = looped.err();
        let outcome = match &internal_error {
            Some(c) => Outcome::InternalError {
                t_s: self.t,
                message: c.message.clone(),
            },
            None => outcome,
        };
        let outcome = self.judge.verdict(outcome);
        self.blocks.controller.finish(outcome.kind());
        self.blocks.estimator.finish(outcome.kind());
        let mut diagnostic_names = self.blocks.controller.diagnostic_names();
        diagnostic_names.extend(self.blocks.estimator.diagnostic_names());
        diagnostic_names.extend(self.plant.diagnostic_names());
        let (rows, streamed) = self.rows.finish();
        Trace {
            rows,
            streamed,
            cross_track: self.cross_track.rms(),
            outcome,
            metrics: self.metrics,
            solve_times: self.solve_times,
            saturated_steps: self.saturated_steps,
            internal_error,
            plant: self.plant.name().to_owned(),
            blocks: self.blocks,
            diagnostic_names,
            wall,
            setup: self.setup,
        }
    }
}

/// The path loop's results from its trace: the summary (Tables 8.1–8.4 metrics, the
/// H∞ inequality, Riccati statistics, estimation RMSE, cross-track) and timing.
fn finish_path(scenario: &Scenario, trace: Trace) -> RunResult {
    let setup = &trace.setup;
    let design = setup.design;
    let names = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
    let state_names = names(design.state_names());
    let input_names = names(design.input_names());
    let rows = trace.rows;
    let sim_s = rows.last().map_or(0.0, |r| r.t_s);
    let mut summary = trace.metrics.summary(
        scenario,
        &trace.plant,
        trace.outcome,
        sim_s,
        trace.blocks.controller.as_ref(),
        trace.blocks.estimator.as_ref(),
        &state_names,
        &input_names,
    );
    summary.cross_track_rmse_m = trace.cross_track;
    let timing = Timing::new(trace.wall.elapsed().as_secs_f64(), &trace.solve_times);
    RunResult {
        summary,
        timing,
        state_names,
        input_names,
        diagnostic_names: trace.diagnostic_names,
        angle_states: design.angle_states().to_vec(),
        rows,
        streamed: trace.streamed,
        solve_times_s: trace.solve_times,
        internal_error: trace.internal_error,
    }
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
