//! The command line: argument types (clap) and the commands they run. `main` only
//! parses and maps errors to exit codes.

use std::fmt::Write as _;

use clap::{Parser, Subcommand, ValueEnum};
use nalgebra::{DMatrix, DVector};

use crate::control::hinf::HinfTuning;
use crate::files::vehicle::TuningName;
use crate::files::world::Fidelity;
use crate::files::{self, vehicle::VehicleSpec, world::WorldSpec};
use crate::math::linalg;
use crate::math::riccati::{CareOptions, CareProblem, feasibility_limit};
use crate::model::car::{CarModel, CarParams};
use crate::model::truck_trailer::{TrailerAxleModel, TruckTrailerParams};
use crate::model::ws4::{Ws4Model, Ws4Params};
use crate::model::{DynamicModel, ModelForm};
use crate::presets;
use crate::sim::report::output::{self, OutputError};
use crate::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario, ScenarioError};
use crate::sim::{self, Outcome};
use crate::telemetry::{self, RerunRecorder, Sink, TelemetryError};
use std::path::{Path, PathBuf};

/// agvlab: model-based control of autonomous ground vehicles (nonlinear H∞ control,
/// H∞ Kalman filtering) on design models of a car, a truck with trailer and a 4WS
/// vehicle.
#[derive(Debug, Parser)]
#[command(name = "agvlab", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// A switch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    /// On.
    On,
    /// Off.
    Off,
}

/// rerun sinks of `run` and `reproduce` (no sink by default).
#[derive(Debug, Clone, Default, clap::Args)]
#[command(group(clap::ArgGroup::new("live_sink").args(["rerun_spawn", "rerun_connect"])))]
pub struct RerunArgs {
    /// Save the recording to this .rrd file (reproduce: a directory, one .rrd per case).
    #[arg(long, value_name = "FILE")]
    pub rerun_save: Option<PathBuf>,
    /// Start a rerun viewer (the `rerun` binary on PATH) and stream to it.
    #[arg(long, conflicts_with = "rerun_save")]
    pub rerun_spawn: bool,
    /// Stream to a running viewer [default address: rerun+http://127.0.0.1:9876/proxy].
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = telemetry::DEFAULT_CONNECT_URL,
        conflicts_with_all = ["rerun_save", "rerun_spawn"]
    )]
    pub rerun_connect: Option<String>,
    /// Rate of the 3D poses in the recording, Hz (at most the control rate).
    #[arg(long, default_value_t = 30.0)]
    pub rerun_hz: f64,
    /// Pace the run to the wall clock for watching it live: FACTOR simulated seconds
    /// per second [default: 1]. Needs --rerun-spawn or --rerun-connect; the run's
    /// numbers do not change.
    #[arg(
        long,
        value_name = "FACTOR",
        num_args = 0..=1,
        default_missing_value = "1",
        requires = "live_sink",
        value_parser = parse_realtime
    )]
    pub realtime: Option<f64>,
}

fn parse_realtime(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(f) if f.is_finite() && f > 0.0 => Ok(f),
        _ => Err(format!(
            "{s:?}: a positive factor (1: real time, 2: twice as fast)"
        )),
    }
}

