//! Validation of the Rapier plant against independent vehicle-dynamics facts
//! (`agvlab validate-plant VEHICLE`, and `tests/it/rapier_car_validation.rs`).
//!
//! For the car:
//! - steady-state cornering at 10 and 20 m/s, steer 0.5°–3°, flat ground, μ = 1: yaw-rate
//!   gain against the single-track model `r/δ = V/(l + K V²)` (bound 5 %), and the
//!   understeer gradient against `K = m/l (l_r/C_f − l_f/C_r)` (bound 10 %);
//! - step-steer yaw-rate rise time (10 → 90 %) against the single-track model's (20 %);
//! - on μ = 0.3 with 12° of steer, the lateral acceleration never above 1.05 μ g;
//! - straight line at constant torque: lateral drift over 100 m (< 0.01 m), and the
//!   acceleration against `T / (R (m + ΣI_w / R²))` (5 %).

use std::fmt::Write as _;

use nalgebra::DVector;

use super::Plant;
use crate::files::vehicle::VehicleSpec;
use crate::files::world::Fidelity;
use crate::math::integrate::rk4;
use crate::model::car::CarModel;
use crate::model::{GRAVITY_MPS2, ModelForm};

/// The checks take the [`Rig`] they run on (the multibody plant at [`DT`] by default).
pub use super::rig::{DT, Rig};

/// One validation check.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckResult {
    /// What was checked.
    pub name: String,
    /// The plant's figure.
    pub measured: f64,
    /// The independent reference figure.
    pub reference: f64,
    /// How the two are compared, e.g. "relative error 0.3 %" or "≤ 1.05 μg".
    pub comparison: String,
    /// Whether the bound holds.
    pub pass: bool,
}

/// Runs the plant from `v0` for `secs` with a PI speed hold (gain `gain` on the speed
/// error and its integral) whose output `cmd` goes into the input `input(t, cmd)`; the
/// truth at 1 kHz.
fn drive_with(
    spec: &VehicleSpec,
    rig: Rig,
    v0: f64,
    secs: f64,
    gain: f64,
    input: impl Fn(f64, f64) -> DVector<f64>,
) -> Vec<DVector<f64>> {
    let dt = rig.dt;
    let mut p = rig.plant(
        spec,
        &DVector::from_column_slice(&[0.0, 0.0, v0, 0.0, 0.0, 0.0]),
    );
    let mut integ = 0.0;
    let mut out = Vec::new();
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (secs / dt) as usize;
    for k in 0..n {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * dt;
        let e = v0 - p.truth()[2];
        integ += e * dt;
        if p.step(&input(t, gain * (e + integ)), dt).is_err() {
            break;
        }
        out.push(p.truth().clone());
    }
    out
}

/// The car with a speed hold at `v0` and steer `steer(t)`.
fn drive(
    spec: &VehicleSpec,
    rig: Rig,
    v0: f64,
    secs: f64,
    steer: impl Fn(f64) -> f64,
) -> Vec<DVector<f64>> {
    drive_with(spec, rig, v0, secs, 3000.0, |t, torque| {
        DVector::from_column_slice(&[torque, steer(t)])
    })
}

fn relative(name: String, measured: f64, reference: f64, bound: f64) -> CheckResult {
    let err = (measured - reference).abs() / reference.abs();
    CheckResult {
        name,
        measured,
        reference,
        comparison: format!(
            "rel. error {:.2} % (bound {:.0} %)",
            100.0 * err,
            100.0 * bound
        ),
        pass: err < bound,
    }
}

/// Steady-state cornering: yaw-rate gains at 10 and 20 m/s for 0.5°, 1°, 2°, 3°, then
/// the understeer gradient estimated at 20 m/s.
#[must_use]
pub fn steady_state_cornering(spec: &VehicleSpec) -> Vec<CheckResult> {
    steady_state_cornering_at(spec, Rig::DEFAULT)
}

