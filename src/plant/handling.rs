//! Handling tests of the car on the Rapier plant that show its tires: the steady-state
//! circular test in the manner of ISO 4138 (constant radius, speed raised slowly), the
//! relaxation lag in a step steer, and braking in a turn (combined slip).
//!
//! **Steady-state circular test.** A driver holds the car on a circle of radius `R`
//! (feed-forward `l/R` plus feedback on the distance to the circle, its integral and
//! the heading error) while a PI speed hold raises the speed slowly. Sampled every
//! 0.1 s while the car is within 0.25 m of the circle: the steer angle against the
//! lateral acceleration `a_y = V_x r` is the understeer characteristic. Its slope in
//! the linear range (`a_y` from 1.25 to 2.5 m/s², once the driver has settled) is the
//! understeer gradient, compared with
//! `K = m/l (l_r/C_f − l_f/C_r)`; its end, the largest lateral acceleration the car
//! holds on the circle, with `μ g`.

use nalgebra::DVector;

use super::Plant;
use super::rapier::RapierPlant;
use super::rig::Rig;
use crate::files::vehicle::VehicleSpec;
use crate::files::world::Fidelity;
use crate::math::angle::wrap_pi;

/// The plant of `fidelity` on flat ground at `x0`, at [`DT`].
fn plant(spec: &VehicleSpec, fidelity: Fidelity, x0: &DVector<f64>) -> RapierPlant {
    Rig { dt: DT, fidelity }.plant(spec, x0)
}

/// One sample of the circular test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleSample {
    /// Time, s.
    pub t_s: f64,
    /// Forward speed, m/s.
    pub speed_mps: f64,
    /// Lateral acceleration `V_x r`, m/s².
    pub lateral_accel_mps2: f64,
    /// Steer angle commanded, rad.
    pub steer_rad: f64,
    /// Distance from the circle, m (positive outside).
    pub off_circle_m: f64,
}

/// The understeer characteristic of a circular test.
#[derive(Debug, Clone, PartialEq)]
pub struct Understeer {
    /// The samples while on the circle.
    pub samples: Vec<CircleSample>,
    /// The slope `dδ/da_y` for `a_y` in `[1.25, 2.5]` m/s², rad/(m/s²).
    pub gradient: f64,
    /// The largest lateral acceleration held on the circle, m/s².
    pub max_lateral_accel_mps2: f64,
}

/// Physics step, s.
const DT: f64 = 0.001;

/// The circular test on radius `radius_m`, the speed raised at `accel_mps2` from 5 m/s,
/// until the car leaves the circle by more than 1 m, the steer saturates or 200 s pass.
#[must_use]
pub fn circular_test(
    spec: &VehicleSpec,
    fidelity: Fidelity,
    radius_m: f64,
    accel_mps2: f64,
) -> Understeer {
    let l = spec.chassis.lf_m + spec.chassis.lr_m;
    let max_steer = spec.steering.max_steer_deg.to_radians();
    let v0 = 5.0;
    // Start on the circle (centre at (0, R)), heading along it, at v0.
    let mut p = plant(
        spec,
        fidelity,
        &DVector::from_column_slice(&[0.0, 0.0, v0, 0.0, 0.0, 0.0]),
    );
    let (mut int_v, mut int_e) = (0.0, 0.0);
    let mut samples = Vec::new();
    let steps = (200.0 / DT) as usize;
    let every = (0.1 / DT) as usize;
    for k in 0..steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * DT;
        let x = p.truth().clone();
        let (px, py, vx, psi, r) = (x[0], x[1], x[2], x[4], x[5]);
        let (dx, dy) = (px, py - radius_m);
        let off = dx.hypot(dy) - radius_m;
        let tangent = dy.atan2(dx) + std::f64::consts::FRAC_PI_2;
        let e_psi = wrap_pi(psi - tangent);
        int_e += off * DT;
        let steer =
            (l / radius_m + 0.1 * off + 0.1 * int_e - 0.8 * e_psi).clamp(-max_steer, max_steer);
        let v_ref = v0 + accel_mps2 * t;
        let e_v = v_ref - vx;
        int_v += e_v * DT;
        let torque = 3000.0 * (e_v + int_v);
        if k % every == 0 && t > 5.0 {
            samples.push(CircleSample {
                t_s: t,
                speed_mps: vx,
                lateral_accel_mps2: vx * r,
                steer_rad: steer,
                off_circle_m: off,
            });
        }
        if off.abs() > 1.0 || steer.abs() >= max_steer {
            break;
        }
        if p.step(&DVector::from_column_slice(&[torque, steer]), DT)
            .is_err()
        {
            break;
        }
    }
    let held: Vec<CircleSample> = samples
        .into_iter()
        .filter(|s| s.off_circle_m.abs() < 0.25)
        .collect();
    let linear: Vec<(f64, f64)> = held
        .iter()
        .filter(|s| s.t_s > 15.0 && (1.25..=2.5).contains(&s.lateral_accel_mps2))
        .map(|s| (s.lateral_accel_mps2, s.steer_rad))
        .collect();
    let gradient = slope(&linear);
    let max_lateral_accel_mps2 = held
        .iter()
        .map(|s| s.lateral_accel_mps2)
        .fold(0.0, f64::max);
    Understeer {
        samples: held,
        gradient,
        max_lateral_accel_mps2,
    }
}

