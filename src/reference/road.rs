//! The reference of a road world: the route's lane centre line, driven at the route's
//! speed profile.
//!
//! Arc length along the route follows `ȧ = v(a)` (RK4 at the physics rate) from the
//! world's `start_m`; at each control instant the pose, heading and curvature come from
//! the map's geometry ([`crate::road::Route::pose`]), not from differences of a
//! resampled polyline. The velocity states are those of steady cornering on the design
//! model at that speed and curvature, so `(x_d, u_d)` is consistent to first order:
//!
//! - car and 4WS: the centre line is the path of the CoG; `r = v κ`, the side slip of
//!   the linear single-track model with the rear wheels straight,
//!   `V_y = r (l_r − m l_f v² / (l C_r))`, the heading `ψ = θ − atan(V_y / V_x)` (the
//!   velocity, not the body, is tangent to the path); the feed-forward is the
//!   steady-state steer and the longitudinal law of [`super::car_feedforward`];
//! - truck: the tractor's rear axle runs on the centre line, `u_d = (v, v κ)`; the
//!   trailer's heading integrates (8.70) `ψ̇ = (v / L_i) sin(θ − ψ)` along it, starting
//!   aligned, and its axle is `L_i` behind the hitch.

use nalgebra::DVector;

use super::ReferenceSpec;
use super::{ProfileSample, Reference};
use crate::model::car::CarParams;
use crate::model::ws4::Ws4Params;
use crate::road::{Pose, RoadTrack, SpeedLimits, SpeedProfile};

/// Grid step of the speed profile, m.
const PROFILE_STEP_M: f64 = 0.5;

/// One instant of a road reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadSample {
    /// Time, s.
    pub t_s: f64,
    /// Arc length along the route, m.
    pub arc_m: f64,
    /// The centre line's pose there.
    pub pose: Pose,
    /// Speed and acceleration along it, m/s and m/s².
    pub speed_mps: f64,
    /// See `speed_mps`.
    pub accel_mps2: f64,
}

/// The route's speed profile under the world's limits.
#[must_use]
pub fn speed_profile(
    track: &RoadTrack,
    reference: &ReferenceSpec,
    lateral_accel_mps2: f64,
    decel_mps2: f64,
) -> SpeedProfile {
    SpeedProfile::of(
        &track.route,
        &SpeedLimits {
            speed_mps: reference.speed_mps,
            lateral_mps2: lateral_accel_mps2,
            accel_mps2: reference.max_accel_mps2,
            decel_mps2,
        },
        PROFILE_STEP_M,
    )
}

/// The samples at `k · dt_s`, k = 0..=steps (`substeps` RK4 steps each), and whether
/// the route ended before the last (the arc is clamped to the route's end).
#[must_use]
pub fn samples(
    track: &RoadTrack,
    profile: &SpeedProfile,
    start_m: f64,
    dt_s: f64,
    steps: usize,
    substeps: usize,
) -> Vec<RoadSample> {
    let length = track.route.length();
    let v = |a: f64| profile.at(a.min(length)).max(0.0);
    let accel = |a: f64| {
        let h = 0.5 * profile.step_m;
        let (lo, hi) = ((a - h).max(0.0), (a + h).min(length));
        if hi > lo {
            v(a) * (v(hi) - v(lo)) / (hi - lo)
        } else {
            0.0
        }
    };
    let mut out = Vec::with_capacity(steps + 1);
    let mut a = start_m.min(length);
    #[allow(clippy::cast_precision_loss)]
    let h = dt_s / substeps.max(1) as f64;
    let mut last_heading: Option<f64> = None;
    for k in 0..=steps {
        #[allow(clippy::cast_precision_loss)]
        let t_s = k as f64 * dt_s;
        let mut pose = track.route.pose(a);
        // Continuous heading (the map's segments and legs may wrap it).
        if let Some(prev) = last_heading {
            pose.heading = prev + crate::math::angle::wrap_pi(pose.heading - prev);
        }
        last_heading = Some(pose.heading);
        out.push(RoadSample {
            t_s,
            arc_m: a,
            pose,
            speed_mps: v(a),
            accel_mps2: accel(a),
        });
        for _ in 0..substeps.max(1) {
            let k1 = v(a);
            let k2 = v(a + 0.5 * h * k1);
            let k3 = v(a + 0.5 * h * k2);
            let k4 = v(a + h * k3);
            a = (a + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)).min(length);
        }
    }
    out
}

/// The time to drive the route from `start_m` to its end on `profile`, s (∞ when the
/// profile stops on the way).
#[must_use]
pub fn time_to_end(track: &RoadTrack, profile: &SpeedProfile, start_m: f64) -> f64 {
    let length = track.route.length();
    let mut a = start_m;
    let mut t = 0.0;
    let step = 0.25 * profile.step_m;
    while a < length {
        let ds = step.min(length - a);
        let v0 = profile.at(a);
        let v1 = profile.at(a + ds);
        let mean = 0.5 * (v0 + v1);
        if !(mean > 1e-6) {
            return f64::INFINITY;
        }
        t += ds / mean;
        a += ds;
    }
    t
}

