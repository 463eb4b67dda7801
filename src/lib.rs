//! # agvlab — model-based control of autonomous ground vehicles
//!
//! A testbed for the controllers and estimators of chapter 8, "Four-Wheel Autonomous
//! Ground Vehicles", of G. Rigatos and K. Busawon, *Robotic Manipulators and Vehicles:
//! Control, Estimation and Filtering* (Springer, 2018): nonlinear H-infinity control
//! (Jacobian linearization and an algebraic Riccati equation solved at every control
//! step), the H-infinity Kalman filter, and flatness-based control with a
//! derivative-free Kalman filter as disturbance observer — run against a Rapier
//! multibody truth plant of a car, a truck with a trailer and a four-wheel-steering
//! vehicle.
//!
//! ```text
//!  Reference ──x_d,u_d──► Controller ──u──► Actuators ──u──► Plant
//!                             ▲                  │             │
//!                          x̂  │                  │ u           ▼
//!                         Estimator ◄────────────┴─── y ─── Sensors
//! ```
//!
//! The crate is laid out by role, one module per block of the diagram:
//!
//! | module | what it holds |
//! |---|---|
//! | [`sim`] | runs: the front door ([`sim::Run`]), setting a run up ([`sim::setup`]: scenarios, choices, blocks), the loop ([`sim::closed_loop`]: the step, the stepper), what a run reports ([`sim::report`]: recorders, outcomes, results, output files) |
//! | [`plant`] | truth plants: the [`plant::Plant`] trait, the Rapier multibody ([`plant::rapier`]), tires, the design-model plant, validation against vehicle-dynamics theory |
//! | [`model`] | design models (what the controllers know): car, truck–trailer, 4WS, the 3-DOF velocity model with its flat outputs; `f(x,u)` and analytic Jacobians |
//! | [`control`] | controllers: the [`control::Controller`] trait; nonlinear H∞ and LQR, flatness, pure pursuit and Stanley, external processes |
//! | [`estimate`] | estimators: the [`estimate::Estimator`] trait; the H∞ Kalman filter (θ = 0 is the EKF), the DFKF disturbance observer, external processes; measurement models, observability |
//! | [`sensors`] | the world's sensors: rates, noise, bias, seeded streams |
//! | [`actuators`] | rate and box limits, held over the control period |
//! | [`reference`](mod@reference) | reference paths and feed-forwards; the flat-output references of the velocity loop |
//! | [`road`] | real roads: the OpenDRIVE reader, plan-view geometry, lanes, routes and speed profiles of road worlds |
//! | [`ros2`] | agvlab as a ROS 2 node: the messages, the node (pure-Rust DDS), the graph in the controller's place and the sensors' readings on their topics |
//! | [`exec`] | the JSON-lines wire of controllers and estimators in other processes |
//! | [`fmu`] | the truth plant as an FMI 2.0 co-simulation unit: its variables, instance state machine, model description and `.fmu` archive (the C functions are the `agvlab-fmu` crate) |
//! | [`files`] | the input files: the vehicle and world files (strict parsing, located errors, overrides by dotted key) and the documented keys and ranges of every file, the sweep file's too (which [`sweep`] reads) |
//! | [`sweep`] | sweeps: grids and Monte-Carlo over stress parameters, in parallel, resumable |
//! | [`telemetry`] | the rerun recorder and layout, static SVG figures |
//! | [`math`] | design mathematics as pure functions: Riccati (CARE) and Lyapunov solvers, discretization, RK4, angles, loop margins |
//! | [`presets`] | shipped nominal vehicles and tunings (benches, tests) |
//! | [`cli`] | the command line, one module per command |
//!
//! The book in `docs/` (an mdBook) describes each part; its Architecture page says
//! where the loop, each block, recorder and file format live.
//!
//! Conventions: SI units throughout (m, s, kg, N, N·m, rad), ISO 8855 axes (X forward,
//! Y left, Z up), yaw counter-clockwise positive. Matrices are `nalgebra::DMatrix<f64>`.

pub mod actuators;
pub mod cli;
pub mod control;
pub mod estimate;
pub mod exec;
pub mod files;
pub mod fmu;
pub mod math;
pub mod model;
pub mod plant;
pub mod presets;
pub mod reference;
pub mod road;
pub mod ros2;
pub mod sensors;
pub mod sim;
pub mod sweep;
pub mod telemetry;
