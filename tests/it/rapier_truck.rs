//! Contract (truck part): the Rapier truck–trailer (truck multibody with a
//! trailer chassis on a revolute hitch, its own axle, and the plant-side `(v, ω)`
//! adapter) against kinematics on a steady circle — hitch angle within 5 % of
//! `asin(L_i/R)`, trailer off-tracking within 10 % of `R − √(R² − L_i²)` — and the H∞
//! controller with the H∞ KF (GNSS on the truck, hitch angle) tracks every truck setpoint
//! with trailer-axle RMSE ≤ 0.15 m, byte-identically for a seed.

use crate::common::SummaryOf as _;
use agvlab::plant::validate;
use agvlab::sim::report::output;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use agvlab::sim::{self, Outcome};

use crate::common;

fn scenario(world: &str) -> Scenario {
    common::scenario(
        world,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
    )
}

#[test]
fn steady_circle_matches_trailer_kinematics() {
    let checks = validate::validate_truck(&common::vehicle("truck_trailer"));
    assert_eq!(checks.len(), 5);
    common::assert_checks_pass(&checks);
    // The hitch angle is the trailer's own: about 19° on a 12 m circle with L_i = 4 m.
    let hitch = &checks[1];
    assert!(
        (hitch.measured - (4.0f64 / 12.33).asin()).abs() < 0.02,
        "{hitch:?}"
    );
}

#[test]
fn truck_setpoints_on_the_rapier_plant() {
    for world in ["truck_setpoint_1", "truck_setpoint_2", "truck_setpoint_3"] {
        let r = sim::run(&scenario(world)).unwrap_or_else(|e| panic!("{e}"));
        let s = r.summary.expect_path();
        eprintln!(
            "{world} (rapier): trailer-axle RMSE X {:.4} Y {:.4}, heading {:.5}",
            s.rmse.x_m, s.rmse.y_m, s.rmse.heading_rad
        );
        assert_eq!(s.plant, "rapier");
        assert_eq!(s.outcome, Outcome::Completed, "{world}");
        assert_eq!(s.riccati.failures, 0, "{world}");
        assert!(
            s.rmse.x_m <= 0.15 && s.rmse.y_m <= 0.15,
            "{world}: {:?}",
            s.rmse
        );
    }
}

#[test]
fn truck_runs_are_deterministic() {
    let s = scenario("truck_setpoint_2");
    let a = sim::run(&s).unwrap_or_else(|e| panic!("{e}"));
    let b = sim::run(&s).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(output::series_csv(&a), output::series_csv(&b));
}
