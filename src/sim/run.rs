//! The front door: every run starts here ([`Run`]).
//!
//! ```no_run
//! use agvlab::sim::{ControllerChoice, EstimatorChoice, PlantChoice, Run, Scenario};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let scenario = Scenario::load(
//!     "worlds/car_path_3.toml".as_ref(),
//!     None,
//!     ControllerChoice::Lqr,
//!     EstimatorChoice::HinfKf,
//!     PlantChoice::Rapier,
//!     None,
//! )?;
//! let result = Run::new(&scenario).out("out/mine").go()?; // the run and its directory
//! println!("{}", result.summary.outcome());
//! # Ok(()) }
//! ```
//!
//! A run is the scenario's unless told otherwise: its controller and estimator
//! ([`Run::controller`], [`Run::estimator`], [`Run::blocks`]), its truth plant
//! ([`Run::plant`]); it is watched by observers ([`Run::observer`]), recorded to rerun
//! ([`Run::rerun`]), paced to the wall clock ([`Run::paced`]), and written to a run
//! directory ([`Run::out`], with its series streamed as the loop goes:
//! [`Run::stream_series`]). [`Run::go`] runs it to its end; [`Run::stepper`] hands it
//! to the caller one control period at a time.

use std::path::{Path, PathBuf};

use super::closed_loop::action::ActionMode;
use super::closed_loop::pace::Pace;
use super::closed_loop::period::{Loop, drive};
use super::closed_loop::stepper::{Driven, Stepper};
use super::report::observer::{Observer, Observers};
use super::report::output::{self, Files, OutputError};
use super::report::result::{RunResult, finish};
use super::report::series::Stream;
use super::setup::{Blocks, Mode, Scenario, ScenarioError, Setup};
use crate::control::Controller;
use crate::estimate::Estimator;
use crate::plant::Plant;
use crate::telemetry::{self, RerunRecorder, Sink, TelemetryError};

/// Runs the scenario as `agvlab run` does, without writing anything:
/// `Run::new(scenario).go()`.
///
/// # Errors
/// As [`Run::go`]: [`RunError::Scenario`] only (nothing is written or recorded).
pub fn run(scenario: &Scenario) -> Result<RunResult, RunError> {
    Run::new(scenario).go()
}

/// Why a run could not be made or its outputs written. A run that starts always ends
/// with a classified outcome ([`super::Outcome`]); these are the failures around it.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario's blocks cannot be built (a tuning that does not fit, a block
    /// outside its loop, an unknown registered controller).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The run directory could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The rerun sink could not be opened or written.
    #[error(transparent)]
    Telemetry(#[from] TelemetryError),
}

/// A rerun recording of a run: where it goes and how often poses are logged.
#[derive(Debug, Clone, PartialEq)]
pub struct Rerun {
    /// The sink: a file, a spawned viewer, a running viewer.
    pub sink: Sink,
    /// Poses and tire forces per simulated second (the series go at the control rate).
    pub poses_hz: f64,
    /// The recording's name (default: the output directory's, else the world's).
    pub name: Option<String>,
}

/// A run being set up: the scenario and what replaces or watches its parts.
pub struct Run<'a> {
    scenario: &'a Scenario,
    controller: Option<Box<dyn Controller>>,
    estimator: Option<Box<dyn Estimator>>,
    plant: Option<Box<dyn Plant>>,
    observers: Vec<&'a mut dyn Observer>,
    rerun: Option<Rerun>,
    realtime: Option<f64>,
    out: Option<PathBuf>,
    files: Files,
    stream: bool,
}

impl std::fmt::Debug for Run<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Run")
            .field("world", &self.scenario.world.world.name)
            .field("controller", &self.controller.as_ref().map(|c| c.name()))
            .field("estimator", &self.estimator.as_ref().map(|e| e.name()))
            .field("plant", &self.plant.as_ref().map(|p| p.name()))
            .field("observers", &self.observers.len())
            .field("rerun", &self.rerun)
            .field("realtime", &self.realtime)
            .field("out", &self.out)
            .finish_non_exhaustive()
    }
}

