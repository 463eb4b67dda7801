//! The tire models of the truth plant, and the wheel's spin.
//!
//! Two models, chosen per vehicle file (`[tires] model`):
//!
//! - **linear** (the default, the design card's "tire lateral forces from cornering
//!   stiffness"): lateral force from cornering stiffness, longitudinal force from slip
//!   ratio, combined and saturated on the friction circle ([`tire_forces`]);
//! - **magic_formula**: Pacejka's MF 5.2 with load dependence and combined slip
//!   ([`magic_formula`]), its coefficients given in the vehicle file or read from a
//!   `.tir` property file ([`tir`]).
//!
//! Per tire, in the wheel frame at the contact point (x along the wheel's heading, y to
//! its left), the linear model is
//!
//! ```text
//! α = atan2(v_y, |v_x|)                       slip angle
//! κ = (ω R − v_x) / max(|v_x|, v_min)         slip ratio
//! F_y = −C_α α,   F_x = C_κ κ                 linear in the slips
//! ‖(F_x, F_y)‖ ≤ μ F_z                         friction circle (both scaled together)
//! ```
//!
//! `C_α` is this tire's share of its axle's cornering stiffness. Below `v_min` the slips
//! are regularized by `v_min` so the forces stay finite and damp motion at standstill.
//! The design models know only the linear part (`F_y = −C_α α` with small-angle
//! slips, no saturation, no load dependence); what they leave out is the point of the
//! truth plant.
//!
//! Either model can lag its slips by relaxation lengths ([`SlipLag`]): the tire's
//! carcass deflects before the contact patch slides, so the force builds over a
//! distance `σ` rolled, a first-order lag of time constant `σ/|V|`:
//! `σ dα'/dt + |V| α' = |V| α` (the same for `κ`), integrated by backward Euler.
//! The linear model takes constant lengths from the vehicle file (default 0: no lag);
//! the Magic Formula's depend on the load ([`magic_formula::Coefficients::relaxation_lengths`]).
//!
//! The wheel's spin is a state of this module ([`WheelSpin`]), not a degree of freedom
//! of the multibody, as vehicle-dynamics codes keep it: `I_w ω̇ = T + M_a`, with `T` the
//! drive torque and `M_a` the tire force's moment about the axle (`−R F_x` on flat
//! ground). The wheel body itself is part of its carrier (the knuckle or the strut),
//! which receives the reaction `−I_w ω̇` about the axle and the gyroscopic moment
//! `−Ω × I_w ω a` of the spinning wheel: the carrier with its wheel is a gyrostat.

pub mod curves;
pub mod magic_formula;
pub mod tir;

pub use magic_formula::{Coefficients, Road};

/// Parameters of one tire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TireParams {
    /// Cornering stiffness of this tire, N/rad (axle stiffness / tires on the axle).
    pub cornering_stiffness_n_per_rad: f64,
    /// Longitudinal slip stiffness, N per unit slip ratio.
    pub longitudinal_stiffness_n: f64,
    /// Friction coefficient μ.
    pub friction_coefficient: f64,
    /// Speed below which slips are regularized, m/s.
    pub min_speed_mps: f64,
}

/// The contact state of one tire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactState {
    /// Contact-point velocity along the wheel heading, m/s.
    pub v_long_mps: f64,
    /// Contact-point velocity across the wheel (to its left), m/s.
    pub v_lat_mps: f64,
    /// Wheel spin rate times rolling radius, m/s.
    pub spin_speed_mps: f64,
    /// How much the spin speed falls per newton of `F_x` over the coming step, m/(N·s)·s
    /// (`dt R² / I_w`). With it the longitudinal force is solved implicitly (backward
    /// Euler on the wheel's spin): the slip of a light wheel relaxes in
    /// `τ = I_w v / (C_κ R²)`, about a millisecond at town speeds, which an explicit
    /// force at a 1 ms step turns into a slip chatter. 0: explicit.
    pub spin_compliance_m_per_n: f64,
    /// Normal load, N (0 when the wheel is off the ground).
    pub normal_load_n: f64,
}

