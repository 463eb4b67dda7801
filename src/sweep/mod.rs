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

//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | the run of a sweep (parallel, sharded, resumed) and the merge of shards |
//! | [`load`] | the sweep file, its worlds and vehicles, the fingerprint, the cases |
//! | `case` | one case: its run, files and record |
//! | [`manifest`] | `sweep.json` and the records that make a sweep resumable |
//! | [`parameter`] | the parameters a sweep varies, one table row each |
//! | [`spec`] | the sweep file's format |
//! | [`summary`] | `cases.csv` and the summary per controller and vehicle |

mod case;
pub mod load;
pub mod manifest;
pub mod parameter;
pub mod spec;
pub mod summary;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::files::SpecError;
use crate::sim::report::output::{OutputError, write_atomic, write_atomic_with};
use crate::sim::setup::ScenarioError;
use spec::Parameter;

pub use case::{outcome_kind, recording_name, run_case};
pub use load::{Sweep, derive_seed};
pub use manifest::Manifest;
use manifest::{read_record, read_record_of};

/// A world's error, naming the world file once.
fn scenario_message(file: &Path, source: &ScenarioError) -> String {
    let text = source.to_string();
    if text.contains(&file.display().to_string()) {
        text
    } else {
        format!("{}: {text}", file.display())
    }
}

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
    /// The estimator it runs with.
    pub estimator: crate::sim::setup::EstimatorChoice,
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
    /// Road worlds: lane departures (both sides).
    #[serde(default)]
    pub lane_departures: Option<u64>,
    /// Road worlds: the largest offset from the lane centre, m.
    #[serde(default)]
    pub max_lane_offset_m: Option<f64>,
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
            // A shard as `--shard` names it; a directory without one holds all cases.
            let shard = |s: Option<(usize, usize)>| {
                s.map_or_else(|| "all cases".to_owned(), |(i, n)| format!("shard {i}/{n}"))
            };
            return Err(SweepError::Mismatch(format!(
                "{} holds {} of this sweep, not {}; use another --out",
                out.display(),
                shard(old.shard),
                shard(manifest.shard)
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
