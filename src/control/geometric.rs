//! Geometric path-tracking baselines: pure pursuit and Stanley lateral control, each
//! with a speed loop on top of the reference's feed-forward — what a controller engineer
//! would compare a model-based law with. One block serves the three vehicles
//! ([`Platform`]): the car (`[T, δ]`), the 4WS vehicle with front steer only
//! (`[F, δ_f, 0]`) and the truck (`[v, ω]`, steering its tractor).
//!
//! Both laws work on the (tractor's) rear axle and front axle of the estimate and of the
//! sampled reference `x_d(t_k)`; tuning follows the usual rules:
//! - pure pursuit (Coulter 1992): look-ahead `L_d = k_v V + L_min` from the rear axle,
//!   `δ = atan(2 l sin α / L_d)` with `α` the bearing of the first reference point at
//!   least `L_d` ahead;
//! - Stanley (Thrun et al. 2006): `δ = ψ_e + atan(k e / (k_s + V))` at the front axle,
//!   `e` the signed cross-track error to the nearest reference point, `ψ_e` the heading
//!   error;
//! - speed (car, 4WS): `T = T_d + m R (k_p e_v + k_i ∫e_v)` (force `F = F_d + m (…)`), a
//!   first-order speed loop of bandwidth `k_p = 1/s` with integral action `k_i = 0.2/s²`;
//!   the truck's speed is its input (`v = v_d`, its drive adapter closes the loop) and
//!   its yaw rate is the bicycle's `ω = v tan δ / L_t`.
//!
//! Neither law has a curvature feed-forward or knows the trailer: the truck's trailer
//! off-tracks, and the metrics (trailer axle) show it.

use nalgebra::DVector;

use super::InputLimits;
use crate::math::angle::wrap_pi;
use crate::model::actuated::ActuatedModel;
use crate::model::any::AnyModel;
use crate::model::car::CarParams;
use crate::reference::Reference;

/// Which lateral law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LateralLaw {
    /// Pure pursuit with look-ahead `k_v V + L_min`.
    PurePursuit {
        /// Look-ahead per speed, s.
        k_v: f64,
        /// Minimum look-ahead, m.
        l_min: f64,
    },
    /// Stanley with gain `k` (1/s) and softening speed `k_s` (m/s).
    Stanley {
        /// Cross-track gain.
        k: f64,
        /// Softening speed.
        k_s: f64,
    },
}

impl LateralLaw {
    /// Pure pursuit with the common rule `L_d = 0.5 s · V + 3 m`.
    #[must_use]
    pub fn pure_pursuit() -> Self {
        Self::PurePursuit {
            k_v: 0.5,
            l_min: 3.0,
        }
    }

    /// Stanley with `k = 2.5`, `k_s = 1 m/s`.
    #[must_use]
    pub fn stanley() -> Self {
        Self::Stanley { k: 2.5, k_s: 1.0 }
    }

    /// The name in outputs.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::PurePursuit { .. } => "pure-pursuit",
            Self::Stanley { .. } => "stanley",
        }
    }
}

/// The vehicle a geometric law steers, from its design model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Platform {
    /// Car: state `[X, Y, V_x, V_y, ψ, r]` at the CoG, input `[T, δ]`.
    Car {
        /// CoG to front axle, m.
        lf_m: f64,
        /// CoG to rear axle, m.
        lr_m: f64,
        /// Mass, kg.
        mass_kg: f64,
        /// Wheel radius, m.
        wheel_radius_m: f64,
    },
    /// 4WS vehicle steered at the front only: same state, input `[F, δ_f, δ_r = 0]`.
    Ws4 {
        /// CoG to front axle, m.
        lf_m: f64,
        /// CoG to rear axle, m.
        lr_m: f64,
        /// Mass, kg.
        mass_kg: f64,
    },
    /// Truck and trailer: state `[x_i, y_i, θ, ψ]` (trailer axle), input `[v, ω]`.
    Truck {
        /// Truck wheelbase `L_t`, m.
        wheelbase_m: f64,
        /// Hitch (truck rear axle) to trailer axle `L_i`, m.
        hitch_to_axle_m: f64,
    },
}

impl Platform {
    /// The platform of a path-tracking design model (`None` for the velocity model).
    #[must_use]
    pub fn of(design: &AnyModel) -> Option<Self> {
        match design {
            AnyModel::Car(m) => Some(Self::car(&m.params)),
            AnyModel::Ws4(m) => Some(Self::Ws4 {
                lf_m: m.params.lf_m,
                lr_m: m.params.lr_m,
                mass_kg: m.params.mass_kg,
            }),
            AnyModel::TrailerAxle(m) => Some(Self::Truck {
                wheelbase_m: m.params.truck_wheelbase_m,
                hitch_to_axle_m: m.params.hitch_to_axle_m,
            }),
            AnyModel::Actuated(m) => Self::of(&m.base.into()),
            AnyModel::TruckTrailer(_) | AnyModel::Velocity3(_) => None,
        }
    }

