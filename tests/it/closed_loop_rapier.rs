//! Contract (car part): the H∞ controller with the H∞ Kalman filter and the
//! chapter's sensors tracks every car path on the Rapier truth plant — a multibody with
//! suspension, load transfer, steering actuator, tire slip and saturation that the
//! controller's affine design model knows nothing of — with RMSE X, Y ≤ 0.10 m and
//! heading ≤ 0.03 rad, zero Riccati failures, and byte-identical outputs for a seed.
//! `validate-plant` prints passing tables for the car and the truck–trailer.

use crate::common::SummaryOf as _;
use std::path::Path;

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
fn car_paths_on_the_rapier_plant() {
    for world in [
        "car_path_1",
        "car_path_2",
        "car_path_3",
        "car_path_4",
        "car_path_5",
    ] {
        let r = sim::run(&scenario(world)).unwrap_or_else(|e| panic!("{e}"));
        let s = r.summary.expect_path();
        eprintln!(
            "{world} (rapier): RMSE X {:.4} Y {:.4} heading {:.5}; gap vx {:.3} vy {:.3} r {:.3}",
            s.rmse.x_m,
            s.rmse.y_m,
            s.rmse.heading_rad,
            s.model_plant_gap_rms["vx_mps"],
            s.model_plant_gap_rms["vy_mps"],
            s.model_plant_gap_rms["r_radps"]
        );
        assert_eq!(s.plant, "rapier");
        assert_eq!(s.outcome, Outcome::Completed, "{world}");
        assert_eq!(s.riccati.failures, 0, "{world}");
        assert!(
            s.rmse.x_m <= 0.10 && s.rmse.y_m <= 0.10 && s.rmse.heading_rad <= 0.03,
            "{world}: {:?}",
            s.rmse
        );
        // The plant is not the design model: the gap is real and reported.
        assert!(s.model_plant_gap_rms["vy_mps"] > 0.01, "{world}");
    }
}

#[test]
fn rapier_runs_are_deterministic() {
    let s = scenario("car_path_3");
    let a = sim::run(&s).unwrap_or_else(|e| panic!("{e}"));
    let b = sim::run(&s).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        serde_json::to_string(&a.summary).ok(),
        serde_json::to_string(&b.summary).ok()
    );
    assert_eq!(output::series_csv(&a), output::series_csv(&b));
}

#[test]
fn validate_plant_cli_prints_a_passing_table() {
    let bin = env!("CARGO_BIN_EXE_agvlab");
    let car = Path::new(env!("CARGO_MANIFEST_DIR")).join("vehicles/car.toml");
    let out = std::process::Command::new(bin)
        .arg("validate-plant")
        .arg(&car)
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("all 14 checks pass") && text.contains("road grade"),
        "{text}"
    );
    let truck = Path::new(env!("CARGO_MANIFEST_DIR")).join("vehicles/truck_trailer.toml");
    let out = std::process::Command::new(bin)
        .arg("validate-plant")
        .arg(&truck)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("all 5 checks pass") && text.contains("hitch angle"),
        "{text}"
    );
}