fn steady_state_cornering_at(spec: &VehicleSpec, rig: Rig) -> Vec<CheckResult> {
    // On Magic Formula tires the linear theory holds at small slip only: 2° and 3° at
    // 20 m/s (a_y of 3 and 4.5 m/s²) are where the tire's nonlinearity shows.
    let degrees: &[f64] = if spec.tires.model == crate::files::vehicle::TireModelName::MagicFormula
    {
        &[0.5, 1.0]
    } else {
        &[0.5, 1.0, 2.0, 3.0]
    };
    let cp = spec.car_params();
    let l = cp.wheelbase_m();
    let mut out = Vec::new();
    let mut k_at_20 = Vec::new();
    for v0 in [10.0, 20.0] {
        for &deg in degrees {
            let delta = f64::to_radians(deg);
            let hist = drive(spec, rig, v0, 6.0, |t| if t > 0.5 { delta } else { 0.0 });
            let Some(last) = hist.last() else { continue };
            let (v, r) = (last[2], last[5]);
            let model = v / (l + cp.understeer_gradient() * v * v);
            out.push(relative(
                format!("yaw-rate gain r/δ (1/s), {v0} m/s, {deg}°"),
                r / delta,
                model,
                0.05,
            ));
            if v0 > 15.0 {
                // δ = (l + K V²) r / V  ⇒  K = (δ V / r − l) / V².
                k_at_20.push((delta * v / r - l) / (v * v));
            }
        }
    }
    #[allow(clippy::cast_precision_loss)]
    let k_plant = k_at_20.iter().sum::<f64>() / k_at_20.len().max(1) as f64;
    out.push(relative(
        "understeer gradient (rad/(m/s²))".to_owned(),
        k_plant,
        cp.understeer_gradient(),
        0.10,
    ));
    out
}

fn rise_time(t: &[f64], r: &[f64]) -> f64 {
    let fin = r.last().copied().unwrap_or(f64::NAN);
    let cross = |frac: f64| {
        t.iter()
            .zip(r)
            .find(|(_, v)| **v >= frac * fin)
            .map_or(f64::NAN, |(t, _)| *t)
    };
    cross(0.9) - cross(0.1)
}

/// Step steer of 1° at 15 m/s: yaw-rate rise time against the single-track model's.
#[must_use]
pub fn step_steer(spec: &VehicleSpec) -> CheckResult {
    step_steer_at(spec, Rig::DEFAULT)
}

fn step_steer_at(spec: &VehicleSpec, rig: Rig) -> CheckResult {
    let dt = rig.dt;
    let v0 = 15.0;
    let delta = f64::to_radians(1.0);
    let step = |t: f64| if t >= 0.5 { delta } else { 0.0 };
    let hist = drive(spec, rig, v0, 4.0, step);
    #[allow(clippy::cast_precision_loss)]
    let times: Vec<f64> = (0..hist.len()).map(|k| (k + 1) as f64 * dt).collect();
    let r_plant: Vec<f64> = hist.iter().map(|x| x[5]).collect();
    let model = CarModel::new(spec.car_params(), ModelForm::Full);
    let mut x = DVector::from_column_slice(&[0.0, 0.0, v0, 0.0, 0.0, 0.0]);
    let r_model: Vec<f64> = times
        .iter()
        .map(|&t| {
            x = rk4(
                &model,
                &x,
                &DVector::from_column_slice(&[0.0, step(t - dt)]),
                dt,
                1,
            );
            x[5]
        })
        .collect();
    relative(
        "step-steer yaw-rate rise time (s), 15 m/s, 1°".to_owned(),
        rise_time(&times, &r_plant),
        rise_time(&times, &r_model),
        0.20,
    )
}

/// μ = 0.3, 12° of steer at 15 m/s: the largest lateral acceleration.
#[must_use]
pub fn friction_limit(spec: &VehicleSpec) -> CheckResult {
    friction_limit_at(spec, Rig::DEFAULT)
}

