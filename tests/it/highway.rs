//! Contract: the chapter's H∞ with the H∞ Kalman filter and the chapter's
//! sensors at highway speed on the Rapier plant. The shipped default (the vehicle
//! files' speed schedule) completes the car's and the 4WS's lane change at 10–30 m/s
//! and slalom at 10–25 m/s with position RMSE ≤ 0.10 m and no Riccati failure, where
//! the fixed weights lose the car above 15 m/s. The actuator-aware design model
//! (`[model] steering = "servo"`) runs the same loop with its filter estimating the
//! servo angle the plant's servo really holds.

use crate::common::SummaryOf as _;
use agvlab::files::vehicle::{SteeringName, TuningName};
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use agvlab::sim::{self, Outcome};

use crate::common;

fn at_speed(world: &str, v: f64) -> Scenario {
    let mut s = common::scenario(
        world,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
    );
    s.world.reference.speed_mps = v;
    s
}

fn position_rmse(s: &agvlab::sim::report::metrics::PathSummary) -> f64 {
    s.rmse.x_m.hypot(s.rmse.y_m)
}

#[test]
fn the_shipped_schedule_holds_the_car_and_the_4ws_from_10_to_30_mps() {
    let mut worst: f64 = 0.0;
    for (worlds, speeds) in [
        (
            ["car_path_3", "ws4_path_3"],
            &[10.0, 15.0, 20.0, 25.0, 30.0][..],
        ),
        (["car_path_4", "ws4_path_4"], &[10.0, 15.0, 20.0, 25.0][..]),
    ] {
        for world in worlds {
            for &v in speeds {
                let s = at_speed(world, v);
                assert_eq!(s.vehicle.controller.tuning, TuningName::Scheduled);
                let r = sim::run(&s)
                    .unwrap_or_else(|e| panic!("{e}"))
                    .summary
                    .into_path();
                let rmse = position_rmse(&r);
                eprintln!(
                    "{world} at {v} m/s: {:?}, position RMSE {rmse:.4} m",
                    r.outcome
                );
                assert_eq!(r.outcome, Outcome::Completed, "{world} at {v} m/s");
                assert_eq!(r.riccati.failures, 0, "{world} at {v} m/s");
                assert!(rmse <= 0.10, "{world} at {v} m/s: {rmse}");
                worst = worst.max(rmse);
            }
        }
    }
    eprintln!("worst position RMSE {worst:.4} m");
}

#[test]
fn the_fixed_weights_lose_the_car_at_highway_speed() {
    // The diagnosis the schedule answers: the same loop with the fixed weights.
    for world in ["car_path_3", "car_path_4"] {
        let mut s = at_speed(world, 25.0);
        s.vehicle.controller.tuning = TuningName::Fixed;
        let r = sim::run(&s)
            .unwrap_or_else(|e| panic!("{e}"))
            .summary
            .into_path();
        eprintln!("{world} at 25 m/s, fixed weights: {:?}", r.outcome);
        assert_ne!(r.outcome, Outcome::Completed, "{world}");
    }
}

#[test]
fn the_actuator_aware_design_estimates_and_steers_through_the_servo() {
    for (world, v) in [
        ("car_path_3", 25.0),
        ("car_path_4", 20.0),
        ("ws4_path_3", 25.0),
    ] {
        let mut s = at_speed(world, v);
        s.vehicle.model.steering = SteeringName::Servo;
        let r = sim::run(&s).unwrap_or_else(|e| panic!("{e}"));
        let m = r.summary.expect_path();
        assert!(
            r.state_names
                .iter()
                .any(|n| n == "steer_rad" || n == "steer_front_rad")
        );
        assert!(r.input_names.iter().any(|n| n.ends_with("rate_radps")));
        let rmse = position_rmse(m);
        eprintln!(
            "{world} at {v} m/s, servo states: {:?}, RMSE {rmse:.4} m, estimation {:?}",
            m.outcome, m.estimation_rmse
        );
        assert_eq!(m.outcome, Outcome::Completed, "{world}");
        assert_eq!(m.riccati.failures, 0, "{world}");
        assert!(rmse <= 0.10, "{world}: {rmse}");
        // The command is the integral of the applied rates: known to the filter exactly.
        // The servo angle is estimated through the vehicle's response, against the
        // angle the plant's second-order servo holds.
        for (name, bound) in [
            ("steer_cmd_rad", 1e-9),
            ("steer_front_cmd_rad", 1e-9),
            ("steer_rad", 5e-3),
            ("steer_front_rad", 5e-3),
        ] {
            if let Some(e) = m.estimation_rmse.get(name) {
                assert!(*e <= bound, "{world}: {name} estimation RMSE {e}");
            }
        }
        // The steering rate stays inside its box (the rate limit the controller
        // saturates against, 60°/s).
        let rate = s.vehicle.steering.max_rate_degps.to_radians();
        let col = r
            .input_names
            .iter()
            .position(|n| n.ends_with("rate_radps"))
            .expect("rate");
        let rows = &r.rows;
        assert!(rows.iter().all(|row| row.input[col].abs() <= rate + 1e-12));
    }
}
