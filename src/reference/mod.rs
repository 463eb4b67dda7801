//! References: full-state `x_d` and feed-forward `u_d` consistent with the design model.
//!
//! A path is a curvature profile `κ(t)` and a speed profile `v(t)` (cosine ramps, so
//! curvature is continuous and `|v̇| ≤ max_accel_mps2`). From them a feed-forward
//! `u_d(t_k)` is computed at every control instant from the profiles *and the reference
//! state itself* (steady-state steering `κ(l + K v²)`, torque that cancels the model's
//! longitudinal coupling and holds `v(t)`), held over the control period, and the nominal
//! design model is integrated under it (RK4 at the physics rate). So `x_d` is exactly the
//! design model's response to `u_d` under zero-order hold: the reference is dynamically
//! consistent by construction, not just a geometric curve.

pub mod flat;
pub mod manoeuvre;
pub mod road;

use std::f64::consts::PI;

use nalgebra::DVector;

use crate::math::integrate::rk4;
use crate::model::DynamicModel;
use crate::model::car::CarParams;
use crate::model::ws4::Ws4Params;
pub use manoeuvre::{PathKind, ReferenceSpec};

/// The sampled reference of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Control period, s.
    pub dt_s: f64,
    /// `x_d(t_k)`, k = 0..=N.
    pub x: Vec<DVector<f64>>,
    /// `u_d(t_k)`, held over `[t_k, t_{k+1})`.
    pub u: Vec<DVector<f64>>,
}

impl Reference {
    /// The sample at control step `k` (clamped to the last one).
    #[must_use]
    pub fn at(&self, k: usize) -> (&DVector<f64>, &DVector<f64>) {
        let i = k.min(self.x.len() - 1);
        (&self.x[i], &self.u[i.min(self.u.len() - 1)])
    }
}

/// The reference of the actuator-aware model `m` from its base model's `base`: per
/// steering channel the servo angle follows the base reference's steer `δ_d`, its
/// command leads it by the servo, `δ_c,d = δ_d + τ δ̇_d` (central differences), and
/// the rate input is `ν_d = (δ_c,d(t_{k+1}) − δ_c,d(t_k)) / T_s`, which the command
/// integrates exactly over the control period.
#[must_use]
pub fn with_servo(base: &Reference, m: &crate::model::actuated::ActuatedModel) -> Reference {
    let n = base.x.len();
    let dt = base.dt_s;
    let steer = |k: usize, ch: usize| base.at(k.min(n - 1)).1[ch];
    let command = |k: usize, ch: usize| {
        let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
        #[allow(clippy::cast_precision_loss)]
        let rate = if hi > lo {
            (steer(hi, ch) - steer(lo, ch)) / ((hi - lo) as f64 * dt)
        } else {
            0.0
        };
        steer(k, ch) + m.servo_s * rate
    };
    let channels = m.channels();
    let mut x = Vec::with_capacity(n);
    let mut u = Vec::with_capacity(n);
    for k in 0..n {
        let (xb, ub) = base.at(k);
        let mut xa = DVector::zeros(xb.len() + 2 * channels.len());
        xa.rows_mut(0, xb.len()).copy_from(xb);
        let mut ua = ub.clone();
        for (j, &ch) in channels.iter().enumerate() {
            let i = m.command_state(j);
            xa[i] = command(k, ch);
            xa[i + 1] = steer(k, ch);
            ua[ch] = if k + 1 < n {
                (command(k + 1, ch) - command(k, ch)) / dt
            } else {
                0.0
            };
        }
        x.push(xa);
        u.push(ua);
    }
    Reference { dt_s: dt, x, u }
}

/// Cosine ramp from 0 (t ≤ t0) to 1 (t ≥ t0 + T) and its time derivative.
fn ramp(t: f64, t0: f64, dur: f64) -> (f64, f64) {
    if t <= t0 {
        (0.0, 0.0)
    } else if t >= t0 + dur {
        (1.0, 0.0)
    } else {
        let p = PI * (t - t0) / dur;
        (0.5 * (1.0 - p.cos()), 0.5 * PI / dur * p.sin())
    }
}

/// Time profiles of a path: speed `v(t)`, acceleration `a(t)`, curvature `κ(t)`, and
/// (parallel shift only) the lateral velocity `v_y(t)` and its derivative.
#[derive(Debug, Clone)]
pub struct Profiles {
    spec: ReferenceSpec,
}

/// One evaluation of the profiles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileSample {
    /// Speed, m/s.
    pub v: f64,
    /// Acceleration, m/s².
    pub a: f64,
    /// Curvature, 1/m.
    pub kappa: f64,
    /// Lateral (crab) velocity, m/s.
    pub vy: f64,
    /// Its derivative, m/s².
    pub vy_dot: f64,
}

impl Profiles {
    /// Profiles of a reference spec (assumed validated).
    #[must_use]
    pub fn new(spec: &ReferenceSpec) -> Self {
        Self { spec: spec.clone() }
    }

