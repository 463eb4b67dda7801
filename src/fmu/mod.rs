//! The truth plant as an FMI 2.0 co-simulation unit (a Functional Mock-up Unit), for
//! masters in other tools: FMPy, Simulink's FMU Import block, OpenModelica and
//! OMSimulator, libcosim.
//!
//! | file | what |
//! |---|---|
//! | [`vocabulary`] | FMI's vocabulary as the unit uses it: statuses, base types, causalities, the variables and where each value lives |
//! | [`definition`] | what a unit is: the vehicle and world files it was made of, its variables and their defaults, its GUID, the plant it builds |
//! | [`variables`] | the unit's variables: parameters, inputs, outputs, each with its unit, description, start and range |
//! | [`instance`] | an instance's state machine: parameters, inputs, `doStep` over whole physics steps, outputs, sensors, saved states, every message for the master's logger |
//! | [`description`] | `modelDescription.xml` of a definition |
//! | [`package`] | the `.fmu` archive: the description, the shared library, the files under `resources/` |
//!
//! The C functions of the standard (`fmi2Instantiate`, `fmi2DoStep`, …) are the
//! `agvlab-fmu` crate (`fmu/` beside this one, a `cdylib`): each is a thin shell over
//! [`Instance`] that checks its pointers, catches any panic, and passes the
//! instance's messages to the master's logger. This crate has no `unsafe` code.

pub mod definition;
pub mod description;
pub mod instance;
pub mod package;
pub mod variables;
pub mod vocabulary;

pub use definition::{Definition, DefinitionError, UnitFile, UnitHeader, unit_scenario};
pub use instance::Instance;
pub use vocabulary::{Causality, Status, Type, Variable};

/// The model identifier of every agvlab FMU: the shared library is
/// `binaries/<platform>/agvlab.<so|dylib|dll>`.
pub const MODEL_IDENTIFIER: &str = "agvlab";

/// The resources file that defines the unit.
pub const UNIT_FILE: &str = "agvlab-unit.toml";
