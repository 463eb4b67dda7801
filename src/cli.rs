//! The command line: argument types (clap) and the commands they run. `main` only
//! parses and maps errors to exit codes.

use std::fmt::Write as _;

use clap::{Parser, Subcommand, ValueEnum};
use nalgebra::{DMatrix, DVector};

use crate::control::hinf::HinfTuning;
use crate::math::linalg;
use crate::math::riccati::{CareOptions, CareProblem, feasibility_limit};
use crate::model::car::{CarModel, CarParams};
use crate::model::truck_trailer::{TrailerAxleModel, TruckTrailerParams};
use crate::model::ws4::{Ws4Model, Ws4Params};
use crate::model::{DynamicModel, ModelForm};
use crate::presets;
use crate::sim::scenario::{
    ControllerChoice, EstimatorChoice, PlantChoice, Scenario, ScenarioError,
};
use crate::sim::{self, Outcome, output, output::OutputError};
use crate::spec::{self, vehicle::VehicleSpec, world::WorldSpec};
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
    /// ended early (diverged, non-finite state; its files are still written), 1 outputs
    /// could not be written.
    Run {
        /// World file (worlds/*.toml). Omit when giving --resolved.
        #[arg(required_unless_present = "resolved")]
        world: Option<PathBuf>,
        /// Vehicle file (default: `vehicles/<world vehicle>.toml`).
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Controller: hinf, hinf-literal, lqr, pure-pursuit, stanley, flatness, or
        /// exec:CMD — an external controller speaking JSON lines on stdin/stdout (see
        /// the README, "Bring your own controller").
        #[arg(long, default_value = "hinf", value_parser = parse_controller)]
        controller: ControllerArg,
        /// Per-step answer timeout of an exec: controller or estimator, s.
        #[arg(long, default_value_t = 10.0)]
        exec_timeout_s: f64,
        /// Estimator: hinf-kf, ekf, truth, dfkf, or exec:CMD — an external estimator
        /// speaking JSON lines (see the README, "Bring your own controller").
        #[arg(long, default_value = "hinf-kf", value_parser = parse_estimator)]
        estimator: EstimatorArg,
        /// Truth plant.
        #[arg(long, value_enum, default_value_t = PlantChoice::Rapier)]
        plant: PlantChoice,
        /// Seed (default: the world's).
        #[arg(long)]
        seed: Option<u64>,
        /// Output directory (default: `out/<world name>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Rerun a scenario.resolved.toml written by an earlier run (world, vehicle and
        /// choices all come from it; --seed and --out still apply).
        #[arg(long, conflicts_with_all = ["world", "vehicle"])]
        resolved: Option<PathBuf>,
        /// Also write the static figures (as `agvlab plot`).
        #[arg(long)]
        plots: bool,
        /// Flatness control: compensate the observer's disturbance estimate.
        #[arg(long, value_enum, default_value_t = OnOff::On)]
        compensate: OnOff,
        /// rerun sinks.
        #[command(flatten)]
        rerun: RerunArgs,
    },
    /// Run a sweep (worlds/sweeps/*.toml): controllers × worlds × a grid and/or a seeded
    /// Monte-Carlo over scenario parameters, in parallel, resumable, shardable. Writes
    /// cases.csv (one row per case), summary.md/summary.json (per controller and vehicle:
    /// success rate, median and 95th-percentile RMSE, breaking points) and one directory
    /// per case under cases/. `agvlab sweep merge DIR... --out DIR` combines shards.
    ///
    /// Exit codes: 0 every case finished (failing cases are results), 2 bad input, 1
    /// outputs could not be written, 3 a case panicked (a bug; the sweep still finished).
    #[command(args_conflicts_with_subcommands = true)]
    Sweep(SweepArgs),
    /// Write a run directory's static SVG figures (XY path, states, inputs, estimation
    /// errors; the chapter's figure kinds) into it, from its series.csv.
    Plot {
        /// A run directory (holding series.csv).
        dir: PathBuf,
    },
    /// Regenerate the chapter's Tables 8.1–8.4 (H∞ control, H∞ KF, the chapter's
    /// sensor sets) and print them beside the chapter's values. One run directory per
    /// case under --out.
    Reproduce {
        /// Which table.
        #[arg(value_enum, default_value_t = TableChoice::All)]
        table: TableChoice,
        /// Truth plant.
        #[arg(long, value_enum, default_value_t = PlantChoice::Rapier)]
        plant: PlantChoice,
        /// Directory holding the shipped worlds.
        #[arg(long, default_value = "worlds")]
        worlds: PathBuf,
        /// Output root.
        #[arg(long, default_value = "out/reproduce")]
        out: PathBuf,
        /// Also write each case's static figures.
        #[arg(long)]
        plots: bool,
        /// rerun sinks (one recording per case).
        #[command(flatten)]
        rerun: RerunArgs,
    },
    /// Linearize a vehicle's design model at a point, solve the H∞ Riccati equation and
    /// print one JSON object: A, B, Q, L, r, rho, P, K (row-major nested arrays) and the
    /// closed-loop eigenvalues of A − BK; or {"error": …} with exit code 1 when there is
    /// no stabilizing solution.
    Linearize {
        /// Vehicle file.
        vehicle: PathBuf,
        /// Comma-separated state (design-model order, see the vehicle's model).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        state: Vec<f64>,
        /// Comma-separated input.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        input: Vec<f64>,
        /// Attenuation level (default: the vehicle file's; `inf` for LQR).
        #[arg(long)]
        rho: Option<f64>,
        /// Scalar input weight r (default: the vehicle file's; per-input weights stay).
        #[arg(long)]
        r: Option<f64>,
        /// Model form (default: the vehicle file's).
        #[arg(long, value_enum)]
        model: Option<FormChoice>,
    },
    /// Validate a vehicle's Rapier plant against independent facts — steady-state
    /// cornering against the single-track model (yaw-rate gain, understeer gradient),
    /// step-steer rise time, the friction limit, a straight line at constant torque — and
    /// print the table. Exit code 1 if a check fails.
    ValidatePlant {
        /// Vehicle file.
        vehicle: PathBuf,
    },
    /// List the shipped vehicles and worlds.
    List {
        /// Directory holding vehicle files.
        #[arg(long, default_value = "vehicles")]
        vehicles: PathBuf,
        /// Directory holding world files.
        #[arg(long, default_value = "worlds")]
        worlds: PathBuf,
    },
    /// Feasibility limit ρ* of the H∞ Riccati equation (smallest attenuation level with
    /// a stabilizing solution), by bisection, for each vehicle's design model
    /// linearized in straight driving at the given speeds.
    Feasibility {
        /// Vehicle(s) to analyse.
        #[arg(long, value_enum, default_value_t = VehicleChoice::All)]
        vehicle: VehicleChoice,
        /// Comma-separated speeds, m/s (each > 0).
        #[arg(long, value_delimiter = ',', default_value = "5,10,20")]
        speeds: Vec<f64>,
        /// Weights: the chapter's (Q = I, r = 0.01, L = I), the shipped Bryson-rule
        /// tunings, or both.
        #[arg(long, value_enum, default_value_t = WeightChoice::Both)]
        weights: WeightChoice,
    },
}

