//! Sweeps: many closed-loop runs over controllers, worlds and parameters (a grid and/or
//! a seeded Monte-Carlo), in parallel, sharded across machines, resumable.
//!
//! - **Cases** are enumerated deterministically: world-major, then controller, then the
//!   axis points (file order), then the Monte-Carlo samples. A case's run seed and its
//!   Monte-Carlo draw derive from the sweep seed and the case's *point* (world and
//!   point index), not from the controller, so every controller meets the same noise and
//!   parameters (common random numbers), and nothing depends on `--jobs` or `--shard`.
//! - **Outputs** (`OUT/`): `sweep.json` (the manifest with the fingerprint of the
//!   sweep and its files), `cases/NNNNNN/` per case (`summary.json`,
//!   `scenario.resolved.toml`, `series.csv` when the case failed, then `case.json`
//!   written last, atomically: the case's completion marker), `cases.csv` (one row per
//!   finished case, by index) and `summary.md`/`summary.json` (per controller and
//!   vehicle: success rate, median and 95th-percentile RMSE, breaking points).
//! - **Resume**: a case whose `case.json` carries the sweep's fingerprint is not run
//!   again; an interrupted sweep rerun with the same `--out` finishes the rest.
//! - **Shards**: `--shard i/N` runs the cases with `index % N == i` (0-based, as Slurm's
//!   `SLURM_ARRAY_TASK_ID` and Kubernetes' `JOB_COMPLETION_INDEX`); [`merge`] combines
//!   shard directories.
//! - **Robustness**: a run that ends early is a classified outcome with its files; a
//!   panic inside a case is caught and classified `internal_error` (a bug, reported, never
//!   hidden), and the sweep goes on.

pub mod parameter;
pub mod spec;
pub mod summary;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::sim::output::{Files, OutputError, write_atomic, write_atomic_with};
use crate::sim::scenario::{ControllerChoice, EstimatorChoice, Scenario, ScenarioError};
use crate::sim::{self, Outcome};
use crate::spec::SpecError;
use crate::spec::world::PathKind;
use spec::{Distribution, Parameter, SweepSpec};

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file is bad.
    #[error(transparent)]
    Spec(#[from] Box<SpecError>),
    /// A world or vehicle it names is bad.
    #[error("{}", scenario_message(file, source))]
    Scenario {
        /// The world file.
        file: PathBuf,
        /// Why.
        source: Box<ScenarioError>,
    },
    /// Outputs could not be written or read.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The sweep has no case (no controller applies to any of its worlds).
    #[error("{0}")]
    Empty(String),
    /// The output directory holds another sweep, or shards do not belong together.
    #[error("{0}")]
    Mismatch(String),
}

/// Which cases keep their `series.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum SeriesPolicy {
    /// Failed (and broken) cases only.
    #[default]
    Failed,
    /// Every case.
    All,
    /// None.
    None,
}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Worker threads.
    pub jobs: usize,
    /// `(i, N)`: run the cases with `index % N == i`.
    pub shard: Option<(usize, usize)>,
    /// Output directory.
    pub out: PathBuf,
    /// Which cases keep their series.
    pub series: SeriesPolicy,
    /// Draw a progress bar (on a terminal).
    pub progress: bool,
    /// Save the broken cases' rerun recordings here (`case-<index>-<controller>-<world>.rrd`).
    pub rerun_save: Option<PathBuf>,
}

/// One case.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Index in the sweep's enumeration.
    pub index: usize,
    /// Index of the world in `[sweep] worlds`.
    pub world: usize,
    /// The controller.
    pub controller: spec::SweepController,
    /// Index of the parameter point within the world (axis points, then samples).
    pub point: usize,
    /// The parameters set (empty: the world as is).
    pub params: BTreeMap<Parameter, f64>,
    /// The run seed.
    pub seed: u64,
}

