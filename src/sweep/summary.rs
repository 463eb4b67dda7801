//! The sweep's tables: `cases.csv` (one row per case) and the summary per controller
//! and vehicle — success rate, median and 95th-percentile RMSE, outcomes, and the
//! breaking point of every swept parameter.
//!
//! A case **breaks** when it does not complete or its RMSE exceeds the sweep's
//! threshold (position RMSE `√(RMSE_X² + RMSE_Y²)` for path runs, yaw-rate RMSE for
//! velocity runs). The **breaking point** of a parameter is the first swept value, going
//! from the neutral value (no change) in the direction that makes the task harder, at
//! which some case of the controller breaks, with the other parameters at their
//! neutral values: upward for lags, noise, bias, payload, roughness, CoG height and
//! speed; downward for friction; both ways for the scale factors and the gust (`≤ a`
//! and `≥ b`). "—" when nothing broke in the range swept.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use super::spec::Parameter;
use super::{CaseRecord, Manifest};

/// Which way a parameter makes the task harder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Harder {
    Up,
    Down,
    Both,
}

fn harder(p: Parameter) -> Harder {
    match p {
        Parameter::DesignIzScale
        | Parameter::DesignMassScale
        | Parameter::DesignCfScale
        | Parameter::DesignCrScale
        | Parameter::CorneringScale
        | Parameter::WindGustN
        | Parameter::GnssBiasM => Harder::Both,
        Parameter::FrictionCoefficient => Harder::Down,
        _ => Harder::Up,
    }
}

fn parameter(name: &str) -> Option<Parameter> {
    Parameter::ALL.into_iter().find(|p| p.name() == name)
}

fn num(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x}"))
}

/// `cases.csv`: index, world, vehicle, controller, estimator, seed, one column per
/// swept parameter (empty: the world's value), outcome, simulated time, RMSEs, RMS
/// effort per input (`effort_1` …), Riccati solves and failures, H∞ margin, broken.
#[must_use]
pub fn cases_csv(manifest: &Manifest, records: &[CaseRecord]) -> String {
    let n_effort = records.iter().map(|r| r.effort.len()).max().unwrap_or(0);
    let mut out = String::from("index,world,vehicle_kind,controller,estimator,seed");
    for p in &manifest.parameters {
        let _ = write!(out, ",{p}");
    }
    out.push_str(
        ",outcome,sim_s,rmse_x_m,rmse_y_m,rmse_heading_rad,rmse_pos_m,rmse_vx_mps,rmse_vy_mps,rmse_r_radps",
    );
    for i in 1..=n_effort {
        let _ = write!(out, ",effort_{i}");
    }
    out.push_str(",riccati_solves,riccati_failures,hinf_margin,broken\n");
    for r in records {
        let _ = write!(
            out,
            "{},{},{},{},{},{}",
            r.index, r.world, r.vehicle_kind, r.controller, r.estimator, r.seed
        );
        for p in &manifest.parameters {
            let _ = write!(out, ",{}", num(r.params.get(p).copied()));
        }
        let _ = write!(
            out,
            ",{},{},{},{},{},{},{},{},{}",
            r.outcome,
            r.sim_s,
            num(r.rmse_x_m),
            num(r.rmse_y_m),
            num(r.rmse_heading_rad),
            num(r.rmse_pos_m),
            num(r.rmse_vx_mps),
            num(r.rmse_vy_mps),
            num(r.rmse_r_radps)
        );
        for i in 0..n_effort {
            let _ = write!(out, ",{}", num(r.effort.get(i).copied()));
        }
        let _ = writeln!(
            out,
            ",{},{},{},{}",
            r.riccati_solves,
            r.riccati_failures,
            num(r.hinf_margin),
            r.broken
        );
    }
    out
}

