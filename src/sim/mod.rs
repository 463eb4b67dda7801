//! The closed loop and its runs, behind one front door ([`Run`]).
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
//! The module has three rooms and a front door; arrows go one way, from the front door
//! down: [`Run`] → [`closed_loop`] → [`report`] → [`setup`].
//!
//! | room | what |
//! |---|---|
//! | [`setup`] | setting a run up: the scenario's files and choices, the design model and reference, the blocks, the registry, the sensor suite |
//! | [`closed_loop`] | the loop: one control period, the run to its end, the stepper, pacing, the panic guard |
//! | [`report`] | what a run reports: the step record, the judge, the metrics, cross-track and lane, rows and series, the outcome, the result, the output files |
//! | `run` | the front door ([`Run`]): every run — the CLI's, sweeps', Python's, ROS 2's, the environments' — starts here |
//! | [`env`](mod@env) | the learning environments' engine: a stepped run with observations and rewards |

pub mod closed_loop;
pub mod env;
pub mod report;
mod run;
pub mod setup;

pub use closed_loop::{ActionMode, StepState, Stepper};
pub use report::{
    Arrived, Caught, Columns, Files, NoObserver, Observer, Observers, Outcome, OutputError,
    PathSummary, Row, RunResult, Summary, Timing, VelocitySummary,
};
pub use run::{Rerun, Run, RunError, run};
pub use setup::{
    Blocks, Choices, ControllerChoice, EstimatorChoice, Mode, Overrides, PlantChoice, Scenario,
    ScenarioError, Setup,
};