/// The row of one finished case (`case.json`, a line of `cases.csv`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CaseRecord {
    /// Case index.
    pub index: usize,
    /// The sweep's fingerprint.
    pub fingerprint: String,
    /// World name.
    pub world: String,
    /// `car`, `ws4` or `truck_trailer`.
    pub vehicle_kind: String,
    /// Controller.
    pub controller: String,
    /// Estimator.
    pub estimator: String,
    /// Run seed.
    pub seed: u64,
    /// Parameters set, by name.
    pub params: BTreeMap<String, f64>,
    /// Outcome kind (`completed`, `diverged`, …, `internal_error`).
    pub outcome: String,
    /// Simulated time reached, s.
    pub sim_s: f64,
    /// Path runs: RMSE of X, Y (m), heading (rad), and `√(X² + Y²)`.
    pub rmse_x_m: Option<f64>,
    /// See `rmse_x_m`.
    pub rmse_y_m: Option<f64>,
    /// See `rmse_x_m`.
    pub rmse_heading_rad: Option<f64>,
    /// See `rmse_x_m`.
    pub rmse_pos_m: Option<f64>,
    /// Path runs: RMS distance to the reference path whatever the timing, m.
    pub cross_track_m: Option<f64>,
    /// Velocity runs: RMSE of `V_x`, `V_y` (m/s), `r` (rad/s).
    pub rmse_vx_mps: Option<f64>,
    /// See `rmse_vx_mps`.
    pub rmse_vy_mps: Option<f64>,
    /// See `rmse_vx_mps`.
    pub rmse_r_radps: Option<f64>,
    /// RMS of each input, in the design model's input order.
    pub effort: Vec<f64>,
    /// Riccati solves and failures.
    pub riccati_solves: u64,
    /// See `riccati_solves`.
    pub riccati_failures: u64,
    /// H∞ bound margin `1 − lhs/rhs` of (8.63) at the end (positive: the bound holds;
    /// none for LQR and the baselines).
    pub hinf_margin: Option<f64>,
    /// Failed or above the sweep's RMSE threshold.
    pub broken: bool,
    /// Wall time of the case, s (not in `cases.csv`: it is not deterministic).
    pub wall_s: f64,
}