impl RerunArgs {
    /// The sink, if any; `case` names the file of one case inside a `--rerun-save`
    /// directory (reproduce).
    #[must_use]
    pub fn sink(&self, case: Option<&str>) -> Option<Sink> {
        if let Some(p) = &self.rerun_save {
            return Some(Sink::Save(match case {
                Some(c) => p.join(format!("{c}.rrd")),
                None => p.clone(),
            }));
        }
        if self.rerun_spawn {
            return Some(Sink::Spawn);
        }
        self.rerun_connect.clone().map(Sink::Connect)
    }
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one closed-loop scenario and write summary.json, series.csv,
    /// scenario.resolved.toml and timing.json into the output directory.
    ///
    /// Exit codes: 0 completed, 2 bad input (file, key, value and line named), 3 the run
    /// ended early (diverged, non-finite state, controller_failed, estimator_failed; its
    /// files are still written), 1 outputs could not be written, 4 an internal error (a
    /// bug: the files as far as the run got, the backtrace in internal_error.txt).
    Run(RunArgs),
    /// Run a sweep (worlds/sweeps/*.toml): controllers × worlds × a grid and/or a seeded
    /// Monte-Carlo over scenario parameters, in parallel, resumable, shardable. Writes
    /// cases.csv (one row per case), summary.md/summary.json (per controller and vehicle:
    /// success rate, median and 95th-percentile RMSE, breaking points) and one directory
    /// per case under cases/. `agvlab sweep merge DIR... --out DIR` combines shards.
    ///
    /// Exit codes: 0 every case finished (failing cases are results), 2 bad input, 1
    /// outputs could not be written, 4 a case ended in internal_error (a bug; the sweep
    /// still finished).
    #[command(args_conflicts_with_subcommands = true)]
    Sweep(SweepArgs),
    /// Write a run directory's static SVG figures (XY path, states, inputs, estimation
    /// errors; the chapter's figure kinds) into it, from its series.csv.
    Plot(PlotArgs),
    /// Run several controllers on one world and compare them: one run directory each
    /// under --out, the overlay figure (compare.svg: paths, distance from the
    /// reference, inputs), the table of their errors, and with a rerun sink one
    /// recording with every run as its own entity subtree (runs/CONTROLLER/…) on the
    /// shared timeline, its layout overlaying their paths and plots.
    Compare(CompareArgs),
    /// Regenerate the chapter's Tables 8.1–8.4 (H∞ control, H∞ KF, the chapter's
    /// sensor sets) and print them beside the chapter's values. One run directory per
    /// case under --out.
    Reproduce(ReproduceArgs),
    /// Linearize a vehicle's design model at a point, solve the H∞ Riccati equation and
    /// print one JSON object: A, B, Q, L, r, rho, P, K (row-major nested arrays) and the
    /// closed-loop eigenvalues of A − BK; or {"error": …} with exit code 1 when there is
    /// no stabilizing solution.
    Linearize(LinearizeArgs),
    /// Validate a vehicle's Rapier plant against independent facts — steady-state
    /// cornering against the single-track model (yaw-rate gain, understeer gradient),
    /// step-steer rise time, the friction limit, a straight line at constant torque — and
    /// print the table. Exit code 1 if a check fails.
    ValidatePlant(ValidatePlantArgs),
    /// The physics rate the truth needs: every world of --worlds on the Rapier plant
    /// (H∞ + H∞ KF) at each physics rate, the control rate unchanged — tracking RMSE,
    /// the trajectory's deviation from the finest rate's, the model–plant gap — and the
    /// validate-plant checks of each vehicle at each rate. Writes convergence.csv and
    /// convergence.md into --out.
    Convergence(ConvergenceArgs),
    /// Stability margins of the steering loop against speed: the shipped tuning's state
    /// feedback at straight driving, the loop broken at the (front) steering input with
    /// the other inputs' loops closed, on the design model alone and with the Rapier
    /// plant's steering servo — phase and gain margins, crossover, delay margin.
    Margins(MarginsArgs),
    /// Open-loop rollover manoeuvres on the Rapier plant: NHTSA's fishhook and FMVSS
    /// 126's sine with dwell at 50 mph, both directions, at 6.5 × the road-wheel steer of
    /// 0.3 g — peak lateral acceleration, peak roll, two-wheel lift, tip-up — beside the
    /// static stability factor t/(2h) (rollover.csv, rollover.svg).
    Rollover(RolloverArgs),
    /// The tires of a vehicle as the truth plant mounts them, linear and Magic Formula
    /// side by side: per axle F_y(α) and F_x(κ) at 0.5, 1 and 1.5 × the static load and
    /// combined slip at α = 1, 2, 4, 8° (tire_curves.csv, tire_curves.svg); for a car
    /// also the steady-state circular test on both tire models, the understeer
    /// characteristic (understeer.csv, understeer.svg).
    TireCurves(TireCurvesArgs),
    /// List the shipped vehicles and worlds.
    List(ListArgs),
    /// Write the truth plant of a vehicle (optionally in a world: its terrain, road,
    /// friction, actuator dynamics, disturbances, initial state) as an FMI 2.0
    /// co-simulation FMU for Simulink, OpenModelica, FMPy and other masters. Inputs are
    /// the applied inputs (series.csv's u_* names), outputs the truth (truth_* names),
    /// tire forces and servo angles.
    ///
    /// Exit codes: 0 written, 2 bad input or the FMU library not built, 1 the file
    /// could not be written.
    Fmu(FmuArgs),
    /// Run a world's truth plant, sensors, reference and metrics as a ROS 2 node (no
    /// ROS 2 installation needed): /clock, /tf, /odom, the sensors' topics,
    /// /reference/path and /reference/odom out; /ackermann_cmd or /actuator_cmd in,
    /// lockstep (deterministic, the default) or real time. Writes the run directory of
    /// `agvlab run`.
    ///
    /// Exit codes: as `run` (3 when the controller's node stops answering:
    /// controller_failed), 2 also when DDS cannot start.
    Ros2(Ros2Args),
    /// Feasibility limit ρ* of the H∞ Riccati equation (smallest attenuation level with
    /// a stabilizing solution), by bisection, for each vehicle's design model
    /// linearized in straight driving at the given speeds.
    Feasibility(FeasibilityArgs),
}

