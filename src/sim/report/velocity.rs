//! The velocity loop of chapter §8.5: flatness-based control of `V_x, V_y, r` with the
//! derivative-free Kalman filter as disturbance observer, on the truth plant — the
//! same loop and front door as every run ([`crate::sim::Run`]), on
//! [`Setup::velocity`](crate::sim::setup::Setup::velocity) with the blocks
//! [`crate::control::flatness::SetpointController`] and
//! [`crate::estimate::dfkf::DfkfEstimator`]; this file holds what the mode measures
//! ([`VelocitySummary`]) and its series' columns.
//!
//! At each control instant: the `velocity` and `yaw_rate` sensors (the world's) give
//! `x̂ = [V_x, V_y, r]` (the last reading of each held); the observer corrects with
//! `z = [V_x, L_f m V_y − I_z r]`; the flatness law gives `u` (compensating with the
//! observer's flat states and `f̂` when `compensate`); the actuators limit it; the plant
//! advances; the observer predicts with `Δu + Φ`. After the run, the true lumped
//! disturbances are measured from the plant's force balance: `f_a = ẏ₁ − v₁` and
//! `f_b = ÿ₂ − v₂` with the flat outputs of the vehicle as one rigid body — its
//! momentum ([`crate::plant::Plant::rigid_velocity`]), whose change over a control
//! period is the impulse of the external forces alone (tires, disturbances, gravity),
//! the chassis' pitch and the wheels' spin cancelling inside it — differenced over the
//! control period, and `v` the applied `Δu + Φ` of the nominal model.

use nalgebra::Vector2;
use serde::Serialize;

use super::metrics::Rms;
use super::outcome::Outcome;
use super::rows::{Columns, Row};
use super::trace::Trace;
use crate::model::any::AnyModel;
use crate::sim::setup::Scenario;

/// The first second is the observer's convergence: left out of the disturbance RMSE.
const SETTLE_S: f64 = 1.0;

/// The design state's names in the series.
const STATES: [&str; 3] = ["vx_mps", "vy_mps", "r_radps"];

/// RMS of `V_x, V_y, r` errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VelocityErrors {
    /// m/s.
    pub vx_mps: f64,
    /// m/s.
    pub vy_mps: f64,
    /// rad/s.
    pub yaw_rate_radps: f64,
}

/// A pair of lumped-disturbance figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DisturbancePair {
    /// `f_a` (m/s²).
    pub f_a: f64,
    /// `f_b` (kg·m²/s³).
    pub f_b: f64,
}

/// `summary.json` of a velocity run (deterministic).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VelocitySummary {
    /// Vehicle name.
    pub vehicle: String,
    /// World name.
    pub world: String,
    /// `"flatness"`.
    pub controller: String,
    /// `"dfkf"`.
    pub estimator: String,
    /// Plant.
    pub plant: String,
    /// Seed.
    pub seed: u64,
    /// Whether the disturbance estimate was compensated.
    pub compensate: bool,
    /// How the run ended.
    pub outcome: Outcome,
    /// Simulated time reached, s.
    pub sim_s: f64,
    /// Velocity tracking RMSE.
    pub rmse: VelocityErrors,
    /// RMS of `f̂ − f` after the first second (null for a run of fewer than three
    /// rows: the true `f` takes a step on each side).
    pub disturbance_rmse: Option<DisturbancePair>,
    /// RMS of the true `f` after the first second (null likewise).
    pub disturbance_rms: Option<DisturbancePair>,
    /// RMS of each input.
    pub control_effort: Vec<f64>,
    /// Control steps where saturation clipped the input.
    pub saturated_steps: u64,
    /// Values that are legal but make the run less than it seems (also on stderr).
    pub warnings: Vec<String>,
}

/// RMS of the finite samples (NaN with none): [`Rms`].
fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let mut acc = Rms::default();
    for x in v {
        acc.add(x);
    }
    acc.rms()
}