/// The chapter's tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TableChoice {
    /// Table 8.1: car, paths 1–5.
    #[value(name = "8.1")]
    T81,
    /// Table 8.2: car path 5 under an I_z error Δa = 0…60 %.
    #[value(name = "8.2")]
    T82,
    /// Table 8.3: 4WS, paths 1–6.
    #[value(name = "8.3")]
    T83,
    /// Table 8.4: 4WS path 3 under an I_z error Δa = 0…60 %.
    #[value(name = "8.4")]
    T84,
    /// Truck–trailer setpoints 1–3 (§8.3; the chapter prints figures, no table):
    /// trailer-axle position and truck heading.
    Truck,
    /// All of them.
    All,
}

/// Design-model form for `linearize`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormChoice {
    /// Trigonometric.
    Full,
    /// The chapter's affine form.
    Affine,
}

/// Vehicle selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VehicleChoice {
    /// The four-wheel car (6 states, 2 inputs).
    Car,
    /// The truck–trailer on its minimal trailer-axle model (4 states, 2 inputs).
    Truck,
    /// The four-wheel-steering vehicle (6 states, 3 inputs).
    Ws4,
    /// All three.
    All,
}

/// Weight selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WeightChoice {
    /// `Q = I`, `R = 0.01·I`, `L = I`.
    Chapter,
    /// The tunings of [`crate::presets`].
    Shipped,
    /// Both.
    Both,
}

/// `agvlab sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// `merge DIR... --out DIR`.
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep file.
    pub file: Option<PathBuf>,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run the cases with index % N == i (0 <= i < N): one slice of a cluster job array
    /// (Slurm: `--shard $SLURM_ARRAY_TASK_ID/N`; Kubernetes indexed jobs:
    /// `--shard $JOB_COMPLETION_INDEX/N`).
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Output directory (default `out/sweeps/<name>`, plus `-shard-i-of-N`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Which cases keep their series.csv.
    #[arg(long, value_enum, default_value_t = crate::sweep::SeriesPolicy::Failed)]
    pub series: crate::sweep::SeriesPolicy,
}

/// `agvlab sweep merge`.
#[derive(Debug, Subcommand)]
pub enum SweepAction {
    /// Combine the output directories of a sweep's shards.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the merged cases.csv and summary go.
        #[arg(long)]
        out: PathBuf,
    },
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

fn parse_controller(s: &str) -> Result<ControllerArg, String> {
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

fn parse_estimator(s: &str) -> Result<EstimatorArg, String> {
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
    #[error("run ended early: {outcome} (outputs in {dir})")]
    Incomplete {
        /// The classified outcome.
        outcome: String,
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
            Self::Input { .. } | Self::Scenario(_) => 2,
            Self::Output(_)
            | Self::NoSolution { .. }
            | Self::Validation { .. }
            | Self::Telemetry(_) => 1,
            Self::Incomplete { .. } => 3,
            Self::Internal { .. } | Self::SweepPanics { .. } => 4,
            Self::Sweep(e) => match e.as_ref() {
                crate::sweep::SweepError::Output(_) => 1,
                _ => 2,
            },
        }
    }
}