/// Least-squares slope of `y` on `x`.
fn slope(points: &[(f64, f64)]) -> f64 {
    #[allow(clippy::cast_precision_loss)]
    let n = points.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    sxy / sxx
}

/// The yaw rate of a step steer of `deg` at `v` m/s (from t = 0.5 s) for 3 s, and the
/// time it first reaches half its final value, s after the step.
#[must_use]
pub fn step_steer_half_time(spec: &VehicleSpec, fidelity: Fidelity, v: f64, deg: f64) -> f64 {
    let delta = deg.to_radians();
    let mut p = plant(
        spec,
        fidelity,
        &DVector::from_column_slice(&[0.0, 0.0, v, 0.0, 0.0, 0.0]),
    );
    let mut int_v = 0.0;
    let mut hist = Vec::new();
    let steps = (3.5 / DT) as usize;
    for k in 0..steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * DT;
        let e_v = v - p.truth()[2];
        int_v += e_v * DT;
        let steer = if t >= 0.5 { delta } else { 0.0 };
        if p.step(
            &DVector::from_column_slice(&[3000.0 * (e_v + int_v), steer]),
            DT,
        )
        .is_err()
        {
            break;
        }
        hist.push((t + DT - 0.5, p.truth()[5]));
    }
    let fin = hist.last().map_or(f64::NAN, |h| h.1);
    hist.iter()
        .find(|(t, r)| *t > 0.0 && *r >= 0.5 * fin)
        .map_or(f64::NAN, |h| h.0)
}

/// Braking in a turn: the car on a circle of `radius_m` at `v` m/s; at 15 s a brake
/// torque `brake_nm` (negative, on the driven wheels) for 0.5 s. Returns, for the front
/// left tire, its state just before the braking and 0.3 s into it:
/// `(α (rad), κ, F_z (N), F_y (N))` each.
#[must_use]
pub fn braking_in_a_turn(
    spec: &VehicleSpec,
    fidelity: Fidelity,
    radius_m: f64,
    v: f64,
    brake_nm: f64,
) -> [(f64, f64, f64, f64); 2] {
    let l = spec.chassis.lf_m + spec.chassis.lr_m;
    let mut p = plant(
        spec,
        fidelity,
        &DVector::from_column_slice(&[0.0, 0.0, v, 0.0, 0.0, 0.0]),
    );
    let (mut int_v, mut int_e) = (0.0, 0.0);
    let mut out = [(f64::NAN, f64::NAN, f64::NAN, f64::NAN); 2];
    let mut held_steer = 0.0;
    let steps = (15.3 / DT) as usize;
    for k in 0..steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * DT;
        let x = p.truth().clone();
        let (dx, dy) = (x[0], x[1] - radius_m);
        let off = dx.hypot(dy) - radius_m;
        let e_psi = wrap_pi(x[4] - (dy.atan2(dx) + std::f64::consts::FRAC_PI_2));
        int_e += off * DT;
        let braking = t >= 15.0;
        // The driver holds the steer while braking (a fixed-steer brake-in-turn).
        if !braking {
            held_steer = l / radius_m + 0.05 * off + 0.02 * int_e - 0.8 * e_psi;
        }
        let steer = held_steer;
        let e_v = v - x[2];
        if !braking {
            int_v += e_v * DT;
        }
        let torque = if braking {
            brake_nm
        } else {
            3000.0 * (e_v + int_v)
        };
        let sample = |p: &RapierPlant| {
            let s = p.tire_states()[0];
            (s.slip_angle_rad, s.slip_ratio, p.normal_loads()[0], s.fy_n)
        };
        if (t - 14.999).abs() < 0.5 * DT {
            out[0] = sample(&p);
        }
        if p.step(&DVector::from_column_slice(&[torque, steer]), DT)
            .is_err()
        {
            break;
        }
        if (t - 15.299).abs() < 0.5 * DT {
            out[1] = sample(&p);
        }
    }
    out
}

