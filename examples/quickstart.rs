//! The README's Rust quick start: one scenario from its files, run on the Rapier plant
//! with the chapter's H∞ controller and H∞ Kalman filter, its run directory written.
//!
//! ```sh
//! cargo run --release --example quickstart
//! ```

use agvlab::sim::scenario::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenario = Scenario::load(
        Path::new("worlds/car_path_3.toml"),
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
        None,
    )?;
    let result = agvlab::sim::run(&scenario)?; // the loop of `agvlab run`
    let s = result.summary.path().ok_or("H∞ runs the path loop")?; // Tables 8.1–8.4's figures
    println!("{}: RMSE Y {:.4} m", s.outcome.kind(), s.rmse.y_m);
    agvlab::sim::output::write_run(Path::new("out/mine"), &scenario, &result)?; // its run directory
    Ok(())
}