/// Runs a parsed command and returns what it prints on stdout.
///
/// # Errors
/// [`CliError`] for invalid input.
pub fn run(cli: &Cli) -> Result<String, CliError> {
    match &cli.command {
        Command::Feasibility {
            vehicle,
            speeds,
            weights,
        } => feasibility(*vehicle, speeds, *weights),
        Command::Run {
            world,
            vehicle,
            controller,
            estimator,
            plant,
            seed,
            out,
            resolved,
            plots,
            compensate,
            rerun,
            exec_timeout_s,
        } => {
            let mut scenario = match resolved {
                Some(path) => load_resolved(path, *seed)?,
                None => {
                    let world = world.as_deref().unwrap_or_else(|| Path::new(""));
                    Scenario::load(
                        world,
                        vehicle.as_deref(),
                        controller.choice,
                        estimator.choice,
                        *plant,
                        *seed,
                    )?
                }
            };
            if resolved.is_none() {
                scenario.run.compensate = *compensate == OnOff::On;
                scenario.run.controller_exec.clone_from(&controller.exec);
                scenario.run.estimator_exec.clone_from(&estimator.exec);
                scenario.run.exec_timeout_s = *exec_timeout_s;
            }
            let dir = out
                .clone()
                .unwrap_or_else(|| PathBuf::from("out").join(&scenario.world.world.name));
            guarded(&scenario, &dir, || {
                if scenario.run.controller == ControllerChoice::Flatness {
                    let report = run_velocity(&scenario, &dir, rerun.sink(None), rerun.rerun_hz)?;
                    if *plots {
                        telemetry::plots::plot_run(&dir)?;
                    }
                    return Ok(report);
                }
                run_one_with(&scenario, &dir, rerun, *plots)
            })
        }
        Command::Sweep(args) => run_sweep(args),
        Command::Plot { dir } => {
            let files = telemetry::plots::plot_run(dir)?;
            Ok(format!("wrote {} in {}\n", files.join(", "), dir.display()))
        }
        Command::Reproduce {
            table,
            plant,
            worlds,
            out,
            plots,
            rerun,
        } => reproduce(*table, *plant, worlds, out, rerun, *plots),
        Command::Linearize {
            vehicle,
            state,
            input,
            rho,
            r,
            model,
        } => linearize(vehicle, state, input, *rho, *r, *model),
        Command::List { vehicles, worlds } => list(vehicles, worlds),
        Command::ValidatePlant { vehicle } => validate_plant(vehicle),
    }
}

/// The chapter's printed values (×10⁻³ m, m, rad) for each table row.
const TABLE_8_1: [(&str, [f64; 3]); 5] = [
    ("1", [4.5, 4.5, 0.1]),
    ("2", [15.1, 5.7, 17.3]),
    ("3", [13.3, 13.7, 18.6]),
    ("4", [15.3, 9.3, 17.0]),
    ("5", [8.7, 15.5, 17.8]),
];
const TABLE_8_2: [(&str, [f64; 3]); 7] = [
    ("0", [8.7, 15.5, 17.8]),
    ("10", [9.0, 16.2, 16.3]),
    ("20", [9.5, 17.2, 14.8]),
    ("30", [10.1, 18.3, 13.4]),
    ("40", [10.8, 19.3, 12.0]),
    ("50", [11.6, 20.3, 10.7]),
    ("60", [12.7, 20.9, 9.5]),
];
const TABLE_8_3: [(&str, [f64; 3]); 6] = [
    ("1", [3.3, 3.3, 0.1]),
    ("2", [6.0, 13.0, 0.7]),
    ("3", [8.2, 6.0, 1.1]),
    ("4", [13.3, 11.6, 2.4]),
    ("5", [5.0, 4.2, 1.0]),
    ("6", [12.2, 12.6, 1.2]),
];
const TABLE_8_4: [(&str, [f64; 3]); 7] = [
    ("0", [8.2, 6.0, 1.1]),
    ("10", [8.2, 6.2, 0.6]),
    ("20", [8.2, 6.3, 0.8]),
    ("30", [8.0, 6.4, 1.3]),
    ("40", [7.9, 6.5, 1.8]),
    ("50", [7.9, 6.6, 2.3]),
    ("60", [7.8, 6.6, 2.8]),
];

/// One reproduced table: rows of (label, ours ×10⁻³, chapter ×10⁻³).
#[derive(Debug, Clone, PartialEq)]
pub struct ReproducedTable {
    /// Table number, e.g. "8.2".
    pub name: &'static str,
    /// Row label column name ("path" or "Δa (%)").
    pub label: &'static str,
    /// Rows: label, our RMSE (X, Y, heading) and the chapter's, both ×10⁻³.
    pub rows: Vec<(String, [f64; 3], [f64; 3])>,
}

/// Runs the cases of `table` and returns the tables (each case's outputs under `out`).
///
/// # Errors
/// [`CliError`] for bad files or outputs; an incomplete case is an error too.
pub fn reproduce_tables(
    table: TableChoice,
    plant: PlantChoice,
    worlds: &Path,
    out: &Path,
) -> Result<Vec<ReproducedTable>, CliError> {
    reproduce_tables_with(table, plant, worlds, out, &RerunArgs::default(), false)
}