fn friction_limit_at(spec: &VehicleSpec, rig: Rig) -> CheckResult {
    let dt = rig.dt;
    let mut low = spec.clone();
    low.tires.friction_coefficient = 0.3;
    let hist = drive(&low, rig, 15.0, 5.0, |t| {
        if t > 0.5 { f64::to_radians(12.0) } else { 0.0 }
    });
    let worst = hist
        .windows(2)
        .map(|w| ((w[1][3] - w[0][3]) / dt + w[1][5] * w[1][2]).abs())
        .fold(0.0, f64::max);
    let limit = 0.3 * GRAVITY_MPS2;
    CheckResult {
        name: "max abs(a_y) (m/s²) on μ = 0.3, 12° at 15 m/s".to_owned(),
        measured: worst,
        reference: limit,
        comparison: format!("{:.4} μg (bound 1.05 μg)", worst / limit),
        pass: worst <= 1.05 * limit,
    }
}

/// Constant 1000 N·m from 2 m/s for 100 m: lateral drift and acceleration.
#[must_use]
pub fn straight_line(spec: &VehicleSpec) -> Vec<CheckResult> {
    straight_line_at(spec, Rig::DEFAULT)
}

fn straight_line_at(spec: &VehicleSpec, rig: Rig) -> Vec<CheckResult> {
    let dt = rig.dt;
    let torque = 1000.0;
    let mut p = rig.plant(
        spec,
        &DVector::from_column_slice(&[0.0, 0.0, 2.0, 0.0, 0.0, 0.0]),
    );
    let mut hist = vec![p.truth().clone()];
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let cap = (60.0 / dt) as usize;
    while p.truth()[0] < 100.0 && hist.len() < cap {
        if p.step(&DVector::from_column_slice(&[torque, 0.0]), dt)
            .is_err()
        {
            break;
        }
        hist.push(p.truth().clone());
    }
    let drift = hist.iter().map(|x| x[1].abs()).fold(0.0, f64::max);
    let (m, rw, iw) = (
        spec.chassis.mass_kg,
        spec.wheels.radius_m,
        spec.wheels.inertia_kgm2,
    );
    let a_theory = torque / (rw * (m + 4.0 * iw / (rw * rw)));
    // Mean over 1.5–3.5 s, once the squat (pitch) transient of the suspension has decayed.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let at = |t: f64| hist.get((t / dt).round() as usize);
    let a_plant = match (at(1.5), at(3.5)) {
        (Some(a), Some(b)) => (b[2] - a[2]) / 2.0,
        _ => f64::NAN,
    };
    vec![
        CheckResult {
            name: "lateral drift (m) over 100 m at 1000 N·m".to_owned(),
            measured: drift,
            reference: 0.0,
            comparison: "bound 0.01 m".to_owned(),
            pass: drift < 0.01,
        },
        relative(
            "acceleration (m/s²) at 1000 N·m vs T/(R(m + ΣI_w/R²))".to_owned(),
            a_plant,
            a_theory,
            0.05,
        ),
    ]
}

/// The 4WS vehicle with a speed hold at `v0` and front and rear steer from t = 0.5 s.
fn drive_ws4(
    spec: &VehicleSpec,
    rig: Rig,
    v0: f64,
    secs: f64,
    front: f64,
    rear: f64,
) -> Vec<DVector<f64>> {
    drive_with(spec, rig, v0, secs, 4000.0, |t, traction| {
        let (df, dr) = if t > 0.5 { (front, rear) } else { (0.0, 0.0) };
        DVector::from_column_slice(&[traction, df, dr])
    })
}

/// 4WS checks: counter-phase rear steer shortens the turning radius as kinematics
/// predicts (`R = l/(tan δ_f − tan δ_r)` against `l/tan δ_f`, at a low 4 m/s where slip is
/// small), and in-phase steer moves the vehicle sideways with yaw rate near zero.
#[must_use]
pub fn validate_ws4(spec: &VehicleSpec) -> Vec<CheckResult> {
    validate_ws4_at(spec, Rig::DEFAULT)
}

