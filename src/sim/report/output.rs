//! Run outputs, written atomically (temporary file + rename) into the run directory:
//! `summary.json` (deterministic), `timing.json` (wall clock), `series.csv`,
//! `scenario.resolved.toml` (enough to rerun: `agvlab run --resolved FILE`).

use std::path::{Path, PathBuf};

use super::outcome::{Caught, Outcome};
use super::result::{RunResult, Summary};
use super::series;
use super::velocity;
use crate::sim::setup::Scenario;

/// Why outputs could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file system error, with the path.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Serialization failed (a bug, reported rather than hidden).
    #[error("cannot serialize {what}: {reason}")]
    Serialize {
        /// Which file.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

/// Writes `contents` to `dir/name` atomically.
///
/// # Errors
/// [`OutputError::Io`].
pub fn write_atomic(dir: &Path, name: &str, contents: &[u8]) -> Result<(), OutputError> {
    write_atomic_with(dir, name, |w| w.write_all(contents))
}

/// Writes `dir/name` atomically from `write`, which streams the contents into a
/// buffered temporary file (so a large file is never held in memory whole); the file
/// appears under its name only once complete.
///
/// # Errors
/// [`OutputError::Io`].
pub fn write_atomic_with(
    dir: &Path,
    name: &str,
    write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp"));
    let io = |p: &Path| {
        let p = p.to_owned();
        move |source| OutputError::Io { path: p, source }
    };
    let f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    let mut w = std::io::BufWriter::new(f);
    write(&mut w).map_err(io(&tmp))?;
    let f = w.into_inner().map_err(|e| io(&tmp)(e.into_error()))?;
    f.sync_all().map_err(io(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, &path).map_err(io(&path))
}

/// The series as CSV, as [`RunResult::columns`] gives it: for a path run `t_s`, then
/// `truth_*`, `ref_*`, `est_*` per design state, `u_*` per input, then the blocks'
/// diagnostics (H∞: `lyapunov_v`, `riccati_residual`); for a velocity run the
/// columns of [`super::velocity`]. Numbers use Rust's shortest round-trip digits, so
/// equal runs give equal bytes.
#[must_use]
pub fn series_csv(result: &RunResult) -> String {
    let c = result.columns();
    let number: fn(f64) -> String = match result.summary {
        Summary::Path(_) => series::number,
        Summary::Velocity(_) => velocity::number,
    };
    let mut out = c.names.join(",");
    out.push('\n');
    for row in c.data.chunks(c.names.len().max(1)).take(c.rows) {
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            out.push_str(&number(*v));
        }
        out.push('\n');
    }
    out
}

/// Which of a run's files [`write_run_with`] writes beside `summary.json`,
/// `scenario.resolved.toml` and `internal_error.txt` (when there is one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Files {
    /// `series.csv`.
    pub series: bool,
    /// `timing.json`.
    pub timing: bool,
}

impl Files {
    /// Every file of a run directory (`agvlab run`'s).
    pub const ALL: Self = Self {
        series: true,
        timing: true,
    };
}

/// Writes all outputs of a run into `dir` (created if missing), in either mode.
///
/// # Errors
/// [`OutputError`].
pub fn write_run(dir: &Path, scenario: &Scenario, result: &RunResult) -> Result<(), OutputError> {
    write_run_with(dir, scenario, result, Files::ALL)
}

/// [`write_run`] of the chosen `files` (a sweep's case keeps its series only when
/// asked, and its wall time in `case.json`). `summary.json` is written last, so a run
/// directory with one is complete.
///
/// # Errors
/// [`OutputError`].
pub fn write_run_with(
    dir: &Path,
    scenario: &Scenario,
    result: &RunResult,
    files: Files,
) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let ser = |what, r: Result<String, String>| {
        r.map_err(|reason| OutputError::Serialize { what, reason })
    };
    let summary = ser(
        "summary.json",
        serde_json::to_string_pretty(&result.summary).map_err(|e| e.to_string()),
    )?;
    let resolved = ser(
        "scenario.resolved.toml",
        toml::to_string(scenario).map_err(|e| e.to_string()),
    )?;
    write_atomic(dir, "scenario.resolved.toml", resolved.as_bytes())?;
    match &result.streamed {
        // Streamed by the loop into its temporary file: now it takes its name (or
        // goes, when the series is not kept).
        Some(series) if files.series => {
            let path = dir.join("series.csv");
            if let Some(e) = &series.error {
                return Err(OutputError::Io {
                    path,
                    source: std::io::Error::other(e.clone()),
                });
            }
            std::fs::rename(&series.tmp, &path).map_err(|source| OutputError::Io {
                path: path.clone(),
                source,
            })?;
        }
        Some(series) => {
            let _ = std::fs::remove_file(&series.tmp);
        }
        None if files.series => {
            write_atomic(dir, "series.csv", series_csv(result).as_bytes())?;
        }
        None => {}
    }
    if files.timing {
        let timing = ser(
            "timing.json",
            serde_json::to_string_pretty(&result.timing).map_err(|e| e.to_string()),
        )?;
        write_atomic(dir, "timing.json", (timing + "\n").as_bytes())?;
    }
    if let Some(c) = &result.internal_error {
        write_atomic(dir, "internal_error.txt", c.report().as_bytes())?;
    }
    if files.series
        && let Some(track) = &scenario.road
    {
        write_atomic(dir, "lanes.csv", lanes_csv(track).as_bytes())?;
    }
    write_atomic(dir, "summary.json", (summary + "\n").as_bytes())
}

/// `lanes.csv` of a road world: the driven lane's edges and the roads' outer edges
/// along the route every metre (`line` = `lane_left`, `lane_right`, `road_left`,
/// `road_right`, left and right of the direction of travel), for `agvlab plot`.
#[must_use]
pub fn lanes_csv(track: &crate::road::RoadTrack) -> String {
    use std::fmt::Write as _;
    let mut out = String::from("line,x_m,y_m\n");
    let names = ["lane_left", "lane_right", "road_left", "road_right"];
    for (name, line) in names.iter().zip(track.edges(1.0)) {
        for p in line {
            let _ = writeln!(out, "{name},{},{}", p[0], p[1]);
        }
    }
    out
}

/// Writes what is known of a run that panicked before its loop could report (while
/// being set up, or while writing): `scenario.resolved.toml`, `summary.json` with the
/// outcome `internal_error`, and `internal_error.txt` with the backtrace.
///
/// # Errors
/// [`OutputError`].
pub fn write_internal_error(
    dir: &Path,
    scenario: &Scenario,
    caught: &Caught,
) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let resolved = toml::to_string(scenario).unwrap_or_default();
    write_atomic(dir, "scenario.resolved.toml", resolved.as_bytes())?;
    write_atomic(dir, "internal_error.txt", caught.report().as_bytes())?;
    let summary = serde_json::json!({
        "vehicle": scenario.vehicle.vehicle.name,
        "vehicle_kind": scenario.vehicle.vehicle.kind.as_str(),
        "world": scenario.world.world.name,
        "controller": scenario.run.controller.as_str(),
        "estimator": scenario.run.estimator.as_str(),
        "plant": scenario.run.plant.as_str(),
        "seed": scenario.run.seed,
        "outcome": Outcome::InternalError { t_s: 0.0, message: caught.message.clone() },
    });
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    write_atomic(dir, "summary.json", (text + "\n").as_bytes())
}
