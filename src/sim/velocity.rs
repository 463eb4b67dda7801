//! The velocity loop of chapter §8.5: flatness-based control of `V_x, V_y, r` with the
//! derivative-free Kalman filter as disturbance observer, on the truth plant.
//!
//! At each control instant: the `velocity` and `yaw_rate` sensors (the world's) give
//! `x̂ = [V_x, V_y, r]` (the last reading of each held); the observer corrects with
//! `z = [V_x, L_f m V_y − I_z r]`; the flatness law gives `u` (compensating with the
//! observer's flat states and `f̂` when `compensate`); the actuators limit it; the plant
//! advances; the observer predicts with `Δu + Φ`. After the run, the true lumped
//! disturbances are measured from the plant: `f_a = ẏ₁ − v₁` and `f_b = ÿ₂ − v₂` with
//! the flat outputs' derivatives from the truth by finite differences over the control
//! period and `v` the applied `Δu + Φ` of the nominal model.

use std::time::Instant;

use nalgebra::DVector;
use serde::Serialize;

use super::Outcome;
use super::output::{OutputError, write_atomic};
use super::scenario::{Scenario, ScenarioError};
use crate::actuators::Actuators;
use crate::control::flatness::{FlatnessController, FlatnessGains};
use crate::estimate::dfkf::{DfkfConfig, DisturbanceObserver};
use crate::model::ModelForm;
use crate::model::velocity3::{FlatOutputs, Velocity3Model};
use crate::reference::flat;
use crate::sensors::{Coordinates, SensorSuite};
use crate::spec::world::SensorKind;

/// The first second is the observer's convergence: left out of the disturbance RMSE.
const SETTLE_S: f64 = 1.0;

/// One control-rate row.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityRow {
    /// Time, s.
    pub t_s: f64,
    /// Truth `[V_x, V_y, r]`.
    pub truth: [f64; 3],
    /// Reference `[V_x, V_y, r]`.
    pub reference: [f64; 3],
    /// Measured/held `[V_x, V_y, r]` the law used.
    pub measured: [f64; 3],
    /// Applied input `[T, δ]`.
    pub input: [f64; 2],
    /// True lumped disturbances `[f_a, f_b]` (NaN where not measurable: the ends).
    pub f_true: [f64; 2],
    /// Observer estimates `[f̂_a, f̂_b]`.
    pub f_hat: [f64; 2],
}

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

/// A velocity run's results.
#[derive(Debug, Clone)]
pub struct VelocityResult {
    /// Summary.
    pub summary: VelocitySummary,
    /// Rows.
    pub rows: Vec<VelocityRow>,
    /// Wall time, s.
    pub wall_s: f64,
    /// The caught panic of an `internal_error` outcome (`internal_error.txt`).
    pub internal_error: Option<super::guard::Caught>,
}

/// The observer's noise settings from the world's sensors and the design model.
fn observer_config(scenario: &Scenario, model: &Velocity3Model) -> DfkfConfig {
    let p = &model.params;
    let sigma = |kind: SensorKind| {
        scenario
            .world
            .sensors
            .iter()
            .find(|s| s.kind == kind)
            .map_or(0.05, |s| s.noise_std.max(1e-4))
    };
    let (sv, sr) = (sigma(SensorKind::Velocity), sigma(SensorKind::YawRate));
    let lfm = p.lf_m * p.mass_kg;
    let q = scenario.vehicle.flatness.disturbance_jerk_density;
    DfkfConfig {
        // f_a in m/s², f_b in kg·m²/s³ (scaled by the flat output's size).
        disturbance_jerk_density: [q[0], q[1] * (lfm * lfm + p.iz_kgm2 * p.iz_kgm2)],
        output_density: 1e-4,
        measurement_variance: [
            sv * sv,
            lfm * lfm * sv * sv + p.iz_kgm2 * p.iz_kgm2 * sr * sr,
        ],
        initial_variance: 1.0,
    }
}

/// RMS of the finite samples (NaN with none): [`super::metrics::Rms`].
fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let mut acc = super::metrics::Rms::default();
    for x in v {
        acc.add(x);
    }
    acc.rms()
}

