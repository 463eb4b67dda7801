//! The documented keys of every input file with their physical ranges: one registry
//! that the validators check against ([`super::Check::range`]) and the book's file
//! tables are generated from ([`markdown`]; a test keeps the two identical).
//!
//! A range is what the physics of a ground vehicle admits, with margin, not what the
//! shipped files use: a value outside it is a typing error or a unit error (a truck of
//! 10⁹ kg, a wheelbase of 10⁹ m), and is rejected with the range in the message.
//! Values inside a range can still make a run meaningless in combination (an H∞ filter
//! θ above the filter's bound, a physics rate too slow for the tire); those are
//! *warnings* ([`crate::sim::setup::Scenario::warnings`]), on stderr and in
//! `summary.json`.
//!
//! The tables are one file per kind of file (`vehicle`, `world`, `world_sensors`,
//! `world_plant`, `sweep`), written in the vocabulary of `key`; this file chains them
//! into [`PARAMS`] and holds the look-up, the number format and the Markdown.

mod key;
mod sweep;
mod vehicle;
mod world;
mod world_plant;
mod world_sensors;

use std::fmt::Write as _;

pub use key::{FileKind, MAX_CONTROL_STEPS, MAX_DURATION_S, MAX_PHYSICS_STEPS, Param, Rule};

/// Every documented key, in the docs' order: the vehicle file's, the world file's (the
/// run, the sensors, the plant), the sweep file's.
pub const PARAMS: &[Param] = &chain::<TABLES_LEN>(TABLES);

/// The tables in the docs' order.
const TABLES: &[&[Param]] = &[
    vehicle::KEYS,
    world::KEYS,
    world_sensors::KEYS,
    world_plant::KEYS,
    sweep::KEYS,
];

/// How many keys the tables hold together.
const TABLES_LEN: usize = {
    let mut n = 0;
    let mut i = 0;
    while i < TABLES.len() {
        n += TABLES[i].len();
        i += 1;
    }
    n
};

/// The tables one after the other, as one array of `N` keys (at compile time).
const fn chain<const N: usize>(tables: &[&[Param]]) -> [Param; N] {
    let mut out = [tables[0][0]; N];
    let mut k = 0;
    let mut i = 0;
    while i < tables.len() {
        let mut j = 0;
        while j < tables[i].len() {
            out[k] = tables[i][j];
            k += 1;
            j += 1;
        }
        i += 1;
    }
    assert!(k == N, "N must be the tables' total length");
    out
}

/// Strips `[n]` indices from a table or key path (`sensors[2]` → `sensors`).
fn strip_indices(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut depth = 0usize;
    for ch in s.chars() {
        match ch {
            '[' => depth += 1,
            ']' => depth = depth.saturating_sub(1),
            _ if depth == 0 => out.push(ch),
            _ => {}
        }
    }
    out
}

/// The registered key `table.key` (indices ignored), if any.
#[must_use]
pub fn lookup(table: &str, key: &str) -> Option<&'static Param> {
    let (t, k) = (strip_indices(table), strip_indices(key));
    PARAMS.iter().find(|p| p.table == t && p.key == k)
}

/// A number as the docs and error messages show it (`60000`, `1e-12`, `3.1416`).
#[must_use]
pub fn show(v: f64) -> String {
    if v.is_infinite() {
        return if v > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        };
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        return format!("{v:e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_owned()
}

/// The rule as text (`[50, 60000]`).
#[must_use]
pub fn rule_text(rule: &Rule) -> String {
    match rule {
        Rule::Range(lo, hi) => format!("[{}, {}]", show(*lo), show(*hi)),
        Rule::List(lo, hi, len) => {
            if lo.is_finite() || hi.is_finite() {
                format!("{len}; each in [{}, {}]", show(*lo), show(*hi))
            } else {
                (*len).to_owned()
            }
        }
        Rule::Text(t) => (*t).to_owned(),
    }
}

/// The Markdown table of a file kind's keys (docs/src/worlds-and-vehicles.md).
#[must_use]
pub fn markdown(file: FileKind) -> String {
    let mut out = String::from("| key | values | meaning |\n|---|---|---|\n");
    for p in PARAMS.iter().filter(|p| p.file == file) {
        let table = if [
            "sensors",
            "disturbances",
            "events",
            "axis",
            "random",
            "ground.patches",
            "road.friction",
        ]
        .contains(&p.table)
        {
            format!("[[{}]]", p.table)
        } else {
            format!("[{}]", p.table)
        };
        let rule = match p.rule {
            Rule::Range(lo, hi) if lo.is_infinite() && hi.is_infinite() => "number".to_owned(),
            r => rule_text(&r),
        };
        let _ = writeln!(out, "| `{table} {}` | {rule} | {} |", p.key, p.doc);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_is_registered_once_and_every_range_is_ordered() {
        let mut seen = std::collections::BTreeSet::new();
        for p in PARAMS {
            assert!(
                seen.insert((p.table, p.key, p.file as u8)),
                "{}.{} registered twice",
                p.table,
                p.key
            );
            if let Rule::Range(lo, hi) | Rule::List(lo, hi, _) = p.rule {
                assert!(lo <= hi, "{}.{}", p.table, p.key);
            }
        }
        assert!(lookup("sensors[3]", "rate_hz").is_some());
        assert!(lookup("flatness", "poles[1]").is_some());
        assert!(lookup("chassis", "no_such_key").is_none());
    }

    #[test]
    fn numbers_show_compactly() {
        assert_eq!(show(60_000.0), "60000");
        assert_eq!(show(0.35), "0.35");
        assert_eq!(show(1e-12), "1e-12");
        assert_eq!(show(2e6), "2e6");
        assert_eq!(show(-std::f64::consts::PI), "-3.1416");
    }
}
