//! What a run produces, in either mode: its rows ([`Row`]), its summary ([`Summary`]:
//! what the path loop or the §8.5 velocity loop measures), its series as columns
//! ([`Columns`]), all in one [`RunResult`], made from the loop's trace.

use serde::Serialize;

use super::metrics::{PathSummary, Timing};
use super::outcome::{Caught, Outcome};
use super::rows::{Columns, Row, path_columns};
use super::series::StreamedSeries;
use super::trace::Trace;
use super::velocity::{self, VelocitySummary};
use crate::model::DynamicModel;
use crate::sim::setup::{Mode, Scenario};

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
    /// The series streamed to disk as the loop ran (a [`crate::sim::Run`] with an output
    /// directory and nothing that holds the rows), to be renamed `series.csv` by
    /// [`super::output::write_run`].
    pub streamed: Option<StreamedSeries>,
    /// Wall-clock time of each controller step, s (telemetry; not in the deterministic
    /// outputs).
    pub solve_times_s: Vec<f64>,
    /// The caught panic of an `internal_error` outcome (`internal_error.txt`).
    pub internal_error: Option<Caught>,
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
            Summary::Path(_) => path_columns(
                &self.rows,
                &self.state_names,
                &self.input_names,
                &self.diagnostic_names,
            ),
            Summary::Velocity(_) => {
                velocity::columns(&self.rows, &self.diagnostic_names, &self.disturbance_truth)
            }
        }
    }
}

/// The loop's trace made into a run's result: the summary of the mode the loop ran in,
/// the names of the series' columns, and the timing.
pub(crate) fn finish(scenario: &Scenario, trace: Trace) -> RunResult {
    let (summary, disturbance_truth) = match trace.setup.mode() {
        Mode::Path => (
            Summary::Path(Box::new(path_summary(scenario, &trace))),
            Vec::new(),
        ),
        Mode::Velocity => {
            let (summary, f_true) = velocity::summary(scenario, &trace);
            (Summary::Velocity(Box::new(summary)), f_true)
        }
    };
    let design = trace.setup.design;
    let names = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
    RunResult {
        summary,
        timing: Timing::new(trace.wall.elapsed().as_secs_f64(), &trace.solve_times),
        state_names: names(design.state_names()),
        input_names: names(design.input_names()),
        diagnostic_names: trace.diagnostic_names,
        angle_states: design.angle_states().to_vec(),
        rows: trace.rows,
        streamed: trace.streamed,
        solve_times_s: trace.solve_times,
        internal_error: trace.internal_error,
        disturbance_truth,
    }
}

/// The path loop's summary from its trace: Tables 8.1–8.4 metrics, the H∞ inequality,
/// Riccati statistics, estimation RMSE, cross-track and lane figures.
fn path_summary(scenario: &Scenario, trace: &Trace) -> PathSummary {
    let design = trace.setup.design;
    let names = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
    let sim_s = trace.rows.last().map_or(0.0, |r| r.t_s);
    let mut summary = trace.metrics.summary(
        scenario,
        &trace.plant,
        trace.outcome.clone(),
        sim_s,
        trace.blocks.controller.as_ref(),
        trace.blocks.estimator.as_ref(),
        &names(design.state_names()),
        &names(design.input_names()),
    );
    summary.cross_track_rmse_m = trace.cross_track;
    if let Some((lane, max_offset)) = trace.lanes {
        summary.lane_departures = Some(lane.left.count + lane.right.count);
        summary.max_lane_offset_m = Some(max_offset);
        summary.lane = Some(lane);
    }
    summary
}