/// Forces of one tire in the wheel frame, and its slips.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TireForces {
    /// Longitudinal force, N.
    pub fx_n: f64,
    /// Lateral force, N.
    pub fy_n: f64,
    /// Slip angle, rad.
    pub slip_angle_rad: f64,
    /// Slip ratio.
    pub slip_ratio: f64,
    /// Whether the friction circle limited the force.
    pub saturated: bool,
}

/// The spin of one wheel about its axle.
///
/// The rate is the wheel's absolute (inertial) angular velocity about the axle, so the
/// carrier's own pitch does not drag the wheel's spin inertia along, as with a wheel on a
/// free bearing; the slip uses the rate relative to the carrier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelSpin {
    /// Absolute spin rate about the axle, rad/s (positive rolls forward).
    pub rate_rad_per_s: f64,
    /// Spin angle relative to the carrier in `[0, 2π)`, rad (for drawing the wheel).
    pub angle_rad: f64,
    /// The same angle, continuous (whole turns counted), rad: what an encoder on the
    /// knuckle counts.
    pub travelled_rad: f64,
    /// Spin inertia, kg·m².
    pub inertia_kgm2: f64,
    /// Rolling radius, m.
    pub radius_m: f64,
}

impl WheelSpin {
    /// A wheel rolling without slip at `speed_mps` on a carrier that does not rotate.
    #[must_use]
    pub fn rolling(speed_mps: f64, inertia_kgm2: f64, radius_m: f64) -> Self {
        Self {
            rate_rad_per_s: speed_mps / radius_m,
            angle_rad: 0.0,
            travelled_rad: 0.0,
            inertia_kgm2,
            radius_m,
        }
    }

    /// The spin's angular momentum about the axle, N·m·s.
    #[must_use]
    pub fn momentum(&self) -> f64 {
        self.inertia_kgm2 * self.rate_rad_per_s
    }

    /// The contact's spin fields for a step of `dt` under `drive_nm`, the carrier
    /// turning at `carrier_rate` about the axle: the spin speed relative to the carrier
    /// at the end of the step under the drive torque alone, m/s, and its compliance to
    /// the longitudinal force, m/N (see [`ContactState`]).
    #[must_use]
    pub fn predicted(&self, carrier_rate: f64, drive_nm: f64, dt: f64) -> (f64, f64) {
        let r = self.radius_m;
        (
            (self.rate_rad_per_s - carrier_rate + dt * drive_nm / self.inertia_kgm2) * r,
            dt * r * r / self.inertia_kgm2,
        )
    }

    /// Advances the spin by `dt` under the total torque about the axle, N·m (drive
    /// plus the tire's moment), semi-implicitly: the rate first, the angle with the
    /// new rate. With the implicit `F_x` of [`tire_forces`] the new rate is the one that
    /// force was solved for.
    pub fn advance(&mut self, torque_nm: f64, carrier_rate: f64, dt: f64) {
        self.rate_rad_per_s += dt * torque_nm / self.inertia_kgm2;
        let turned = dt * (self.rate_rad_per_s - carrier_rate);
        self.angle_rad = (self.angle_rad + turned).rem_euclid(std::f64::consts::TAU);
        self.travelled_rad += turned;
    }
}