/// `--controller`: a built-in controller, or `exec:CMD`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ControllerArg {
    /// The built-in choice (`hinf` for an exec controller: its tuning names the weights
    /// nobody uses, and the scenario records the command).
    pub choice: ControllerChoice,
    /// The command of `exec:CMD`.
    pub exec: Option<String>,
}

/// Parses a `--controller` value (`hinf`, …, `exec:CMD`).
///
/// # Errors
/// A message naming the value and the choices.
pub fn parse_controller(s: &str) -> Result<ControllerArg, String> {
    if let Some(cmd) = s.strip_prefix("exec:") {
        if cmd.trim().is_empty() {
            return Err("exec: needs a command, e.g. exec:\"python3 ctl.py\"".to_owned());
        }
        return Ok(ControllerArg {
            choice: ControllerChoice::Hinf,
            exec: Some(cmd.to_owned()),
        });
    }
    <ControllerChoice as ValueEnum>::from_str(s, false)
        .map(|choice| ControllerArg { choice, exec: None })
        .map_err(|_| {
            format!(
                "unknown controller {s:?} (hinf, hinf-literal, lqr, pure-pursuit, stanley, flatness, exec:CMD)"
            )
        })
}

/// `--estimator`: a built-in estimator, or `exec:CMD`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EstimatorArg {
    /// The built-in choice (`hinf-kf` for an exec estimator).
    pub choice: EstimatorChoice,
    /// The command of `exec:CMD`.
    pub exec: Option<String>,
}

