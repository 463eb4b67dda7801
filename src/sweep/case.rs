//! One case of a sweep: its scenario run behind the panic boundary, its record
//! (`case.json`, written last: the case's completion marker) and files, and the
//! recording of a broken case.

use std::path::Path;

use super::load::Sweep;
use super::manifest::case_dir;
use super::spec;
use super::{Case, CaseRecord, SeriesPolicy};
use crate::sim::report::output::{Files, OutputError, write_atomic};
use crate::sim::setup::Scenario;
use crate::sim::{self, Outcome};

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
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
    let ran = crate::sim::closed_loop::guard::catch(|| sim::run(&scenario));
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
                    record.lane_departures = s.lane_departures;
                    record.max_lane_offset_m = s.max_lane_offset_m.and_then(finite);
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
                    record.broken = match h.break_on {
                        spec::BreakOn::Position => {
                            record.rmse_pos_m.is_none_or(|e| e > h.rmse_threshold_m)
                        }
                        spec::BreakOn::CrossTrack => {
                            record.cross_track_m.is_none_or(|e| e > h.rmse_threshold_m)
                        }
                        // A road world breaks when it leaves its lane (the threshold
                        // does not apply); any other world by its cross-track error.
                        spec::BreakOn::Lane => match record.lane_departures {
                            Some(n) => n > 0,
                            None => record.cross_track_m.is_none_or(|e| e > h.rmse_threshold_m),
                        },
                    };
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
            crate::sim::report::output::write_run_with(&dir, &scenario, &r, files)?;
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
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let name = recording_name(case, scenario);
    let rerun = sim::Rerun {
        sink: crate::telemetry::Sink::Save(dir.join(&name)),
        poses_hz: 30.0,
        name: Some(name),
    };
    match crate::sim::closed_loop::guard::catch(|| sim::Run::new(scenario).rerun(rerun).go()) {
        Ok(Ok(_)) => Ok(()),
        Ok(Err(e)) => Err(e.to_string()),
        Err(caught) => Err(caught.report()),
    }
}

/// The `kind` of an outcome (`completed`, `diverged`, …).
#[must_use]
pub fn outcome_kind(o: &Outcome) -> String {
    o.kind().to_owned()
}
