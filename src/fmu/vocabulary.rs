//! FMI 2.0's vocabulary as the unit uses it: the status of every call ([`Status`]), a
//! variable's base type and causality, and the unit's variables ([`Variable`]) with
//! where each value lives (a parameter, an input, an output).

/// An FMI status, in the standard's order of severity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// All is well.
    Ok,
    /// Done, with something the master should know (an input clamped to its range).
    Warning,
    /// The step could not be completed and the plant has ended (rollover): outputs
    /// hold the last state; `fmi2Terminated` is true.
    Discard,
    /// The call was refused (bad value, wrong mode); the instance is still usable.
    Error,
    /// The instance cannot go on (a panic inside, caught at the boundary).
    Fatal,
}

/// Base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer`.
    Integer,
}

impl Type {
    /// The standard's name (`Real`, `Integer`).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Real => "Real",
            Self::Integer => "Integer",
        }
    }
}

/// Causality of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set before the plant is built (`variability = "fixed"`).
    Parameter,
    /// Set by the master at any communication point.
    Input,
    /// Read by the master.
    Output,
}

/// Where a variable's value lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Slot {
    Param(Param),
    Input(usize),
    /// Index into the instance's Real outputs.
    Output(usize),
    /// Index into the instance's Integer outputs.
    IntOutput(usize),
}

/// The parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Param {
    X,
    Y,
    Heading,
    TrailerHeading,
    Speed,
    Friction,
    PhysicsHz,
    Seed,
}

/// One variable of the unit (its value reference is its index in
/// [`super::Definition::variables`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name (`series.csv`'s column name where it has one).
    pub name: String,
    /// Base type.
    pub ty: Type,
    /// Causality.
    pub causality: Causality,
    /// Unit (`m`, `rad/s`, `N.m`; empty: dimensionless).
    pub unit: &'static str,
    /// Description.
    pub description: String,
    /// Start value (parameters and inputs).
    pub start: Option<f64>,
    /// Range (parameters and inputs).
    pub range: Option<(f64, f64)>,
    pub(super) slot: Slot,
}

/// The parameters' values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Params {
    pub(super) x_m: f64,
    pub(super) y_m: f64,
    pub(super) heading_rad: f64,
    pub(super) trailer_heading_rad: f64,
    pub(super) speed_mps: f64,
    pub(super) friction: f64,
    pub(super) physics_hz: f64,
    pub(super) seed: i32,
}
