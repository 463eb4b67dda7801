//! Design models: what the controllers and estimators know about the vehicles.
//!
//! Every model implements [`DynamicModel`]: `ẋ = f(x, u)` with analytic Jacobians
//! `A = ∂f/∂x`, `B = ∂f/∂u` (tested against central finite differences in
//! `tests/it/jacobians_fd.rs`). States and inputs also have named structs (e.g.
//! [`car::CarState`]) for code that reads better with names than indices.
//!
//! | model | states | inputs | chapter |
//! |---|---|---|---|
//! | [`car::CarModel`] | X, Y, V_x, V_y, ψ, r | T, δ | §8.2, (8.22) affine form |
//! | [`truck_trailer::TruckTrailerModel`] | x_t, y_t, θ, x_i, y_i, ψ | v, ω | §8.3, (8.70) |
//! | [`truck_trailer::TrailerAxleModel`] | x_i, y_i, θ, ψ | v, ω | minimal model for design |
//! | [`ws4::Ws4Model`] | X, Y, V_x, V_y, θ, r | F_l, δ_f, δ_r | §8.4, (8.146) affine form |
//! | [`velocity3::Velocity3Model`] | V_x, V_y, r | T, δ | §8.5, flat outputs |
//! | [`actuated::ActuatedModel`] | the car's or 4WS's, + δ_c, δ per steer | steer rates ν | actuator-aware design |

use nalgebra::{DMatrix, DVector};

pub mod actuated;
pub mod any;
pub mod car;
pub mod truck_trailer;
pub mod velocity3;
pub mod ws4;

/// Which form of a vehicle model to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModelForm {
    /// Trigonometric in the steering angles, all input products kept.
    #[default]
    Full,
    /// The chapter's input-affine form: `cos δ ≈ 1`, `sin δ ≈ δ`, products `uᵢuⱼ` and
    /// squares `uᵢ²` of inputs dropped.
    Affine,
}

/// The Jacobians of `f` at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct Jacobians {
    /// `A = ∂f/∂x` (n×n).
    pub a: DMatrix<f64>,
    /// `B = ∂f/∂u` (n×m).
    pub b: DMatrix<f64>,
}

/// A continuous-time model `ẋ = f(x, u)`.
///
/// Vectors passed in must have [`nx`](Self::nx) and [`nu`](Self::nu) entries; the
/// implementations index them directly and panic on shorter vectors (a programming
/// error, not a user-input error).
pub trait DynamicModel: Send + Sync {
    /// State names, in order, with units (e.g. `"vx_mps"`).
    fn state_names(&self) -> &'static [&'static str];
    /// Input names, in order, with units.
    fn input_names(&self) -> &'static [&'static str];
    /// Indices of states that are angles (errors in them are wrapped to `[-π, π)`).
    fn angle_states(&self) -> &'static [usize];
    /// `ẋ = f(x, u)`.
    fn f(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64>;
    /// `A = ∂f/∂x`, `B = ∂f/∂u` at `(x, u)`.
    fn jacobians(&self, x: &DVector<f64>, u: &DVector<f64>) -> Jacobians;

    /// Number of states.
    fn nx(&self) -> usize {
        self.state_names().len()
    }
    /// Number of inputs.
    fn nu(&self) -> usize {
        self.input_names().len()
    }
}

impl<M: DynamicModel + ?Sized> DynamicModel for &M {
    fn state_names(&self) -> &'static [&'static str] {
        (**self).state_names()
    }
    fn input_names(&self) -> &'static [&'static str] {
        (**self).input_names()
    }
    fn angle_states(&self) -> &'static [usize] {
        (**self).angle_states()
    }
    fn f(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        (**self).f(x, u)
    }
    fn jacobians(&self, x: &DVector<f64>, u: &DVector<f64>) -> Jacobians {
        (**self).jacobians(x, u)
    }
}

/// Standard gravity, m/s².
pub const GRAVITY_MPS2: f64 = 9.806_65;

/// Defines a plain struct of named `f64` fields with conversions to and from
/// `DVector<f64>` in declaration order.
macro_rules! named_vector {
    (
        $(#[$meta:meta])*
        $name:ident { $( $(#[$fmeta:meta])* $field:ident => $label:literal ),+ $(,)? }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: f64, )+
        }

        impl $name {
            /// Component names with units, in vector order.
            pub const NAMES: &'static [&'static str] = &[$($label),+];

            /// The components as a column vector, in [`Self::NAMES`] order.
            #[must_use]
            pub fn to_vector(&self) -> nalgebra::DVector<f64> {
                nalgebra::DVector::from_column_slice(&[$(self.$field),+])
            }

            /// Reads the components from a vector; `None` if its length is wrong.
            #[must_use]
            pub fn from_vector(v: &nalgebra::DVector<f64>) -> Option<Self> {
                if v.len() != Self::NAMES.len() {
                    return None;
                }
                let mut it = v.iter().copied();
                Some(Self { $( $field: it.next()?, )+ })
            }
        }
    };
}
pub(crate) use named_vector;

/// `vx` kept away from zero by `min_speed` (sign preserved; zero counts as forward) and
/// its derivative with respect to `vx` (0 inside the guard band, 1 outside).
#[must_use]
pub(crate) fn guarded_speed(vx: f64, min_speed: f64) -> (f64, f64) {
    if vx.abs() >= min_speed {
        (vx, 1.0)
    } else if vx < 0.0 {
        (-min_speed, 0.0)
    } else {
        (min_speed, 0.0)
    }
}

/// `f` of a 6-state planar vehicle `[X, Y, V_x, V_y, ψ, r]` from its velocity subsystem
/// `[V̇_x, V̇_y, ṙ]` (the car and the 4WS vehicle share this kinematics).
#[must_use]
pub(crate) fn planar_f(x: &DVector<f64>, velocity_dot: [f64; 3]) -> DVector<f64> {
    let (vx, vy, psi, r) = (x[2], x[3], x[4], x[5]);
    let (s, c) = psi.sin_cos();
    DVector::from_column_slice(&[
        vx * c - vy * s,
        vx * s + vy * c,
        velocity_dot[0],
        velocity_dot[1],
        r,
        velocity_dot[2],
    ])
}

/// Jacobians of a 6-state planar vehicle from the velocity subsystem's partials `dx`
/// (by `V_x, V_y, r`) and `du` (by the `M` inputs).
#[must_use]
pub(crate) fn planar_jacobians<const M: usize>(
    x: &DVector<f64>,
    dx: &[[f64; 3]; 3],
    du: &[[f64; M]; 3],
) -> Jacobians {
    let (vx, vy, psi) = (x[2], x[3], x[4]);
    let (s, c) = psi.sin_cos();
    let mut a = DMatrix::<f64>::zeros(6, 6);
    a[(0, 2)] = c;
    a[(0, 3)] = -s;
    a[(0, 4)] = -vx * s - vy * c;
    a[(1, 2)] = s;
    a[(1, 3)] = c;
    a[(1, 4)] = vx * c - vy * s;
    a[(4, 5)] = 1.0;
    let mut b = DMatrix::<f64>::zeros(6, M);
    // Velocity rows 2, 3, 5 depend on (V_x, V_y, r) = columns 2, 3, 5.
    for (row, vrow) in [(2, 0), (3, 1), (5, 2)] {
        for (col, vcol) in [(2, 0), (3, 1), (5, 2)] {
            a[(row, col)] = dx[vrow][vcol];
        }
        for j in 0..M {
            b[(row, j)] = du[vrow][j];
        }
    }
    Jacobians { a, b }
}