/// The summary of one controller on one vehicle kind.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Group {
    /// Controller.
    pub controller: String,
    /// Vehicle kind.
    pub vehicle_kind: String,
    /// The RMSE summarized: `pos_m` (path runs) or `r_radps` (velocity runs).
    pub metric: String,
    /// Cases.
    pub cases: usize,
    /// Completed cases.
    pub completed: usize,
    /// Cases that neither failed nor exceeded the threshold.
    pub succeeded: usize,
    /// `succeeded / cases`.
    pub success_rate: f64,
    /// Median RMSE over completed cases (none if none completed).
    pub rmse_median: Option<f64>,
    /// 95th percentile (nearest rank) over completed cases.
    pub rmse_p95: Option<f64>,
    /// Cases per outcome kind.
    pub outcomes: BTreeMap<String, usize>,
    /// Riccati failures over all cases.
    pub riccati_failures: u64,
    /// Breaking point per swept parameter (`None`: nothing broke).
    pub breaking_points: BTreeMap<String, BreakingPoint>,
}

/// Where a parameter first breaks a controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct BreakingPoint {
    /// The largest breaking value below neutral (downward).
    pub below: Option<f64>,
    /// The smallest breaking value above neutral (upward).
    pub above: Option<f64>,
}

/// The whole summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Sweep name.
    pub name: String,
    /// Cases in the sweep, and finished here.
    pub total_cases: usize,
    /// Finished cases summarized.
    pub finished_cases: usize,
    /// Position-RMSE threshold, m.
    pub rmse_threshold_m: f64,
    /// Yaw-rate-RMSE threshold, rad/s.
    pub rmse_threshold_radps: f64,
    /// Per controller and vehicle kind.
    pub groups: Vec<Group>,
}

fn percentile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    #[allow(
        clippy::cast_precision_loss,
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss
    )]
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    Some(sorted[rank - 1])
}

fn median(sorted: &[f64]) -> Option<f64> {
    let n = sorted.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(sorted[n / 2]),
        _ => Some(0.5 * (sorted[n / 2 - 1] + sorted[n / 2])),
    }
}

/// Summarizes `records`.
#[must_use]
pub fn summarize(manifest: &Manifest, records: &[CaseRecord]) -> Summary {
    let mut keys: Vec<(String, String)> = records
        .iter()
        .map(|r| (r.controller.clone(), r.vehicle_kind.clone()))
        .collect();
    keys.sort();
    keys.dedup();
    let groups = keys
        .into_iter()
        .map(|(controller, kind)| {
            let rs: Vec<&CaseRecord> = records
                .iter()
                .filter(|r| r.controller == controller && r.vehicle_kind == kind)
                .collect();
            let velocity = rs.iter().any(|r| r.rmse_r_radps.is_some());
            let metric = |r: &CaseRecord| {
                if velocity {
                    r.rmse_r_radps
                } else {
                    r.rmse_pos_m
                }
            };
            let done: Vec<&&CaseRecord> = rs.iter().filter(|r| r.outcome == "completed").collect();
            let mut errs: Vec<f64> = done.iter().filter_map(|r| metric(r)).collect();
            errs.sort_by(f64::total_cmp);
            let mut outcomes = BTreeMap::new();
            for r in &rs {
                *outcomes.entry(r.outcome.clone()).or_insert(0) += 1;
            }
            let succeeded = rs.iter().filter(|r| !r.broken).count();
            #[allow(clippy::cast_precision_loss)]
            let success_rate = if rs.is_empty() {
                0.0
            } else {
                succeeded as f64 / rs.len() as f64
            };
            let breaking_points = manifest
                .parameters
                .iter()
                .filter_map(|name| {
                    let p = parameter(name)?;
                    Some((name.clone(), breaking_point(p, manifest, &rs)))
                })
                .collect();
            Group {
                controller,
                vehicle_kind: kind,
                metric: if velocity { "r_radps" } else { "pos_m" }.to_owned(),
                cases: rs.len(),
                completed: done.len(),
                succeeded,
                success_rate,
                rmse_median: median(&errs),
                rmse_p95: percentile(&errs, 0.95),
                outcomes,
                riccati_failures: rs.iter().map(|r| r.riccati_failures).sum(),
                breaking_points,
            }
        })
        .collect();
    Summary {
        name: manifest.name.clone(),
        total_cases: manifest.total_cases,
        finished_cases: records.len(),
        rmse_threshold_m: manifest.rmse_threshold_m,
        rmse_threshold_radps: manifest.rmse_threshold_radps,
        groups,
    }
}