/// A world's error, naming the world file once.
fn scenario_message(file: &Path, source: &ScenarioError) -> String {
    let text = source.to_string();
    if text.contains(&file.display().to_string()) {
        text
    } else {
        format!("{}: {text}", file.display())
    }
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// FNV-1a, 64 bit, as hex.
fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// SplitMix64: a well-mixed seed from the sweep seed and a stream number.
#[must_use]
pub fn derive_seed(sweep_seed: u64, stream: u64) -> u64 {
    let mut z = sweep_seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A loaded sweep: the spec, its worlds (resolved with their vehicles) and cases.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The file.
    pub spec: SweepSpec,
    /// The world files.
    pub world_files: Vec<PathBuf>,
    /// The worlds, resolved (controller choices are set per case).
    pub worlds: Vec<Scenario>,
    /// Every case.
    pub cases: Vec<Case>,
    /// Fingerprint of the sweep file and every world and vehicle file it uses.
    pub fingerprint: String,
}

/// Whether `controller` applies to a world: flatness needs velocity setpoints (and the
/// car); the path controllers (an external one too) run everywhere, a velocity world
/// giving them its path reference.
fn applies(controller: &spec::SweepController, world: &Scenario) -> bool {
    if controller == &spec::SweepController::Builtin(ControllerChoice::Flatness) {
        world.world.reference.path == PathKind::Velocity
            && world.vehicle.vehicle.kind == crate::spec::vehicle::VehicleKind::Car
    } else {
        true
    }
}

fn estimator_for(controller: ControllerChoice) -> EstimatorChoice {
    if controller == ControllerChoice::Flatness {
        EstimatorChoice::Dfkf
    } else {
        EstimatorChoice::HinfKf
    }
}

impl Sweep {
    /// Loads a sweep file and everything it names, and enumerates its cases.
    ///
    /// # Errors
    /// [`SweepError`] naming the file, key and value.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let spec = SweepSpec::load(path).map_err(Box::new)?;
        // Library controllers must be registered by the program running the sweep.
        for c in &spec.sweep.controllers {
            if let Some(name) = c.library()
                && crate::sim::registry::lookup(name).is_none()
            {
                let text = crate::spec::read(path).map_err(Box::new)?;
                let mut check = crate::spec::Check::new(path, &text);
                let registered = crate::sim::registry::names();
                check.fail(
                    "sweep",
                    "controllers",
                    c.name(),
                    format!(
                        "no controller is registered as {name:?} (registered: {}; lib: names are registered with agvlab::sim::registry by the program that runs the sweep)",
                        if registered.is_empty() {
                            "none".to_owned()
                        } else {
                            registered.join(", ")
                        }
                    ),
                );
                check.finish().map_err(Box::new)?;
            }
        }
        let world_files = spec.world_paths(path);
        let vehicle = spec.vehicle_path(path);
        if let (Some(v), Some(name)) = (&vehicle, &spec.sweep.vehicle)
            && !v.is_file()
        {
            let text = crate::spec::read(path).map_err(Box::new)?;
            let dir = v.parent().unwrap_or_else(|| Path::new("vehicles"));
            let mut c = crate::spec::Check::new(path, &text);
            c.fail(
                "sweep",
                "vehicle",
                format!("{name:?}"),
                format!(
                    "no vehicle file {} (available in {}/: {})",
                    v.display(),
                    dir.display(),
                    crate::spec::names_in(dir).join(", ")
                ),
            );
            c.finish().map_err(Box::new)?;
        }
        let mut worlds = Vec::with_capacity(world_files.len());
        let mut digest = format!(
            "agvlab {}\n{}",
            env!("CARGO_PKG_VERSION"),
            toml::to_string(&spec).unwrap_or_default()
        );
        for (f, name) in world_files.iter().zip(&spec.sweep.worlds) {
            if !f.is_file() {
                // A name the sweep file gives: its error, at its line.
                let text = crate::spec::read(path).map_err(Box::new)?;
                let dir = f.parent().unwrap_or_else(|| Path::new("worlds"));
                let mut c = crate::spec::Check::new(path, &text);
                c.fail(
                    "sweep",
                    "worlds",
                    name,
                    format!(
                        "no world file {} (available in {}/: {})",
                        f.display(),
                        dir.display(),
                        crate::spec::names_in(dir).join(", ")
                    ),
                );
                c.finish().map_err(Box::new)?;
            }
            let s = Scenario::load(
                f,
                vehicle.as_deref(),
                ControllerChoice::Hinf,
                EstimatorChoice::HinfKf,
                spec.sweep.plant,
                None,
            )
            .map_err(|source| SweepError::Scenario {
                file: f.clone(),
                source: Box::new(source),
            })?;
            // A choice on an axis needs what it chooses in the vehicle: Magic Formula
            // tires, a speed schedule, steering to make servo states of.
            for (i, a) in spec.axis.iter().enumerate() {
                if !a.values.contains(&1.0) {
                    continue;
                }
                let problem = match a.parameter {
                    spec::Parameter::TireModel if s.vehicle.tires.magic_formula.is_none() => Some(
                        "tire_model = 1 needs Magic Formula tires, and the vehicle has no [tires.magic_formula] (run the sweep on an _mf vehicle: [sweep] vehicle = \"car_mf\")",
                    ),
                    spec::Parameter::Tuning if s.vehicle.controller.schedule.is_empty() => {
                        Some("tuning = 1 needs [[controller.schedule]] points in the vehicle file")
                    }
                    spec::Parameter::SteeringModel
                        if s.vehicle.vehicle.kind
                            == crate::spec::vehicle::VehicleKind::TruckTrailer =>
                    {
                        Some("steering_model = 1 is for the car and the 4WS vehicle")
                    }
                    _ => None,
                };
                if let Some(why) = problem {
                    let text = crate::spec::read(path).map_err(Box::new)?;
                    let mut c = crate::spec::Check::new(path, &text);
                    c.fail(
                        &format!("axis[{i}]"),
                        "values",
                        "1",
                        format!(
                            "{why} (world {} runs on {:?})",
                            f.display(),
                            s.vehicle.vehicle.name
                        ),
                    );
                    c.finish().map_err(Box::new)?;
                }
            }
            // The resolved files, not their paths: an edited world changes the sweep.
            digest.push_str(&toml::to_string(&s).unwrap_or_default());
            worlds.push(s);
        }
        let mut sweep = Self {
            fingerprint: fnv1a(digest.as_bytes()),
            spec,
            world_files,
            worlds,
            cases: Vec::new(),
        };
        sweep.cases = sweep.enumerate();
        if sweep.cases.is_empty() {
            return Err(SweepError::Empty(format!(
                "{}: sweep.controllers: no controller applies to any world \
                 (flatness needs a velocity world and the car)",
                path.display()
            )));
        }
        Ok(sweep)
    }

    fn enumerate(&self) -> Vec<Case> {
        let axis_points = self.spec.axis_points();
        let samples = self.spec.sweep.samples;
        let mut cases = Vec::new();
        for (wi, world) in self.worlds.iter().enumerate() {
            // Points of this world: the axis points, then the draws (or the world as is).
            let mut points: Vec<BTreeMap<Parameter, f64>> = axis_points.clone();
            for s in 0..samples {
                points.push(self.draw(wi, s));
            }
            if points.is_empty() {
                points.push(BTreeMap::new());
            }
            for controller in &self.spec.sweep.controllers {
                if !applies(controller, world) {
                    continue;
                }
                for (pi, params) in points.iter().enumerate() {
                    let stream = ((wi as u64) << 32) | pi as u64;
                    cases.push(Case {
                        index: cases.len(),
                        world: wi,
                        controller: controller.clone(),
                        point: pi,
                        params: params.clone(),
                        seed: derive_seed(self.spec.sweep.seed, stream),
                    });
                }
            }
        }
        cases
    }

    /// Monte-Carlo draw `s` of world `wi` (the same for every controller).
    fn draw(&self, wi: usize, s: usize) -> BTreeMap<Parameter, f64> {
        let stream = (1u64 << 63) | ((wi as u64) << 32) | s as u64;
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(self.spec.sweep.seed, stream));
        self.spec
            .random
            .iter()
            .map(|r| {
                let (lo, hi) = r.parameter.range();
                let v = match r.distribution {
                    Distribution::Uniform => {
                        let (a, b) = (r.min.unwrap_or(lo), r.max.unwrap_or(hi));
                        a + (b - a) * rng.random::<f64>()
                    }
                    Distribution::Normal => {
                        let n: f64 = rng.sample(rand_distr::StandardNormal);
                        r.mean.unwrap_or(0.0) + r.std.unwrap_or(0.0) * n
                    }
                };
                (r.parameter, v.clamp(lo, hi))
            })
            .collect()
    }

    /// The scenario of `case`.
    #[must_use]
    pub fn scenario(&self, case: &Case) -> Scenario {
        let mut s = self.worlds[case.world].clone();
        s.run.controller = case.controller.choice();
        s.run.estimator = estimator_for(case.controller.choice());
        s.run.controller_exec = case.controller.exec().map(str::to_owned);
        s.run.controller_lib = case.controller.library().map(str::to_owned);
        s.run.seed = case.seed;
        if let Some(d) = self.spec.sweep.duration_s {
            s.world.world.duration_s = d.min(s.world.world.duration_s);
        }
        for (p, v) in &case.params {
            p.apply(&mut s, *v);
        }
        if s.world.ground.roughness_amplitude_m > 0.0 {
            cover_path_with_ground(&mut s);
        }
        s
    }

    /// The cases of shard `(i, n)` (all when `None`).
    #[must_use]
    pub fn shard(&self, shard: Option<(usize, usize)>) -> Vec<&Case> {
        self.cases
            .iter()
            .filter(|c| shard.is_none_or(|(i, n)| c.index % n == i))
            .collect()
    }
}