/// Runs a velocity scenario (`--controller flatness --estimator dfkf`).
///
/// # Errors
/// [`ScenarioError::Unavailable`] for a vehicle other than the car or a reference the
/// flat map cannot invert.
pub fn run(scenario: &Scenario) -> Result<VelocityResult, ScenarioError> {
    run_observed(scenario, &mut super::NoObserver)
}

/// [`run`] with `observer` watching every control step (telemetry).
///
/// # Errors
/// As [`run`].
#[allow(clippy::too_many_lines)]
pub fn run_observed(
    scenario: &Scenario,
    observer: &mut dyn super::Observer,
) -> Result<VelocityResult, ScenarioError> {
    let wall = Instant::now();
    let w = &scenario.world;
    if scenario.vehicle.vehicle.kind != crate::spec::vehicle::VehicleKind::Car {
        return Err(ScenarioError::Unavailable(
            "flatness control is defined for the car's 3-DOF model".to_owned(),
        ));
    }
    let dt = 1.0 / w.rates.control_hz;
    let sub = w.substeps();
    let h = dt / f64::from(u32::try_from(sub).unwrap_or(u32::MAX));
    let steps = w.control_steps();
    let p = scenario.design_car_params();
    let model = Velocity3Model::new(p, ModelForm::Affine);
    let refs = flat::build(&w.reference, &model, dt, steps)
        .map_err(|e| ScenarioError::Unavailable(format!("velocity reference: {e}")))?;
    let limits = scenario.limits();
    let ctl = FlatnessController::new(
        model,
        FlatnessGains::from_poles(
            scenario.vehicle.flatness.poles[0],
            scenario.vehicle.flatness.poles[1],
        ),
        Some(limits.clone()),
    );
    // Truth starts at the first reference with the world's speed offset.
    let r0 = refs
        .states
        .first()
        .copied()
        .unwrap_or([w.reference.speed_mps, 0.0, 0.0]);
    let x0 = DVector::from_column_slice(&[
        w.initial_offset.x_m,
        w.initial_offset.y_m,
        r0[0] + w.initial_offset.speed_mps,
        r0[1],
        w.initial_offset.heading_rad,
        r0[2],
    ]);
    let truth = crate::model::car::CarModel::new(scenario.vehicle.car_params(), ModelForm::Full);
    let mut plant = super::build_plant(
        scenario,
        &x0,
        crate::model::any::AnyModel::Car(truth),
        0.0,
        h,
    );
    let mut sensors = SensorSuite::new(
        &w.sensors,
        Coordinates::Planar,
        w.rates.control_hz,
        scenario.run.seed,
    );
    let kinds: Vec<SensorKind> = w.sensors.iter().map(|s| s.kind).collect();
    let velocity_of = |x: &DVector<f64>| [x[2], x[3], x[5]];
    let flat_of = |v: [f64; 3]| {
        model
            .flat_outputs(&DVector::from_column_slice(&v))
            .unwrap_or(FlatOutputs {
                y1: v[0],
                y2: f64::NAN,
                y2_dot: f64::NAN,
            })
    };
    let mut measured = velocity_of(plant.truth());
    let y0 = flat_of(measured);
    let mut obs =
        DisturbanceObserver::new([y0.y1, y0.y2, y0.y2_dot], observer_config(scenario, &model));
    let u0 = DVector::from_column_slice(&[0.0, 0.0]);
    let mut actuators = Actuators::new(limits, scenario.vehicle.rate_limits(), u0);
    let mut rows: Vec<VelocityRow> = Vec::with_capacity(steps + 1);
    let mut v_applied: Vec<[f64; 2]> = Vec::with_capacity(steps + 1);
    let mut outcome = Outcome::Completed;
    let mut saturated_steps = 0u64;
    let lfm = p.lf_m * p.mass_kg;
    let unmatched_gain = dt / (scenario.vehicle.flatness.unmatched_filter_s + dt);
    let mut unmatched = 0.0;
    // The panic boundary (as in `sim::run`): a panic in a step ends the run as
    // `internal_error` with the rows so far.
    let inject = super::guard::injected_panic_time();
    let mut t_now = 0.0;
    let looped = super::guard::catch(|| {
        for k in 0..=steps {
            #[allow(clippy::cast_precision_loss)]
            let t = k as f64 * dt;
            t_now = t;
            super::guard::maybe_inject(inject, t);
            let truth = velocity_of(plant.truth());
            if !truth.iter().all(|v| v.is_finite()) {
                outcome = Outcome::NonFiniteState { t_s: t };
                break;
            }
            let mut fresh = false;
            for reading in sensors.sample(k, plant.truth()) {
                match kinds.get(reading.sensor) {
                    Some(SensorKind::Velocity) => {
                        measured[0] = reading.y[0];
                        measured[1] = reading.y[1];
                        fresh = true;
                    }
                    Some(SensorKind::YawRate) => {
                        measured[2] = reading.y[0];
                        fresh = true;
                    }
                    _ => {}
                }
            }
            if fresh {
                obs.correct([measured[0], lfm * measured[1] - p.iz_kgm2 * measured[2]]);
            }
            let (flat_used, f_hat) = if scenario.run.compensate {
                let z = obs.state();
                // The part of ẏ₂ the nominal model does not explain (forces entering at the
                // ẏ₂ level, which the steering cannot cancel), low-passed.
                let raw = z[2] - flat_of(measured).y2_dot;
                if raw.is_finite() {
                    unmatched += unmatched_gain * (raw - unmatched);
                }
                (
                    Some(FlatOutputs {
                        y1: z[0],
                        y2: z[1],
                        y2_dot: z[2],
                    }),
                    obs.disturbance(),
                )
            } else {
                (None, [0.0, 0.0])
            };
            let x_hat = DVector::from_column_slice(&measured);
            let mut reference = refs.flat.get(k).copied().unwrap_or_default();
            if scenario.run.compensate {
                // Move the y₂ reference so that the yaw rate, not V_y, keeps its setpoint.
                reference.y2 += model.unmatched_y2_shift(unmatched, measured[0]);
            }
            // A singular flat map ends the run; its step is still a row, with the
            // input held (every run has its first row).
            let (u, v_now, singular) = match ctl.step(&x_hat, flat_used, &reference, f_hat) {
                Ok(step) => {
                    if step.saturated {
                        saturated_steps += 1;
                    }
                    let u = actuators.apply(&step.u, dt).clone();
                    // What the applied (limited) input does on the nominal model.
                    let v_now = ctl.virtual_input(&x_hat, &u).unwrap_or(step.v_applied);
                    (u, v_now, false)
                }
                Err(_) => {
                    let u = actuators.applied().clone();
                    let v_now = ctl.virtual_input(&x_hat, &u).unwrap_or([f64::NAN; 2]);
                    (u, v_now, true)
                }
            };
            v_applied.push(v_now);
            rows.push(VelocityRow {
                t_s: t,
                truth,
                reference: refs.states.get(k).copied().unwrap_or([f64::NAN; 3]),
                measured,
                input: [u[0], u[1]],
                f_true: [f64::NAN; 2],
                f_hat: obs.disturbance(),
            });
            observer.step(t, plant.as_ref());
            if singular {
                outcome = Outcome::FlatnessSingular { t_s: t };
                break;
            }
            if k == steps {
                break;
            }
            #[allow(clippy::cast_precision_loss)]
            let t_next = (k + 1) as f64 * dt;
            if let Some(o) = super::advance_plant(plant.as_mut(), &u, h, sub, t_next) {
                outcome = o;
                break;
            }
            obs.predict(v_now, dt);
        }
    });
    let internal_error = looped.err();
    if let Some(c) = &internal_error {
        outcome = Outcome::InternalError {
            t_s: t_now,
            message: c.message.clone(),
        };
    }
    // f_true of the last rows needs rows k ± 1 of the same length as v_applied.
    v_applied.truncate(rows.len());
    // True lumped disturbances: f_a(k) = (y₁(k+1) − y₁(k))/dt − v₁(k),
    // f_b(k) = (y₂(k+1) − 2y₂(k) + y₂(k−1))/dt² − (v₂(k−1) + v₂(k))/2.
    let y: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.truth[0], lfm * r.truth[1] - p.iz_kgm2 * r.truth[2]))
        .collect();
    for k in 1..rows.len().saturating_sub(1) {
        let fa = (y[k + 1].0 - y[k].0) / dt - v_applied[k][0];
        let fb = (y[k + 1].1 - 2.0 * y[k].1 + y[k - 1].1) / (dt * dt)
            - 0.5 * (v_applied[k - 1][1] + v_applied[k][1]);
        rows[k].f_true = [fa, fb];
    }
    // The disturbance errors after the observer settles (all rows if the run was
    // shorter).
    let settle = if rows
        .iter()
        .any(|r| r.t_s >= SETTLE_S && r.f_true[0].is_finite())
    {
        SETTLE_S
    } else {
        0.0
    };
    let after = |r: &&VelocityRow| r.t_s >= settle;
    let rmse = VelocityErrors {
        vx_mps: rms(rows.iter().map(|r| r.truth[0] - r.reference[0])),
        vy_mps: rms(rows.iter().map(|r| r.truth[1] - r.reference[1])),
        yaw_rate_radps: rms(rows.iter().map(|r| r.truth[2] - r.reference[2])),
    };
    let has_truth = rows.iter().any(|r| r.f_true[0].is_finite());
    let disturbance_rmse = has_truth.then(|| DisturbancePair {
        f_a: rms(rows.iter().filter(after).map(|r| r.f_hat[0] - r.f_true[0])),
        f_b: rms(rows.iter().filter(after).map(|r| r.f_hat[1] - r.f_true[1])),
    });
    let disturbance_rms = has_truth.then(|| DisturbancePair {
        f_a: rms(rows.iter().filter(after).map(|r| r.f_true[0])),
        f_b: rms(rows.iter().filter(after).map(|r| r.f_true[1])),
    });
    let summary = VelocitySummary {
        vehicle: scenario.vehicle.vehicle.name.clone(),
        world: w.world.name.clone(),
        controller: "flatness".to_owned(),
        estimator: "dfkf".to_owned(),
        plant: plant.name().to_owned(),
        seed: scenario.run.seed,
        compensate: scenario.run.compensate,
        outcome,
        sim_s: rows.last().map_or(0.0, |r| r.t_s),
        rmse,
        disturbance_rmse,
        disturbance_rms,
        control_effort: (0..2)
            .map(|i| rms(rows.iter().map(|r| r.input[i])))
            .collect(),
        saturated_steps,
        warnings: scenario.warnings(),
    };
    Ok(VelocityResult {
        summary,
        rows,
        wall_s: wall.elapsed().as_secs_f64(),
        internal_error,
    })
}