/// [`reproduce_tables`] with rerun sinks (one recording per case) and figures.
///
/// # Errors
/// As [`reproduce_tables`], and [`CliError::Telemetry`].
pub fn reproduce_tables_with(
    table: TableChoice,
    plant: PlantChoice,
    worlds: &Path,
    out: &Path,
    rerun: &RerunArgs,
    plots: bool,
) -> Result<Vec<ReproducedTable>, CliError> {
    let mut tables = Vec::new();
    let want = |t: TableChoice| table == t || table == TableChoice::All;
    let case = |world: &str, iz_scale: f64, dir: PathBuf| -> Result<[f64; 3], CliError> {
        let mut s = Scenario::load(
            &worlds.join(format!("{world}.toml")),
            None,
            ControllerChoice::Hinf,
            EstimatorChoice::HinfKf,
            plant,
            None,
        )?;
        s.world.mismatch.iz_scale = iz_scale;
        let case = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let result = execute(&s, &dir, rerun.sink(Some(&case)), rerun.rerun_hz, plots)?;
        if result.summary.outcome != Outcome::Completed {
            return Err(incomplete(&s, &result.summary.outcome, &dir));
        }
        let r = &result.summary.rmse;
        Ok([r.x_m * 1e3, r.y_m * 1e3, r.heading_rad * 1e3])
    };
    let paths = |name: &'static str,
                 prefix: &str,
                 chapter: &[(&str, [f64; 3])]|
     -> Result<ReproducedTable, CliError> {
        let mut rows = Vec::new();
        for (label, ch) in chapter {
            let world = format!("{prefix}_{label}");
            rows.push((
                (*label).to_owned(),
                case(&world, 1.0, out.join(format!("table_{name}")).join(&world))?,
                *ch,
            ));
        }
        Ok(ReproducedTable {
            name,
            label: "path",
            rows,
        })
    };
    let sweep = |name: &'static str,
                 world: &str,
                 chapter: &[(&str, [f64; 3])]|
     -> Result<ReproducedTable, CliError> {
        let mut rows = Vec::new();
        for (label, ch) in chapter {
            let da: f64 = label.parse().unwrap_or(0.0);
            let dir = out
                .join(format!("table_{name}"))
                .join(format!("{world}_da{label}"));
            rows.push((
                (*label).to_owned(),
                case(world, 1.0 + da / 100.0, dir)?,
                *ch,
            ));
        }
        Ok(ReproducedTable {
            name,
            label: "Δa (%)",
            rows,
        })
    };
    if want(TableChoice::T81) {
        tables.push(paths("8.1", "car_path", &TABLE_8_1)?);
    }
    if want(TableChoice::T82) {
        tables.push(sweep("8.2", "car_path_5", &TABLE_8_2)?);
    }
    if want(TableChoice::T83) {
        tables.push(paths("8.3", "ws4_path", &TABLE_8_3)?);
    }
    if want(TableChoice::T84) {
        tables.push(sweep("8.4", "ws4_path_3", &TABLE_8_4)?);
    }
    if want(TableChoice::Truck) {
        let none = [f64::NAN; 3];
        let mut t = paths(
            "truck",
            "truck_setpoint",
            &[("1", none), ("2", none), ("3", none)],
        )?;
        t.label = "setpoint";
        tables.push(t);
    }
    Ok(tables)
}

fn reproduce(
    table: TableChoice,
    plant: PlantChoice,
    worlds: &Path,
    out: &Path,
    rerun: &RerunArgs,
    plots: bool,
) -> Result<String, CliError> {
    if let Some(dir) = &rerun.rerun_save {
        std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
            path: dir.clone(),
            source,
        })?;
    }
    let tables = reproduce_tables_with(table, plant, worlds, out, rerun, plots)?;
    let mut s = String::new();
    for t in &tables {
        let title = if t.name == "truck" {
            "Truck-trailer setpoints (trailer-axle X, Y and truck heading; the chapter has no table)".to_owned()
        } else {
            format!("Table {}", t.name)
        };
        let _ = writeln!(
            s,
            "{title} (RMSE, x10^-3; ours on plant '{}' / chapter)\n",
            plant.as_str()
        );
        let _ = writeln!(
            s,
            "| {} | X (m) ours | X chapter | Y (m) ours | Y chapter | heading (rad) ours | heading chapter |",
            t.label
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for (label, ours, ch) in &t.rows {
            let chapter = |v: f64| {
                if v.is_finite() {
                    format!("{v:.1}")
                } else {
                    "—".to_owned()
                }
            };
            let _ = writeln!(
                s,
                "| {label} | {:.1} | {} | {:.1} | {} | {:.2} | {} |",
                ours[0],
                chapter(ch[0]),
                ours[1],
                chapter(ch[1]),
                ours[2],
                chapter(ch[2])
            );
        }
        s.push('\n');
    }
    let _ = writeln!(s, "run directories under {}", out.display());
    Ok(s)
}

fn json_matrix(m: &DMatrix<f64>) -> serde_json::Value {
    serde_json::Value::Array(
        (0..m.nrows())
            .map(|i| {
                serde_json::Value::Array(
                    (0..m.ncols())
                        .map(|j| serde_json::json!(m[(i, j)]))
                        .collect(),
                )
            })
            .collect(),
    )
}