/// Centres the heightfield on the reference path and sizes it to cover it (a rough
/// road is only rough where the vehicle drives).
fn cover_path_with_ground(s: &mut Scenario) {
    let setup = crate::sim::scenario::Setup::new(s);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for x in &setup.reference.x {
        for i in 0..2 {
            lo[i] = lo[i].min(x[i]);
            hi[i] = hi[i].max(x[i]);
        }
    }
    if lo[0].is_finite() && hi[0].is_finite() {
        let g = &mut s.world.ground;
        g.center_x_m = 0.5 * (lo[0] + hi[0]);
        g.center_y_m = 0.5 * (lo[1] + hi[1]);
        // The path's extent and a margin, within the heightfield's cell budget.
        g.size_m = ((hi[0] - lo[0]).max(hi[1] - lo[1]) + 60.0).min(4000.0 * g.cell_m);
    }
}

/// The sweep's manifest (`sweep.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Sweep name.
    pub name: String,
    /// Fingerprint.
    pub fingerprint: String,
    /// Cases in the whole sweep.
    pub total_cases: usize,
    /// Parameters (CSV columns).
    pub parameters: Vec<String>,
    /// The swept (`[[axis]]`) parameters: those with breaking points.
    #[serde(default)]
    pub axes: Vec<String>,
    /// Thresholds.
    pub rmse_threshold_m: f64,
    /// See `rmse_threshold_m`.
    pub rmse_threshold_radps: f64,
    /// What `rmse_threshold_m` applies to: `position` or `cross_track`.
    #[serde(default)]
    pub break_on: spec::BreakOn,
    /// The shard this directory ran (`None`: all, or merged).
    pub shard: Option<(usize, usize)>,
}

