//! The truck and trailer of chapter §8.3: kinematic, with the hitch at the truck's rear
//! axle centre.
//!
//! [`TruckTrailerModel`] is (8.70) as printed (it is correct):
//! `x = [x_t, y_t, θ, x_i, y_i, ψ]`, `u = [v, ω]`,
//!
//! ```text
//! ẋ_t = v cos θ,  ẏ_t = v sin θ,  θ̇ = ω,
//! ẋ_i = v cos(θ−ψ) cos ψ,  ẏ_i = v cos(θ−ψ) sin ψ,  ψ̇ = (v/L_i) sin(θ−ψ).
//! ```
//!
//! Two facts the chapter does not mention:
//! - `x_i − x_t + L_i cos ψ` and `y_i − y_t + L_i sin ψ` are conserved by these
//!   dynamics, so every linearization has two uncontrollable modes at λ = 0 and the
//!   Riccati equation has no stabilizing solution on the raw 6-state model. The
//!   controllers are designed on [`TrailerAxleModel`], the 4-state model on the
//!   invariant manifold where both quantities are 0 (the trailer is attached).
//! - The trailer states are unobservable from truck position alone (the truck's motion
//!   does not depend on the trailer), so a trailer sensor (hitch angle) is needed.

use nalgebra::{DMatrix, DVector};

use super::{DynamicModel, Jacobians, named_vector};

/// Nominal parameters of the truck–trailer combination.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruckTrailerParams {
    /// Truck wheelbase `L_t` (front to rear axle), m. Not used by the kinematic model
    /// (the yaw rate ω is an input); used by the steering adapter `δ = atan(L_t ω / v)`.
    pub truck_wheelbase_m: f64,
    /// Hitch point (truck rear axle centre) to trailer axle centre `L_i`, m.
    pub hitch_to_axle_m: f64,
}

impl TruckTrailerParams {
    /// A light truck (3.5 m wheelbase) with a single-axle trailer (4.0 m drawbar).
    #[must_use]
    pub fn light_truck() -> Self {
        Self {
            truck_wheelbase_m: 3.5,
            hitch_to_axle_m: 4.0,
        }
    }
}

named_vector! {
    /// State of the truck–trailer (6 states, (8.70)).
    TruckTrailerState {
        /// Truck rear-axle centre x, m.
        xt_m => "xt_m",
        /// Truck rear-axle centre y, m.
        yt_m => "yt_m",
        /// Truck heading θ, rad.
        theta_rad => "theta_rad",
        /// Trailer axle centre x, m.
        xi_m => "xi_m",
        /// Trailer axle centre y, m.
        yi_m => "yi_m",
        /// Trailer heading ψ, rad.
        psi_rad => "psi_rad",
    }
}

named_vector! {
    /// State of the minimal (trailer-axle) model.
    TrailerAxleState {
        /// Trailer axle centre x, m.
        xi_m => "xi_m",
        /// Trailer axle centre y, m.
        yi_m => "yi_m",
        /// Truck heading θ, rad.
        theta_rad => "theta_rad",
        /// Trailer heading ψ, rad.
        psi_rad => "psi_rad",
    }
}

named_vector! {
    /// Input of the truck–trailer.
    TruckInput {
        /// Truck longitudinal speed at the rear axle, m/s.
        v_mps => "v_mps",
        /// Truck yaw rate, rad/s.
        omega_radps => "omega_radps",
    }
}

/// The raw 6-state kinematic model (8.70).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruckTrailerModel {
    /// Parameters.
    pub params: TruckTrailerParams,
}

/// The 4-state trailer-axle model `x = [x_i, y_i, θ, ψ]` used for control and
/// estimation: `ẋ_i = v cos(θ−ψ) cos ψ`, `ẏ_i = v cos(θ−ψ) sin ψ`, `θ̇ = ω`,
/// `ψ̇ = (v/L_i) sin(θ−ψ)`. The truck axle is `(x_i + L_i cos ψ, y_i + L_i sin ψ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrailerAxleModel {
    /// Parameters.
    pub params: TruckTrailerParams,
}

impl TrailerAxleModel {
    /// Projects a 6-state onto the minimal coordinates (drops the truck position).
    #[must_use]
    pub fn from_full(x: &DVector<f64>) -> DVector<f64> {
        DVector::from_column_slice(&[x[3], x[4], x[2], x[5]])
    }