/// The §8.5 metrics of a velocity run from the loop's trace: the velocity RMSE, and
/// the true lumped disturbances measured from the plant (its rigid-body momentum, or
/// its truth state when it is one body) — `f_a(k) = (y₁(k+1) −
/// y₁(k))/dt − v₁(k)`, `f_b(k) = (y₂(k+1) − 2y₂(k) + y₂(k−1))/dt² − (v₂(k−1) +
/// v₂(k))/2`, with `v` the virtual input `Δ u + Φ` of the applied input on the nominal
/// model at the estimate — against the observer's estimates; with the true
/// disturbances, one per row (NaN at the ends).
pub(crate) fn summary(scenario: &Scenario, trace: &Trace) -> (VelocitySummary, Vec<[f64; 2]>) {
    let dt = 1.0 / scenario.world.rates.control_hz;
    let AnyModel::Velocity3(model) = trace.setup.design else {
        unreachable!("Setup::velocity has the 3-DOF model")
    };
    let p = model.params;
    let lfm = p.lf_m * p.mass_kg;
    let column = |name: &str| trace.diagnostic_names.iter().position(|n| n == name);
    let (fa_col, fb_col) = (column("f_a_est"), column("f_b_est"));
    let rows = &trace.rows;
    let f_hat: Vec<[f64; 2]> = rows
        .iter()
        .map(|r| {
            let diag = |c: Option<usize>| c.and_then(|i| r.diagnostics.get(i).copied());
            [
                diag(fa_col).unwrap_or(f64::NAN),
                diag(fb_col).unwrap_or(f64::NAN),
            ]
        })
        .collect();
    let mut f_true = vec![[f64::NAN; 2]; rows.len()];
    // What the applied (limited) input does on the nominal model at the estimate.
    let v_applied: Vec<[f64; 2]> = trace
        .rows
        .iter()
        .map(|r| {
            model
                .delta_phi(&r.estimate)
                .map_or([f64::NAN; 2], |(delta, phi)| {
                    let a = delta * Vector2::new(r.input[0], r.input[1]) + phi;
                    [a[0], a[1]]
                })
        })
        .collect();
    // The vehicle as one rigid body (its momentum: the external forces alone), else
    // the truth state.
    let rigid = trace.rigid.len() == rows.len();
    let y: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let x = if rigid {
                trace.rigid[k]
            } else {
                [r.truth[0], r.truth[1], r.truth[2]]
            };
            (x[0], lfm * x[1] - p.iz_kgm2 * x[2])
        })
        .collect();
    for k in 1..rows.len().saturating_sub(1) {
        let fa = (y[k + 1].0 - y[k].0) / dt - v_applied[k][0];
        let fb = (y[k + 1].1 - 2.0 * y[k].1 + y[k - 1].1) / (dt * dt)
            - 0.5 * (v_applied[k - 1][1] + v_applied[k][1]);
        f_true[k] = [fa, fb];
    }
    // The disturbance errors after the observer settles (all rows if the run was
    // shorter).
    let settle = if rows
        .iter()
        .zip(&f_true)
        .any(|(r, f)| r.t_s >= SETTLE_S && f[0].is_finite())
    {
        SETTLE_S
    } else {
        0.0
    };
    // (time, f, f̂) of each row after the observer settled.
    let settled: Vec<(f64, [f64; 2], [f64; 2])> = rows
        .iter()
        .zip(f_true.iter().zip(&f_hat))
        .map(|(r, (f, fh))| (r.t_s, *f, *fh))
        .filter(|(t, _, _)| *t >= settle)
        .collect();
    let rmse = VelocityErrors {
        vx_mps: rms(rows.iter().map(|r| r.truth[0] - r.reference[0])),
        vy_mps: rms(rows.iter().map(|r| r.truth[1] - r.reference[1])),
        yaw_rate_radps: rms(rows.iter().map(|r| r.truth[2] - r.reference[2])),
    };
    let has_truth = f_true.iter().any(|f| f[0].is_finite());
    let disturbance_rmse = has_truth.then(|| DisturbancePair {
        f_a: rms(settled.iter().map(|(_, f, fh)| fh[0] - f[0])),
        f_b: rms(settled.iter().map(|(_, f, fh)| fh[1] - f[1])),
    });
    let disturbance_rms = has_truth.then(|| DisturbancePair {
        f_a: rms(settled.iter().map(|(_, f, _)| f[0])),
        f_b: rms(settled.iter().map(|(_, f, _)| f[1])),
    });
    let summary = VelocitySummary {
        vehicle: scenario.vehicle.vehicle.name.clone(),
        world: scenario.world.world.name.clone(),
        controller: trace.blocks.controller.name().to_owned(),
        estimator: trace.blocks.estimator.name().to_owned(),
        plant: trace.plant.clone(),
        seed: scenario.run.seed,
        compensate: scenario.run.compensate,
        outcome: trace.outcome.clone(),
        sim_s: rows.last().map_or(0.0, |r| r.t_s),
        rmse,
        disturbance_rmse,
        disturbance_rms,
        control_effort: (0..2)
            .map(|i| rms(rows.iter().map(|r| r.input[i])))
            .collect(),
        saturated_steps: trace.saturated_steps,
        warnings: scenario.warnings(),
    };
    (summary, f_true)
}

/// The series of a velocity run: `t_s`, `truth_*`, `ref_*`, `est_*` of `[V_x, V_y, r]`
/// (the estimate is what the law used), the inputs, then each lumped disturbance
/// against its estimate (`f_a_true, f_a_est, f_b_true, f_b_est`).
pub(crate) fn columns(
    rows: &[Row],
    diagnostic_names: &[String],
    disturbance_truth: &[[f64; 2]],
) -> Columns {
    let mut names = vec!["t_s".to_owned()];
    for prefix in ["truth", "ref", "est"] {
        names.extend(STATES.iter().map(|n| format!("{prefix}_{n}")));
    }
    names.extend(
        [
            "u_torque_nm",
            "u_steer_rad",
            "f_a_true",
            "f_a_est",
            "f_b_true",
            "f_b_est",
        ]
        .map(str::to_owned),
    );
    let column = |name: &str| diagnostic_names.iter().position(|n| n == name);
    let (fa_col, fb_col) = (column("f_a_est"), column("f_b_est"));
    let mut data = Vec::with_capacity(rows.len() * names.len());
    for (k, r) in rows.iter().enumerate() {
        let diag = |c: Option<usize>| {
            c.and_then(|i| r.diagnostics.get(i).copied())
                .unwrap_or(f64::NAN)
        };
        let f = disturbance_truth.get(k).copied().unwrap_or([f64::NAN; 2]);
        data.push(r.t_s);
        for v in [&r.truth, &r.reference, &r.estimate] {
            data.extend(v.iter().take(3));
        }
        data.extend(r.input.iter().take(2));
        data.extend([f[0], diag(fa_col), f[1], diag(fb_col)]);
    }
    Columns {
        names,
        data,
        rows: rows.len(),
    }
}

/// A number of a velocity run's `series.csv`: Rust's `Debug` form (shortest
/// round-trip digits, always with a decimal point or exponent).
pub(crate) fn number(v: f64) -> String {
    format!("{v:?}")
}
