//! The loop: one control period at a time, and the run to its end.
//!
//! | file | what |
//! |---|---|
//! | `period` | the loop (`Loop::step` is the module diagram of [`crate::sim`] in code) and the run to its end |
//! | [`action`] | the step's input port: how an action given from outside meets the controller's command ([`ActionMode`]) |
//! | `measurements` | the readings due at a step, handed to the estimator |
//! | [`stepper`] | the loop stepped from outside, the action on the step's input port ([`Stepper`], [`ActionMode`]) |
//! | [`pace`] | pacing a run to the wall clock |
//! | [`guard`] | the panic boundary: a bug ends a run as `internal_error` |
//!
//! The loop imports the set-up ([`super::setup`]) and the report types
//! ([`super::report`]); neither imports it. Runs are started by the front door,
//! [`super::Run`].

pub mod action;
pub mod guard;
mod measurements;
pub mod pace;
pub(crate) mod period;
pub mod stepper;

pub use action::ActionMode;
pub use pace::Pace;
pub use stepper::{StepState, Stepper};
