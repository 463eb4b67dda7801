//! Setting a run up: what a run is made of, before its first step.
//!
//! | file | what |
//! |---|---|
//! | [`choices`] | which controller, estimator and plant run, the seed, the external blocks |
//! | [`scenario`] | the vehicle and world files with the choices ([`Scenario`]), and the blocks' configurations they give |
//! | [`design`] | the design model, the reference and the initial states ([`Setup`], for the path or the velocity loop) |
//! | [`blocks`] | the controller, estimator and plant a scenario names ([`Blocks::of`], [`plant_world`]) |
//! | [`registry`] | controllers registered by name (`lib:NAME`) |
//! | [`sensors`] | the world's sensors as a run mounts them ([`sensor_suite`]) |
//! | `observer` | the velocity loop's disturbance observer as the world's sensors give it |
//!
//! Nothing here knows the loop or what a run reports: the loop
//! ([`super::closed_loop`]) and the report types ([`super::report`]) import from here,
//! never the other way.

pub mod blocks;
pub mod choices;
pub mod design;
mod observer;
pub mod registry;
pub mod scenario;
pub mod sensors;

pub(crate) use blocks::build_plant;
pub use blocks::{Blocks, plant_world};
pub use choices::{
    Choices, ControllerChoice, DEFAULT_EXEC_TIMEOUT_S, EstimatorChoice, PlantChoice,
};
pub use design::{Mode, Setup};
pub use scenario::{Overrides, Scenario, ScenarioError, road_file};
pub use sensors::sensor_suite;
