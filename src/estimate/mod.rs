//! Estimators: each owns its own copy of a design model and sees only measurements `y`
//! and the applied input `u`, never the truth.
//!
//! - [`hinf_kf::HinfKalmanFilter`]: the chapter's H∞ Kalman filter (8.66)–(8.67) with
//!   nonlinear propagation of the estimate; `θ = 0` is the extended Kalman filter.
//! - [`hinf_kf::ExtendedKalmanFilter`]: the textbook EKF (covariance form, Joseph
//!   update), kept as an independent implementation the `θ = 0` case is tested against.
//! - [`dfkf::DisturbanceObserver`]: the derivative-free Kalman filter on the flat form
//!   of the velocity model (§8.5.4), estimating the lumped disturbances `f_a, f_b`.
//! - [`measurement`]: sensor models `y = h(x)` with Jacobians `C = ∂h/∂x`.
//! - [`observability`]: rank tests that show which sensor sets can estimate what.

pub mod dfkf;
pub mod hinf_kf;
pub mod measurement;
pub mod observability;

pub use measurement::MeasurementModel;