/// Parses an `--estimator` value (`hinf-kf`, …, `exec:CMD`).
///
/// # Errors
/// A message naming the value and the choices.
pub fn parse_estimator(s: &str) -> Result<EstimatorArg, String> {
    if let Some(cmd) = s.strip_prefix("exec:") {
        if cmd.trim().is_empty() {
            return Err("exec: needs a command, e.g. exec:\"python3 kf.py\"".to_owned());
        }
        return Ok(EstimatorArg {
            choice: EstimatorChoice::HinfKf,
            exec: Some(cmd.to_owned()),
        });
    }
    <EstimatorChoice as ValueEnum>::from_str(s, false)
        .map(|choice| EstimatorArg { choice, exec: None })
        .map_err(|_| format!("unknown estimator {s:?} (hinf-kf, ekf, truth, dfkf, exec:CMD)"))
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("{s}: a shard is i/N with 0 <= i < N (e.g. 0/4)");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// An error of a command, with the exit code it maps to.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A vehicle or world file is bad (exit code 2).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Outputs could not be written (exit code 1).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// No stabilizing solution (`linearize`, exit code 1); the JSON goes to stdout.
    #[error("{json}")]
    NoSolution {
        /// `{"error": …}`.
        json: String,
    },
    /// A plant validation check failed (exit code 1); the table says which.
    #[error("plant validation failed:\n{table}")]
    Validation {
        /// The checks.
        table: String,
    },
    /// The run ended before its duration (exit code 3); its files were written.
    #[error(
        "{} at t = {t_s:.2} s: {reason} (outputs in {dir})",
        if *early { "run ended early" } else { "run failed" }
    )]
    Incomplete {
        /// Whether the run stopped before its duration ([`Outcome::ends_run_early`]).
        early: bool,
        /// When, s.
        t_s: f64,
        /// What happened ([`Outcome::reason`]).
        reason: String,
        /// The run directory.
        dir: String,
    },
    /// A panic inside a run (exit code 4): a bug in agvlab, never the input's fault.
    /// The outcome is `internal_error`; the run's files are written as far as they go
    /// and `internal_error.txt` holds the backtrace.
    #[error(
        "internal error (a bug in agvlab) in {scenario}: {message}; outputs and the backtrace in {dir}/internal_error.txt"
    )]
    Internal {
        /// The scenario: world, files, choices, seed.
        scenario: String,
        /// The panic message.
        message: String,
        /// The run directory.
        dir: String,
    },
    /// Telemetry could not be recorded or figures drawn (exit code 1; the run's own
    /// files were written).
    #[error(transparent)]
    Telemetry(#[from] TelemetryError),
    /// A sweep could not run (exit code 2 for bad files, 1 for outputs).
    #[error(transparent)]
    Sweep(Box<crate::sweep::SweepError>),
    /// A sweep case panicked (exit code 4): a bug, reported with the sweep's results.
    #[error(
        "{report}\n{panics} case(s) ended in internal_error (a bug; see their internal_error.txt)"
    )]
    SweepPanics {
        /// The sweep's report.
        report: String,
        /// How many.
        panics: usize,
    },
    /// An FMU could not be written (exit code 1 for the file, 2 for the rest).
    #[error(transparent)]
    Fmu(#[from] crate::fmu::package::PackError),
    /// The ROS 2 graph could not be joined (exit code 2).
    #[error("{0}")]
    Ros2(String),
    /// Bad user input (exit code 2).
    #[error("invalid {what}: {value} ({why})")]
    Input {
        /// Which argument.
        what: &'static str,
        /// The offending value.
        value: String,
        /// What it must be.
        why: &'static str,
    },
}

impl From<sim::RunError> for CliError {
    fn from(e: sim::RunError) -> Self {
        match e {
            sim::RunError::Scenario(e) => Self::Scenario(e),
            sim::RunError::Output(e) => Self::Output(e),
            sim::RunError::Telemetry(e) => Self::Telemetry(e),
        }
    }
}

impl From<crate::sweep::SweepError> for CliError {
    fn from(e: crate::sweep::SweepError) -> Self {
        Self::Sweep(Box::new(e))
    }
}

impl CliError {
    /// The process exit code for this error.
    #[must_use]
    pub fn exit_code(&self) -> i32 {
        match self {
            Self::Input { .. } | Self::Scenario(_) | Self::Ros2(_) => 2,
            Self::Output(_)
            | Self::NoSolution { .. }
            | Self::Validation { .. }
            | Self::Telemetry(_) => 1,
            Self::Incomplete { .. } => 3,
            Self::Fmu(e) => match e {
                crate::fmu::package::PackError::Io { .. } => 1,
                _ => 2,
            },
            Self::Internal { .. } | Self::SweepPanics { .. } => 4,
            Self::Sweep(e) => match e.as_ref() {
                crate::sweep::SweepError::Output(_) => 1,
                _ => 2,
            },
        }
    }
}

/// Puts the Rapier plant's fidelity `f` in force in `scenario` (`--fidelity`; the
/// resolved scenario records it as the world's `[plant] fidelity`).
fn set_fidelity(scenario: &mut Scenario, f: Option<Fidelity>) -> Result<(), CliError> {
    let Some(f) = f else {
        return Ok(());
    };
    if scenario.run.plant != PlantChoice::Rapier && f != Fidelity::Multibody {
        return Err(CliError::Input {
            what: "--fidelity",
            value: f.as_str().to_owned(),
            why: "is the Rapier plant's fidelity; the design-model plant (--plant model) has none",
        });
    }
    scenario.world.plant.fidelity = f;
    Ok(())
}