/// [`validate_ws4`] at physics step `dt` (s).
#[must_use]
pub fn validate_ws4_at(spec: &VehicleSpec, rig: Rig) -> Vec<CheckResult> {
    let l = spec.chassis.lf_m + spec.chassis.lr_m;
    let (v_low, delta) = (4.0, f64::to_radians(3.0));
    let radius = |h: &[DVector<f64>]| h.last().map_or(f64::NAN, |x| x[2] / x[5]);
    let r_front = radius(&drive_ws4(spec, rig, v_low, 8.0, delta, 0.0));
    let r_counter = radius(&drive_ws4(spec, rig, v_low, 8.0, delta, -delta));
    let kinematic_ratio = delta.tan() / (delta.tan() + delta.tan());
    let mut out = vec![
        relative(
            format!(
                "turning radius (m), front steer {:.0}°, {v_low} m/s, vs l/tan δ",
                delta.to_degrees()
            ),
            r_front,
            l / delta.tan(),
            0.10,
        ),
        relative(
            "turning-radius ratio counter-phase / front-only vs kinematics".to_owned(),
            r_counter / r_front,
            kinematic_ratio,
            0.10,
        ),
    ];
    // In phase: a crab. Compare the yaw rate with the front-only one at the same speed.
    let v = 10.0;
    let d = f64::to_radians(2.0);
    let front_only = drive_ws4(spec, rig, v, 4.0, d, 0.0);
    let in_phase = drive_ws4(spec, rig, v, 4.0, d, d);
    let r_f = front_only.last().map_or(f64::NAN, |x| x[5]);
    let last = in_phase
        .last()
        .cloned()
        .unwrap_or_else(|| DVector::from_element(6, f64::NAN));
    out.push(CheckResult {
        name: format!(
            "in-phase steer {:.0}° at {v} m/s: yaw rate vs front-only (rad/s)",
            d.to_degrees()
        ),
        measured: last[5],
        reference: r_f,
        comparison: format!(
            "abs(r) = {:.1} % of front-only (bound 10 %)",
            100.0 * (last[5] / r_f).abs()
        ),
        pass: (last[5] / r_f).abs() < 0.10,
    });
    out.push(relative(
        "in-phase lateral velocity V_y (m/s) vs kinematic V tan δ".to_owned(),
        last[3],
        v * d.tan(),
        0.25,
    ));
    out
}

/// The truck–trailer at a constant `(v, ω)` command through its adapter for `secs`,
/// from a straight start at `v`.
fn drive_truck(spec: &VehicleSpec, rig: Rig, v: f64, omega: f64, secs: f64) -> Vec<DVector<f64>> {
    let dt = rig.dt;
    let li = spec.truck_params().hitch_to_axle_m;
    let x0 = DVector::from_column_slice(&[0.0, 0.0, 0.0, -li, 0.0, 0.0]);
    let mut p = rig.plant_in(spec, super::rapier::PlantWorld::default(), &x0, v);
    let u = DVector::from_column_slice(&[v, omega]);
    let mut out = Vec::new();
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (secs / dt) as usize;
    for _ in 0..n {
        if p.step(&u, dt).is_err() {
            break;
        }
        out.push(p.truth().clone());
    }
    out
}

/// Truck–trailer checks on a steady circle at low speed (where tire slip is small):
/// the hitch angle against the kinematic steady state `θ − ψ = asin(L_i/R_h) + atan(h/R)`
/// (hitch `h` behind the rear axle, `R_h = √(R² + h²)`), and the trailer's off-tracking
/// `R − √(R_h² − L_i²)`, both at the truck's measured rear-axle radius `R`; that radius
/// against the adapter's kinematic `v/ω`; and a straight run: lateral drift of truck and
/// trailer over 100 m.
#[must_use]
pub fn validate_truck(spec: &VehicleSpec) -> Vec<CheckResult> {
    validate_truck_at(spec, Rig::DEFAULT)
}