impl<'a> Run<'a> {
    /// The scenario's run: its controller, estimator, plant, sensors, actuators and
    /// reference, in the loop its controller runs in (the path loop, or the §8.5
    /// velocity loop for flatness control).
    #[must_use]
    pub fn new(scenario: &'a Scenario) -> Self {
        Self {
            scenario,
            controller: None,
            estimator: None,
            plant: None,
            observers: Vec::new(),
            rerun: None,
            realtime: None,
            out: None,
            files: Files::ALL,
            stream: false,
        }
    }

    /// Your own controller in the scenario's place. In the velocity loop the design
    /// state is `[V_x, V_y, r]`, the input `[T, δ]` and the reference the flat
    /// setpoints' (with `u_d = 0`).
    #[must_use]
    pub fn controller(mut self, controller: Box<dyn Controller>) -> Self {
        self.controller = Some(controller);
        self
    }

    /// Your own estimator in the scenario's place (its diagnostics `f_a_est`,
    /// `f_b_est` are a velocity run's `f̂` columns).
    #[must_use]
    pub fn estimator(mut self, estimator: Box<dyn Estimator>) -> Self {
        self.estimator = Some(estimator);
        self
    }

    /// Both blocks at once ([`Run::controller`], [`Run::estimator`]).
    #[must_use]
    pub fn blocks(self, blocks: Blocks) -> Self {
        self.controller(blocks.controller)
            .estimator(blocks.estimator)
    }

    /// Your own truth plant: any [`Plant`] (another simulator, a hardware-in-the-loop
    /// bridge, a variant of a shipped one). It must start at [`Setup::x0_truth`] of
    /// `Setup::of(scenario)` in plant coordinates (car and 4WS: `[X, Y, V_x, V_y, ψ,
    /// r]`; truck: the raw model's `[x_t, y_t, θ, x_i, y_i, ψ]`); it is stepped at the
    /// world's physics rate with the applied input held over each control period, the
    /// sensors read its `truth()`, the model–plant gap uses its `derivative`, and
    /// `summary.json` names it.
    #[must_use]
    pub fn plant(mut self, plant: Box<dyn Plant>) -> Self {
        self.plant = Some(plant);
        self
    }

    /// An observer of every control step (telemetry, your own recorder); several are
    /// called in the order given.
    #[must_use]
    pub fn observer(mut self, observer: &'a mut dyn Observer) -> Self {
        self.observers.push(observer);
        self
    }

    /// Records the run to rerun: into a file, or streamed live to a viewer. The
    /// recording is named after the output directory, else the world.
    #[must_use]
    pub fn rerun(mut self, rerun: Rerun) -> Self {
        self.rerun = Some(rerun);
        self
    }

    /// Paces the run to `realtime` simulated seconds per wall second (a factor that is
    /// not a positive number is ignored).
    #[must_use]
    pub fn paced(mut self, realtime: f64) -> Self {
        self.realtime = Some(realtime);
        self
    }

    /// Writes the run directory into `dir` (created if missing) when the run ends:
    /// `summary.json`, `timing.json`, `series.csv`, `scenario.resolved.toml`
    /// ([`output::write_run`]).
    #[must_use]
    pub fn out(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out = Some(dir.into());
        self
    }

    /// Which of the run directory's files are written besides `summary.json` and
    /// `scenario.resolved.toml` (default: all).
    #[must_use]
    pub fn files(mut self, files: Files) -> Self {
        self.files = files;
        self
    }

    /// With [`Run::out`]: the series goes to `series.csv` as the loop runs instead of
    /// being held, so memory does not grow with the run's duration; the result then
    /// holds only the last row. The bytes are those of the held series. Ignored when
    /// nothing is written, when a rerun recording needs the rows at its end, and for a
    /// velocity run (its disturbance columns are measured from the whole run).
    #[must_use]
    pub fn stream_series(mut self) -> Self {
        self.stream = true;
        self
    }