/// Forces of one tire (see the module docs).
#[must_use]
pub fn tire_forces(p: &TireParams, c: &ContactState) -> TireForces {
    let fz = c.normal_load_n.max(0.0);
    let speed = c.v_long_mps.abs().max(p.min_speed_mps);
    let slip_angle = c.v_lat_mps.atan2(speed);
    // F_x = C_κ (s − c F_x − v) / V  ⇒  F_x = C_κ (s − v) / (V + C_κ c).
    let ck = p.longitudinal_stiffness_n;
    let mut fx = ck * (c.spin_speed_mps - c.v_long_mps) / (speed + ck * c.spin_compliance_m_per_n);
    let slip_ratio = if ck > 0.0 { fx / ck } else { 0.0 };
    let mut fy = -p.cornering_stiffness_n_per_rad * slip_angle;
    let limit = p.friction_coefficient * fz;
    let norm = fx.hypot(fy);
    let saturated = norm > limit;
    if saturated {
        let scale = if norm > 0.0 { limit / norm } else { 0.0 };
        fx *= scale;
        fy *= scale;
    }
    TireForces {
        fx_n: fx,
        fy_n: fy,
        slip_angle_rad: slip_angle,
        slip_ratio,
        saturated,
    }
}

/// A mounted tire: its force model and, for the linear model, its relaxation lengths.
#[derive(Debug, Clone, PartialEq)]
pub struct Tire {
    /// How force follows from slip.
    pub model: TireModel,
    /// Linear model: relaxation lengths `(σ_κ, σ_α)`, m (0: no lag). The Magic Formula
    /// takes its own from its coefficients.
    pub relaxation_m: (f64, f64),
}

/// A tire's force model.
#[derive(Debug, Clone, PartialEq)]
pub enum TireModel {
    /// Linear in the slips, saturated on the friction circle.
    Linear(TireParams),
    /// Pacejka's Magic Formula.
    MagicFormula(Box<MagicFormulaTire>),
}

/// A Magic Formula tire as mounted.
#[derive(Debug, Clone, PartialEq)]
pub struct MagicFormulaTire {
    /// Its coefficients (with the axle's scaling applied).
    pub coefficients: Coefficients,
    /// Whether this tire is the mirror image of the one the data describe (it is on the
    /// other side of the vehicle): lateral slip and force change sign.
    pub mirrored: bool,
    /// Speed below which slips are regularized, m/s.
    pub min_speed_mps: f64,
}

/// The relaxation state of one tire: the lagged slip angle and slip ratio.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlipLag {
    /// Lagged slip angle, rad.
    pub alpha_rad: f64,
    /// Lagged slip ratio.
    pub kappa: f64,
}

/// One backward-Euler step of `σ ẋ' + V x' = V x`: `a = dt V/σ`.
fn lag_gain(dt: f64, speed: f64, sigma: f64) -> Option<f64> {
    (sigma > 0.0 && dt > 0.0).then(|| dt * speed / sigma)
}

impl Tire {
    /// A linear tire without relaxation.
    #[must_use]
    pub fn linear(p: TireParams) -> Self {
        Self {
            model: TireModel::Linear(p),
            relaxation_m: (0.0, 0.0),
        }
    }

    /// The forces of this tire on `road` for a step of `dt` (the slips lagged through
    /// `lag`, which is advanced). Without relaxation the linear tire is exactly
    /// [`tire_forces`] with its stiffnesses scaled by `road.stiffness_scale` and its μ
    /// the road's.
    #[must_use]
    pub fn forces(&self, road: &Road, c: &ContactState, lag: &mut SlipLag, dt: f64) -> TireForces {
        match &self.model {
            TireModel::Linear(p) => {
                let p = TireParams {
                    cornering_stiffness_n_per_rad: p.cornering_stiffness_n_per_rad
                        * road.stiffness_scale,
                    longitudinal_stiffness_n: p.longitudinal_stiffness_n * road.stiffness_scale,
                    friction_coefficient: road.friction,
                    ..*p
                };
                let (sk, sa) = self.relaxation_m;
                if sk <= 0.0 && sa <= 0.0 {
                    return tire_forces(&p, c);
                }
                linear_lagged(&p, c, lag, dt, self.relaxation_m)
            }
            TireModel::MagicFormula(m) => m.forces(road, c, lag, dt),
        }
    }
}