/// The breaking point of `p` over `rs` (cases where every other parameter is at its
/// neutral value or unset).
fn breaking_point(p: Parameter, manifest: &Manifest, rs: &[&CaseRecord]) -> BreakingPoint {
    let others_neutral = |r: &CaseRecord| {
        manifest.parameters.iter().all(|name| {
            if name == p.name() {
                return true;
            }
            match (
                r.params.get(name),
                parameter(name).and_then(Parameter::neutral),
            ) {
                (None, _) => true,
                (Some(v), Some(n)) => *v == n,
                (Some(_), None) => false,
            }
        })
    };
    let broken: Vec<f64> = rs
        .iter()
        .filter(|r| r.broken && others_neutral(r))
        .filter_map(|r| r.params.get(p.name()).copied())
        .collect();
    let min = broken.iter().copied().reduce(f64::min);
    let max = broken.iter().copied().reduce(f64::max);
    match (harder(p), p.neutral()) {
        (Harder::Up, Some(n)) => BreakingPoint {
            below: None,
            above: broken.iter().copied().filter(|v| *v > n).reduce(f64::min),
        },
        (Harder::Up, None) => BreakingPoint {
            below: None,
            above: min,
        },
        (Harder::Down, Some(n)) => BreakingPoint {
            below: broken.iter().copied().filter(|v| *v < n).reduce(f64::max),
            above: None,
        },
        (Harder::Down, None) => BreakingPoint {
            below: max,
            above: None,
        },
        (Harder::Both, Some(n)) => BreakingPoint {
            below: broken.iter().copied().filter(|v| *v < n).reduce(f64::max),
            above: broken.iter().copied().filter(|v| *v > n).reduce(f64::min),
        },
        (Harder::Both, None) => BreakingPoint {
            below: max,
            above: min,
        },
    }
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "—".to_owned(), |x| format!("{x:.digits$}"))
}

fn fmt_break(b: &BreakingPoint) -> String {
    match (b.below, b.above) {
        (None, None) => "—".to_owned(),
        (Some(a), None) => format!("≤ {a}"),
        (None, Some(b)) => format!("≥ {b}"),
        (Some(a), Some(b)) => format!("≤ {a}, ≥ {b}"),
    }
}

/// The summary as Markdown tables.
#[must_use]
pub fn markdown(manifest: &Manifest, s: &Summary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Sweep {}: {} of {} cases\n\nA case breaks when it fails or its RMSE exceeds {} m \
         (position, path runs) or {} rad/s (yaw rate, velocity runs). RMSE statistics are \
         over completed cases.\n",
        s.name, s.finished_cases, s.total_cases, s.rmse_threshold_m, s.rmse_threshold_radps
    );
    out.push_str(
        "| controller | vehicle | cases | success | median RMSE | p95 RMSE | outcomes |\n|---|---|---|---|---|---|---|\n",
    );
    for g in &s.groups {
        let unit = if g.metric == "r_radps" { "rad/s" } else { "m" };
        let outcomes: Vec<String> = g.outcomes.iter().map(|(k, n)| format!("{k} {n}")).collect();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.1} % | {} {unit} | {} {unit} | {} |",
            g.controller,
            g.vehicle_kind,
            g.cases,
            100.0 * g.success_rate,
            fmt_opt(g.rmse_median, 4),
            fmt_opt(g.rmse_p95, 4),
            outcomes.join(", ")
        );
    }
    if !manifest.parameters.is_empty() {
        out.push_str("\nBreaking points (first swept value that breaks a case, others neutral):\n\n| controller | vehicle |");
        for p in &manifest.parameters {
            let _ = write!(out, " {p} |");
        }
        out.push_str("\n|---|---|");
        for _ in &manifest.parameters {
            out.push_str("---|");
        }
        out.push('\n');
        for g in &s.groups {
            let _ = write!(out, "| {} | {} |", g.controller, g.vehicle_kind);
            for p in &manifest.parameters {
                let b = g.breaking_points.get(p).copied().unwrap_or_default();
                let _ = write!(out, " {} |", fmt_break(&b));
            }
            out.push('\n');
        }
    }
    out
}