    /// The profiles at time `t`.
    #[must_use]
    #[allow(clippy::many_single_char_names)]
    pub fn at(&self, t: f64) -> ProfileSample {
        let s = &self.spec;
        let t0 = s.start_s;
        let dv = s.speed_change_mps;
        let (v, a) = if dv == 0.0 {
            (s.speed_mps, 0.0)
        } else {
            let dur = PI * dv.abs() / (2.0 * s.max_accel_mps2);
            let (r, rd) = ramp(t, t0, dur);
            (s.speed_mps + dv * r, dv * rd)
        };
        let v_ref = s.speed_mps.max(1e-3);
        let mut out = ProfileSample {
            v,
            a,
            kappa: 0.0,
            vy: 0.0,
            vy_dot: 0.0,
        };
        match s.path {
            // Velocity setpoints are for the flatness controller; as a path (for the
            // other controllers) they are a straight line at the initial speed.
            PathKind::Straight | PathKind::Velocity | PathKind::Road => {}
            PathKind::Circle => {
                out.kappa = ramp(t, t0, s.ramp_s).0 / s.radius_m.unwrap_or(f64::INFINITY);
            }
            PathKind::LaneChange => {
                let period = s.period_s.unwrap_or(1.0);
                let tau = t - t0;
                if (0.0..=period).contains(&tau) {
                    let amp = 2.0 * PI * s.lateral_offset_m.unwrap_or(0.0)
                        / (v_ref * v_ref * period * period);
                    out.kappa = amp * (2.0 * PI * tau / period).sin();
                }
            }
            PathKind::Slalom => {
                // ψ_d(τ) = ψ₀ sin(ωτ) w(τ), w ramping up over the first period and down
                // over the last; κ = ψ̇_d / v (continuous).
                let period = s.period_s.unwrap_or(1.0);
                let cycles = f64::from(s.cycles.unwrap_or(1));
                let psi0 = s.heading_amplitude_deg.unwrap_or(0.0).to_radians();
                let w_ang = 2.0 * PI / period;
                let tau = t - t0;
                let total = cycles * period;
                if (0.0..=total).contains(&tau) {
                    let (up, upd) = ramp(tau, 0.0, period);
                    let (down, downd) = ramp(tau, total - period, period);
                    let w = up - down;
                    let wd = upd - downd;
                    let psi_dot =
                        psi0 * (w_ang * (w_ang * tau).cos() * w + (w_ang * tau).sin() * wd);
                    out.kappa = psi_dot / v.max(1e-3);
                }
            }
            PathKind::FigureEight => {
                let radius = s.radius_m.unwrap_or(f64::INFINITY);
                let circle_s = 2.0 * PI * radius / v_ref;
                let t1 = t0 + s.ramp_s + circle_s - s.ramp_s; // switch so each loop is ≈ one turn
                let t2 = t1 + s.ramp_s + circle_s;
                let k = ramp(t, t0, s.ramp_s).0 - 2.0 * ramp(t, t1, s.ramp_s).0
                    + ramp(t, t2, s.ramp_s).0;
                out.kappa = k / radius;
            }
            PathKind::Turn => {
                // ω = vκ = (Δψ/T)(1 − cos(2πτ/T)) over T = 2·ramp_s: heading changes by Δψ.
                let dur = 2.0 * s.ramp_s;
                let tau = t - t0;
                if (0.0..=dur).contains(&tau) {
                    let dpsi = s.heading_change_deg.unwrap_or(0.0).to_radians();
                    out.kappa = dpsi / dur * (1.0 - (2.0 * PI * tau / dur).cos()) / v.max(1e-3);
                }
            }
            PathKind::ParallelShift => {
                // v_y(τ) = (Δy/T)(1 − cos(2πτ/T)) shifts the vehicle by Δy without yaw.
                let period = s.period_s.unwrap_or(1.0);
                let tau = t - t0;
                if (0.0..=period).contains(&tau) {
                    let dy = s.lateral_offset_m.unwrap_or(0.0);
                    let phase = 2.0 * PI * tau / period;
                    out.vy = dy / period * (1.0 - phase.cos());
                    out.vy_dot = dy / period * 2.0 * PI / period * phase.sin();
                }
            }
        }
        out
    }
}

/// Gain of the feed-forward's hold on its own reference speed, 1/s.
const SPEED_HOLD_PER_S: f64 = 1.0;

/// Feed-forward of the car from the profiles and the reference state.
#[must_use]
pub fn car_feedforward(p: &CarParams, prof: &ProfileSample, xd: &DVector<f64>) -> DVector<f64> {
    let l = p.wheelbase_m();
    let steer = prof.kappa * (l + p.understeer_gradient() * prof.v * prof.v);
    // Affine model: V̇x = r Vy + T/(mR) + (C_f/m) β_f δ. Cancel the coupling, hold v(t).
    let (vx, vy, r) = (xd[2], xd[3], xd[5]);
    let bf = (vy + p.lf_m * r) / vx.abs().max(p.min_speed_mps);
    let want = prof.a + SPEED_HOLD_PER_S * (prof.v - vx);
    let torque =
        p.mass_kg * p.wheel_radius_m * (want - r * vy - p.cf_n_per_rad * bf * steer / p.mass_kg);
    DVector::from_column_slice(&[torque, steer])
}