/// [`validate_truck`] at physics step `dt` (s).
#[must_use]
pub fn validate_truck_at(spec: &VehicleSpec, rig: Rig) -> Vec<CheckResult> {
    let dt = rig.dt;
    let li = spec.truck_params().hitch_to_axle_m;
    let h = spec.hitch.as_ref().map_or(0.0, |x| x.offset_m);
    let (v, r_cmd) = (2.0, 12.0);
    let hist = drive_truck(spec, rig, v, v / r_cmd, 60.0);
    // Steady state: the last 10 s (the hitch angle settles over a few L_i of travel).
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let last_10_s = (10.0 / dt).round() as usize;
    let tail = &hist[hist.len().saturating_sub(last_10_s)..];
    let (Some(first), Some(last)) = (tail.first(), tail.last()) else {
        return Vec::new();
    };
    #[allow(clippy::cast_precision_loss)]
    let secs = tail.len() as f64 * dt;
    let dtheta = crate::math::angle::wrap_pi(last[2] - first[2]);
    let omega = dtheta / secs;
    let path: f64 = tail
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    let radius = path / dtheta;
    #[allow(clippy::cast_precision_loss)]
    let mean =
        |f: &dyn Fn(&DVector<f64>) -> f64| tail.iter().map(f).sum::<f64>() / tail.len() as f64;
    let hitch = mean(&|x| crate::math::angle::wrap_pi(x[2] - x[5]));
    // Circle centre from each rear-axle sample: R to the left of the heading.
    let trailer_radius = mean(&|x| {
        let (cx, cy) = (x[0] - radius * x[2].sin(), x[1] + radius * x[2].cos());
        (x[3] - cx).hypot(x[4] - cy)
    });
    let r_h = radius.hypot(h);
    let hitch_kin = (li / r_h).asin() + (h / radius).atan();
    let off_kin = radius - (r_h * r_h - li * li).sqrt();
    let mut out = vec![
        relative(
            format!("truck rear-axle radius (m) at {v} m/s vs v/ω = {r_cmd} m"),
            radius,
            r_cmd,
            0.05,
        ),
        relative(
            format!("steady hitch angle θ − ψ (rad) on R = {radius:.2} m vs kinematic"),
            hitch,
            hitch_kin,
            0.05,
        ),
        relative(
            "trailer off-tracking R − R_i (m) vs kinematic".to_owned(),
            radius - trailer_radius,
            off_kin,
            0.10,
        ),
        relative(
            "speed held by the adapter (m/s)".to_owned(),
            path / secs,
            v,
            0.02,
        ),
    ];
    let _ = omega;
    let straight = drive_truck(spec, rig, 5.0, 0.0, 100.0 / 5.0);
    let drift = straight
        .iter()
        .map(|x| x[1].abs().max(x[4].abs()))
        .fold(0.0, f64::max);
    out.push(CheckResult {
        name: "lateral drift of truck and trailer (m) over 100 m at 5 m/s".to_owned(),
        measured: drift,
        reference: 0.0,
        comparison: "bound 0.01 m".to_owned(),
        pass: drift < 0.01,
    });
    out
}

