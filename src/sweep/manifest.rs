//! The sweep's manifest (`sweep.json`) and the case records on disk that make a sweep
//! resumable: a case whose `case.json` carries the sweep's fingerprint (and is the
//! record of the same controller, seed and parameters) is finished.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::load::Sweep;
use super::spec;
use super::{Case, CaseRecord, SweepError};
use crate::sim::report::output::OutputError;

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
    pub(super) fn of(sweep: &Sweep, shard: Option<(usize, usize)>) -> Self {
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

    pub(super) fn read(dir: &Path) -> Result<Option<Self>, SweepError> {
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

pub(super) fn case_dir(out: &Path, index: usize) -> PathBuf {
    out.join("cases").join(format!("{index:06}"))
}

/// Reads a finished case's record, if there is one with `fingerprint`.
pub(super) fn read_record(out: &Path, index: usize, fingerprint: &str) -> Option<CaseRecord> {
    let text = std::fs::read_to_string(case_dir(out, index).join("case.json")).ok()?;
    let r: CaseRecord = serde_json::from_str(&text).ok()?;
    (r.fingerprint == fingerprint && r.index == index).then_some(r)
}

/// [`read_record`], and only if it is the record of `case` (same controller, seed and
/// parameters: a stale directory never stands in for another case).
pub(super) fn read_record_of(out: &Path, case: &Case, fingerprint: &str) -> Option<CaseRecord> {
    let r = read_record(out, case.index, fingerprint)?;
    let params: BTreeMap<String, f64> = case
        .params
        .iter()
        .map(|(p, v)| (p.name().to_owned(), *v))
        .collect();
    (r.controller == case.controller.name() && r.seed == case.seed && r.params == params)
        .then_some(r)
}
