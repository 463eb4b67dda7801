//! # agvlab — model-based control of autonomous ground vehicles
//!
//! A testbed for the controllers and estimators of the chapter "Four-Wheel Autonomous
//! Ground Vehicles": nonlinear H-infinity control (Jacobian linearization and an
//! algebraic Riccati equation solved at every control step), the H-infinity Kalman
//! filter, and (later) flatness-based control with a derivative-free Kalman filter.
//!
//! The crate is laid out by role:
//!
//! | module | what it holds |
//! |---|---|
//! | [`model`] | design models (what the controllers know): car, truck–trailer, 4WS, 3-DOF velocity model with its flat outputs; `f(x,u)` and analytic Jacobians |
//! | [`control`] | controllers: nonlinear H∞ and LQR (the same block with ρ = ∞) |
//! | [`estimate`] | estimators: H∞ Kalman filter (θ = 0 is the EKF), the standard EKF, measurement models, observability |
//! | [`presets`] | shipped nominal vehicles and Bryson-rule tunings |
//! | [`math`] | design mathematics as pure functions: Riccati (CARE) solver, Lyapunov solver, discretization, RK4, angle helpers |
//!
//! ```text
//!  Reference ──x_d,u_d──► Controller ──u──► Actuators ──► Plant
//!                             ▲                             │
//!                          x̂  │                             ▼
//!                         Estimator ◄──────── y ──────── Sensors
//! ```
//!
//! Conventions: SI units throughout (m, s, kg, N, N·m, rad), ISO 8855 axes (X forward,
//! Y left, Z up), yaw counter-clockwise positive. Matrices are `nalgebra::DMatrix<f64>`.

pub mod actuators;
pub mod cli;
pub mod control;
pub mod estimate;
pub mod math;
pub mod model;
pub mod plant;
pub mod presets;
pub mod reference;
pub mod sensors;
pub mod sim;
pub mod spec;
pub mod sweep;
pub mod telemetry;