/// The linear tire with relaxation (see the module docs).
fn linear_lagged(
    p: &TireParams,
    c: &ContactState,
    lag: &mut SlipLag,
    dt: f64,
    (sigma_k, sigma_a): (f64, f64),
) -> TireForces {
    let fz = c.normal_load_n.max(0.0);
    let speed = c.v_long_mps.abs().max(p.min_speed_mps);
    let (alpha, k0, k1) = lagged_slips(c, speed, lag, dt, (sigma_k, sigma_a));
    let ck = p.longitudinal_stiffness_n;
    let mut fx = ck * k0 / (1.0 + ck * k1);
    let mut fy = -p.cornering_stiffness_n_per_rad * alpha;
    let limit = p.friction_coefficient * fz;
    let norm = fx.hypot(fy);
    let saturated = norm > limit;
    if saturated {
        let scale = if norm > 0.0 { limit / norm } else { 0.0 };
        fx *= scale;
        fy *= scale;
    }
    let kappa = k0 - k1 * fx;
    *lag = SlipLag {
        alpha_rad: alpha,
        kappa,
    };
    TireForces {
        fx_n: fx,
        fy_n: fy,
        slip_angle_rad: alpha,
        slip_ratio: kappa,
        saturated,
    }
}

/// This step's slips through the relaxation lags of lengths `(σ_κ, σ_α)`: the lagged
/// slip angle, and the slip ratio at the end of the step as `k0 − k1 F_x`.
fn lagged_slips(
    c: &ContactState,
    speed: f64,
    lag: &SlipLag,
    dt: f64,
    (sigma_k, sigma_a): (f64, f64),
) -> (f64, f64, f64) {
    let raw_alpha = c.v_lat_mps.atan2(speed);
    let alpha = lag_gain(dt, speed, sigma_a)
        .map_or(raw_alpha, |a| (lag.alpha_rad + a * raw_alpha) / (1.0 + a));
    let (k0, k1) = slip_affine(c, speed, lag.kappa, lag_gain(dt, speed, sigma_k));
    (alpha, k0, k1)
}

/// The slip ratio at the end of the step as an affine function of the longitudinal
/// force, `κ = k0 − k1 F_x`: the spin gives way by `c F_x` over the step, and with a
/// relaxation gain `a` the lagged slip moves towards it, `κ' = (κ'_prev + a κ)/(1 + a)`.
fn slip_affine(c: &ContactState, speed: f64, prev: f64, gain: Option<f64>) -> (f64, f64) {
    let k0 = (c.spin_speed_mps - c.v_long_mps) / speed;
    let k1 = c.spin_compliance_m_per_n / speed;
    match gain {
        None => (k0, k1),
        Some(a) => ((prev + a * k0) / (1.0 + a), a * k1 / (1.0 + a)),
    }
}