    /// Lifts minimal coordinates to the 6-state with the trailer attached.
    #[must_use]
    pub fn to_full(&self, x: &DVector<f64>) -> DVector<f64> {
        let li = self.params.hitch_to_axle_m;
        let (xi, yi, theta, psi) = (x[0], x[1], x[2], x[3]);
        DVector::from_column_slice(&[xi + li * psi.cos(), yi + li * psi.sin(), theta, xi, yi, psi])
    }
}

/// Trailer rows shared by both models: derivatives of `(ẋ_i, ẏ_i, ψ̇)` and their
/// partials with respect to `(θ, ψ)` and `(v, ω)`.
#[allow(clippy::type_complexity)]
fn trailer_rows(li: f64, theta: f64, psi: f64, v: f64) -> ([f64; 3], [[f64; 2]; 3], [[f64; 2]; 3]) {
    let (sb, cb) = (theta - psi).sin_cos();
    let (sp, cp) = psi.sin_cos();
    let f = [v * cb * cp, v * cb * sp, v / li * sb];
    let d_state = [
        [-v * sb * cp, v * (sb * cp - cb * sp)],
        [-v * sb * sp, v * (sb * sp + cb * cp)],
        [v / li * cb, -v / li * cb],
    ];
    let d_input = [[cb * cp, 0.0], [cb * sp, 0.0], [sb / li, 0.0]];
    (f, d_state, d_input)
}

const FULL_ANGLES: &[usize] = &[2, 5];
const AXLE_ANGLES: &[usize] = &[2, 3];

impl DynamicModel for TruckTrailerModel {
    fn state_names(&self) -> &'static [&'static str] {
        TruckTrailerState::NAMES
    }
    fn input_names(&self) -> &'static [&'static str] {
        TruckInput::NAMES
    }
    fn angle_states(&self) -> &'static [usize] {
        FULL_ANGLES
    }

    fn f(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        let (theta, psi, v, w) = (x[2], x[5], u[0], u[1]);
        let (ft, _, _) = trailer_rows(self.params.hitch_to_axle_m, theta, psi, v);
        DVector::from_column_slice(&[v * theta.cos(), v * theta.sin(), w, ft[0], ft[1], ft[2]])
    }

    fn jacobians(&self, x: &DVector<f64>, u: &DVector<f64>) -> Jacobians {
        let (theta, psi, v) = (x[2], x[5], u[0]);
        let (_, ds, di) = trailer_rows(self.params.hitch_to_axle_m, theta, psi, v);
        let (s, c) = theta.sin_cos();
        let mut a = DMatrix::<f64>::zeros(6, 6);
        let mut b = DMatrix::<f64>::zeros(6, 2);
        a[(0, 2)] = -v * s;
        a[(1, 2)] = v * c;
        b[(0, 0)] = c;
        b[(1, 0)] = s;
        b[(2, 1)] = 1.0;
        for (k, row) in [3, 4, 5].into_iter().enumerate() {
            a[(row, 2)] = ds[k][0];
            a[(row, 5)] = ds[k][1];
            b[(row, 0)] = di[k][0];
        }
        Jacobians { a, b }
    }
}

impl DynamicModel for TrailerAxleModel {
    fn state_names(&self) -> &'static [&'static str] {
        TrailerAxleState::NAMES
    }
    fn input_names(&self) -> &'static [&'static str] {
        TruckInput::NAMES
    }
    fn angle_states(&self) -> &'static [usize] {
        AXLE_ANGLES
    }

    fn f(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        let (theta, psi, v, w) = (x[2], x[3], u[0], u[1]);
        let (ft, _, _) = trailer_rows(self.params.hitch_to_axle_m, theta, psi, v);
        DVector::from_column_slice(&[ft[0], ft[1], w, ft[2]])
    }

    fn jacobians(&self, x: &DVector<f64>, u: &DVector<f64>) -> Jacobians {
        let (theta, psi, v) = (x[2], x[3], u[0]);
        let (_, ds, di) = trailer_rows(self.params.hitch_to_axle_m, theta, psi, v);
        let mut a = DMatrix::<f64>::zeros(4, 4);
        let mut b = DMatrix::<f64>::zeros(4, 2);
        b[(2, 1)] = 1.0;
        for (k, row) in [0, 1, 3].into_iter().enumerate() {
            a[(row, 2)] = ds[k][0];
            a[(row, 3)] = ds[k][1];
            b[(row, 0)] = di[k][0];
        }
        Jacobians { a, b }
    }
}
