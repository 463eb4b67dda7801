//! What a run produces, in either mode: its rows ([`Row`]), its summary ([`Summary`]:
//! what the path loop or the §8.5 velocity loop measures), its series as columns
//! ([`Columns`]), all in one [`RunResult`]; and the loop's trace before the summary.

use std::time::Instant;

use nalgebra::DVector;
use serde::Serialize;

use super::blocks::Blocks;
use super::guard;
use super::metrics::{Metrics, PathSummary, Timing};
use super::outcome::Outcome;
use super::scenario::{Mode, Scenario, Setup};
use super::series::StreamedSeries;
use super::velocity::VelocitySummary;
use crate::model::DynamicModel;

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

/// `summary.json`: what the run's mode measures (written as the variant's fields alone).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Summary {
    /// A path run: Tables 8.1–8.4's errors, the H∞ inequality, Riccati and estimation
    /// figures, the cross-track distance.
    Path(Box<PathSummary>),
    /// A velocity run (§8.5): the velocity errors and the lumped disturbances against
    /// the observer's estimates.
    Velocity(Box<VelocitySummary>),
}

impl Summary {
    /// How the run ended.
    #[must_use]
    pub fn outcome(&self) -> &Outcome {
        match self {
            Self::Path(s) => &s.outcome,
            Self::Velocity(s) => &s.outcome,
        }
    }

    /// Simulated time reached, s.
    #[must_use]
    pub fn sim_s(&self) -> f64 {
        match self {
            Self::Path(s) => s.sim_s,
            Self::Velocity(s) => s.sim_s,
        }
    }

    /// The legal values that make the run less than it seems.
    #[must_use]
    pub fn warnings(&self) -> &[String] {
        match self {
            Self::Path(s) => &s.warnings,
            Self::Velocity(s) => &s.warnings,
        }
    }

    /// The path run's summary (`None` for a velocity run).
    #[must_use]
    pub fn path(&self) -> Option<&PathSummary> {
        match self {
            Self::Path(s) => Some(s),
            Self::Velocity(_) => None,
        }
    }

    /// The velocity run's summary (`None` for a path run).
    #[must_use]
    pub fn velocity(&self) -> Option<&VelocitySummary> {
        match self {
            Self::Velocity(s) => Some(s),
            Self::Path(_) => None,
        }
    }
}

/// The series as named columns, row-major: what `series.csv` holds, as numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Column names (`t_s`, `truth_*`, …), as the file's header.
    pub names: Vec<String>,
    /// The values, row after row (`rows × names.len()`).
    pub data: Vec<f64>,
    /// Rows.
    pub rows: usize,
}

impl Columns {
    /// The column named `name`, if there is one.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.names.iter().position(|n| n == name)?;
        let w = self.names.len();
        Some((0..self.rows).map(|r| self.data[r * w + c]).collect())
    }
}

/// Everything a run produced, in either mode.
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
    /// The series streamed to disk as the loop ran ([`super::run_streamed`]), to be renamed
    /// `series.csv` by [`super::output::write_run`].
    pub streamed: Option<StreamedSeries>,
    /// Wall-clock time of each controller step, s (telemetry; not in the deterministic
    /// outputs).
    pub solve_times_s: Vec<f64>,
    /// The caught panic of an `internal_error` outcome (`internal_error.txt`).
    pub internal_error: Option<guard::Caught>,
    /// The true lumped disturbances `[f_a, f_b]` of a velocity run, one per row (NaN at
    /// the ends), measured from the plant after the run; empty for a path run.
    pub disturbance_truth: Vec<[f64; 2]>,
}

impl RunResult {
    /// The series as columns (the rows held: a streamed run holds only its last, and
    /// its series is the file).
    #[must_use]
    pub fn columns(&self) -> Columns {
        match &self.summary {
            Summary::Path(_) => super::output::path_columns(self),
            Summary::Velocity(_) => super::velocity::columns(self),
        }
    }
}

/// The loop's trace made into a run's result, by the mode the loop ran in.
pub(crate) fn finish(scenario: &Scenario, trace: Trace) -> RunResult {
    match trace.setup.mode() {
        Mode::Path => finish_path(scenario, trace),
        Mode::Velocity => super::velocity::finish(scenario, trace),
    }
}

/// What the loop produced, before a mode's summary (the path loop's
/// [`finish_path`], the velocity loop's [`super::velocity`] metrics).
pub(crate) struct Trace {
    /// The rows (when streamed, the last).
    pub(crate) rows: Vec<Row>,
    /// The streamed series, if the rows were streamed.
    pub(crate) streamed: Option<StreamedSeries>,
    /// Cross-track RMS of the truth from the reference path (path loops; NaN else).
    pub(crate) cross_track: f64,
    /// A road world's lane figures and the largest offset from the lane centre.
    pub(crate) lanes: Option<(super::lane::LaneSummary, f64)>,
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
    /// The vehicle as one rigid body at each row, `[V_x, V_y, r]` from its momentum
    /// (the velocity loop on a plant of several bodies; empty else).
    pub(crate) rigid: Vec<[f64; 3]>,
    /// When the run started.
    pub(crate) wall: Instant,
    /// The models and reference the loop ran on.
    pub(crate) setup: Setup,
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
    if let Some((lane, max_offset)) = trace.lanes {
        summary.lane_departures = Some(lane.left.count + lane.right.count);
        summary.max_lane_offset_m = Some(max_offset);
        summary.lane = Some(lane);
    }
    let timing = Timing::new(trace.wall.elapsed().as_secs_f64(), &trace.solve_times);
    RunResult {
        summary: Summary::Path(Box::new(summary)),
        timing,
        state_names,
        input_names,
        diagnostic_names: trace.diagnostic_names,
        angle_states: design.angle_states().to_vec(),
        rows,
        streamed: trace.streamed,
        solve_times_s: trace.solve_times,
        internal_error: trace.internal_error,
        disturbance_truth: Vec::new(),
    }
}