impl Manifest {
    fn of(sweep: &Sweep, shard: Option<(usize, usize)>) -> Self {
        Self {
            name: sweep.spec.sweep.name.clone(),
            fingerprint: sweep.fingerprint.clone(),
            total_cases: sweep.cases.len(),
            parameters: sweep
                .spec
                .parameters()
                .iter()
                .map(|p| p.name().to_owned())
                .collect(),
            axes: sweep
                .spec
                .axis_parameters()
                .iter()
                .map(|p| p.name().to_owned())
                .collect(),
            rmse_threshold_m: sweep.spec.sweep.rmse_threshold_m,
            rmse_threshold_radps: sweep.spec.sweep.rmse_threshold_radps,
            break_on: sweep.spec.sweep.break_on,
            shard,
        }
    }

    fn read(dir: &Path) -> Result<Option<Self>, SweepError> {
        let path = dir.join("sweep.json");
        if !path.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|source| OutputError::Io {
            path: path.clone(),
            source,
        })?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| SweepError::Mismatch(format!("{}: {e}", path.display())))
    }
}

fn case_dir(out: &Path, index: usize) -> PathBuf {
    out.join("cases").join(format!("{index:06}"))
}

/// Reads a finished case's record, if there is one with `fingerprint`.
fn read_record(out: &Path, index: usize, fingerprint: &str) -> Option<CaseRecord> {
    let text = std::fs::read_to_string(case_dir(out, index).join("case.json")).ok()?;
    let r: CaseRecord = serde_json::from_str(&text).ok()?;
    (r.fingerprint == fingerprint && r.index == index).then_some(r)
}

/// [`read_record`], and only if it is the record of `case` (same controller, seed and
/// parameters: a stale directory never stands in for another case).
fn read_record_of(out: &Path, case: &Case, fingerprint: &str) -> Option<CaseRecord> {
    let r = read_record(out, case.index, fingerprint)?;
    let params: BTreeMap<String, f64> = case
        .params
        .iter()
        .map(|(p, v)| (p.name().to_owned(), *v))
        .collect();
    (r.controller == case.controller.name() && r.seed == case.seed && r.params == params)
        .then_some(r)
}

