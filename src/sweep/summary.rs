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
//! and `≥ b`). "—" when nothing broke in the range swept; "nominal" when a case with
//! the parameter at its neutral value (or the world as is) already breaks.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use super::parameter::{Harder, Parameter};
use super::{CaseRecord, Manifest};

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
    let mut out = Vec::new();
    // Writing into a Vec cannot fail; the rows are UTF-8.
    let _ = write_cases_csv(&mut out, manifest, records);
    String::from_utf8(out).unwrap_or_default()
}

/// [`cases_csv`], written row by row into `w` (a sweep's table is never held whole).
///
/// # Errors
/// Those of `w`.
pub fn write_cases_csv(
    w: &mut dyn std::io::Write,
    manifest: &Manifest,
    records: &[CaseRecord],
) -> std::io::Result<()> {
    let n_effort = records.iter().map(|r| r.effort.len()).max().unwrap_or(0);
    write!(w, "index,world,vehicle_kind,controller,estimator,seed")?;
    for p in &manifest.parameters {
        write!(w, ",{p}")?;
    }
    write!(
        w,
        ",outcome,sim_s,rmse_x_m,rmse_y_m,rmse_heading_rad,rmse_pos_m,cross_track_m,lane_departures,max_lane_offset_m,rmse_vx_mps,rmse_vy_mps,rmse_r_radps"
    )?;
    for i in 1..=n_effort {
        write!(w, ",effort_{i}")?;
    }
    writeln!(w, ",riccati_solves,riccati_failures,hinf_margin,broken")?;
    for r in records {
        write!(
            w,
            "{},{},{},{},{},{}",
            r.index, r.world, r.vehicle_kind, r.controller, r.estimator, r.seed
        )?;
        for p in &manifest.parameters {
            write!(w, ",{}", num(r.params.get(p).copied()))?;
        }
        write!(
            w,
            ",{},{},{},{},{},{},{},{},{},{},{},{}",
            r.outcome,
            r.sim_s,
            num(r.rmse_x_m),
            num(r.rmse_y_m),
            num(r.rmse_heading_rad),
            num(r.rmse_pos_m),
            num(r.cross_track_m),
            r.lane_departures
                .map_or_else(String::new, |n| n.to_string()),
            num(r.max_lane_offset_m),
            num(r.rmse_vx_mps),
            num(r.rmse_vy_mps),
            num(r.rmse_r_radps)
        )?;
        for i in 0..n_effort {
            write!(w, ",{}", num(r.effort.get(i).copied()))?;
        }
        writeln!(
            w,
            ",{},{},{},{}",
            r.riccati_solves,
            r.riccati_failures,
            num(r.hinf_margin),
            r.broken
        )?;
    }
    Ok(())
}

/// The summary of one controller on one vehicle kind.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Group {
    /// Controller.
    pub controller: String,
    /// Estimator.
    pub estimator: String,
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
    /// Path runs: median cross-track RMSE over completed cases, m.
    pub cross_track_median: Option<f64>,
    /// Cases per outcome kind.
    pub outcomes: BTreeMap<String, usize>,
    /// Riccati failures over all cases.
    pub riccati_failures: u64,
    /// Breaking point per swept parameter (`None`: nothing broke).
    pub breaking_points: BTreeMap<String, BreakingPoint>,
    /// Monte-Carlo parameters: Spearman rank correlation of the drawn value with the
    /// RMSE over completed cases (which parameter drives the error), with at least 8
    /// cases.
    pub sensitivity: BTreeMap<String, f64>,
}

impl Group {
    /// The controller, and its estimator where it is not the controller's own (the
    /// H∞ KF for a path controller, the DFKF for flatness): `hinf`, `hinf + ekf`.
    #[must_use]
    pub fn label(&self) -> String {
        let own = if self.controller == "flatness" {
            "dfkf"
        } else {
            "hinf-kf"
        };
        if self.estimator == own || self.estimator.is_empty() {
            self.controller.clone()
        } else {
            format!("{} + {}", self.controller, self.estimator)
        }
    }
}