/// Feed-forward of the 4WS vehicle from the profiles and the reference state.
#[must_use]
pub fn ws4_feedforward(p: &Ws4Params, prof: &ProfileSample, xd: &DVector<f64>) -> DVector<f64> {
    let (kf, kr) = (
        p.front_axle_stiffness_n_per_rad(),
        p.rear_axle_stiffness_n_per_rad(),
    );
    let l = p.wheelbase_m();
    let m = p.mass_kg;
    let (df, dr) = if prof.vy != 0.0 || prof.vy_dot != 0.0 {
        // Crab without yaw (r = ṙ = 0): lateral force m v̇_y shared so the yaw moment is 0.
        let beta = prof.vy / prof.v.max(p.min_speed_mps);
        (
            beta + m * prof.vy_dot * p.lr_m / (kf * l),
            beta + m * prof.vy_dot * p.lf_m / (kr * l),
        )
    } else {
        let k_us = m / l * (p.lr_m / kf - p.lf_m / kr);
        (prof.kappa * (l + k_us * prof.v * prof.v), 0.0)
    };
    let (vx, vy, r) = (xd[2], xd[3], xd[5]);
    let g = vx.abs().max(p.min_speed_mps);
    let bf = (vy + p.lf_m * r) / g;
    let br = (vy - p.lr_m * r) / g;
    let want = prof.a + SPEED_HOLD_PER_S * (prof.v - vx);
    // Affine: m V̇x = m r Vy + 2F_l + K_f β_f δ_f + K_r β_r δ_r − c_a Vx|Vx|.
    let traction =
        0.5 * (m * (want - r * vy) - kf * bf * df - kr * br * dr + p.drag_kg_per_m * vx * vx.abs());
    DVector::from_column_slice(&[traction, df, dr])
}

/// Feed-forward of the truck: `(v, ω) = (v(t), v(t) κ(t))`.
#[must_use]
pub fn truck_feedforward(prof: &ProfileSample) -> DVector<f64> {
    DVector::from_column_slice(&[prof.v, prof.v * prof.kappa])
}

/// Builds the sampled reference: `steps` control periods of `dt_s`, `substeps` RK4 steps
/// each, from `x0`, with the feed-forward `ff(profile, x_d)` held over each period.
pub fn build<M: DynamicModel, F: Fn(&ProfileSample, &DVector<f64>) -> DVector<f64>>(
    model: &M,
    spec: &ReferenceSpec,
    x0: DVector<f64>,
    dt_s: f64,
    steps: usize,
    substeps: usize,
    ff: F,
) -> Reference {
    let profiles = Profiles::new(spec);
    let mut xs = Vec::with_capacity(steps + 1);
    let mut us = Vec::with_capacity(steps + 1);
    let mut x = x0;
    for k in 0..=steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * dt_s;
        let u = ff(&profiles.at(t), &x);
        xs.push(x.clone());
        if k < steps {
            x = rk4(model, &x, &u, dt_s, substeps);
        }
        us.push(u);
    }
    Reference { dt_s, x: xs, u: us }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn the_servo_reference_integrates_its_own_rates() {
        use crate::model::ModelForm;
        use crate::model::actuated::{ActuatedBase, ActuatedModel};
        use crate::model::car::{CarModel, CarParams};
        let car = CarModel::new(CarParams::mid_size_car(), ModelForm::Affine);
        let m = ActuatedModel::new(ActuatedBase::Car(car), 0.03);
        let dt = 0.01;
        let steer = |k: usize| 0.05 * (0.02 * k as f64).sin();
        let base = Reference {
            dt_s: dt,
            x: (0..500)
                .map(|_| DVector::from_column_slice(&[0.0, 0.0, 10.0, 0.0, 0.0, 0.0]))
                .collect(),
            u: (0..500)
                .map(|k| DVector::from_column_slice(&[0.0, steer(k)]))
                .collect(),
        };
        let r = with_servo(&base, &m);
        for k in 1..498 {
            let (x0, u0) = r.at(k);
            let (x1, _) = r.at(k + 1);
            // The command integrates the rate exactly over the period.
            assert!((x0[6] + u0[1] * dt - x1[6]).abs() < 1e-15, "{k}");
            // The servo angle is the base steer, and the command leads it by τ δ̇.
            assert!((x0[7] - steer(k)).abs() < 1e-15);
            let rate = (steer(k + 1) - steer(k - 1)) / (2.0 * dt);
            assert!((x0[6] - steer(k) - 0.03 * rate).abs() < 1e-12);
        }
    }

    #[test]
    fn ramps_are_continuous_and_bounded() {
        for k in 0..=100 {
            let t = f64::from(k) * 0.05;
            let (r, rd) = ramp(t, 1.0, 2.0);
            assert!((0.0..=1.0).contains(&r));
            assert!((0.0..=PI / 4.0 + 1e-12).contains(&rd));
        }
        assert_eq!(ramp(0.5, 1.0, 2.0), (0.0, 0.0));
        assert_eq!(ramp(3.5, 1.0, 2.0), (1.0, 0.0));
    }
}