/// The checks of a car on Magic Formula tires: its small-slip yaw-rate gain against the
/// same car on the linear tires of its file (1 %), the steady-state circular test
/// (ISO 4138 manner, R = 50 m) — the linear twin's understeer gradient against the
/// linear theory (5 %: the test itself), the MF car's at least that and within 20 % (load
/// transfer on load-sensitive tires adds understeer even at 0.2 g) — and its largest lateral
/// acceleration against `μ_y g` of the tires at their static loads (within 80–105 %) —
/// the relaxation lag of a 1° step steer at 15 m/s (the delay the lag adds to the yaw
/// rate's half-rise time, against the front tires' `σ_α/V`, 50 %), and braking in a turn
/// (the front-left tire's lateral force falls as the combined-slip formula says, 1 %).
#[must_use]
pub fn validate_tires(spec: &VehicleSpec, fidelity: Fidelity) -> Vec<CheckResult> {
    let rig = Rig { dt: DT, fidelity };
    use super::handling;
    use super::tire::{Road, TireModel};
    let mut linear = spec.clone();
    linear.tires.model = crate::files::vehicle::TireModelName::Linear;
    linear.tires.magic_formula = None;
    let mut out = Vec::new();
    for v0 in [10.0, 20.0] {
        // Small slip: 0.5° (a_y of 0.3 and 0.8 m/s²).
        let delta = 0.5f64.to_radians();
        let gain = |s: &VehicleSpec| {
            drive(s, rig, v0, 6.0, |t| if t > 0.5 { delta } else { 0.0 })
                .last()
                .map_or(f64::NAN, |x| x[5] / delta)
        };
        out.push(relative(
            format!("MF vs linear tires: yaw-rate gain r/δ (1/s), {v0} m/s, 0.5°"),
            gain(spec),
            gain(&linear),
            0.01,
        ));
    }
    let circle = handling::circular_test(spec, fidelity, 50.0, 0.15);
    let theory = spec.car_params().understeer_gradient();
    out.push(relative(
        "circular test R = 50 m, linear tires: understeer gradient (rad/(m/s²)) vs theory"
            .to_owned(),
        handling::circular_test(&linear, fidelity, 50.0, 0.15).gradient,
        theory,
        0.05,
    ));
    let mut mf_gradient = relative(
        "circular test R = 50 m, MF tires: understeer gradient (rad/(m/s²)) vs theory, ≥ it"
            .to_owned(),
        circle.gradient,
        theory,
        0.20,
    );
    mf_gradient.pass &= circle.gradient >= theory;
    out.push(mf_gradient);
    let tires = super::rapier::axle_tires(spec);
    let mf = |i: usize| match tires.get(i).map(|t| &t.2.model) {
        Some(TireModel::MagicFormula(m)) => Some((m.coefficients, tires[i].1)),
        _ => None,
    };
    // The axles' μ_y at their static loads, weighted by the loads.
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..tires.len() {
        if let Some((c, load)) = mf(i) {
            num += c.friction(load, &Road::NOMINAL).1 * load;
            den += load;
        }
    }
    let mu = spec.tires.friction_coefficient * num / den;
    let limit = mu * crate::model::GRAVITY_MPS2;
    let ratio = circle.max_lateral_accel_mps2 / limit;
    out.push(CheckResult {
        name: format!("circular test R = 50 m: largest a_y held (m/s²) vs μ_y g (μ_y = {mu:.3})"),
        measured: circle.max_lateral_accel_mps2,
        reference: limit,
        comparison: format!("{:.1} % of μ_y g (bound 80–105 %)", 100.0 * ratio),
        pass: (0.80..=1.05).contains(&ratio),
    });
    // Relaxation: the same car without the lag.
    let mut no_lag = spec.clone();
    if let Some(t) = no_lag.tires.magic_formula.as_mut() {
        for a in [&mut t.front, &mut t.rear, &mut t.trailer]
            .into_iter()
            .flatten()
        {
            a.coefficients.insert("lambda_sigma_alpha".to_owned(), 0.0);
            a.coefficients.insert("lambda_sigma_kappa".to_owned(), 0.0);
        }
    }
    let v = 15.0;
    let delay = handling::step_steer_half_time(spec, fidelity, v, 1.0)
        - handling::step_steer_half_time(&no_lag, fidelity, v, 1.0);
    let sigma = mf(0).map_or(f64::NAN, |(c, load)| c.relaxation_lengths(load).1);
    out.push(relative(
        format!(
            "step steer 1° at {v} m/s: delay the relaxation adds (s) vs σ_α/V (σ_α = {sigma:.3} m)"
        ),
        delay,
        sigma / v,
        0.5,
    ));
    // Braking in a turn: the front-left tire before and 0.3 s into the braking.
    let [before, during] = handling::braking_in_a_turn(spec, fidelity, 50.0, 14.0, -1500.0);
    if let Some((c, _)) = mf(0) {
        let road = Road {
            stiffness_scale: 1.0,
            friction: spec.tires.friction_coefficient,
        };
        let (alpha, kappa, fz, fy) = during;
        let pure = c.pure_forces(fz, &road, alpha.tan(), 0.0).1;
        let combined = c.forces(fz, &road, alpha.tan(), kappa).1;
        let mut check = relative(
            format!(
                "braking in a turn (R = 50 m, 14 m/s, −1500 N·m): front-left F_y/F_y0 at κ = {kappa:.3} vs G_yκ"
            ),
            fy / pure,
            combined / pure,
            0.01,
        );
        // And the braking did take lateral force.
        check.pass &= fy / pure < 0.99;
        out.push(check);
        let _ = before;
    }
    out
}