/// Runs one case and writes its files; returns its record.
///
/// # Errors
/// [`OutputError`] when its files cannot be written.
pub fn run_case(
    sweep: &Sweep,
    case: &Case,
    out: &Path,
    series: SeriesPolicy,
    rerun_save: Option<&Path>,
) -> Result<CaseRecord, OutputError> {
    let wall = std::time::Instant::now();
    let scenario = sweep.scenario(case);
    let dir = case_dir(out, case.index);
    std::fs::create_dir_all(&dir).map_err(|source| OutputError::Io {
        path: dir.clone(),
        source,
    })?;
    let h = &sweep.spec.sweep;
    let mut record = CaseRecord {
        index: case.index,
        fingerprint: sweep.fingerprint.clone(),
        world: scenario.world.world.name.clone(),
        vehicle_kind: scenario.vehicle.vehicle.kind.as_str().to_owned(),
        controller: case.controller.name(),
        estimator: scenario.run.estimator.as_str().to_owned(),
        seed: case.seed,
        params: case
            .params
            .iter()
            .map(|(p, v)| (p.name().to_owned(), *v))
            .collect(),
        outcome: "internal_error".to_owned(),
        broken: true,
        ..CaseRecord::default()
    };
    let resolved = toml::to_string(&scenario).unwrap_or_default();
    write_atomic(&dir, "scenario.resolved.toml", resolved.as_bytes())?;
    // A panic is a bug: catch it so the sweep goes on, and classify it (the loops
    // catch panics in a step themselves; this catches the rest).
    let ran = crate::sim::guard::catch(|| sim::run(&scenario));
    let keep_series = |broken: bool| match series {
        SeriesPolicy::All => true,
        SeriesPolicy::Failed => broken,
        SeriesPolicy::None => false,
    };
    match ran {
        Ok(Ok(r)) => {
            record.outcome = outcome_kind(r.summary.outcome());
            record.sim_s = r.summary.sim_s();
            match &r.summary {
                sim::Summary::Path(s) => {
                    record.rmse_x_m = finite(s.rmse.x_m);
                    record.rmse_y_m = finite(s.rmse.y_m);
                    record.rmse_heading_rad = finite(s.rmse.heading_rad);
                    record.rmse_pos_m = finite(s.rmse.x_m.hypot(s.rmse.y_m));
                    record.cross_track_m = finite(s.cross_track_rmse_m);
                    record.effort = r
                        .input_names
                        .iter()
                        .filter_map(|n| s.control_effort.get(n).copied())
                        .collect();
                    record.riccati_solves = s.riccati.solves;
                    record.riccati_failures = s.riccati.failures;
                    record.hinf_margin = s
                        .hinf_bound
                        .as_ref()
                        .and_then(|b| finite(1.0 - b.lhs / b.rhs));
                    let judged = match h.break_on {
                        spec::BreakOn::Position => record.rmse_pos_m,
                        spec::BreakOn::CrossTrack => record.cross_track_m,
                    };
                    record.broken = judged.is_none_or(|e| e > h.rmse_threshold_m);
                }
                sim::Summary::Velocity(s) => {
                    record.rmse_vx_mps = finite(s.rmse.vx_mps);
                    record.rmse_vy_mps = finite(s.rmse.vy_mps);
                    record.rmse_r_radps = finite(s.rmse.yaw_rate_radps);
                    record.effort.clone_from(&s.control_effort);
                    record.broken = record
                        .rmse_r_radps
                        .is_none_or(|e| e > h.rmse_threshold_radps);
                }
            }
            record.broken |= *r.summary.outcome() != Outcome::Completed;
            let files = Files {
                series: keep_series(record.broken),
                timing: false,
            };
            crate::sim::output::write_run_with(&dir, &scenario, &r, files)?;
        }
        Ok(Err(e)) => {
            record.outcome = "unavailable".to_owned();
            write_atomic(&dir, "error.txt", e.to_string().as_bytes())?;
        }
        Err(caught) => {
            write_atomic(&dir, "internal_error.txt", caught.report().as_bytes())?;
        }
    }
    // A broken case's recording: the same deterministic run again, observed (before
    // case.json, so an interrupted sweep redoes it).
    if let Some(rrd_dir) = rerun_save.filter(|_| record.broken)
        && let Err(e) = record_case(&scenario, case, rrd_dir)
    {
        write_atomic(&dir, "recording_error.txt", e.as_bytes())?;
    }
    record.wall_s = wall.elapsed().as_secs_f64();
    let json = serde_json::to_string_pretty(&record).unwrap_or_default();
    write_atomic(&dir, "case.json", json.as_bytes())?;
    Ok(record)
}