/// Where a parameter first breaks a controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct BreakingPoint {
    /// Broken already at the neutral value (or with the world as is): the parameter
    /// has no breaking point of its own.
    pub at_neutral: bool,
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
    let mut keys: Vec<(String, String, String)> = records
        .iter()
        .map(|r| {
            (
                r.controller.clone(),
                r.estimator.clone(),
                r.vehicle_kind.clone(),
            )
        })
        .collect();
    keys.sort();
    keys.dedup();
    let groups = keys
        .into_iter()
        .map(|(controller, estimator, kind)| {
            let rs: Vec<&CaseRecord> = records
                .iter()
                .filter(|r| {
                    r.controller == controller && r.estimator == estimator && r.vehicle_kind == kind
                })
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
            let mut cross: Vec<f64> = done.iter().filter_map(|r| r.cross_track_m).collect();
            cross.sort_by(f64::total_cmp);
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
                .axes
                .iter()
                .filter_map(|name| {
                    let p = parameter(name)?;
                    Some((name.clone(), breaking_point(p, manifest, &rs)))
                })
                .collect();
            let drawn: Vec<&String> = manifest
                .parameters
                .iter()
                .filter(|p| !manifest.axes.contains(p))
                .collect();
            let sensitivity = drawn
                .into_iter()
                .filter_map(|p| {
                    let pairs: Vec<(f64, f64)> = done
                        .iter()
                        .filter_map(|r| Some((*r.params.get(p)?, metric(r)?)))
                        .collect();
                    (pairs.len() >= 8)
                        .then(|| spearman(&pairs))
                        .flatten()
                        .map(|rho| (p.clone(), rho))
                })
                .collect();
            Group {
                controller,
                estimator,
                vehicle_kind: kind,
                metric: if velocity { "r_radps" } else { "pos_m" }.to_owned(),
                cases: rs.len(),
                completed: done.len(),
                succeeded,
                success_rate,
                rmse_median: median(&errs),
                rmse_p95: percentile(&errs, 0.95),
                cross_track_median: median(&cross),
                outcomes,
                riccati_failures: rs.iter().map(|r| r.riccati_failures).sum(),
                breaking_points,
                sensitivity,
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

/// Ranks with ties averaged (1-based).
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        #[allow(clippy::cast_precision_loss)]
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation of the pairs (`None` when either side is constant).
fn spearman(pairs: &[(f64, f64)]) -> Option<f64> {
    let (a, b): (Vec<f64>, Vec<f64>) = pairs.iter().copied().unzip();
    let (ra, rb) = (ranks(&a), ranks(&b));
    #[allow(clippy::cast_precision_loss)]
    let n = ra.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// The value a parameter is "unstressed" at over `rs`: its neutral value, or, for one
/// without (μ, speeds: the world's own) that every case sets (a grid), the easiest
/// value the cases give it (the largest when smaller is harder, the smallest when
/// larger is) — so a grid of such parameters still has breaking points, each with the
/// others at their easiest. `None`: the cases that leave it unset are the baseline.
fn baseline(p: Parameter, rs: &[&CaseRecord]) -> Option<f64> {
    if let Some(n) = p.neutral() {
        return Some(n);
    }
    // A case that leaves it unset (one at a time) is its baseline already.
    if rs.iter().any(|r| !r.params.contains_key(p.name())) {
        return None;
    }
    let values = rs.iter().filter_map(|r| r.params.get(p.name()).copied());
    match p.harder() {
        Harder::Up => values.reduce(f64::min),
        Harder::Down => values.reduce(f64::max),
        Harder::Both => None,
    }
}

/// The breaking point of `p` over `rs` (cases where every other parameter is at its
/// baseline, [`baseline`]): the first value, going from the baseline the harder way,
/// that breaks a case.
fn breaking_point(p: Parameter, manifest: &Manifest, rs: &[&CaseRecord]) -> BreakingPoint {
    let bases: BTreeMap<&str, Option<f64>> = manifest
        .parameters
        .iter()
        .map(|name| (name.as_str(), parameter(name).and_then(|q| baseline(q, rs))))
        .collect();
    let at_base = |r: &CaseRecord, name: &str| match (r.params.get(name), bases.get(name)) {
        (None, _) => true,
        (Some(v), Some(Some(n))) => v == n,
        (Some(_), _) => false,
    };
    let others_neutral = |r: &CaseRecord| {
        manifest
            .parameters
            .iter()
            .all(|name| name == p.name() || at_base(r, name))
    };
    let broken: Vec<f64> = rs
        .iter()
        .filter(|r| r.broken && others_neutral(r))
        .filter_map(|r| r.params.get(p.name()).copied())
        .collect();
    // Broken with this parameter at its baseline (or unset) and the others too.
    let at_neutral = rs
        .iter()
        .any(|r| r.broken && others_neutral(r) && at_base(r, p.name()));
    if at_neutral {
        return BreakingPoint {
            at_neutral,
            ..BreakingPoint::default()
        };
    }
    let min = broken.iter().copied().reduce(f64::min);
    let max = broken.iter().copied().reduce(f64::max);
    match (p.harder(), bases.get(p.name()).copied().flatten()) {
        (Harder::Up, Some(n)) => BreakingPoint {
            at_neutral,
            below: None,
            above: broken.iter().copied().filter(|v| *v > n).reduce(f64::min),
        },
        (Harder::Up, None) => BreakingPoint {
            at_neutral,
            below: None,
            above: min,
        },
        (Harder::Down, Some(n)) => BreakingPoint {
            at_neutral,
            below: broken.iter().copied().filter(|v| *v < n).reduce(f64::max),
            above: None,
        },
        (Harder::Down, None) => BreakingPoint {
            at_neutral,
            below: max,
            above: None,
        },
        (Harder::Both, Some(n)) => BreakingPoint {
            at_neutral,
            below: broken.iter().copied().filter(|v| *v < n).reduce(f64::max),
            above: broken.iter().copied().filter(|v| *v > n).reduce(f64::min),
        },
        (Harder::Both, None) => BreakingPoint {
            at_neutral,
            below: max,
            above: min,
        },
    }
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "—".to_owned(), |x| format!("{x:.digits$}"))
}

fn fmt_break(b: &BreakingPoint) -> String {
    if b.at_neutral {
        return "nominal".to_owned();
    }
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
        "# Sweep {}: {} of {} cases\n\nA case breaks when it fails or its {} exceeds {} m \
         (path runs) or its yaw-rate RMSE {} rad/s (velocity runs). RMSE statistics are \
         over completed cases.\n",
        s.name,
        s.finished_cases,
        s.total_cases,
        match manifest.break_on {
            super::spec::BreakOn::Position => "position RMSE",
            super::spec::BreakOn::CrossTrack => "cross-track RMSE",
            super::spec::BreakOn::Lane =>
                "vehicle leaves its lane (road worlds: any lane departure) or, off roads, its cross-track RMSE",
        },
        s.rmse_threshold_m,
        s.rmse_threshold_radps
    );
    out.push_str(
        "| controller | vehicle | cases | success | median RMSE | p95 RMSE | median cross-track | outcomes |\n|---|---|---|---|---|---|---|---|\n",
    );
    for g in &s.groups {
        let unit = if g.metric == "r_radps" { "rad/s" } else { "m" };
        let outcomes: Vec<String> = g.outcomes.iter().map(|(k, n)| format!("{k} {n}")).collect();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.1} % | {} {unit} | {} {unit} | {} | {} |",
            g.label(),
            g.vehicle_kind,
            g.cases,
            100.0 * g.success_rate,
            fmt_opt(g.rmse_median, 4),
            fmt_opt(g.rmse_p95, 4),
            g.cross_track_median
                .map_or_else(|| "—".to_owned(), |x| format!("{x:.4} m")),
            outcomes.join(", ")
        );
    }
    if !manifest.axes.is_empty() {
        out.push_str("\nBreaking points (first swept value that breaks a case, the others neutral — or, without a neutral value, at their easiest swept value; \"nominal\": broken without the stress):\n\n| controller | vehicle |");
        for p in &manifest.axes {
            let _ = write!(out, " {p} |");
        }
        out.push_str("\n|---|---|");
        for _ in &manifest.axes {
            out.push_str("---|");
        }
        out.push('\n');
        for g in &s.groups {
            let _ = write!(out, "| {} | {} |", g.label(), g.vehicle_kind);
            for p in &manifest.axes {
                let b = g.breaking_points.get(p).copied().unwrap_or_default();
                let _ = write!(out, " {} |", fmt_break(&b));
            }
            out.push('\n');
        }
    }
    let drawn: Vec<&String> = manifest
        .parameters
        .iter()
        .filter(|p| !manifest.axes.contains(p))
        .collect();
    if !drawn.is_empty() && s.groups.iter().any(|g| !g.sensitivity.is_empty()) {
        out.push_str(
            "\nSensitivity (Spearman rank correlation of each drawn parameter with the RMSE, completed cases; |ρ| near 1: that parameter drives the error):\n\n| controller | vehicle |",
        );
        for p in &drawn {
            let _ = write!(out, " {p} |");
        }
        out.push_str("\n|---|---|");
        for _ in &drawn {
            out.push_str("---|");
        }
        out.push('\n');
        for g in &s.groups {
            let _ = write!(out, "| {} | {} |", g.label(), g.vehicle_kind);
            for p in &drawn {
                let v = g.sensitivity.get(*p).copied();
                let _ = write!(out, " {} |", fmt_opt(v, 2));
            }
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(index: usize, params: &[(&str, f64)], broken: bool, rmse: f64) -> CaseRecord {
        CaseRecord {
            index,
            world: "w".to_owned(),
            vehicle_kind: "car".to_owned(),
            controller: "hinf".to_owned(),
            estimator: "hinf-kf".to_owned(),
            params: params.iter().map(|(k, v)| ((*k).to_owned(), *v)).collect(),
            outcome: if broken && rmse.is_nan() {
                "diverged"
            } else {
                "completed"
            }
            .to_owned(),
            sim_s: 1.0,
            rmse_pos_m: rmse.is_finite().then_some(rmse),
            broken,
            ..CaseRecord::default()
        }
    }

    fn manifest() -> Manifest {
        Manifest {
            name: "t".to_owned(),
            fingerprint: String::new(),
            total_cases: 9,
            parameters: vec!["design_iz_scale".to_owned(), "actuator_lag_s".to_owned()],
            axes: vec!["design_iz_scale".to_owned(), "actuator_lag_s".to_owned()],
            rmse_threshold_m: 0.5,
            rmse_threshold_radps: 0.1,
            break_on: super::super::spec::BreakOn::Position,
            shard: None,
        }
    }

    #[test]
    fn spearman_is_one_for_monotone_pairs_and_handles_ties() {
        let up: Vec<(f64, f64)> = (0..10)
            .map(|i| (f64::from(i), f64::from(i).powi(3)))
            .collect();
        assert!((spearman(&up).expect("varies") - 1.0).abs() < 1e-12);
        let down: Vec<(f64, f64)> = (0..10).map(|i| (f64::from(i), -f64::from(i))).collect();
        assert!((spearman(&down).expect("varies") + 1.0).abs() < 1e-12);
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        assert_eq!(spearman(&[(1.0, 2.0), (1.0, 3.0)]), None);
    }

    /// A grid of two parameters without neutral values (μ harder down, a speed harder
    /// up), every case setting both: each parameter's breaking point is read with the
    /// other at its easiest swept value (μ = 1, speed 10).
    #[test]
    fn a_grid_without_neutral_values_breaks_from_the_easiest_values() {
        let (mu, v) = ("friction_coefficient", "speed_mps");
        let mut records = Vec::new();
        for (i, (m, s)) in [1.0, 0.6, 0.3]
            .iter()
            .flat_map(|m| [10.0, 20.0, 30.0].map(move |s| (*m, s)))
            .enumerate()
        {
            // Breaks below μ = 0.6 at any speed, and at 30 m/s on any μ.
            let broken = m < 0.6 || s >= 30.0;
            records.push(record(i, &[(mu, m), (v, s)], broken, 0.1));
        }
        let m = Manifest {
            parameters: vec![mu.to_owned(), v.to_owned()],
            axes: vec![mu.to_owned(), v.to_owned()],
            total_cases: records.len(),
            ..manifest()
        };
        let s = summarize(&m, &records);
        let b = &s.groups[0].breaking_points;
        assert_eq!(
            (b[mu].below, b[mu].above, b[mu].at_neutral),
            (Some(0.3), None, false)
        );
        assert_eq!(
            (b[v].below, b[v].above, b[v].at_neutral),
            (None, Some(30.0), false)
        );
        // One at a time (the other unset in the cases that stress one), the world's
        // own value stays the baseline: unchanged behaviour.
        let one = vec![
            record(0, &[], false, 0.1),
            record(1, &[(v, 10.0)], true, 0.9),
            record(2, &[(v, 20.0)], true, 0.9),
        ];
        let s = summarize(&m, &one);
        assert_eq!(s.groups[0].breaking_points[v].above, Some(10.0));
    }

    #[test]
    fn breaking_points_go_from_neutral_in_the_harder_direction() {
        let lag = "actuator_lag_s";
        let iz = "design_iz_scale";
        let records = vec![
            record(0, &[], false, 0.02),
            record(1, &[(lag, 0.05)], false, 0.1),
            // Non-monotone on purpose: 0.1 breaks, 0.2 does not, 0.4 does.
            record(2, &[(lag, 0.1)], true, f64::NAN),
            record(3, &[(lag, 0.2)], false, 0.3),
            record(4, &[(lag, 0.4)], true, 0.9),
            record(5, &[(iz, 0.25)], true, 0.8),
            record(6, &[(iz, 0.5)], true, 0.6),
            record(7, &[(iz, 2.0)], false, 0.04),
            record(8, &[(iz, 3.0)], true, 0.7),
        ];
        let m = manifest();
        let s = summarize(&m, &records);
        let g = &s.groups[0];
        assert_eq!(g.cases, 9);
        assert_eq!(g.succeeded, 4);
        assert_eq!(g.completed, 8);
        let b = |k: &str| g.breaking_points[k];
        assert_eq!((b(lag).below, b(lag).above), (None, Some(0.1)));
        assert_eq!((b(iz).below, b(iz).above), (Some(0.5), Some(3.0)));
        // RMSE statistics over the completed cases: 0.02 0.04 0.1 0.3 0.6 0.7 0.8 0.9.
        assert!(g.rmse_median.is_some_and(|m| (m - 0.45).abs() < 1e-15));
        assert_eq!(g.rmse_p95, Some(0.9));
        let md = markdown(&m, &s);
        assert!(md.contains("| ≤ 0.5, ≥ 3 | ≥ 0.1 |"), "{md}");

        // Broken without any stress: the parameters have no breaking point of their own.
        let mut nominal_broken = records;
        nominal_broken[0] = record(0, &[], true, 0.7);
        let s = summarize(&m, &nominal_broken);
        assert!(s.groups[0].breaking_points[lag].at_neutral);
        assert!(markdown(&m, &s).contains("| nominal | nominal |"));
    }
}
