//! The 3-DOF velocity model of chapter §8.5 and its flat outputs.
//!
//! `x = [V_x, V_y, r]`, `u = [T, δ]`, the car's velocity dynamics ([`super::car`]).
//!
//! Flat outputs `y₁ = V_x`, `y₂ = L_f m V_y − I_z r`. For any front-tire force,
//!
//! ```text
//! ẏ₂ = L_f m V̇_y − I_z ṙ = −L_f m V_x r + (L_f + L_r) F_yr,   F_yr = −C_r (V_y − L_r r)/V_x
//! ```
//!
//! which does not depend on `u`. Differentiating once more, with `l = L_f + L_r`,
//! `ÿ₂ = a₁ V̇_x + a₂ V̇_y + a₃ ṙ` where
//!
//! ```text
//! a₁ = −L_f m r + l C_r (V_y − L_r r)/V_x²,  a₂ = −l C_r / V_x,  a₃ = −L_f m V_x + l C_r L_r / V_x.
//! ```
//!
//! With the affine velocity model `ẋ = f₀(x) + G(x) u` this gives
//! `[ẏ₁, ÿ₂]ᵀ = Δ u + Φ` with `Δ = [G₁; aᵀG]`, `Φ = [f₀,₁; aᵀf₀]`, and
//!
//! ```text
//! det Δ = −C_f / (m² R I_z V_x) · [ (L_f m V_x)² + C_r l (I_z − m L_f L_r) ].
//! ```
//!
//! The chapter's (8.211) has `C_r I_z L_r` where this has `C_r I_z l`, and its
//! condition "`I_z > L_f m`" is not dimensionally meaningful: `Δ` is singular at
//! `V_x² = C_r l (m L_f L_r − I_z)/(L_f m)²` whenever `I_z < m L_f L_r` (a dynamic index
//! below one), a real speed for many cars. The state is recovered from `(y₁, y₂, ẏ₂)`
//! by a 2×2 linear solve whose determinant is
//! `−[(L_f m V_x)² + C_r l (I_z − m L_f L_r)]/V_x` (the same bracket).
//!
//! `Δ, Φ` are defined on the affine form only: the full form is not input-affine
//! (`V̇_x` contains `cos δ`).

use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

use super::car::{CarParams, car_velocity_dynamics};
use super::{DynamicModel, Jacobians, ModelForm, named_vector};

named_vector! {
    /// State of the 3-DOF velocity model.
    VelocityState {
        /// Longitudinal velocity, m/s.
        vx_mps => "vx_mps",
        /// Lateral velocity, m/s.
        vy_mps => "vy_mps",
        /// Yaw rate, rad/s.
        r_radps => "r_radps",
    }
}

/// Why a flatness map could not be evaluated.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FlatnessError {
    /// `|V_x|` below the model's minimum speed: the slip model (and flatness) is singular.
    #[error("longitudinal speed {vx_mps} m/s is below the minimum {min_mps} m/s")]
    SpeedTooLow {
        /// The speed given.
        vx_mps: f64,
        /// The model's minimum.
        min_mps: f64,
    },
    /// The map is singular at this point (`det Δ ≈ 0` or the inverse map's determinant
    /// vanishes).
    #[error("flatness map singular: determinant {det:e}")]
    Singular {
        /// The (near-zero) determinant.
        det: f64,
    },
}

/// The 3-DOF velocity model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Velocity3Model {
    /// The car's parameters.
    pub params: CarParams,
    /// Full or affine form (`Δ`, `Φ` always use the affine form).
    pub form: ModelForm,
}

const NO_ANGLES: &[usize] = &[];

impl DynamicModel for Velocity3Model {
    fn state_names(&self) -> &'static [&'static str] {
        VelocityState::NAMES
    }
    fn input_names(&self) -> &'static [&'static str] {
        super::car::CarInput::NAMES
    }
    fn angle_states(&self) -> &'static [usize] {
        NO_ANGLES
    }
    fn f(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        let v = car_velocity_dynamics(&self.params, self.form, x[0], x[1], x[2], u[0], u[1]);
        DVector::from_column_slice(&v.f)
    }
    fn jacobians(&self, x: &DVector<f64>, u: &DVector<f64>) -> Jacobians {
        let v = car_velocity_dynamics(&self.params, self.form, x[0], x[1], x[2], u[0], u[1]);
        Jacobians {
            a: DMatrix::from_fn(3, 3, |i, j| v.dx[i][j]),
            b: DMatrix::from_fn(3, 2, |i, j| v.du[i][j]),
        }
    }
}

/// Flat outputs and their derivatives `(y₁, y₂, ẏ₂)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatOutputs {
    /// `y₁ = V_x`, m/s.
    pub y1: f64,
    /// `y₂ = L_f m V_y − I_z r`, kg·m²/s.
    pub y2: f64,
    /// `ẏ₂`, kg·m²/s².
    pub y2_dot: f64,
}

impl Velocity3Model {
    /// A model with the given parameters and form.
    #[must_use]
    pub fn new(params: CarParams, form: ModelForm) -> Self {
        Self { params, form }
    }

    fn check_speed(&self, vx: f64) -> Result<(), FlatnessError> {
        if vx.abs() < self.params.min_speed_mps || !vx.is_finite() {
            Err(FlatnessError::SpeedTooLow {
                vx_mps: vx,
                min_mps: self.params.min_speed_mps,
            })
        } else {
            Ok(())
        }
    }

