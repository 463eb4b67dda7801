//! Contract: the Rapier car plant against independent vehicle-dynamics facts (the
//! car's validation items; the checks live in `agvlab::plant::validate`, shared with
//! `agvlab validate-plant`):
//! (a) steady-state cornering at 10 and 20 m/s, steer 0.5°–3°, flat ground, μ = 1:
//!     yaw-rate gain within 5 % of the single-track model with the same parameters, and
//!     the understeer gradient within 10 % of `m/l (l_r/C_f − l_f/C_r)`;
//! (b) step-steer yaw-rate rise time within 20 % of the single-track model's;
//! (c) on μ = 0.3 with large steer the lateral acceleration never exceeds 1.05 μ g, and
//!     it does saturate (above 0.7 μ g, where the linear model would demand far more);
//! (d) straight line at constant torque: lateral drift < 0.01 m over 100 m, initial
//!     acceleration within 5 % of `T / (R (m + ΣI_w / R²))`.

use agvlab::files::vehicle::VehicleSpec;
use agvlab::model::GRAVITY_MPS2;
use agvlab::plant::validate::{self, CheckResult};

use crate::common;

fn car() -> VehicleSpec {
    common::vehicle("car")
}

fn assert_all(checks: &[CheckResult]) {
    common::assert_checks_pass(checks);
}

#[test]
fn steady_state_cornering_matches_the_single_track_model() {
    let checks = validate::steady_state_cornering(&car());
    assert_eq!(checks.len(), 9);
    assert_all(&checks);
}

#[test]
fn step_steer_rise_time_matches_the_single_track_model() {
    let c = validate::step_steer(&car());
    assert!(c.reference > 0.05 && c.reference < 1.0, "{c:?}");
    assert_all(&[c]);
}

#[test]
fn lateral_acceleration_saturates_at_the_friction_limit() {
    let c = validate::friction_limit(&car());
    assert!(
        c.measured > 0.7 * 0.3 * GRAVITY_MPS2,
        "does not saturate: {c:?}"
    );
    assert_all(&[c]);
}

#[test]
fn straight_line_at_constant_torque() {
    assert_all(&validate::straight_line(&car()));
}