/// The file a case's recording goes to: `case-<index>-<controller>-<world>.rrd`.
#[must_use]
pub fn recording_name(case: &Case, scenario: &Scenario) -> String {
    let clean = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    format!(
        "case-{:06}-{}-{}.rrd",
        case.index,
        clean(&case.controller.name()),
        clean(&scenario.world.world.name)
    )
}

/// Runs `scenario` again with a recorder saving to `dir` (poses at 30 Hz).
fn record_case(scenario: &Scenario, case: &Case, dir: &Path) -> Result<(), String> {
    use crate::telemetry::{self, RerunRecorder, Sink};
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let file = dir.join(recording_name(case, scenario));
    let rec = telemetry::open(&Sink::Save(file.clone()), &recording_name(case, scenario))
        .map_err(|e| e.to_string())?;
    let mut recorder = RerunRecorder::new(rec, scenario, 30.0).map_err(|e| e.to_string())?;
    let done = crate::sim::guard::catch(|| sim::run_observed(scenario, &mut recorder));
    match done {
        Ok(Ok(r)) => recorder.finish(&r).map_err(|e| e.to_string()),
        Ok(Err(e)) => Err(e.to_string()),
        Err(caught) => Err(caught.report()),
    }
}

/// The `kind` of an outcome (`completed`, `diverged`, …).
#[must_use]
pub fn outcome_kind(o: &Outcome) -> String {
    o.kind().to_owned()
}

/// What a sweep (or a merge) produced.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// The manifest.
    pub manifest: Manifest,
    /// The finished cases, by index.
    pub records: Vec<CaseRecord>,
    /// Cases run now (the rest were finished before: resumed).
    pub ran_now: usize,
    /// Cases of this directory's scope not finished.
    pub missing: usize,
    /// Wall time, s.
    pub wall_s: f64,
    /// The summary text (also in `summary.md`).
    pub summary: String,
}