/// Handwheel-to-road-wheel steering ratio used to turn the NHTSA and FMVSS 126
/// handwheel rates into road-wheel rates (the plant steers the road wheels).
pub const STEERING_RATIO: f64 = 16.0;

/// 50 mph, the speed of NHTSA's fishhook and (80 km/h ≈) FMVSS 126's sine with dwell.
pub const ROLLOVER_TEST_SPEED_MPS: f64 = 22.352;

/// One sample of an open-loop manoeuvre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ManeuverSample {
    /// Time from the start of the steering, s.
    pub t_s: f64,
    /// Road-wheel steer commanded, rad.
    pub steer_rad: f64,
    /// Forward speed, m/s.
    pub speed_mps: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate_radps: f64,
    /// Lateral acceleration `V_x r + V̇_y`, m/s² (finite difference of `V_y`).
    pub lateral_accel_mps2: f64,
    /// Chassis roll angle, rad (positive: right side down).
    pub roll_rad: f64,
    /// Both left wheels off the ground.
    pub left_lifted: bool,
    /// Both right wheels off the ground.
    pub right_lifted: bool,
    /// The least loaded wheel's normal load over its load at the start, 0–1+ (0: off
    /// the ground).
    pub min_load_fraction: f64,
}

/// The outcome of an open-loop rollover manoeuvre.
#[derive(Debug, Clone, PartialEq)]
pub struct Maneuver {
    /// `fishhook` or `sine_with_dwell`, and the first steer's side.
    pub name: String,
    /// Entry speed, m/s.
    pub speed_mps: f64,
    /// Steer amplitude, rad (road wheel).
    pub amplitude_rad: f64,
    /// Largest `|roll|`, rad.
    pub peak_roll_rad: f64,
    /// Largest `|a_y|`, m/s².
    pub peak_lateral_accel_mps2: f64,
    /// Time with both wheels of one side off the ground, s (two-wheel lift).
    pub two_wheel_lift_s: f64,
    /// The plant tipped past 60°.
    pub rolled_over: bool,
    /// The samples, every 10 ms.
    pub samples: Vec<ManeuverSample>,
}

/// The road-wheel steer at which the car reaches lateral acceleration `a_y` at speed
/// `v`: the slowly increasing steer test (NHTSA, 13.5°/s of handwheel: 0.84°/s of road
/// wheel at [`STEERING_RATIO`]) with the speed held; `NaN` if it is not reached at the
/// steering limit.
#[must_use]
pub fn steer_at_lateral_accel(spec: &VehicleSpec, fidelity: Fidelity, v: f64, a_y: f64) -> f64 {
    let rate = (13.5 / STEERING_RATIO).to_radians();
    let max_steer = spec.steering.max_steer_deg.to_radians();
    let mut p = plant(
        spec,
        fidelity,
        &DVector::from_column_slice(&[0.0, 0.0, v, 0.0, 0.0, 0.0]),
    );
    let mut int_v = 0.0;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let steps = ((1.0 + max_steer / rate) / DT) as usize;
    for k in 0..steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * DT;
        let steer = (rate * (t - 1.0)).max(0.0);
        let x = p.truth().clone();
        if t > 1.5 && x[2] * x[5] >= a_y {
            return steer;
        }
        let e_v = v - x[2];
        int_v += e_v * DT;
        let torque = 3000.0 * (e_v + int_v);
        if p.step(&DVector::from_column_slice(&[torque, steer]), DT)
            .is_err()
        {
            break;
        }
    }
    f64::NAN
}

