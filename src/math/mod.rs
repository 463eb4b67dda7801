//! Design mathematics as pure functions returning result structs or typed errors.
//!
//! Nothing here knows about vehicles: the blocks in [`crate::control`] and
//! [`crate::estimate`] call these functions and are tested through them.

pub mod angle;
pub mod chi2;
pub mod describing;
pub mod discretize;
pub mod integrate;
pub mod linalg;
pub mod lyapunov;
pub mod margins;
pub mod quadrature;
pub mod riccati;
pub mod small;
