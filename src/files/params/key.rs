//! The vocabulary of the registry: which file a key belongs to ([`FileKind`]), what
//! values it admits ([`Rule`]), one documented key ([`Param`]), and the bounds of a
//! run that the duration ranges of every file share.

/// Which kind of file a key belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// `vehicles/*.toml`.
    Vehicle,
    /// `worlds/*.toml`.
    World,
    /// `worlds/sweeps/*.toml`.
    Sweep,
}

/// What values a key admits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// A number in `[lo, hi]`.
    Range(f64, f64),
    /// A list whose every entry is in `[lo, hi]`; the text says its length.
    List(f64, f64, &'static str),
    /// A non-numeric value; the text says which.
    Text(&'static str),
}

/// One documented key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// The file kind.
    pub file: FileKind,
    /// Table path without indices (`chassis`, `sensors`, `ground.patches`).
    pub table: &'static str,
    /// Key (`mass_kg`).
    pub key: &'static str,
    /// Admissible values.
    pub rule: Rule,
    /// What it is (the docs' text, Markdown).
    pub doc: &'static str,
}

/// One table entry (the tables' shorthand).
pub(super) const fn p(
    file: FileKind,
    table: &'static str,
    key: &'static str,
    rule: Rule,
    doc: &'static str,
) -> Param {
    Param {
        file,
        table,
        key,
        rule,
        doc,
    }
}

/// Largest duration of a run, s.
pub const MAX_DURATION_S: f64 = 3600.0;
/// Largest number of control steps of a run (series rows: memory).
pub const MAX_CONTROL_STEPS: f64 = 1e6;
/// Largest number of physics steps of a run (time).
pub const MAX_PHYSICS_STEPS: f64 = 1e8;
