//! The command line: argument types (clap) and the commands they run. `main` only
//! parses and maps errors to exit codes.

use std::fmt::Write as _;

use clap::{Parser, Subcommand, ValueEnum};
use nalgebra::{DMatrix, DVector};

use crate::control::hinf::HinfTuning;
use crate::math::linalg;
use crate::math::riccati::{CareOptions, CareProblem, feasibility_limit};
use crate::model::car::{CarModel, CarParams};
use crate::model::truck_trailer::{TrailerAxleModel, TruckTrailerParams};
use crate::model::ws4::{Ws4Model, Ws4Params};
use crate::model::{DynamicModel, ModelForm};
use crate::presets;

/// agvlab: model-based control of autonomous ground vehicles (nonlinear H∞ control,
/// H∞ Kalman filtering) on design models of a car, a truck with trailer and a 4WS
/// vehicle.
#[derive(Debug, Parser)]
#[command(name = "agvlab", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Feasibility limit ρ* of the H∞ Riccati equation (smallest attenuation level with
    /// a stabilizing solution), by bisection, for each vehicle's design model
    /// linearized in straight driving at the given speeds.
    Feasibility {
        /// Vehicle(s) to analyse.
        #[arg(long, value_enum, default_value_t = VehicleChoice::All)]
        vehicle: VehicleChoice,
        /// Comma-separated speeds, m/s (each > 0).
        #[arg(long, value_delimiter = ',', default_value = "5,10,20")]
        speeds: Vec<f64>,
        /// Weights: the chapter's (Q = I, r = 0.01, L = I), the shipped Bryson-rule
        /// tunings, or both.
        #[arg(long, value_enum, default_value_t = WeightChoice::Both)]
        weights: WeightChoice,
    },
}

/// Vehicle selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VehicleChoice {
    /// The four-wheel car (6 states, 2 inputs).
    Car,
    /// The truck–trailer on its minimal trailer-axle model (4 states, 2 inputs).
    Truck,
    /// The four-wheel-steering vehicle (6 states, 3 inputs).
    Ws4,
    /// All three.
    All,
}

/// Weight selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WeightChoice {
    /// `Q = I`, `R = 0.01·I`, `L = I`.
    Chapter,
    /// The tunings of [`crate::presets`].
    Shipped,
    /// Both.
    Both,
}

/// An error of a command, with the exit code it maps to.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad user input (exit code 2).
    #[error("invalid {what}: {value} ({why})")]
    Input {
        /// Which argument.
        what: &'static str,
        /// The offending value.
        value: String,
        /// What it must be.
        why: &'static str,
    },
}

impl CliError {
    /// The process exit code for this error.
    #[must_use]
    pub fn exit_code(&self) -> i32 {
        match self {
            Self::Input { .. } => 2,
        }
    }
}

/// Runs a parsed command and returns what it prints on stdout.
///
/// # Errors
/// [`CliError`] for invalid input.
pub fn run(cli: &Cli) -> Result<String, CliError> {
    match &cli.command {
        Command::Feasibility {
            vehicle,
            speeds,
            weights,
        } => feasibility(*vehicle, speeds, *weights),
    }
}

fn chapter_problem<M: DynamicModel>(model: &M, x: &DVector<f64>, u: &DVector<f64>) -> CareProblem {
    let j = model.jacobians(x, u);
    let (n, m) = (x.len(), u.len());
    CareProblem {
        a: j.a,
        b: j.b,
        q: DMatrix::identity(n, n),
        r: DMatrix::identity(m, m) * 0.01,
        l: DMatrix::identity(n, n),
        rho: f64::INFINITY,
    }
}

fn shipped_problem<M: DynamicModel>(
    model: &M,
    x: &DVector<f64>,
    u: &DVector<f64>,
    t: &HinfTuning,
) -> CareProblem {
    let j = model.jacobians(x, u);
    let n = x.len();
    let r: Vec<f64> = t.r_weights.iter().map(|w| w * t.r).collect();
    CareProblem {
        a: j.a,
        b: j.b,
        q: linalg::diag(&t.q_diag),
        r: linalg::diag(&r),
        l: DMatrix::identity(n, n),
        rho: f64::INFINITY,
    }
}

fn feasibility(
    vehicle: VehicleChoice,
    speeds: &[f64],
    weights: WeightChoice,
) -> Result<String, CliError> {
    if let Some(bad) = speeds.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return Err(CliError::Input {
            what: "--speeds",
            value: bad.to_string(),
            why: "every speed must be a finite number > 0 m/s",
        });
    }
    let mut rows: Vec<(String, f64, &'static str, Option<f64>)> = Vec::new();
    let opts = CareOptions::default();
    let want = |v: VehicleChoice| vehicle == v || vehicle == VehicleChoice::All;
    let weight_sets: &[&'static str] = match weights {
        WeightChoice::Chapter => &["chapter"],
        WeightChoice::Shipped => &["shipped"],
        WeightChoice::Both => &["chapter", "shipped"],
    };
    let limit = |p: &CareProblem| feasibility_limit(p, 1e-3, 1e6, 1e-6, &opts);
    for &v in speeds {
        let straight = DVector::from_column_slice(&[0.0, 0.0, v, 0.0, 0.0, 0.0]);
        for &w in weight_sets {
            if want(VehicleChoice::Car) {
                let m = CarModel::new(CarParams::mid_size_car(), ModelForm::Affine);
                let u = DVector::zeros(2);
                let p = if w == "chapter" {
                    chapter_problem(&m, &straight, &u)
                } else {
                    shipped_problem(&m, &straight, &u, &presets::car_tuning(1.0))
                };
                rows.push(("car".into(), v, w, limit(&p)));
            }
            if want(VehicleChoice::Truck) {
                let m = TrailerAxleModel {
                    params: TruckTrailerParams::light_truck(),
                };
                let x = DVector::zeros(4);
                let u = DVector::from_column_slice(&[v, 0.0]);
                let p = if w == "chapter" {
                    chapter_problem(&m, &x, &u)
                } else {
                    shipped_problem(&m, &x, &u, &presets::truck_tuning(1.0))
                };
                rows.push(("truck_trailer".into(), v, w, limit(&p)));
            }
            if want(VehicleChoice::Ws4) {
                let params = Ws4Params::utility_vehicle();
                let m = Ws4Model::new(params, ModelForm::Affine);
                let u = DVector::from_column_slice(&[0.5 * params.drag_kg_per_m * v * v, 0.0, 0.0]);
                let p = if w == "chapter" {
                    chapter_problem(&m, &straight, &u)
                } else {
                    shipped_problem(&m, &straight, &u, &presets::ws4_tuning(1.0))
                };
                rows.push(("ws4".into(), v, w, limit(&p)));
            }
        }
    }
    let mut out = String::new();
    let _ = writeln!(out, "| vehicle | speed (m/s) | weights | rho* |");
    let _ = writeln!(out, "|---|---|---|---|");
    for (name, v, w, rho) in rows {
        let rho = rho.map_or_else(|| "none below 1e6".to_owned(), |r| format!("{r:.4}"));
        let _ = writeln!(out, "| {name} | {v} | {w} | {rho} |");
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn bad_speed_is_an_input_error() {
        let cli =
            Cli::try_parse_from(["agvlab", "feasibility", "--speeds", "10,-3"]).expect("parses");
        let err = run(&cli).expect_err("negative speed");
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("-3"));
    }
}
