//! The closed loop and its runs.
//!
//! ```text
//!              x_d, u_d                    u (applied)
//!  Reference ───────────► Controller ──► Actuators ──┬──────────► Plant
//!                             ▲                      │              │ truth
//!                          x̂  │                      ▼ u            ▼
//!                          Estimator ◄──────── y ───────────── Sensors
//!                             │
//!                      step record ─► recorders: judge · metrics · cross-track · rows · observer
//! ```
//!
//! At each control instant `t_k`: the sensors due at `k` read the plant's truth and the
//! estimator corrects with them; the controller maps `(x̂, x_d, u_d)` to a command; the
//! actuators apply their rate and box limits; the recorders tap the step; the plant
//! advances over the control period at the physics rate with the applied input held;
//! the estimator predicts to `t_{k+1}` with that input (the `u → estimator` edge). The
//! estimator never sees the truth.
//!
//! Where each part lives:
//!
//! | file | what |
//! |---|---|
//! | `closed_loop` | the loop: one control period (`Loop::step`) and the run to its end |
//! | [`blocks`] | the controller, estimator and plant a scenario names ([`Blocks::of`]) |
//! | `measurements` | the readings due at a step, handed to the estimator |
//! | `record` | what recorders see of a step; the solve statistics |
//! | [`judge`], [`metrics`], [`cross_track`], [`lane`], `series`, [`observer`] | the recorders: failure checks, the summary's accumulators, the cross-track distance, a road world's lane position and departures, the rows, telemetry |
//! | [`outcome`], [`result`] | how a run ended; what it produced, in either mode (one [`RunResult`]) |
//! | [`scenario`] | a scenario's files and choices, and the design model, reference and plant coordinates they give ([`scenario::Setup`]) |
//! | [`stepper`] | the loop stepped from outside (Gymnasium, agents) |
//! | [`velocity`] | the §8.5 velocity loop's metrics and series |
//! | [`output`] | the run directory's files, written atomically |
//! | [`guard`] | the panic boundary: a bug ends a run as `internal_error` |
//! | [`registry`] | controllers registered by name (`lib:NAME`) |

pub mod blocks;
mod closed_loop;
pub mod cross_track;
pub mod env;
pub mod guard;
pub mod judge;
pub mod lane;
mod measurements;
pub mod metrics;
pub mod observer;
pub mod outcome;
pub mod output;
mod record;
pub mod registry;
pub mod result;
pub mod scenario;
mod series;
pub mod stepper;
pub mod velocity;

pub use blocks::Blocks;
pub use judge::NEES_LIMIT;
pub use measurements::sensor_suite;
pub use observer::{Arrived, NoObserver, Observer};
pub use outcome::Outcome;
pub use result::{Columns, Row, RunResult, Summary};
pub use series::{StreamedSeries, tmp_path as series_tmp_path};
pub use stepper::{Drive, External, StepState, Stepper};

use closed_loop::{Loop, drive};
use result::{Trace, finish};
use scenario::{Scenario, ScenarioError, Setup};
use series::Rows;

/// Runs a scenario, in the loop its controller runs in ([`Setup::of`]: the path loop,
/// or the §8.5 velocity loop for flatness control).
///
/// # Errors
/// [`ScenarioError::Unavailable`] when the vehicle's tuning does not fit its design
/// model, or flatness control is asked of a vehicle or reference it is not defined
/// for (validated files never do the first).
pub fn run(scenario: &Scenario) -> Result<RunResult, ScenarioError> {
    run_observed(scenario, &mut NoObserver)
}

/// Runs a scenario with `observer` watching every control step.
///
/// # Errors
/// As [`run`].
pub fn run_observed(
    scenario: &Scenario,
    observer: &mut dyn Observer,
) -> Result<RunResult, ScenarioError> {
    let setup = Setup::of(scenario)?;
    let blocks = Blocks::of(scenario, &setup)?;
    let trace = run_loop(scenario, setup, blocks, None, observer);
    Ok(finish(scenario, trace))
}

/// [`run`] with the series streamed to a temporary file in `dir` (created if missing)
/// as the loop runs, rather than held: memory does not grow with the run's duration.
/// [`output::write_run`] into the same `dir` gives it its name; the bytes are those of
/// [`run`]'s `series.csv`. (A velocity run holds its rows: its disturbance columns
/// are measured from the whole run once it ended.)
///
/// # Errors
/// As [`run`]. A directory or file that cannot be written is reported by
/// [`output::write_run`].
pub fn run_streamed(
    scenario: &Scenario,
    dir: &std::path::Path,
) -> Result<RunResult, ScenarioError> {
    let setup = Setup::of(scenario)?;
    let blocks = Blocks::of(scenario, &setup)?;
    let streams = setup.mode() == scenario::Mode::Path;
    let mut l = Loop::new(scenario, setup, blocks, None);
    if streams {
        l.rows = Rows::Streamed(Box::new(series::Stream::create(dir)));
    }
    Ok(finish(scenario, drive(l, &mut NoObserver)))
}

/// Runs a scenario with your own controller and estimator (see [`Blocks`]): the plant,
/// sensors, actuators, reference, metrics and outputs are the scenario's, as for
/// `agvlab run`. The loop is the scenario's ([`Setup::of`]); in the velocity loop
/// the design state is `[V_x, V_y, r]`, the input `[T, δ]`, the reference the flat
/// setpoints' (with `u_d = 0`), and the estimator's diagnostics `f_a_est`, `f_b_est`
/// are the `f̂` columns (NaN without them).
///
/// # Errors
/// As [`run`].
pub fn run_blocks(
    scenario: &Scenario,
    blocks: Blocks,
    observer: &mut dyn Observer,
) -> Result<RunResult, ScenarioError> {
    let setup = Setup::of(scenario)?;
    let trace = run_loop(scenario, setup, blocks, None, observer);
    Ok(finish(scenario, trace))
}

/// [`run_blocks`] on your own truth plant: any [`crate::plant::Plant`] (another
/// simulator, a hardware-in-the-loop bridge, a variant of a shipped one). It must start
/// at [`Setup::x0_truth`] of `Setup::of(scenario)` in plant coordinates (car and 4WS:
/// `[X, Y, V_x, V_y, ψ, r]`; truck: the raw model's `[x_t, y_t, θ, x_i, y_i, ψ]`) and
/// is stepped at the world's physics rate with the applied input held over each
/// control period; the sensors read its `truth()`, the model–plant gap uses its
/// `derivative`, and `summary.json` names it.
///
/// # Errors
/// As [`run`].
pub fn run_on_plant(
    scenario: &Scenario,
    blocks: Blocks,
    plant: Box<dyn crate::plant::Plant>,
    observer: &mut dyn Observer,
) -> Result<RunResult, ScenarioError> {
    let setup = Setup::of(scenario)?;
    let trace = run_loop(scenario, setup, blocks, Some(plant), observer);
    Ok(finish(scenario, trace))
}

/// The loop of every mode, built and run to its end: what differs (the design model,
/// the reference, the blocks) is in `setup` and `blocks`; what a mode reports is built
/// from the trace.
pub(crate) fn run_loop(
    scenario: &Scenario,
    setup: Setup,
    blocks: Blocks,
    plant: Option<Box<dyn crate::plant::Plant>>,
    observer: &mut dyn Observer,
) -> Trace {
    drive(Loop::new(scenario, setup, blocks, plant), observer)
}