/// Puts the tuning `t` in force in `vehicle` (`--tuning`).
fn set_tuning(
    vehicle: &mut crate::files::vehicle::VehicleSpec,
    t: TuningName,
) -> Result<(), CliError> {
    if t == TuningName::Scheduled && vehicle.controller.schedule.is_empty() {
        return Err(CliError::Input {
            what: "--tuning",
            value: t.as_str().to_owned(),
            why: "the vehicle file has no [[controller.schedule]] points",
        });
    }
    vehicle.controller.tuning = t;
    Ok(())
}

/// Runs a parsed command and returns what it prints on stdout.
///
/// # Errors
/// [`CliError`] for invalid input.
pub fn run(cli: &Cli) -> Result<String, CliError> {
    match &cli.command {
        Command::Run(a) => run::command(a),
        Command::Sweep(a) => run_sweep(a),
        Command::Plot(a) => plot::command(a),
        Command::Compare(a) => compare::command(a),
        Command::Reproduce(a) => reproduce(
            a.table,
            reproduce::Truth {
                plant: a.plant,
                fidelity: a.fidelity,
                physics_hz: a.physics_hz,
            },
            &a.worlds,
            &a.out,
            &a.rerun,
            a.plots,
        ),
        Command::Linearize(a) => linearize(&a.vehicle, &a.state, &a.input, a.rho, a.r, a.model),
        Command::List(a) => list(&a.vehicles, &a.worlds),
        Command::Fmu(a) => fmu::command(a),
        Command::Ros2(a) => ros2::command(a),
        Command::ValidatePlant(a) => validate_plant(&a.vehicle, a.fidelity),
        Command::TireCurves(a) => tire_curves(&a.vehicle, &a.out),
        Command::Rollover(a) => rollover(&a.vehicle, a.speed, a.fidelity, &a.out),
        Command::Margins(a) => margins(
            &a.vehicle,
            &a.speeds,
            a.rho,
            a.servo_s,
            a.amplitude_deg,
            a.tuning,
        ),
        Command::Convergence(a) => convergence(
            &a.worlds,
            &a.only,
            &a.rates,
            !a.no_validate,
            a.fidelity,
            &a.out,
        ),
        Command::Feasibility(a) => feasibility(a.vehicle, &a.speeds, a.weights),
    }
}

mod compare;
mod convergence;
mod feasibility;
mod fmu;
mod linearize;
mod list;
mod margins;
mod plot;
mod reproduce;
mod rollover;
mod ros2;
mod run;
mod sweep;
mod tire_curves;
mod validate;

pub use compare::CompareArgs;
pub use convergence::ConvergenceArgs;
use convergence::convergence;
use feasibility::feasibility;
pub use feasibility::{FeasibilityArgs, VehicleChoice, WeightChoice};
pub use fmu::{FmiVersion, FmuArgs};
use linearize::linearize;
pub use linearize::{FormChoice, LinearizeArgs};
pub use list::ListArgs;
use list::list;
pub use margins::MarginsArgs;
use margins::margins;
pub use plot::PlotArgs;
use reproduce::reproduce;
pub use reproduce::{ReproduceArgs, TableChoice};
pub use reproduce::{ReproducedTable, Truth, reproduce_tables, reproduce_tables_with};
pub use rollover::RolloverArgs;
use rollover::rollover;
pub use ros2::Ros2Args;
use run::path_summary;
pub use run::{RunArgs, execute};
use run::{incomplete, load_resolved};
pub use sweep::{SweepAction, SweepArgs, run_sweep};
pub use tire_curves::TireCurvesArgs;
use tire_curves::tire_curves;
pub use validate::ValidatePlantArgs;
use validate::validate_plant;

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn bad_speed_is_an_input_error() {
        let cli =
            Cli::try_parse_from(["agvlab", "feasibility", "--speeds", "10,-3"]).expect("parses");
        let err = run(&cli).expect_err("negative speed");
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("-3"));
    }
}