fn linearize(
    vehicle: &Path,
    state: &[f64],
    input: &[f64],
    rho: Option<f64>,
    r: Option<f64>,
    form: Option<FormChoice>,
) -> Result<String, CliError> {
    let vehicle =
        &spec::resolve(spec::params::FileKind::Vehicle, vehicle).map_err(ScenarioError::from)?;
    let spec = VehicleSpec::load(vehicle).map_err(ScenarioError::from)?;
    let mut spec = spec;
    if let Some(f) = form {
        spec.model.form = match f {
            FormChoice::Full => crate::spec::vehicle::FormName::Full,
            FormChoice::Affine => crate::spec::vehicle::FormName::Affine,
        };
    }
    let model = match spec.vehicle.kind {
        crate::spec::vehicle::VehicleKind::Car => {
            crate::model::any::AnyModel::Car(CarModel::new(spec.car_params(), spec.form()))
        }
        crate::spec::vehicle::VehicleKind::Ws4 => {
            crate::model::any::AnyModel::Ws4(Ws4Model::new(spec.ws4_params(), spec.form()))
        }
        crate::spec::vehicle::VehicleKind::TruckTrailer => {
            crate::model::any::AnyModel::TrailerAxle(TrailerAxleModel {
                params: spec.truck_params(),
            })
        }
    };
    let (n, m) = (model.nx(), model.nu());
    if state.len() != n || state.iter().any(|v| !v.is_finite()) {
        return Err(CliError::Input {
            what: "--state",
            value: format!("{state:?}"),
            why: "needs one finite number per design state (see the vehicle's model)",
        });
    }
    if input.len() != m || input.iter().any(|v| !v.is_finite()) {
        return Err(CliError::Input {
            what: "--input",
            value: format!("{input:?}"),
            why: "needs one finite number per input",
        });
    }
    let mut tuning = spec.tuning();
    if let Some(rho) = rho {
        if !(rho > 0.0) {
            return Err(CliError::Input {
                what: "--rho",
                value: rho.to_string(),
                why: "must be > 0 (inf for LQR)",
            });
        }
        tuning.rho = rho;
    }
    if let Some(r) = r {
        if !(r.is_finite() && r > 0.0) {
            return Err(CliError::Input {
                what: "--r",
                value: r.to_string(),
                why: "must be a finite number > 0",
            });
        }
        tuning.r = r;
    }
    let x = DVector::from_column_slice(state);
    let u = DVector::from_column_slice(input);
    let j = model.jacobians(&x, &u);
    let problem = tuning.care_problem(j.a.clone(), j.b.clone());
    let rdiag: Vec<f64> = problem.r.diagonal().iter().copied().collect();
    let rho_json = if tuning.rho.is_finite() {
        serde_json::json!(tuning.rho)
    } else {
        serde_json::json!("inf")
    };
    match crate::math::riccati::solve_care(&problem, &CareOptions::default(), None) {
        Ok(sol) => {
            let mut k = j.b.transpose() * &sol.p;
            for (i, mut row) in k.row_iter_mut().enumerate() {
                row /= rdiag[i];
            }
            let eig = linalg::eigenvalues(&(&j.a - &j.b * &k)).unwrap_or_default();
            let v = serde_json::json!({
                "states": model.state_names(),
                "inputs": model.input_names(),
                "A": json_matrix(&j.a),
                "B": json_matrix(&j.b),
                "Q": json_matrix(&problem.q),
                "L": json_matrix(&problem.l),
                "r": tuning.r,
                "r_weights": tuning.r_weights,
                "rho": rho_json,
                "P": json_matrix(&sol.p),
                "K": json_matrix(&k),
                "residual": sol.residual,
                "closed_loop_eigenvalues": eig.iter().map(|z| serde_json::json!([z.re, z.im])).collect::<Vec<_>>(),
            });
            Ok(format!(
                "{}\n",
                serde_json::to_string_pretty(&v).unwrap_or_default()
            ))
        }
        Err(e) => Err(CliError::NoSolution {
            json: serde_json::json!({ "error": e.to_string(), "rho": rho_json }).to_string(),
        }),
    }
}

fn validate_plant(vehicle: &Path) -> Result<String, CliError> {
    let vehicle =
        &spec::resolve(spec::params::FileKind::Vehicle, vehicle).map_err(ScenarioError::from)?;
    let spec = VehicleSpec::load(vehicle).map_err(ScenarioError::from)?;
    let checks = match spec.vehicle.kind {
        crate::spec::vehicle::VehicleKind::Car => crate::plant::validate::validate_car(&spec),
        crate::spec::vehicle::VehicleKind::Ws4 => crate::plant::validate::validate_ws4(&spec),
        crate::spec::vehicle::VehicleKind::TruckTrailer => {
            crate::plant::validate::validate_truck(&spec)
        }
    };
    let table = crate::plant::validate::table(&checks);
    if checks.iter().all(|c| c.pass) {
        Ok(format!(
            "Rapier plant of {} ({})\n\n{table}\nall {} checks pass\n",
            spec.vehicle.name,
            vehicle.display(),
            checks.len()
        ))
    } else {
        Err(CliError::Validation { table })
    }
}