/// Runs the road-wheel steer program `steer(t)` (t from its start, over `duration_s`)
/// open loop at entry speed `v`: one second straight with the speed held, then the
/// throttle released (coasting) as the program starts.
fn open_loop(
    spec: &VehicleSpec,
    fidelity: Fidelity,
    name: String,
    v: f64,
    amplitude: f64,
    duration_s: f64,
    steer: impl Fn(f64) -> f64,
) -> Maneuver {
    let mut p = plant(
        spec,
        fidelity,
        &DVector::from_column_slice(&[0.0, 0.0, v, 0.0, 0.0, 0.0]),
    );
    let mut int_v = 0.0;
    let mut out = Maneuver {
        name,
        speed_mps: v,
        amplitude_rad: amplitude,
        peak_roll_rad: 0.0,
        peak_lateral_accel_mps2: 0.0,
        two_wheel_lift_s: 0.0,
        rolled_over: false,
        samples: Vec::new(),
    };
    let lead = 1.0;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let steps = ((lead + duration_s) / DT) as usize;
    let every = 10;
    let mut vy_prev = 0.0;
    let mut start_loads: Option<Vec<f64>> = None;
    for k in 0..steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * DT - lead;
        let x = p.truth().clone();
        let (delta, torque) = if t < 0.0 {
            let e_v = v - x[2];
            int_v += e_v * DT;
            (0.0, 3000.0 * (e_v + int_v))
        } else {
            (steer(t), 0.0)
        };
        if t >= 0.0 {
            let roll = p.diagnostics().first().copied().unwrap_or(f64::NAN);
            let a_y = x[2] * x[5] + (x[3] - vy_prev) / DT;
            let [left, right] = p.side_lifted();
            let loads = p.normal_loads();
            let start = start_loads.get_or_insert_with(|| loads.clone());
            let min_load_fraction = loads
                .iter()
                .zip(start.iter())
                .map(|(f, f0)| f / f0.max(1.0))
                .fold(f64::INFINITY, f64::min);
            out.peak_roll_rad = out.peak_roll_rad.max(roll.abs());
            out.peak_lateral_accel_mps2 = out.peak_lateral_accel_mps2.max(a_y.abs());
            if left || right {
                out.two_wheel_lift_s += DT;
            }
            if k % every == 0 {
                out.samples.push(ManeuverSample {
                    t_s: t,
                    steer_rad: delta,
                    speed_mps: x[2],
                    yaw_rate_radps: x[5],
                    lateral_accel_mps2: a_y,
                    roll_rad: roll,
                    left_lifted: left,
                    right_lifted: right,
                    min_load_fraction,
                });
            }
        }
        vy_prev = x[3];
        match p.step(&DVector::from_column_slice(&[torque, delta]), DT) {
            Ok(()) => {}
            Err(super::PlantFault::Rollover) => {
                out.rolled_over = true;
                break;
            }
            Err(super::PlantFault::NonFinite) => break,
        }
    }
    out
}

/// NHTSA's fishhook (road-edge recovery) at speed `v` with road-wheel amplitude
/// `amplitude` (NHTSA: 6.5 × the steer of 0.3 g): steer to `±A` at 720°/s of handwheel,
/// dwell 250 ms, reverse to `∓A` at the same rate, hold 3 s, return. `left_first`:
/// the first steer is to the left.
#[must_use]
pub fn fishhook(
    spec: &VehicleSpec,
    fidelity: Fidelity,
    v: f64,
    amplitude: f64,
    left_first: bool,
) -> Maneuver {
    let rate = (720.0 / STEERING_RATIO).to_radians();
    let sign = if left_first { 1.0 } else { -1.0 };
    let a = amplitude;
    let t1 = a / rate;
    let t2 = t1 + 0.25;
    let t3 = t2 + 2.0 * a / rate;
    let t4 = t3 + 3.0;
    let t5 = t4 + a / rate;
    let program = move |t: f64| {
        sign * if t < t1 {
            rate * t
        } else if t < t2 {
            a
        } else if t < t3 {
            a - rate * (t - t2)
        } else if t < t4 {
            -a
        } else if t < t5 {
            -a + rate * (t - t4)
        } else {
            0.0
        }
    };
    let side = if left_first { "left" } else { "right" };
    open_loop(
        spec,
        fidelity,
        format!("fishhook, {side} first"),
        v,
        a,
        t5 + 1.0,
        program,
    )
}

/// FMVSS 126's sine with dwell at speed `v`, road-wheel amplitude `amplitude` (the
/// standard's largest: 6.5 × the steer of 0.3 g): one 0.7 Hz sine period, its second
/// peak held 500 ms, then 2 s at zero.
#[must_use]
pub fn sine_with_dwell(
    spec: &VehicleSpec,
    fidelity: Fidelity,
    v: f64,
    amplitude: f64,
    left_first: bool,
) -> Maneuver {
    let w = 2.0 * std::f64::consts::PI * 0.7;
    let sign = if left_first { 1.0 } else { -1.0 };
    let quarter = 0.25 / 0.7;
    let (peak, dwell_end, end) = (3.0 * quarter, 3.0 * quarter + 0.5, 4.0 * quarter + 0.5);
    let program = move |t: f64| {
        sign * amplitude
            * if t < peak {
                (w * t).sin()
            } else if t < dwell_end {
                -1.0
            } else if t < end {
                (w * (t - 0.5)).sin()
            } else {
                0.0
            }
    };
    let side = if left_first { "left" } else { "right" };
    open_loop(
        spec,
        fidelity,
        format!("sine with dwell, {side} first"),
        v,
        amplitude,
        end + 2.0,
        program,
    )
}