    /// Runs to the end and writes what was asked: the run directory, then the rerun
    /// recording's end.
    ///
    /// # Errors
    /// [`RunError::Scenario`] when the blocks cannot be built (before the run starts);
    /// [`RunError::Output`] and [`RunError::Telemetry`] when its outputs cannot be
    /// written or its recording opened.
    pub fn go(self) -> Result<RunResult, RunError> {
        let scenario = self.scenario;
        let setup = Setup::of(scenario)?;
        let blocks = Self::built(self.controller, self.estimator, scenario, &setup)?;
        let mut recorder = match &self.rerun {
            Some(r) => Some(recorder(r, scenario, self.out.as_deref())?),
            None => None,
        };
        let mut pace = self.realtime.and_then(Pace::new);
        let streams =
            self.stream && self.files.series && recorder.is_none() && setup.mode() == Mode::Path;
        let mut l = Loop::new(scenario, setup, blocks, self.plant);
        if streams && let Some(dir) = &self.out {
            l.rows = super::report::series::Rows::Streamed(Box::new(Stream::create(dir)));
        }
        let mut observers = self.observers;
        let mut watching: Vec<&mut dyn Observer> = observers
            .iter_mut()
            .map(|o| &mut **o as &mut dyn Observer)
            .collect();
        if let Some(r) = recorder.as_mut() {
            watching.push(r);
        }
        if let Some(p) = pace.as_mut() {
            watching.push(p);
        }
        let result = finish(scenario, drive(l, &mut Observers(watching)));
        if let Some(dir) = &self.out {
            output::write_run_with(dir, scenario, &result, self.files)?;
        }
        if let Some(r) = recorder {
            r.finish(&result)?;
        }
        Ok(result)
    }

    /// The run handed to the caller one control period at a time, the action on the
    /// step's input port meaning `mode` ([`ActionMode`]): the path loop on the
    /// scenario's plant (or [`Run::plant`]), sensors and estimator (or
    /// [`Run::estimator`]); under [`ActionMode::ResidualController`] the scenario's
    /// controller (or [`Run::controller`]) gives the command the action corrects.
    /// Observers, recordings and output directories are for [`Run::go`]: a stepper
    /// reports through [`Stepper::finish`].
    ///
    /// # Errors
    /// [`ScenarioError`] when the estimator or the controller cannot be built for the
    /// path loop.
    pub fn stepper(self, mode: ActionMode) -> Result<Stepper, ScenarioError> {
        let scenario = self.scenario;
        let setup = Setup::new(scenario);
        let base = match (mode, self.controller) {
            (ActionMode::ResidualController, Some(c)) => Some(c),
            (ActionMode::ResidualController, None) => {
                Some(Blocks::controller_of(scenario, &setup)?)
            }
            (ActionMode::Absolute | ActionMode::ResidualFeedForward, _) => None,
        };
        let estimator = match self.estimator {
            Some(e) => e,
            None => Blocks::estimator_of(scenario, &setup)?,
        };
        let blocks = Blocks {
            controller: Box::new(Driven::new(base)),
            estimator,
        };
        let mut l = Loop::new(scenario, setup, blocks, self.plant);
        l.action_mode = mode;
        Ok(Stepper::start(scenario, l))
    }

    /// The blocks of a run: those given, the scenario's for the others.
    fn built(
        controller: Option<Box<dyn Controller>>,
        estimator: Option<Box<dyn Estimator>>,
        scenario: &Scenario,
        setup: &Setup,
    ) -> Result<Blocks, ScenarioError> {
        let controller = match controller {
            Some(c) => c,
            None => Blocks::controller_of(scenario, setup)?,
        };
        let estimator = match estimator {
            Some(e) => e,
            None => Blocks::estimator_of(scenario, setup)?,
        };
        Ok(Blocks {
            controller,
            estimator,
        })
    }
}

/// The rerun recorder of a run: streaming live to a viewer, or batched into a file;
/// named after the output directory, else the world.
fn recorder(
    r: &Rerun,
    scenario: &Scenario,
    out: Option<&Path>,
) -> Result<RerunRecorder, TelemetryError> {
    let name = r
        .name
        .clone()
        .unwrap_or_else(|| recording_name(scenario, out));
    let rec = telemetry::open(&r.sink, &name)?;
    let recorder = RerunRecorder::new(rec, scenario, r.poses_hz)?;
    Ok(match r.sink {
        Sink::Save(_) => recorder,
        Sink::Spawn | Sink::Connect(_) => recorder.live(),
    })
}

/// A recording's name: the output directory's, else the world's.
fn recording_name(scenario: &Scenario, out: Option<&Path>) -> String {
    out.and_then(Path::file_name).map_or_else(
        || scenario.world.world.name.clone(),
        |n| n.to_string_lossy().into_owned(),
    )
}
