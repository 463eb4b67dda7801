//! What the loop produced when it ended ([`Trace`]), before a mode's summary is made of
//! it ([`super::result`]).

use std::time::Instant;

use super::lane::LaneSummary;
use super::metrics::Metrics;
use super::outcome::{Caught, Outcome};
use super::rows::Row;
use super::series::StreamedSeries;
use crate::sim::setup::{Blocks, Setup};

/// What the loop produced, before a mode's summary (the path loop's
/// metrics, the velocity loop's [`super::velocity`] ones).
pub(crate) struct Trace {
    /// The rows (when streamed, the last).
    pub(crate) rows: Vec<Row>,
    /// The streamed series, if the rows were streamed.
    pub(crate) streamed: Option<StreamedSeries>,
    /// Cross-track RMS of the truth from the reference path (path loops; NaN else).
    pub(crate) cross_track: f64,
    /// A road world's lane figures and the largest offset from the lane centre.
    pub(crate) lanes: Option<(LaneSummary, f64)>,
    /// How the run ended (after the judge's verdict).
    pub(crate) outcome: Outcome,
    /// The in-loop accumulators.
    pub(crate) metrics: Metrics,
    /// Wall-clock time of each controller step, s.
    pub(crate) solve_times: Vec<f64>,
    /// Control steps where the controller clipped its command.
    pub(crate) saturated_steps: u64,
    /// The caught panic of an `internal_error` outcome.
    pub(crate) internal_error: Option<Caught>,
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
