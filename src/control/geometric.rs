//! Geometric path-tracking baselines for the car: pure pursuit and Stanley lateral
//! control, each with a PI speed loop on top of the reference's feed-forward torque —
//! what a controller engineer would compare a model-based law with.
//!
//! Both read the estimate `x̂ = [X, Y, V_x, V_y, ψ, r]` (CoG) and the sampled reference
//! path `x_d(t_k)`; tuning follows the usual rules:
//! - pure pursuit (Coulter 1992): look-ahead `L_d = k_v V + L_min` from the rear axle,
//!   `δ = atan(2 l sin α / L_d)` with `α` the bearing of the look-ahead point;
//! - Stanley (Thrun et al. 2006): `δ = ψ_e + atan(k e / (k_s + V))` at the front axle,
//!   `e` the signed cross-track error to the nearest path point, `ψ_e` the heading error;
//! - speed: `T = T_d + m R (k_p e_v + k_i ∫e_v)` (a first-order speed loop of bandwidth
//!   `k_p` with integral action).

use nalgebra::DVector;

use super::InputLimits;
use crate::math::angle::wrap_pi;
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
}

/// A geometric controller with a PI speed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricController {
    params: CarParams,
    law: LateralLaw,
    limits: Option<InputLimits>,
    speed_kp: f64,
    speed_ki: f64,
    integral: f64,
}

impl GeometricController {
    /// A controller for a car with parameters `params`.
    #[must_use]
    pub fn new(params: CarParams, law: LateralLaw, limits: Option<InputLimits>) -> Self {
        Self {
            params,
            law,
            limits,
            speed_kp: 1.0,
            speed_ki: 0.2,
            integral: 0.0,
        }
    }

    /// `[T, δ]` at control step `k` of `reference`, control period `dt_secs`.
    pub fn step(
        &mut self,
        x_hat: &DVector<f64>,
        reference: &Reference,
        k: usize,
        dt_secs: f64,
    ) -> DVector<f64> {
        let p = &self.params;
        let l = p.lf_m + p.lr_m;
        let (x, y, vx, psi) = (x_hat[0], x_hat[1], x_hat[2], x_hat[4]);
        let (c, s) = (psi.cos(), psi.sin());
        let (xd, ud) = reference.at(k);
        let steer = match self.law {
            LateralLaw::PurePursuit { k_v, l_min } => {
                let ld = k_v * vx.abs() + l_min;
                let (rx, ry) = (x - p.lr_m * c, y - p.lr_m * s);
                // The first reference point at least L_d from the rear axle, ahead in time.
                let target = (k..reference.x.len())
                    .map(|i| &reference.x[i])
                    .find(|q| (q[0] - rx).hypot(q[1] - ry) >= ld)
                    .or_else(|| reference.x.last());
                target.map_or(0.0, |q| {
                    let alpha = wrap_pi((q[1] - ry).atan2(q[0] - rx) - psi);
                    (2.0 * l * alpha.sin() / ld).atan()
                })
            }
            LateralLaw::Stanley { k: gain, k_s } => {
                let (fx, fy) = (x + p.lf_m * c, y + p.lf_m * s);
                // Nearest reference point to the front axle, searched around step k
                // (the reference points are the CoG's: shift them to the front axle).
                let lo = k.saturating_sub(200);
                let hi = (k + 200).min(reference.x.len());
                let nearest = (lo..hi)
                    .map(|i| {
                        let q = &reference.x[i];
                        let (qc, qs) = (q[4].cos(), q[4].sin());
                        let (qx, qy) = (q[0] + p.lf_m * qc, q[1] + p.lf_m * qs);
                        ((qx - fx).hypot(qy - fy), qx, qy, q[4])
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                nearest.map_or(0.0, |(_, qx, qy, qpsi)| {
                    // Positive when the axle is left of the path (steer right).
                    let e = -(fx - qx) * qpsi.sin() + (fy - qy) * qpsi.cos();
                    wrap_pi(qpsi - psi) + (-gain * e).atan2(k_s + vx.abs())
                })
            }
        };
        let ev = xd[2] - vx;
        self.integral += ev * dt_secs;
        let torque = ud[0]
            + p.mass_kg * p.wheel_radius_m * (self.speed_kp * ev + self.speed_ki * self.integral);
        let u = DVector::from_column_slice(&[torque, steer]);
        match &self.limits {
            Some(lim) => lim.saturate(&u).0,
            None => u,
        }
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
        let mut ctl = GeometricController::new(p, law, None);
        let mut x = DVector::from_column_slice(&[0.0, 0.3, 10.0, 0.0, 0.0, 0.0]);
        let mut worst: f64 = 0.0;
        for k in 0..2900 {
            let u = ctl.step(&x, &reference, k, 0.01);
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