impl MagicFormulaTire {
    /// The forces (see [`Tire::forces`]).
    #[must_use]
    pub fn forces(&self, road: &Road, c: &ContactState, lag: &mut SlipLag, dt: f64) -> TireForces {
        let mf = &self.coefficients;
        let fz = c.normal_load_n.max(0.0);
        let speed = c.v_long_mps.abs().max(self.min_speed_mps);
        let (alpha, k0, k1) = lagged_slips(c, speed, lag, dt, mf.relaxation_lengths(fz));
        let sign = if self.mirrored { -1.0 } else { 1.0 };
        let alpha_star = sign * alpha.tan();
        let (fx, kappa) = mf.solve_longitudinal(fz, road, alpha_star, k0, k1);
        let (_, fy) = mf.forces(fz, road, alpha_star, kappa);
        let fy = sign * fy;
        *lag = SlipLag {
            alpha_rad: alpha,
            kappa,
        };
        let (mux, muy) = mf.friction(fz, road);
        TireForces {
            fx_n: fx,
            fy_n: fy,
            slip_angle_rad: alpha,
            slip_ratio: kappa,
            saturated: fx.hypot(fy) >= 0.95 * mux.max(muy) * fz,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: TireParams = TireParams {
        cornering_stiffness_n_per_rad: 40_000.0,
        longitudinal_stiffness_n: 100_000.0,
        friction_coefficient: 1.0,
        min_speed_mps: 0.5,
    };

    fn contact(vx: f64, vy: f64, spin: f64, fz: f64) -> ContactState {
        ContactState {
            v_long_mps: vx,
            v_lat_mps: vy,
            spin_speed_mps: spin,
            normal_load_n: fz,
            spin_compliance_m_per_n: 0.0,
        }
    }

    #[test]
    fn linear_regime_is_cornering_stiffness_times_slip() {
        let f = tire_forces(&P, &contact(20.0, 0.2, 20.0, 4000.0));
        let alpha = (0.2_f64 / 20.0).atan();
        assert!((f.fy_n + 40_000.0 * alpha).abs() < 1e-9);
        assert!(f.fx_n.abs() < 1e-12 && !f.saturated);
        // The sign opposes the sliding: moving left, pushed right.
        assert!(f.fy_n < 0.0);
    }

    #[test]
    fn friction_circle_bounds_the_combined_force() {
        for (vy, spin) in [(3.0, 10.0), (0.0, 15.0), (-5.0, 2.0), (8.0, 10.0)] {
            let f = tire_forces(&P, &contact(10.0, vy, spin, 3000.0));
            assert!(f.fx_n.hypot(f.fy_n) <= 3000.0 * (1.0 + 1e-12), "{f:?}");
        }
        let f = tire_forces(&P, &contact(10.0, 5.0, 10.0, 3000.0));
        assert!(f.saturated && (f.fy_n + 3000.0).abs() < 1e-9);
    }

    #[test]
    fn drive_torque_gives_forward_force_and_no_load_no_force() {
        let f = tire_forces(&P, &contact(10.0, 0.0, 10.2, 4000.0));
        assert!((f.fx_n - 100_000.0 * 0.02).abs() < 1e-9);
        let f = tire_forces(&P, &contact(10.0, 1.0, 12.0, 0.0));
        assert_eq!((f.fx_n, f.fy_n), (0.0, 0.0));
    }

    #[test]
    fn implicit_force_is_the_end_of_step_slip_force() {
        // With compliance c the force equals C_κ times the slip after the spin has
        // given way by c F_x.
        let mut k = contact(5.0, 0.0, 5.5, 4000.0);
        k.spin_compliance_m_per_n = 1e-4;
        let f = tire_forces(&P, &k);
        let slip_after = (5.5 - 1e-4 * f.fx_n - 5.0) / 5.0;
        assert!((f.fx_n - 100_000.0 * slip_after).abs() < 1e-9, "{f:?}");
        assert!(f.fx_n > 0.0 && f.fx_n < 100_000.0 * 0.1);
    }

    #[test]
    fn spin_state_ends_the_step_at_the_implicit_force_slip() {
        // The force solved against the predicted spin, fed back as −R F_x, leaves the
        // wheel exactly at the spin that force was solved for; the slip then relaxes
        // monotonically towards the drive's steady state without chatter.
        let mut w = WheelSpin::rolling(5.0, 1.2, 0.3);
        let dt = 1e-3;
        let drive = 300.0;
        let mut slips = Vec::new();
        for _ in 0..200 {
            let (spin, compliance) = w.predicted(0.0, drive, dt);
            let f = tire_forces(
                &P,
                &ContactState {
                    v_long_mps: 5.0,
                    v_lat_mps: 0.0,
                    spin_speed_mps: spin,
                    spin_compliance_m_per_n: compliance,
                    normal_load_n: 4000.0,
                },
            );
            w.advance(drive - w.radius_m * f.fx_n, 0.0, dt);
            assert!((w.rate_rad_per_s * w.radius_m - (spin - compliance * f.fx_n)).abs() < 1e-12);
            slips.push(f.slip_ratio);
        }
        assert!(slips.windows(2).all(|s| s[1] >= s[0] - 1e-15), "{slips:?}");
        // Steady state: R F_x = T, so κ = T / (R C_κ).
        let last = slips[slips.len() - 1];
        assert!((last - 300.0 / (0.3 * 100_000.0)).abs() < 1e-9, "{last}");
        assert!((0.0..std::f64::consts::TAU).contains(&w.angle_rad));
    }

    #[test]
    fn standstill_is_finite() {
        let f = tire_forces(&P, &contact(0.0, 0.0, 0.0, 4000.0));
        assert_eq!((f.fx_n, f.fy_n), (0.0, 0.0));
        let f = tire_forces(&P, &contact(0.0, 0.01, 0.0, 4000.0));
        assert!(f.fy_n.is_finite() && f.fy_n < 0.0);
    }

    #[test]
    fn relaxation_is_a_first_order_lag_of_time_constant_sigma_over_v() {
        // Linear tire, σ_α = 1 m at 10 m/s: τ = 0.1 s. A step in lateral slip reaches
        // 1 − e⁻¹ of its force after τ (backward Euler at 1 ms: within 0.5 %).
        let tire = Tire {
            model: TireModel::Linear(P),
            relaxation_m: (0.0, 1.0),
        };
        let road = Road::NOMINAL;
        let c = contact(10.0, 0.2, 10.0, 4000.0);
        let steady = tire_forces(&P, &c).fy_n;
        let mut lag = SlipLag::default();
        let mut f = TireForces::default();
        for _ in 0..100 {
            f = tire.forces(&road, &c, &mut lag, 1e-3);
        }
        let share = f.fy_n / steady;
        assert!((share - (1.0 - (-1.0f64).exp())).abs() < 0.005, "{share}");
        // Without relaxation it is the plain tire, bit for bit.
        let plain = Tire::linear(P).forces(&road, &c, &mut SlipLag::default(), 1e-3);
        assert_eq!(plain, tire_forces(&P, &c));
    }

    #[test]
    fn a_mirrored_magic_formula_tire_is_the_mirror_image() {
        let mut k = Coefficients::defaults();
        for (name, v) in [
            ("F_z0", 4000.0),
            ("R_0", 0.3),
            ("p_Cx1", 1.6),
            ("p_Dx1", 1.1),
            ("p_Kx1", 20.0),
            ("p_Cy1", 1.3),
            ("p_Dy1", 1.0),
            ("p_Ky1", -15.0),
            ("p_Ky2", 1.5),
            ("r_Bx1", 12.0),
            ("r_Cx1", 1.0),
            ("r_By1", 10.0),
            ("r_Cy1", 1.0),
            ("p_Hy1", 0.01),
            ("p_Vy1", 0.05),
        ] {
            *k.by_book_name(name).expect("known") = v;
        }
        let tire = |mirrored| MagicFormulaTire {
            coefficients: k,
            mirrored,
            min_speed_mps: 0.5,
        };
        let road = Road::NOMINAL;
        let left = tire(false).forces(
            &road,
            &contact(15.0, 0.5, 15.3, 4000.0),
            &mut SlipLag::default(),
            0.0,
        );
        let right = tire(true).forces(
            &road,
            &contact(15.0, -0.5, 15.3, 4000.0),
            &mut SlipLag::default(),
            0.0,
        );
        assert!((left.fy_n + right.fy_n).abs() < 1e-9 && (left.fx_n - right.fx_n).abs() < 1e-9);
        // The shifts make a force at zero slip, opposite on the two sides.
        let l0 = tire(false).forces(
            &road,
            &contact(15.0, 0.0, 15.0, 4000.0),
            &mut SlipLag::default(),
            0.0,
        );
        let r0 = tire(true).forces(
            &road,
            &contact(15.0, 0.0, 15.0, 4000.0),
            &mut SlipLag::default(),
            0.0,
        );
        assert!(l0.fy_n.abs() > 100.0 && (l0.fy_n + r0.fy_n).abs() < 1e-9);
    }
}
