//! The integration tests, one crate: each module holds the tests of one contract (the
//! file's doc says which), the helpers are in `tests/common`. One crate links the
//! dependency tree once instead of once per file.
//!
//! `cargo test --release --test it MODULE::` runs one module's tests.

#[path = "../common/mod.rs"]
mod common;
/// `examples/custom_controller.rs`, which two modules run.
#[path = "../../examples/custom_controller.rs"]
#[allow(dead_code)]
mod example;

mod angles;
mod baselines_rapier;
mod closed_loop_model_plant;
mod closed_loop_rapier;
mod convergence;
mod custom_controller;
mod custom_plant;
mod determinism;
mod docs;
mod exec_controller;
mod fidelity;
mod flatness;
mod flatness_rapier;
mod fmu;
mod fuzz_files;
mod highway;
mod hinf_controller;
mod hinf_kf;
mod jacobians_fd;
mod margins;
mod messages;
mod overrides;
mod panic_boundary;
mod rapier_car_validation;
mod rapier_truck;
mod rapier_world;
mod rapier_ws4;
mod reference;
mod riccati;
mod road;
mod rollover;
mod sensors;
mod spec_errors;
mod stepper;
mod sweep;
mod sweep_registry;
mod telemetry;
mod tires_mf;
mod velocity_blocks;
mod viewer;
