//! Contract: the Rapier car plant against independent vehicle-dynamics facts (issue 4,
//! validation items for the car).
//! (a) steady-state cornering at 10 and 20 m/s, steer 0.5°–3°, flat ground, μ = 1:
//!     yaw-rate gain within 5 % of the single-track model with the same parameters, and
//!     the understeer gradient within 10 % of `m/l (l_r/C_f − l_f/C_r)`;
//! (b) step-steer yaw-rate rise time within 20 % of the single-track model's;
//! (c) on μ = 0.3 with large steer the lateral acceleration never exceeds 1.05 μ g;
//! (d) straight line at constant torque: lateral drift < 0.01 m over 100 m, initial
//!     acceleration within 5 % of `T / (R (m + ΣI_w / R²))`.

use std::path::Path;

use agvlab::math::integrate::rk4;
use agvlab::model::car::CarModel;
use agvlab::model::{GRAVITY_MPS2, ModelForm};
use agvlab::plant::Plant;
use agvlab::plant::rapier::RapierPlant;
use agvlab::spec::vehicle::VehicleSpec;
use nalgebra::DVector;

const DT: f64 = 0.001;

fn car() -> VehicleSpec {
    VehicleSpec::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("vehicles/car.toml"))
        .expect("car.toml")
}

/// Runs the plant with a PI speed hold at `v0` and steer `steer(t)`; returns the truth
/// history at 1 kHz.
fn drive(spec: &VehicleSpec, v0: f64, secs: f64, steer: impl Fn(f64) -> f64) -> Vec<DVector<f64>> {
    let mut p = RapierPlant::car(
        spec,
        &DVector::from_column_slice(&[0.0, 0.0, v0, 0.0, 0.0, 0.0]),
        DT,
    );
    let mut integ = 0.0;
    let mut out = Vec::new();
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (secs / DT) as usize;
    for k in 0..n {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * DT;
        let e = v0 - p.truth()[2];
        integ += e * DT;
        let torque = 3000.0 * e + 3000.0 * integ;
        p.step(&DVector::from_column_slice(&[torque, steer(t)]), DT)
            .expect("finite");
        out.push(p.truth().clone());
    }
    out
}

#[test]
fn steady_state_cornering_matches_the_single_track_model() {
    let spec = car();
    let cp = spec.car_params();
    let l = cp.wheelbase_m();
    let mut k_estimates = Vec::new();
    for v0 in [10.0, 20.0] {
        for deg in [0.5, 1.0, 2.0, 3.0] {
            let delta = f64::to_radians(deg);
            let hist = drive(&spec, v0, 6.0, |t| if t > 0.5 { delta } else { 0.0 });
            let last = hist.last().expect("samples");
            let (v, r) = (last[2], last[5]);
            let gain_model = v / (l + cp.understeer_gradient() * v * v);
            let gain = r / delta;
            let err = (gain - gain_model).abs() / gain_model;
            eprintln!(
                "V {v0} m/s, steer {deg} deg: yaw-rate gain {gain:.4} vs single-track {gain_model:.4} ({:.2} %)",
                100.0 * err
            );
            assert!(err < 0.05, "V {v0}, {deg} deg: gain {gain} vs {gain_model}");
            // δ = (l + K V²) r / V  ⇒  K = (δ V / r − l) / V².
            k_estimates.push((delta * v / r - l) / (v * v));
        }
    }
    // The understeer gradient is best resolved at the higher speed.
    let k_plant: f64 = k_estimates[4..].iter().sum::<f64>() / 4.0;
    let k_theory = cp.understeer_gradient();
    eprintln!("understeer gradient: plant {k_plant:.5e}, theory {k_theory:.5e} rad/(m/s^2)");
    assert!(
        (k_plant - k_theory).abs() < 0.10 * k_theory,
        "{k_plant} vs {k_theory}"
    );
}

fn rise_time(t: &[f64], r: &[f64], t_step: f64) -> f64 {
    let fin = *r.last().expect("samples");
    let t10 = t
        .iter()
        .zip(r)
        .find(|(_, v)| **v >= 0.1 * fin)
        .map_or(f64::NAN, |(t, _)| *t);
    let t90 = t
        .iter()
        .zip(r)
        .find(|(_, v)| **v >= 0.9 * fin)
        .map_or(f64::NAN, |(t, _)| *t);
    let _ = t_step;
    t90 - t10
}

