//! Contract: the geometric baselines run on the same interfaces and metrics as
//! the model-based controllers, on the Rapier plant, for the three vehicles (car, 4WS
//! steered at the front only, truck steering its tractor), and track a path with
//! bounded error; the model-based H∞ loop, which has the timed reference and the model,
//! tracks tighter.

use crate::common::SummaryOf as _;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice};
use agvlab::sim::{self, Outcome};

use crate::common;

#[test]
fn pure_pursuit_and_stanley_track_on_every_vehicle() {
    // (world, bound on the position RMSE of either axis for the baselines, m)
    for (world, bound) in [
        ("car_path_3", 0.15),
        ("ws4_path_3", 0.1),
        ("truck_setpoint_1", 0.1),
    ] {
        let hinf = sim::run(&common::scenario(
            world,
            ControllerChoice::Hinf,
            EstimatorChoice::HinfKf,
            PlantChoice::Rapier,
        ))
        .expect("runs")
        .summary
        .into_path();
        for c in [ControllerChoice::PurePursuit, ControllerChoice::Stanley] {
            let s = common::scenario(world, c, EstimatorChoice::HinfKf, PlantChoice::Rapier);
            let r = sim::run(&s).expect("runs");
            let sum = r.summary.expect_path();
            eprintln!(
                "{world} {}: RMSE X {:.4} Y {:.4} heading {:.4} (H∞ {:.4} {:.4} {:.4})",
                c.as_str(),
                sum.rmse.x_m,
                sum.rmse.y_m,
                sum.rmse.heading_rad,
                hinf.rmse.x_m,
                hinf.rmse.y_m,
                hinf.rmse.heading_rad
            );
            assert_eq!(sum.outcome, Outcome::Completed, "{world} {c:?}");
            assert_eq!(sum.controller, c.as_str());
            assert!(
                sum.rmse.x_m < bound && sum.rmse.y_m < bound,
                "{world} {c:?}: {:?}",
                sum.rmse
            );
            // No Riccati equation is solved, so none fails and no time is spent on one.
            assert_eq!(sum.riccati.failures, 0);
            assert!(r.solve_times_s.is_empty());
            // The model-based loop is tighter in the lateral direction on the car.
            if world == "car_path_3" {
                assert!(hinf.rmse.y_m < sum.rmse.y_m, "{world} {c:?}");
            }
        }
    }
}
