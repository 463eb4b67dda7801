//! What a run reports: what the recorders see of a step, the recorders themselves, how
//! the run ended, and what it produced.
//!
//! | file | what |
//! |---|---|
//! | `record` | what recorders see of a step (`StepRecord`); the solve statistics |
//! | [`judge`] | the failure checks: divergence, stuck, estimator consistency, Riccati feasibility |
//! | [`metrics`] | the path summary's accumulators ([`PathSummary`], [`Timing`]) |
//! | [`cross_track`], [`lane`] | the cross-track distance; a road world's lane position and departures |
//! | [`rows`], [`series`] | one row per step and the series as columns; rows held or streamed to `series.csv` |
//! | [`observer`] | the telemetry tap ([`Observer`]) and the readings it is shown |
//! | [`outcome`] | how a run ended ([`Outcome`]), a caught panic ([`Caught`]) |
//! | `trace`, [`result`], [`velocity`] | what the loop left when it ended; the run's result in either mode ([`RunResult`]); the §8.5 velocity loop's summary and series |
//! | [`output`] | the run directory's files, written atomically |
//!
//! These know the scenario ([`super::setup`]) and nothing of the loop: the loop
//! ([`super::closed_loop`]) fills them.

pub mod cross_track;
pub mod judge;
pub mod lane;
pub mod metrics;
pub mod observer;
pub mod outcome;
pub mod output;
pub(crate) mod record;
pub mod result;
pub mod rows;
pub mod series;
pub(crate) mod trace;
pub mod velocity;

pub use metrics::{PathSummary, Timing};
pub use observer::{Arrived, NoObserver, Observer, Observers};
pub use outcome::{Caught, Outcome};
pub use output::{Files, OutputError, write_run, write_run_with};
pub use result::{RunResult, Summary};
pub use rows::{Columns, Row};
pub use series::StreamedSeries;
pub use velocity::VelocitySummary;
