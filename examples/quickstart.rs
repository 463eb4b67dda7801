//! The README's Rust quick start: one scenario from its files, run on the Rapier plant
//! with the chapter's H∞ controller and H∞ Kalman filter, its run directory written.
//!
//! ```sh
//! cargo run --release --example quickstart
//! ```

use agvlab::sim::{ControllerChoice, EstimatorChoice, PlantChoice, Run, Scenario};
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
    // The front door of every run: here the scenario's own blocks and plant, its run
    // directory written (.controller(..), .estimator(..), .plant(..), .observer(..),
    // .rerun(..) and .paced(..) replace or watch its parts).
    let result = Run::new(&scenario).out("out/mine").go()?;
    let s = result.summary.path().ok_or("H∞ runs the path loop")?; // Tables 8.1–8.4's figures
    println!("{}: RMSE Y {:.4} m", s.outcome.kind(), s.rmse.y_m);
    Ok(())
}