fn profile_sample(s: &RoadSample) -> ProfileSample {
    ProfileSample {
        v: s.speed_mps,
        a: s.accel_mps2,
        kappa: s.pose.curvature,
        vy: 0.0,
        vy_dot: 0.0,
    }
}

/// A planar reference state `[X, Y, V_x, V_y, ψ, r]` on the centre line with side
/// slip `V_y / v = (l_r − m l_f v² / (l K_r)) κ`.
fn planar_state(s: &RoadSample, lr: f64, lf: f64, mass: f64, l: f64, kr: f64) -> DVector<f64> {
    let v = s.speed_mps;
    let r = v * s.pose.curvature;
    let vy_lin = r * (lr - mass * lf * v * v / (l * kr));
    let beta = if v > 1e-6 { (vy_lin / v).atan() } else { 0.0 };
    DVector::from_column_slice(&[
        s.pose.x,
        s.pose.y,
        v * beta.cos(),
        v * beta.sin(),
        s.pose.heading - beta,
        r,
    ])
}

/// A planar vehicle's reference along `samples`: the steady-cornering state of its
/// single-track geometry `(l_r, l_f, m, l, K_r)` and the feed-forward `ff` on it.
fn planar(
    samples: &[RoadSample],
    dt_s: f64,
    (lr, lf, mass, l, kr): (f64, f64, f64, f64, f64),
    ff: impl Fn(&ProfileSample, &DVector<f64>) -> DVector<f64>,
) -> Reference {
    let (x, u) = samples
        .iter()
        .map(|s| {
            let xd = planar_state(s, lr, lf, mass, l, kr);
            let ud = ff(&profile_sample(s), &xd);
            (xd, ud)
        })
        .unzip();
    Reference { dt_s, x, u }
}

/// The car's reference along `samples`.
#[must_use]
pub fn car(p: &CarParams, samples: &[RoadSample], dt_s: f64) -> Reference {
    let geometry = (p.lr_m, p.lf_m, p.mass_kg, p.wheelbase_m(), p.cr_n_per_rad);
    planar(samples, dt_s, geometry, |prof, xd| {
        super::car_feedforward(p, prof, xd)
    })
}

/// The 4WS vehicle's reference along `samples` (rear wheels straight: the route is
/// driven like a car's; the crab of `parallel_shift` is not a road manoeuvre).
#[must_use]
pub fn ws4(p: &Ws4Params, samples: &[RoadSample], dt_s: f64) -> Reference {
    let geometry = (
        p.lr_m,
        p.lf_m,
        p.mass_kg,
        p.wheelbase_m(),
        p.rear_axle_stiffness_n_per_rad(),
    );
    planar(samples, dt_s, geometry, |prof, xd| {
        super::ws4_feedforward(p, prof, xd)
    })
}

/// The truck's reference along `samples`: design state `[x_i, y_i, θ, ψ]` (the
/// trailer's axle, the tractor's and the trailer's headings), `u_d = (v, v κ)`.
#[must_use]
pub fn truck(hitch_to_axle_m: f64, samples: &[RoadSample], dt_s: f64) -> Reference {
    let li = hitch_to_axle_m;
    let mut psi = samples.first().map_or(0.0, |s| s.pose.heading);
    let mut x = Vec::with_capacity(samples.len());
    let mut u = Vec::with_capacity(samples.len());
    for (k, s) in samples.iter().enumerate() {
        let theta = s.pose.heading;
        x.push(DVector::from_column_slice(&[
            s.pose.x - li * psi.cos(),
            s.pose.y - li * psi.sin(),
            theta,
            psi,
        ]));
        u.push(DVector::from_column_slice(&[
            s.speed_mps,
            s.speed_mps * s.pose.curvature,
        ]));
        // ψ over the period: RK4 with θ and v linear between the samples.
        if let Some(next) = samples.get(k + 1) {
            let f = |tau: f64, psi: f64| {
                let th = theta + tau * (next.pose.heading - theta);
                let v = s.speed_mps + tau * (next.speed_mps - s.speed_mps);
                v / li * (th - psi).sin()
            };
            let n = 10;
            let h = 1.0 / f64::from(n);
            for i in 0..n {
                let tau = f64::from(i) * h;
                let k1 = f(tau, psi);
                let k2 = f(tau + 0.5 * h, psi + 0.5 * h * dt_s * k1);
                let k3 = f(tau + 0.5 * h, psi + 0.5 * h * dt_s * k2);
                let k4 = f(tau + h, psi + h * dt_s * k3);
                psi += h * dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            }
        }
    }
    Reference { dt_s, x, u }
}