fn list(vehicles: &Path, worlds: &Path) -> Result<String, CliError> {
    let mut out = String::new();
    let entries = |dir: &Path| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .map(|rd| {
                rd.filter_map(Result::ok)
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|e| e == "toml"))
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    };
    let _ = writeln!(out, "vehicles ({}):", vehicles.display());
    for p in entries(vehicles) {
        match VehicleSpec::load(&p) {
            Ok(v) => {
                let _ = writeln!(
                    out,
                    "  {:<28} {:<14} {}",
                    p.display(),
                    v.vehicle.kind.as_str(),
                    v.vehicle.name
                );
            }
            Err(e) => {
                let _ = writeln!(out, "  {:<28} INVALID: {e}", p.display());
            }
        }
    }
    let _ = writeln!(out, "worlds ({}):", worlds.display());
    for p in entries(worlds) {
        match WorldSpec::load(&p) {
            Ok(w) => {
                let _ = writeln!(
                    out,
                    "  {:<34} {:<14} {}",
                    p.display(),
                    w.world.vehicle,
                    w.world.description
                );
            }
            Err(e) => {
                let _ = writeln!(out, "  {:<34} INVALID: {e}", p.display());
            }
        }
    }
    let sweeps = worlds.join("sweeps");
    let _ = writeln!(out, "sweeps ({}):", sweeps.display());
    for p in entries(&sweeps) {
        match crate::sweep::spec::SweepSpec::load(&p) {
            Ok(s) => {
                let _ = writeln!(out, "  {:<40} {}", p.display(), s.sweep.description);
            }
            Err(e) => {
                let _ = writeln!(out, "  {:<34} INVALID: {e}", p.display());
            }
        }
    }
    Ok(out)
}

/// Runs a scenario, writes its outputs, returns the printed report.
///
/// # Errors
/// [`CliError`].
pub fn run_one(scenario: &Scenario, dir: &Path) -> Result<String, CliError> {
    run_one_with(scenario, dir, &RerunArgs::default(), false)
}

/// Runs `scenario`, recording it to the rerun sink if one is given; writes its outputs
/// into `dir` (then the recording, then the figures if `plots`).
///
/// # Errors
/// [`CliError`]: bad scenario, unwritable outputs, a sink that cannot be opened.
pub fn execute(
    scenario: &Scenario,
    dir: &Path,
    sink: Option<Sink>,
    poses_hz: f64,
    plots: bool,
) -> Result<sim::RunResult, CliError> {
    let result = match sink {
        None => {
            let r = sim::run(scenario)?;
            output::write_run(dir, scenario, &r)?;
            r
        }
        Some(sink) => {
            let rec = telemetry::open(&sink, &recording_name(scenario, dir))?;
            let mut recorder = RerunRecorder::new(rec, scenario, poses_hz)?;
            let r = sim::run_observed(scenario, &mut recorder)?;
            output::write_run(dir, scenario, &r)?;
            recorder.finish(&r)?;
            r
        }
    };
    if plots {
        telemetry::plots::plot_run(dir)?;
    }
    Ok(result)
}

/// `agvlab sweep`.
///
/// # Errors
/// [`CliError`].
pub fn run_sweep(args: &SweepArgs) -> Result<String, CliError> {
    use std::io::IsTerminal as _;
    let (report, out_dir) = match (&args.action, &args.file) {
        (Some(SweepAction::Merge { dirs, out }), _) => {
            (crate::sweep::merge(dirs, out)?, out.clone())
        }
        (None, Some(file)) => {
            let file = &spec::resolve(spec::params::FileKind::Sweep, file)
                .map_err(|e| crate::sweep::SweepError::Spec(Box::new(e)))?;
            let sweep = crate::sweep::Sweep::load(file)?;
            let out = args.out.clone().unwrap_or_else(|| {
                let base = PathBuf::from("out").join("sweeps");
                match args.shard {
                    Some((i, n)) => {
                        base.join(format!("{}-shard-{i}-of-{n}", sweep.spec.sweep.name))
                    }
                    None => base.join(&sweep.spec.sweep.name),
                }
            });
            let jobs = args.jobs.unwrap_or_else(|| {
                std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
            });
            if jobs == 0 {
                return Err(CliError::Input {
                    what: "option",
                    value: "--jobs 0".to_owned(),
                    why: "at least one worker",
                });
            }
            let opts = crate::sweep::SweepOptions {
                jobs,
                shard: args.shard,
                out: out.clone(),
                series: args.series,
                progress: std::io::stderr().is_terminal(),
            };
            (crate::sweep::run(&sweep, &opts)?, out)
        }
        (None, None) => {
            return Err(CliError::Input {
                what: "arguments",
                value: "sweep".to_owned(),
                why: "give a sweep file, or `merge DIR... --out DIR`",
            });
        }
    };
    let panics = report
        .records
        .iter()
        .filter(|r| r.outcome == "internal_error")
        .count();
    let text = format!(
        "{}\n{} cases finished ({} run now, {} missing) in {:.1} s; outputs in {}\n",
        report.summary,
        report.records.len(),
        report.ran_now,
        report.missing,
        report.wall_s,
        out_dir.display()
    );
    if panics > 0 {
        return Err(CliError::SweepPanics {
            report: text,
            panics,
        });
    }
    Ok(text)
}