/// Coasting speed loss over 4 s after 1 s of settling, from 15 m/s with no torque and
/// no steer, on a straight OpenDRIVE road of grade `grade` (the plant's road surface).
fn coast_on_grade(spec: &VehicleSpec, rig: Rig, grade: f64) -> f64 {
    use crate::road::{Leg, Network, RoadTrack};
    let text = format!(
        r#"<OpenDRIVE><header revMajor="1" revMinor="6"/>
  <road id="1" length="600" junction="-1">
    <planView><geometry s="0" x="0" y="0" hdg="0" length="600"><line/></geometry></planView>
    <elevationProfile><elevation s="0" a="0" b="{grade}" c="0" d="0"/></elevationProfile>
    <lanes><laneSection s="0"><center><lane id="0" type="none"/></center>
      <right><lane id="-1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane></right>
    </laneSection></lanes>
  </road>
</OpenDRIVE>"#
    );
    let Ok(network) = Network::parse(std::path::Path::new("grade.xodr"), &text) else {
        return f64::NAN;
    };
    let legs = vec![Leg {
        road: "1".to_owned(),
        lane: -1,
    }];
    let Ok(track) = RoadTrack::from_network("grade.xodr".into(), network, legs, Vec::new()) else {
        return f64::NAN;
    };
    let world = super::rapier::PlantWorld {
        road: Some(std::sync::Arc::new(track.surface_mesh(2.0))),
        ..super::rapier::PlantWorld::default()
    };
    let dt = rig.dt;
    let x0 = DVector::from_column_slice(&[20.0, -1.75, 15.0, 0.0, 0.0, 0.0]);
    let mut p = rig.plant_in(spec, world, &x0, 0.0);
    let zero = DVector::zeros(2);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let (settle, end) = ((1.0 / dt).round() as usize, (5.0 / dt).round() as usize);
    let mut v = [0.0; 2];
    for k in 1..=end {
        if p.step(&zero, dt).is_err() {
            return f64::NAN;
        }
        if k == settle {
            v[0] = p.truth()[2];
        }
    }
    v[1] = p.truth()[2];
    v[0] - v[1]
}

/// Coasting up a 4 % road grade: the deceleration over the level road's (the plant's
/// own losses) against `g sin(atan 0.04)` (bound 5 %).
#[must_use]
pub fn road_grade_at(spec: &VehicleSpec, rig: Rig) -> CheckResult {
    let level = coast_on_grade(spec, rig, 0.0) / 4.0;
    let up = coast_on_grade(spec, rig, 0.04) / 4.0;
    relative(
        "coasting up a 4 % road grade: deceleration beyond the level road's (m/s²) vs g sin(grade)"
            .to_owned(),
        up - level,
        GRAVITY_MPS2 * 0.04f64.atan().sin(),
        0.05,
    )
}

/// All checks for a car.
#[must_use]
pub fn validate_car(spec: &VehicleSpec) -> Vec<CheckResult> {
    validate_car_at(spec, Rig::DEFAULT)
}

/// [`validate_car`] at physics step `dt` (s).
#[must_use]
pub fn validate_car_at(spec: &VehicleSpec, rig: Rig) -> Vec<CheckResult> {
    let mut out = steady_state_cornering_at(spec, rig);
    out.push(step_steer_at(spec, rig));
    out.push(friction_limit_at(spec, rig));
    out.extend(straight_line_at(spec, rig));
    out.push(road_grade_at(spec, rig));
    if spec.tires.model == crate::files::vehicle::TireModelName::MagicFormula {
        out.extend(validate_tires(spec, rig.fidelity));
    }
    out
}

/// The checks as a markdown table.
#[must_use]
pub fn table(checks: &[CheckResult]) -> String {
    let mut s =
        String::from("| check | plant | reference | comparison | pass |\n|---|---|---|---|---|\n");
    for c in checks {
        let _ = writeln!(
            s,
            "| {} | {:.5} | {:.5} | {} | {} |",
            c.name,
            c.measured,
            c.reference,
            c.comparison,
            if c.pass { "yes" } else { "NO" }
        );
    }
    s
}