    /// The car with parameters `p`.
    #[must_use]
    pub fn car(p: &CarParams) -> Self {
        Self::Car {
            lf_m: p.lf_m,
            lr_m: p.lr_m,
            mass_kg: p.mass_kg,
            wheel_radius_m: p.wheel_radius_m,
        }
    }

    fn wheelbase(&self) -> f64 {
        match *self {
            Self::Car { lf_m, lr_m, .. } | Self::Ws4 { lf_m, lr_m, .. } => lf_m + lr_m,
            Self::Truck { wheelbase_m, .. } => wheelbase_m,
        }
    }

    /// `(x, y, heading)` of the (tractor's) rear axle centre at state `x`.
    fn rear_axle(&self, x: &DVector<f64>) -> (f64, f64, f64) {
        match *self {
            Self::Car { lr_m, .. } | Self::Ws4 { lr_m, .. } => {
                (x[0] - lr_m * x[4].cos(), x[1] - lr_m * x[4].sin(), x[4])
            }
            Self::Truck {
                hitch_to_axle_m, ..
            } => (
                x[0] + hitch_to_axle_m * x[3].cos(),
                x[1] + hitch_to_axle_m * x[3].sin(),
                x[2],
            ),
        }
    }

    /// `(x, y, heading)` of the (tractor's) front axle centre.
    fn front_axle(&self, x: &DVector<f64>) -> (f64, f64, f64) {
        let (rx, ry, h) = self.rear_axle(x);
        let l = self.wheelbase();
        (rx + l * h.cos(), ry + l * h.sin(), h)
    }
}

/// The drive-by-wire speed loop of the geometric baselines (and of a ROS 2 stack's
/// `/ackermann_cmd`): the reference's feed-forward plus PI on the speed error,
/// `feedforward + scale (k_p e_v + k_i ∫e_v)` with `k_p = 1/s`, `k_i = 0.2/s²` and
/// `scale` the mass times the wheel radius (a torque: the car) or the mass (a force:
/// the 4WS vehicle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLoop {
    kp: f64,
    ki: f64,
    integral: f64,
}

impl Default for SpeedLoop {
    fn default() -> Self {
        Self {
            kp: 1.0,
            ki: 0.2,
            integral: 0.0,
        }
    }
}

impl SpeedLoop {
    /// The longitudinal input that brings the speed `v` to `v_target` over one control
    /// period `dt_s` (the error's integral advances by it).
    pub fn input(&mut self, v_target: f64, v: f64, feedforward: f64, scale: f64, dt_s: f64) -> f64 {
        let ev = v_target - v;
        self.integral += ev * dt_s;
        feedforward + scale * (self.kp * ev + self.ki * self.integral)
    }
}

/// A geometric controller with a speed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricController {
    platform: Platform,
    law: LateralLaw,
    limits: Option<InputLimits>,
    speed: SpeedLoop,
    /// On an actuator-aware design model: steer angles become rates that take the
    /// command state there in one control period.
    steer_rates: Option<ActuatedModel>,
}

impl GeometricController {
    /// A controller for `platform`.
    #[must_use]
    pub fn new(platform: Platform, law: LateralLaw, limits: Option<InputLimits>) -> Self {
        Self {
            platform,
            law,
            limits,
            speed: SpeedLoop::default(),
            steer_rates: None,
        }
    }

    /// The same law on the actuator-aware `design` ([`ActuatedModel`]): its steer angle,
    /// limited by `limits` (the base model's inputs), is commanded as the rate that takes
    /// the command state `δ_c` there in one control period.
    #[must_use]
    pub fn with_steer_rates(mut self, design: ActuatedModel) -> Self {
        self.steer_rates = Some(design);
        self
    }

