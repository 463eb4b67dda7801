//! Contract (4WS part): the Rapier 4WS plant (front and rear steered knuckles,
//! all-wheel drive, aerodynamic drag) against kinematics — counter-phase rear steer
//! halves the turning radius for equal angles, in-phase steer crabs sideways with no
//! yaw — and the H∞ controller with the H∞ KF tracks every 4WS path on it within
//! RMSE X, Y ≤ 0.10 m and heading ≤ 0.03 rad, with a smooth longitudinal response
//! (model–plant gap of V̇_x under 1 m/s² RMS).

use crate::common;
use crate::common::SummaryOf as _;

use agvlab::plant::validate;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice};
use agvlab::sim::{self, Outcome};

#[test]
fn four_wheel_steering_kinematics() {
    let checks = validate::validate_ws4(&common::vehicle("ws4"));
    assert_eq!(checks.len(), 4);
    common::assert_checks_pass(&checks);
}

#[test]
fn ws4_paths_on_the_rapier_plant() {
    for world in [
        "ws4_path_1",
        "ws4_path_2",
        "ws4_path_3",
        "ws4_path_4",
        "ws4_path_5",
        "ws4_path_6",
    ] {
        let s = common::scenario(
            world,
            ControllerChoice::Hinf,
            EstimatorChoice::HinfKf,
            PlantChoice::Rapier,
        );
        let r = sim::run(&s)
            .unwrap_or_else(|e| panic!("{e}"))
            .summary
            .into_path();
        eprintln!(
            "{world} (rapier): RMSE X {:.4} Y {:.4} heading {:.5}",
            r.rmse.x_m, r.rmse.y_m, r.rmse.heading_rad
        );
        assert_eq!(r.outcome, Outcome::Completed, "{world}");
        assert_eq!(r.riccati.failures, 0, "{world}");
        assert!(
            r.rmse.x_m <= 0.10 && r.rmse.y_m <= 0.10 && r.rmse.heading_rad <= 0.03,
            "{world}: {:?}",
            r.rmse
        );
        // The plant's own longitudinal dynamics are smooth: an explicit tire force on
        // the light wheels' spin chattered here (gap V̇_x 3.8–7.8 m/s² RMS) before the
        // implicit solve; what is left is the real model–plant difference.
        let gap = r.model_plant_gap_rms["vx_mps"];
        assert!(gap < 1.0, "{world}: V̇_x gap {gap}");
    }
}