/// The recording's name: the output directory's, else the world's.
fn recording_name(scenario: &Scenario, dir: &Path) -> String {
    dir.file_name().map_or_else(
        || scenario.world.world.name.clone(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// Runs a velocity scenario (flatness + DFKF), writes its outputs into `dir` (and to
/// the rerun `sink`, poses at `poses_hz`), and returns the report.
///
/// # Errors
/// [`CliError`]; an incomplete run is [`CliError::Incomplete`] after its files are
/// written.
pub fn run_velocity(
    scenario: &Scenario,
    dir: &Path,
    sink: Option<Sink>,
    poses_hz: f64,
) -> Result<String, CliError> {
    let r = match sink {
        None => {
            let r = sim::velocity::run(scenario)?;
            sim::velocity::write(dir, scenario, &r)?;
            r
        }
        Some(sink) => {
            let rec = telemetry::open(&sink, &recording_name(scenario, dir))?;
            let mut recorder = RerunRecorder::new(rec, scenario, poses_hz)?;
            let r = sim::velocity::run_observed(scenario, &mut recorder)?;
            sim::velocity::write(dir, scenario, &r)?;
            recorder.finish_velocity(&r)?;
            r
        }
    };
    let s = &r.summary;
    if s.outcome != Outcome::Completed {
        return Err(incomplete(scenario, &s.outcome, dir));
    }
    let nan = DisturbancePairView::default();
    let (rms, err) = (
        s.disturbance_rms.map_or(nan, DisturbancePairView::from),
        s.disturbance_rmse.map_or(nan, DisturbancePairView::from),
    );
    Ok(format!(
        "{} / {} / flatness + dfkf / compensate {} / plant {} / seed {}\n\
         RMSE  V_x {:.4} m/s  V_y {:.4} m/s  r {:.5} rad/s\n\
         disturbance f_a: RMS {:.4}, estimation RMSE {:.4} ({:.1} %)\n\
         disturbance f_b: RMS {:.1}, estimation RMSE {:.1} ({:.1} %)\n\
         outputs in {} ({:.2} s wall)\n",
        s.world,
        s.vehicle,
        if s.compensate { "on" } else { "off" },
        s.plant,
        s.seed,
        s.rmse.vx_mps,
        s.rmse.vy_mps,
        s.rmse.yaw_rate_radps,
        rms.f_a,
        err.f_a,
        100.0 * err.f_a / rms.f_a,
        rms.f_b,
        err.f_b,
        100.0 * err.f_b / rms.f_b,
        dir.display(),
        r.wall_s
    ))
}

/// The disturbance figures for printing (NaN when the run was too short to have them).
#[derive(Clone, Copy)]
struct DisturbancePairView {
    f_a: f64,
    f_b: f64,
}

impl Default for DisturbancePairView {
    fn default() -> Self {
        Self {
            f_a: f64::NAN,
            f_b: f64::NAN,
        }
    }
}

impl From<sim::velocity::DisturbancePair> for DisturbancePairView {
    fn from(p: sim::velocity::DisturbancePair) -> Self {
        Self {
            f_a: p.f_a,
            f_b: p.f_b,
        }
    }
}

/// [`run_one`] with rerun sinks and figures.
///
/// # Errors
/// As [`run_one`], and [`CliError::Telemetry`].
pub fn run_one_with(
    scenario: &Scenario,
    dir: &Path,
    rerun: &RerunArgs,
    plots: bool,
) -> Result<String, CliError> {
    let result = execute(scenario, dir, rerun.sink(None), rerun.rerun_hz, plots)?;
    let s = &result.summary;
    if s.outcome != Outcome::Completed {
        return Err(incomplete(scenario, &s.outcome, dir));
    }
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} / {} / {} / {} / plant {} / seed {}",
        s.world, s.vehicle, s.controller, s.estimator, s.plant, s.seed
    );
    let _ = writeln!(
        out,
        "RMSE  X {:.4} m  Y {:.4} m  heading {:.5} rad{}",
        s.rmse.x_m,
        s.rmse.y_m,
        s.rmse.heading_rad,
        s.rmse
            .hitch_rad
            .map_or_else(String::new, |h| format!("  hitch {h:.5} rad"))
    );
    let _ = writeln!(
        out,
        "max   X {:.4} m  Y {:.4} m  heading {:.5} rad",
        s.max_abs_error.x_m, s.max_abs_error.y_m, s.max_abs_error.heading_rad
    );
    if s.riccati.solves > 0 {
        let _ = writeln!(
            out,
            "Riccati: {} solves, {} failures, max residual {:.1e}",
            s.riccati.solves, s.riccati.failures, s.riccati.residual_max
        );
    }
    if let Some(b) = &s.hinf_bound {
        let _ = writeln!(
            out,
            "H-inf inequality (8.63): {:.4e} <= {:.4e}: {}",
            b.lhs,
            b.rhs,
            if b.holds { "holds" } else { "VIOLATED" }
        );
    }
    let _ = writeln!(
        out,
        "outputs in {} ({:.2} s wall)",
        dir.display(),
        result.timing.wall_s
    );
    Ok(out)
}

/// One line naming a scenario: world, files, choices and seed.
fn scenario_label(s: &Scenario) -> String {
    format!(
        "{} (world {}, vehicle {}, {} / {}, plant {}, seed {})",
        s.world.world.name,
        s.world_file,
        s.vehicle_file,
        s.run.controller.as_str(),
        s.run.estimator.as_str(),
        s.run.plant.as_str(),
        s.run.seed
    )
}

/// The error of a run that did not complete: `internal_error` (exit 4) or an early end
/// (exit 3).
fn incomplete(scenario: &Scenario, outcome: &Outcome, dir: &Path) -> CliError {
    match outcome {
        Outcome::InternalError { t_s, message } => CliError::Internal {
            scenario: format!("{} at t = {t_s} s", scenario_label(scenario)),
            message: message.clone(),
            dir: dir.display().to_string(),
        },
        o => CliError::Incomplete {
            outcome: format!("{o:?}"),
            dir: dir.display().to_string(),
        },
    }
}

/// Runs `f` (one scenario's run and outputs) behind the panic boundary: a panic
/// outside the loop's own boundary (setting up, writing) still gives the files that can
/// be written and [`CliError::Internal`].
fn guarded(
    scenario: &Scenario,
    dir: &Path,
    f: impl FnOnce() -> Result<String, CliError>,
) -> Result<String, CliError> {
    for w in scenario.warnings() {
        eprintln!("agvlab: warning: {w}");
    }
    match sim::guard::catch(f) {
        Ok(r) => r,
        Err(caught) => {
            let _ = output::write_internal_error(dir, scenario, &caught);
            Err(CliError::Internal {
                scenario: scenario_label(scenario),
                message: caught.message,
                dir: dir.display().to_string(),
            })
        }
    }
}

/// Loads a `scenario.resolved.toml`, revalidating its vehicle and world.
fn load_resolved(path: &Path, seed: Option<u64>) -> Result<Scenario, CliError> {
    let text = spec::read(path).map_err(ScenarioError::from)?;
    let mut scenario: Scenario = spec::parse(path, &text).map_err(ScenarioError::from)?;
    let vtext = toml::to_string(&scenario.vehicle).unwrap_or_default();
    VehicleSpec::from_text(path, &vtext).map_err(ScenarioError::from)?;
    let wtext = toml::to_string(&scenario.world).unwrap_or_default();
    WorldSpec::from_text(path, &wtext).map_err(ScenarioError::from)?;
    if let Some(seed) = seed {
        scenario.run.seed = seed;
    }
    Ok(scenario)
}

fn chapter_problem<M: DynamicModel>(model: &M, x: &DVector<f64>, u: &DVector<f64>) -> CareProblem {
    let j = model.jacobians(x, u);
    let (n, m) = (x.len(), u.len());
    CareProblem {
        a: j.a,
        b: j.b,
        q: DMatrix::identity(n, n),
        r: DMatrix::identity(m, m) * 0.01,
        l: DMatrix::identity(n, n),
        rho: f64::INFINITY,
    }
}

fn shipped_problem<M: DynamicModel>(
    model: &M,
    x: &DVector<f64>,
    u: &DVector<f64>,
    t: &HinfTuning,
) -> CareProblem {
    let j = model.jacobians(x, u);
    t.clone().lqr().care_problem(j.a, j.b)
}

fn feasibility(
    vehicle: VehicleChoice,
    speeds: &[f64],
    weights: WeightChoice,
) -> Result<String, CliError> {
    if let Some(bad) = speeds.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return Err(CliError::Input {
            what: "--speeds",
            value: bad.to_string(),
            why: "every speed must be a finite number > 0 m/s",
        });
    }
    let mut rows: Vec<(String, f64, &'static str, Option<f64>)> = Vec::new();
    let opts = CareOptions::default();
    let want = |v: VehicleChoice| vehicle == v || vehicle == VehicleChoice::All;
    let weight_sets: &[&'static str] = match weights {
        WeightChoice::Chapter => &["chapter"],
        WeightChoice::Shipped => &["shipped"],
        WeightChoice::Both => &["chapter", "shipped"],
    };
    let limit = |p: &CareProblem| feasibility_limit(p, 1e-3, 1e6, 1e-6, &opts);
    for &v in speeds {
        let straight = DVector::from_column_slice(&[0.0, 0.0, v, 0.0, 0.0, 0.0]);
        for &w in weight_sets {
            if want(VehicleChoice::Car) {
                let m = CarModel::new(CarParams::mid_size_car(), ModelForm::Affine);
                let u = DVector::zeros(2);
                let p = if w == "chapter" {
                    chapter_problem(&m, &straight, &u)
                } else {
                    shipped_problem(&m, &straight, &u, &presets::car_tuning(1.0))
                };
                rows.push(("car".into(), v, w, limit(&p)));
            }
            if want(VehicleChoice::Truck) {
                let m = TrailerAxleModel {
                    params: TruckTrailerParams::light_truck(),
                };
                let x = DVector::zeros(4);
                let u = DVector::from_column_slice(&[v, 0.0]);
                let p = if w == "chapter" {
                    chapter_problem(&m, &x, &u)
                } else {
                    shipped_problem(&m, &x, &u, &presets::truck_tuning(1.0))
                };
                rows.push(("truck_trailer".into(), v, w, limit(&p)));
            }
            if want(VehicleChoice::Ws4) {
                let params = Ws4Params::utility_vehicle();
                let m = Ws4Model::new(params, ModelForm::Affine);
                let u = DVector::from_column_slice(&[0.5 * params.drag_kg_per_m * v * v, 0.0, 0.0]);
                let p = if w == "chapter" {
                    chapter_problem(&m, &straight, &u)
                } else {
                    shipped_problem(&m, &straight, &u, &presets::ws4_tuning(1.0))
                };
                rows.push(("ws4".into(), v, w, limit(&p)));
            }
        }
    }
    let mut out = String::new();
    let _ = writeln!(out, "| vehicle | speed (m/s) | weights | rho* |");
    let _ = writeln!(out, "|---|---|---|---|");
    for (name, v, w, rho) in rows {
        let rho = rho.map_or_else(|| "none below 1e6".to_owned(), |r| format!("{r:.4}"));
        let _ = writeln!(out, "| {name} | {v} | {w} | {rho} |");
    }
    Ok(out)
}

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
