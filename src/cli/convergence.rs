//! `agvlab convergence`: which physics rate the truth needs. Every shipped car, 4WS and
//! truck world on the Rapier plant (H∞ + H∞ KF, the control rate unchanged) at each
//! physics rate: the tracking RMSE, how far the trajectory lies from the finest rate's,
//! the model–plant gap; and the `validate-plant` checks of each vehicle at each rate.

use rayon::prelude::*;

use super::*;
use crate::files::vehicle::VehicleKind;
use crate::plant::validate::{self, CheckResult};

/// The arguments of `agvlab convergence`.
#[derive(Debug, clap::Args)]
pub struct ConvergenceArgs {
    /// Physics rates, Hz (integer multiples of the worlds' control rate).
    #[arg(long, value_delimiter = ',', default_values_t = [200.0, 500.0, 1000.0, 2000.0, 4000.0])]
    pub rates: Vec<f64>,
    /// Where the worlds are.
    #[arg(long, default_value = "worlds")]
    pub worlds: PathBuf,
    /// Only these worlds (file stems, comma-separated; default: all).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Skip the validate-plant checks.
    #[arg(long)]
    pub no_validate: bool,
    /// The Rapier plant's fidelity.
    #[arg(long, value_enum, default_value_t = Fidelity::Multibody)]
    pub fidelity: Fidelity,
    /// Output directory.
    #[arg(long, default_value = "out/convergence")]
    pub out: PathBuf,
}

/// One world at one rate.
#[derive(Debug, Clone)]
struct Point {
    world: String,
    rate_hz: f64,
    outcome: String,
    rmse: [f64; 3],
    /// Largest distance of the tracked point from the finest rate's at the same instant.
    max_dev_m: f64,
    /// RMS of the model–plant gap of the lateral state (car, 4WS: `V_y`, m/s²; truck:
    /// trailer heading `ψ`, rad/s).
    gap: f64,
    wall_s: f64,
    xy: Vec<[f64; 2]>,
}

fn run_at(scenario: &Scenario, rate_hz: f64) -> Result<Point, CliError> {
    let mut s = scenario.clone();
    s.world.rates.physics_hz = rate_hz;
    let r = sim::run(&s)?;
    let summary = path_summary(&r, "convergence")?;
    let gap_state = match s.vehicle.vehicle.kind {
        VehicleKind::Car | VehicleKind::Ws4 => "vy_mps",
        VehicleKind::TruckTrailer => "psi_rad",
    };
    Ok(Point {
        world: s.world.world.name.clone(),
        rate_hz,
        outcome: summary.outcome.kind().to_owned(),
        rmse: [summary.rmse.x_m, summary.rmse.y_m, summary.rmse.heading_rad],
        max_dev_m: f64::NAN,
        gap: summary
            .model_plant_gap_rms
            .get(gap_state)
            .copied()
            .unwrap_or(f64::NAN),
        wall_s: r.timing.wall_s,
        xy: r
            .rows
            .iter()
            .map(|row| [row.truth[0], row.truth[1]])
            .collect(),
    })
}