/// `series.csv` of a velocity run (same column scheme as the other runs, plus the
/// disturbances).
#[must_use]
pub fn series_csv(result: &VelocityResult) -> String {
    use std::fmt::Write as _;
    let names = ["vx_mps", "vy_mps", "r_radps"];
    let mut out = String::from("t_s");
    for prefix in ["truth", "ref", "est"] {
        for n in names {
            let _ = write!(out, ",{prefix}_{n}");
        }
    }
    out.push_str(",u_torque_nm,u_steer_rad,f_a_true,f_a_est,f_b_true,f_b_est\n");
    for r in &result.rows {
        let vals = [r.t_s]
            .into_iter()
            .chain(r.truth)
            .chain(r.reference)
            .chain(r.measured)
            .chain(r.input)
            .chain([r.f_true[0], r.f_hat[0], r.f_true[1], r.f_hat[1]]);
        let line: Vec<String> = vals.map(|v| format!("{v:?}")).collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}

/// Writes `summary.json`, `series.csv` and `scenario.resolved.toml` into `dir`.
///
/// # Errors
/// [`OutputError`].
pub fn write(
    dir: &std::path::Path,
    scenario: &Scenario,
    result: &VelocityResult,
) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let json = serde_json::to_string_pretty(&result.summary).unwrap_or_default();
    write_atomic(dir, "summary.json", json.as_bytes())?;
    write_atomic(dir, "series.csv", series_csv(result).as_bytes())?;
    let resolved = toml::to_string(scenario).unwrap_or_default();
    write_atomic(dir, "scenario.resolved.toml", resolved.as_bytes())?;
    if let Some(c) = &result.internal_error {
        write_atomic(dir, "internal_error.txt", c.report().as_bytes())?;
    }
    Ok(())
}