    /// The flat outputs at state `x = [V_x, V_y, r]`.
    ///
    /// # Errors
    /// [`FlatnessError::SpeedTooLow`] below the minimum speed.
    pub fn flat_outputs(&self, x: &DVector<f64>) -> Result<FlatOutputs, FlatnessError> {
        let p = &self.params;
        let (vx, vy, r) = (x[0], x[1], x[2]);
        self.check_speed(vx)?;
        let l = p.wheelbase_m();
        let fyr = -p.cr_n_per_rad * (vy - p.lr_m * r) / vx;
        Ok(FlatOutputs {
            y1: vx,
            y2: p.lf_m * p.mass_kg * vy - p.iz_kgm2 * r,
            y2_dot: -p.lf_m * p.mass_kg * vx * r + l * fyr,
        })
    }

    /// The inverse map `(y₁, y₂, ẏ₂) ↦ (V_x, V_y, r)`.
    ///
    /// # Errors
    /// [`FlatnessError::SpeedTooLow`] or [`FlatnessError::Singular`].
    pub fn state_from_flat(&self, y: &FlatOutputs) -> Result<DVector<f64>, FlatnessError> {
        let p = &self.params;
        let vx = y.y1;
        self.check_speed(vx)?;
        let (m, iz, lf, lr, cr) = (p.mass_kg, p.iz_kgm2, p.lf_m, p.lr_m, p.cr_n_per_rad);
        let l = p.wheelbase_m();
        // [ L_f m          −I_z                 ] [V_y]   [ y₂ ]
        // [ −C_r l / V_x   −L_f m V_x + C_r l L_r/V_x ] [ r ] = [ ẏ₂ ]
        let mat = Matrix2::new(lf * m, -iz, -cr * l / vx, -lf * m * vx + cr * l * lr / vx);
        let det = mat.determinant();
        let scale = (lf * m * (lf * m * vx).abs()).max(iz * cr * l / vx.abs());
        if !(det.abs() > 1e-12 * scale) {
            return Err(FlatnessError::Singular { det });
        }
        let sol = mat
            .lu()
            .solve(&Vector2::new(y.y2, y.y2_dot))
            .ok_or(FlatnessError::Singular { det })?;
        Ok(DVector::from_column_slice(&[vx, sol[0], sol[1]]))
    }

    /// The shift of the `y₂` reference that keeps the yaw rate on its setpoint when a
    /// disturbance `d` enters at the `ẏ₂` level (`ẏ₂ = g(x) + d`, e.g. a lateral force
    /// `F` and yaw torque `M` on the body give `d = L_f F − M`).
    ///
    /// The steering acts on `ÿ₂` only, so such a `d` cannot be cancelled: at a steady
    /// state `ẏ₂ = 0` forces `g(x) = −d`, a one-parameter family of `(V_y, r)`. Holding
    /// `r = r_d` leaves `V_y` to absorb it: `∂g/∂V_y · ΔV_y = −d` with
    /// `∂g/∂V_y = −l C_r / V_x`, so `ΔV_y = d V_x / (l C_r)` and `Δy₂ = L_f m ΔV_y`.
    #[must_use]
    pub fn unmatched_y2_shift(&self, d: f64, vx: f64) -> f64 {
        let p = &self.params;
        p.lf_m * p.mass_kg * d * vx / (p.wheelbase_m() * p.cr_n_per_rad)
    }

    /// `Δ` and `Φ` of `[ẏ₁, ÿ₂]ᵀ = Δ u + Φ` at state `x` (affine form).
    ///
    /// # Errors
    /// [`FlatnessError::SpeedTooLow`] below the minimum speed.
    pub fn delta_phi(
        &self,
        x: &DVector<f64>,
    ) -> Result<(Matrix2<f64>, Vector2<f64>), FlatnessError> {
        let p = &self.params;
        let (vx, vy, r) = (x[0], x[1], x[2]);
        self.check_speed(vx)?;
        let (m, lf, lr, cr) = (p.mass_kg, p.lf_m, p.lr_m, p.cr_n_per_rad);
        let l = p.wheelbase_m();
        let a1 = -lf * m * r + l * cr * (vy - lr * r) / (vx * vx);
        let a2 = -l * cr / vx;
        let a3 = -lf * m * vx + l * cr * lr / vx;
        let f0 = car_velocity_dynamics(p, ModelForm::Affine, vx, vy, r, 0.0, 0.0);
        let g = f0.du; // affine: G(x) does not depend on u
        let delta = Matrix2::new(
            g[0][0],
            g[0][1],
            a1 * g[0][0] + a2 * g[1][0] + a3 * g[2][0],
            a1 * g[0][1] + a2 * g[1][1] + a3 * g[2][1],
        );
        let phi = Vector2::new(f0.f[0], a1 * f0.f[0] + a2 * f0.f[1] + a3 * f0.f[2]);
        Ok((delta, phi))
    }

    /// The closed form of `det Δ` (see the module docs).
    #[must_use]
    pub fn delta_determinant(&self, vx: f64) -> f64 {
        let p = &self.params;
        let (m, iz, lf, lr, cr, cf) = (
            p.mass_kg,
            p.iz_kgm2,
            p.lf_m,
            p.lr_m,
            p.cr_n_per_rad,
            p.cf_n_per_rad,
        );
        let l = p.wheelbase_m();
        -cf / (m * m * p.wheel_radius_m * iz * vx)
            * ((lf * m * vx).powi(2) + cr * l * (iz - m * lf * lr))
    }
}