pub(super) fn convergence(
    worlds: &Path,
    only: &[String],
    rates: &[f64],
    validate_vehicles: bool,
    fidelity: Fidelity,
    out: &Path,
) -> Result<String, CliError> {
    let mut rates = rates.to_vec();
    rates.sort_by(f64::total_cmp);
    rates.dedup();
    let finest = *rates.last().ok_or_else(|| {
        CliError::Scenario(ScenarioError::Unavailable("--rates is empty".to_owned()))
    })?;
    let mut scenarios = Vec::new();
    for stem in files::names_in(worlds) {
        if !only.is_empty() && !only.contains(&stem) {
            continue;
        }
        let mut scenario = Scenario::load(
            &worlds.join(&stem).with_extension("toml"),
            None,
            ControllerChoice::Hinf,
            EstimatorChoice::HinfKf,
            PlantChoice::Rapier,
            None,
        )?;
        scenario.world.plant.fidelity = fidelity;
        scenarios.push(scenario);
    }
    let jobs: Vec<(usize, f64)> = (0..scenarios.len())
        .flat_map(|i| rates.iter().map(move |r| (i, *r)))
        .collect();
    let mut points = jobs
        .par_iter()
        .map(|&(i, r)| run_at(&scenarios[i], r))
        .collect::<Result<Vec<_>, _>>()?;
    // Deviation from the finest rate's trajectory, instant by instant.
    for scenario in &scenarios {
        let name = &scenario.world.world.name;
        let reference = points
            .iter()
            .find(|p| &p.world == name && p.rate_hz == finest)
            .map(|p| p.xy.clone())
            .unwrap_or_default();
        for p in points.iter_mut().filter(|p| &p.world == name) {
            p.max_dev_m =
                p.xy.iter()
                    .zip(&reference)
                    .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                    .fold(0.0, f64::max);
        }
    }
    let mut text = String::new();
    let _ = writeln!(
        text,
        "Convergence of the {} Rapier plant in the physics rate (H∞ + H∞ KF, control {} Hz; deviation from the {finest} Hz run)\n",
        fidelity.as_str(),
        scenarios
            .first()
            .map_or(100.0, |s| s.world.rates.control_hz)
    );
    let _ = writeln!(
        text,
        "| world | physics Hz | outcome | RMSE X (mm) | RMSE Y (mm) | RMSE heading (mrad) | max deviation (mm) | gap lateral | wall (s) |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut csv = String::from(
        "world,physics_hz,outcome,rmse_x_m,rmse_y_m,rmse_heading_rad,max_deviation_m,gap_lateral,wall_s\n",
    );
    for p in &points {
        let _ = writeln!(
            text,
            "| {} | {} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.4} | {:.2} |",
            p.world,
            p.rate_hz,
            p.outcome,
            1e3 * p.rmse[0],
            1e3 * p.rmse[1],
            1e3 * p.rmse[2],
            1e3 * p.max_dev_m,
            p.gap,
            p.wall_s
        );
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{}",
            p.world,
            p.rate_hz,
            p.outcome,
            p.rmse[0],
            p.rmse[1],
            p.rmse[2],
            p.max_dev_m,
            p.gap,
            p.wall_s
        );
    }
    if validate_vehicles {
        let _ = writeln!(
            text,
            "\nvalidate-plant at each physics rate (checks passed; failing checks named)\n"
        );
        let mut kinds: Vec<(VehicleKind, VehicleSpec)> = Vec::new();
        for s in &scenarios {
            if !kinds.iter().any(|(k, _)| *k == s.vehicle.vehicle.kind) {
                kinds.push((s.vehicle.vehicle.kind, s.vehicle.clone()));
            }
        }
        let runs: Vec<(usize, f64)> = (0..kinds.len())
            .flat_map(|i| rates.iter().map(move |r| (i, *r)))
            .collect();
        let results: Vec<Vec<CheckResult>> = runs
            .par_iter()
            .map(|&(i, r)| {
                let (kind, spec) = &kinds[i];
                let rig = validate::Rig {
                    dt: 1.0 / r,
                    fidelity,
                };
                match kind {
                    VehicleKind::Car => validate::validate_car_at(spec, rig),
                    VehicleKind::Ws4 => validate::validate_ws4_at(spec, rig),
                    VehicleKind::TruckTrailer => validate::validate_truck_at(spec, rig),
                }
            })
            .collect();
        let _ = writeln!(
            text,
            "| vehicle | physics Hz | passed | failing |\n|---|---|---|---|"
        );
        for ((i, r), checks) in runs.iter().zip(&results) {
            let failing: Vec<&str> = checks
                .iter()
                .filter(|c| !c.pass)
                .map(|c| c.name.as_str())
                .collect();
            let _ = writeln!(
                text,
                "| {} | {r} | {}/{} | {} |",
                kinds[*i].0.as_str(),
                checks.len() - failing.len(),
                checks.len(),
                if failing.is_empty() {
                    "—".to_owned()
                } else {
                    failing.join("; ")
                }
            );
        }
    }
    std::fs::create_dir_all(out).map_err(|source| OutputError::Io {
        path: out.to_owned(),
        source,
    })?;
    output::write_atomic(out, "convergence.csv", csv.as_bytes())?;
    output::write_atomic(out, "convergence.md", text.as_bytes())?;
    let _ = writeln!(text, "\nwritten: {}", out.join("convergence.csv").display());
    Ok(text)
}