    /// The command at control step `k` of `reference`, control period `dt_secs`, and
    /// whether saturation clipped it.
    pub fn step(
        &mut self,
        x_hat: &DVector<f64>,
        reference: &Reference,
        k: usize,
        dt_secs: f64,
    ) -> (DVector<f64>, bool) {
        let pf = self.platform;
        let l = pf.wheelbase();
        let (xd, ud) = reference.at(k);
        let speed = match pf {
            Platform::Car { .. } | Platform::Ws4 { .. } => x_hat[2],
            Platform::Truck { .. } => ud[0],
        };
        let steer = match self.law {
            LateralLaw::PurePursuit { k_v, l_min } => {
                let ld = k_v * speed.abs() + l_min;
                let (rx, ry, heading) = pf.rear_axle(x_hat);
                // The first reference point at least L_d from the rear axle, ahead in time.
                let target = (k..reference.x.len())
                    .map(|i| pf.rear_axle(&reference.x[i]))
                    .find(|q| (q.0 - rx).hypot(q.1 - ry) >= ld)
                    .or_else(|| reference.x.last().map(|q| pf.rear_axle(q)));
                target.map_or(0.0, |q| {
                    let alpha = wrap_pi((q.1 - ry).atan2(q.0 - rx) - heading);
                    (2.0 * l * alpha.sin() / ld).atan()
                })
            }
            LateralLaw::Stanley { k: gain, k_s } => {
                let (fx, fy, heading) = pf.front_axle(x_hat);
                // Nearest reference front axle, searched around step k.
                let lo = k.saturating_sub(200);
                let hi = (k + 200).min(reference.x.len());
                let nearest = (lo..hi)
                    .map(|i| {
                        let q = pf.front_axle(&reference.x[i]);
                        ((q.0 - fx).hypot(q.1 - fy), q)
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                nearest.map_or(0.0, |(_, (qx, qy, qh))| {
                    // Positive when the axle is left of the path (steer right).
                    let e = -(fx - qx) * qh.sin() + (fy - qy) * qh.cos();
                    wrap_pi(qh - heading) + (-gain * e).atan2(k_s + speed.abs())
                })
            }
        };
        let u = match pf {
            Platform::Car {
                mass_kg,
                wheel_radius_m,
                ..
            } => {
                let scale = mass_kg * wheel_radius_m;
                let torque = self.speed.input(xd[2], x_hat[2], ud[0], scale, dt_secs);
                DVector::from_column_slice(&[torque, steer])
            }
            Platform::Ws4 { mass_kg, .. } => {
                let force = self.speed.input(xd[2], x_hat[2], ud[0], mass_kg, dt_secs);
                DVector::from_column_slice(&[force, steer, 0.0])
            }
            Platform::Truck { .. } => DVector::from_column_slice(&[speed, speed * steer.tan() / l]),
        };
        match &self.limits {
            Some(lim) => lim.saturate(&u),
            None => (u, false),
        }
    }
}

/// Pure pursuit and Stanley as loop blocks (no diagnostics; no Riccati equation).
impl super::Controller for GeometricController {
    fn name(&self) -> &str {
        self.law.name()
    }
    fn step(&mut self, c: &super::ControlContext<'_>) -> super::Command {
        let mut u = GeometricController::step(self, c.x_hat, c.reference, c.k, c.dt_s).0;
        if let Some(m) = &self.steer_rates {
            for (j, &ch) in m.channels().iter().enumerate() {
                u[ch] = (u[ch] - c.x_hat[m.command_state(j)]) / c.dt_s;
            }
        }
        super::Command::new(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::integrate::rk4;
    use crate::model::car::CarModel;
    use crate::model::{DynamicModel, ModelForm};

    /// A circle of radius 40 m at 10 m/s sampled at 100 Hz (positions, heading, speed).
    fn circle() -> Reference {
        let (r, v, dt) = (40.0, 10.0, 0.01);
        let w = v / r;
        let xs = (0..3000)
            .map(|k| {
                let t = f64::from(k) * dt;
                let th = w * t;
                DVector::from_column_slice(&[r * th.sin(), r * (1.0 - th.cos()), v, 0.0, th, w])
            })
            .collect::<Vec<_>>();
        let us = vec![DVector::from_column_slice(&[0.0, 0.0]); xs.len()];
        Reference {
            dt_s: dt,
            x: xs,
            u: us,
        }
    }

    fn track(law: LateralLaw) -> f64 {
        let p = CarParams::mid_size_car();
        let model = CarModel::new(p, ModelForm::Full);
        let reference = circle();
        let mut ctl = GeometricController::new(Platform::car(&p), law, None);
        let mut x = DVector::from_column_slice(&[0.0, 0.3, 10.0, 0.0, 0.0, 0.0]);
        let mut worst: f64 = 0.0;
        for k in 0..2900 {
            let (u, _) = ctl.step(&x, &reference, k, 0.01);
            x = rk4(&model, &x, &u, 0.01, 10);
            if k > 1500 {
                // Radial error to the circle centred at (0, 40).
                let e = ((x[0]).hypot(x[1] - 40.0) - 40.0).abs();
                worst = worst.max(e);
            }
        }
        assert!(
            model
                .f(&x, &DVector::zeros(2))
                .iter()
                .all(|v| v.is_finite())
        );
        worst
    }

    #[test]
    fn both_laws_hold_a_circle_with_a_bounded_offset() {
        let pp = track(LateralLaw::pure_pursuit());
        let st = track(LateralLaw::stanley());
        eprintln!("steady radial error: pure pursuit {pp:.3} m, Stanley {st:.3} m");
        // Neither law has a curvature feed-forward: pure pursuit aims at a chord of the
        // circle and Stanley needs a standing cross-track error to hold the steady steer,
        // so both settle a quarter metre off a 40 m circle at 10 m/s; both stay bounded.
        assert!(pp < 0.5, "{pp}");
        assert!(st < 0.5, "{st}");
    }
}