/// Runs (or resumes) a sweep into `options.out`.
///
/// # Errors
/// [`SweepError`]; a failing case is a result, not an error.
pub fn run(sweep: &Sweep, options: &SweepOptions) -> Result<SweepReport, SweepError> {
    let wall = std::time::Instant::now();
    let out = &options.out;
    std::fs::create_dir_all(out).map_err(|source| OutputError::Io {
        path: out.clone(),
        source,
    })?;
    let manifest = Manifest::of(sweep, options.shard);
    if let Some(old) = Manifest::read(out)? {
        if old.fingerprint != manifest.fingerprint {
            return Err(SweepError::Mismatch(format!(
                "{} holds another sweep or other files ({} \"{}\", this is {} \"{}\"); use another --out",
                out.display(),
                old.fingerprint,
                old.name,
                manifest.fingerprint,
                manifest.name
            )));
        }
        if old.shard != manifest.shard {
            return Err(SweepError::Mismatch(format!(
                "{} holds shard {:?} of this sweep, not {:?}",
                out.display(),
                old.shard,
                manifest.shard
            )));
        }
    }
    let json = serde_json::to_string_pretty(&manifest).unwrap_or_default();
    write_atomic(out, "sweep.json", json.as_bytes())?;

    let scope = sweep.shard(options.shard);
    let todo: Vec<&Case> = scope
        .iter()
        .copied()
        .filter(|c| read_record_of(out, c, &sweep.fingerprint).is_none())
        .collect();
    let bar = if options.progress {
        indicatif::ProgressBar::new(todo.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} cases  {elapsed_precise} (eta {eta})  {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs.max(1))
        .build()
        .map_err(|e| SweepError::Mismatch(format!("thread pool: {e}")))?;
    // Each case's record is on disk once it finishes (`case.json`); only whether it
    // could be written is kept here, so the memory does not grow with the cases run.
    let results: Vec<Result<(), OutputError>> = pool.install(|| {
        todo.par_iter()
            .map(|c| {
                let r = run_case(sweep, c, out, options.series, options.rerun_save.as_deref());
                bar.inc(1);
                r.map(drop)
            })
            .collect()
    });
    bar.finish_and_clear();
    for r in results {
        r?;
    }
    let records: Vec<CaseRecord> = scope
        .iter()
        .filter_map(|c| read_record_of(out, c, &sweep.fingerprint))
        .collect();
    let missing = scope.len() - records.len();
    let summary = write_tables(out, &manifest, &records)?;
    Ok(SweepReport {
        manifest,
        records,
        ran_now: todo.len(),
        missing,
        wall_s: wall.elapsed().as_secs_f64(),
        summary,
    })
}

/// Writes `cases.csv`, `summary.md` and `summary.json` into `out`; returns the summary.
fn write_tables(
    out: &Path,
    manifest: &Manifest,
    records: &[CaseRecord],
) -> Result<String, SweepError> {
    write_atomic_with(out, "cases.csv", |w| {
        summary::write_cases_csv(w, manifest, records)
    })?;
    let s = summary::summarize(manifest, records);
    let json = serde_json::to_string_pretty(&s).unwrap_or_default();
    write_atomic(out, "summary.json", json.as_bytes())?;
    let md = summary::markdown(manifest, &s);
    write_atomic(out, "summary.md", md.as_bytes())?;
    Ok(md)
}

/// Combines shard directories of one sweep into `out`: the finished cases of all, each
/// once (by index), `cases.csv` and the summary over them.
///
/// # Errors
/// [`SweepError::Mismatch`] when the directories hold different sweeps.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<SweepReport, SweepError> {
    let wall = std::time::Instant::now();
    let mut manifest: Option<Manifest> = None;
    let mut by_index: BTreeMap<usize, CaseRecord> = BTreeMap::new();
    for d in dirs {
        let m = Manifest::read(d)?.ok_or_else(|| {
            SweepError::Mismatch(format!(
                "{}: no sweep.json (not a sweep output)",
                d.display()
            ))
        })?;
        if let Some(first) = &manifest
            && first.fingerprint != m.fingerprint
        {
            return Err(SweepError::Mismatch(format!(
                "{} is sweep {} \"{}\", not {} \"{}\"",
                d.display(),
                m.fingerprint,
                m.name,
                first.fingerprint,
                first.name
            )));
        }
        let cases = d.join("cases");
        let entries = std::fs::read_dir(&cases).map_err(|source| OutputError::Io {
            path: cases.clone(),
            source,
        })?;
        let mut indices: Vec<usize> = entries
            .filter_map(Result::ok)
            .filter_map(|e| e.file_name().to_str().and_then(|n| n.parse().ok()))
            .collect();
        indices.sort_unstable();
        for i in indices {
            if let Some(r) = read_record(d, i, &m.fingerprint) {
                by_index.entry(i).or_insert(r);
            }
        }
        manifest.get_or_insert(m);
    }
    let mut manifest =
        manifest.ok_or_else(|| SweepError::Mismatch("no directories to merge".to_owned()))?;
    manifest.shard = None;
    std::fs::create_dir_all(out).map_err(|source| OutputError::Io {
        path: out.to_owned(),
        source,
    })?;
    let json = serde_json::to_string_pretty(&manifest).unwrap_or_default();
    write_atomic(out, "sweep.json", json.as_bytes())?;
    let records: Vec<CaseRecord> = by_index.into_values().collect();
    let summary = write_tables(out, &manifest, &records)?;
    Ok(SweepReport {
        missing: manifest.total_cases.saturating_sub(records.len()),
        manifest,
        records,
        ran_now: 0,
        wall_s: wall.elapsed().as_secs_f64(),
        summary,
    })
}