#[test]
fn step_steer_rise_time_matches_the_single_track_model() {
    let spec = car();
    let v0 = 15.0;
    let delta = f64::to_radians(1.0);
    let step = |t: f64| if t >= 0.5 { delta } else { 0.0 };
    let hist = drive(&spec, v0, 4.0, step);
    #[allow(clippy::cast_precision_loss)]
    let times: Vec<f64> = (0..hist.len()).map(|k| (k + 1) as f64 * DT).collect();
    let r_plant: Vec<f64> = hist.iter().map(|x| x[5]).collect();
    let model = CarModel::new(spec.car_params(), ModelForm::Full);
    let mut x = DVector::from_column_slice(&[0.0, 0.0, v0, 0.0, 0.0, 0.0]);
    let mut r_model = Vec::new();
    for &t in &times {
        x = rk4(
            &model,
            &x,
            &DVector::from_column_slice(&[0.0, step(t - DT)]),
            DT,
            1,
        );
        r_model.push(x[5]);
    }
    let (tp, tm) = (
        rise_time(&times, &r_plant, 0.5),
        rise_time(&times, &r_model, 0.5),
    );
    eprintln!("step steer at {v0} m/s: yaw-rate rise time plant {tp:.3} s, single-track {tm:.3} s");
    assert!((tp - tm).abs() < 0.2 * tm, "{tp} vs {tm}");
}

#[test]
fn lateral_acceleration_saturates_at_the_friction_limit() {
    let mut spec = car();
    spec.tires.friction_coefficient = 0.3;
    let v0 = 15.0;
    let hist = drive(&spec, v0, 5.0, |t| {
        if t > 0.5 { f64::to_radians(12.0) } else { 0.0 }
    });
    let mut worst = 0.0_f64;
    for w in hist.windows(2) {
        // a_y = V̇_y + r V_x (body frame).
        let ay = (w[1][3] - w[0][3]) / DT + w[1][5] * w[1][2];
        worst = worst.max(ay.abs());
    }
    let limit = 0.3 * GRAVITY_MPS2;
    eprintln!("mu = 0.3, 12 deg steer at 15 m/s: max |a_y| {worst:.3} m/s^2 (mu g = {limit:.3})");
    assert!(worst <= 1.05 * limit, "{worst} > 1.05 * {limit}");
    // And it does saturate: the linear model would demand far more.
    assert!(worst > 0.7 * limit);
}

#[test]
fn straight_line_at_constant_torque() {
    let spec = car();
    let torque = 1000.0;
    let mut p = RapierPlant::car(
        &spec,
        &DVector::from_column_slice(&[0.0, 0.0, 2.0, 0.0, 0.0, 0.0]),
        DT,
    );
    let mut hist = vec![p.truth().clone()];
    while p.truth()[0] < 100.0 {
        p.step(&DVector::from_column_slice(&[torque, 0.0]), DT)
            .expect("finite");
        hist.push(p.truth().clone());
    }
    let drift = hist.iter().map(|x| x[1].abs()).fold(0.0, f64::max);
    let (m, rw, iw) = (
        spec.chassis.mass_kg,
        spec.wheels.radius_m,
        spec.wheels.inertia_kgm2,
    );
    let a_theory = torque / (rw * (m + 4.0 * iw / (rw * rw)));
    // Initial acceleration: mean over 1.5–3.5 s, once the squat (pitch) transient of the
    // 1.4 Hz suspension has decayed (the reference point sits below the chassis CoM, so
    // pitching shows in its velocity).
    let a_plant = (hist[3500][2] - hist[1500][2]) / 2.0;
    eprintln!(
        "constant torque {torque} N m: lateral drift {drift:.2e} m over 100 m; acceleration {a_plant:.4} vs {a_theory:.4} m/s^2"
    );
    assert!(drift < 0.01, "drift {drift}");
    assert!(
        (a_plant - a_theory).abs() < 0.05 * a_theory,
        "{a_plant} vs {a_theory}"
    );
}
