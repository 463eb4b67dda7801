//! `agvlab compare WORLD --controllers hinf,lqr,stanley`: the controllers on one world,
//! each run in its own directory, one recording with every run as its own entity
//! subtree on the shared `sim_time` timeline (`runs/<controller>/…`), the overlay
//! figure, and the table of their errors.

use std::fmt::Write as _;

use super::*;
use crate::telemetry::plots::RUN_COLOURS;

/// The arguments of `agvlab compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// World: a file, or a name in worlds/ (a path world).
    #[arg(required_unless_present = "runs")]
    pub world: Option<PathBuf>,
    /// Controllers, comma-separated: hinf, hinf-literal, lqr, pure-pursuit, stanley,
    /// exec:CMD.
    #[arg(
        long,
        value_delimiter = ',',
        required_unless_present = "runs",
        value_parser = parse_controller
    )]
    pub controllers: Vec<ControllerArg>,
    /// Instead of a world and controllers: run directories or sweep cases (each with
    /// its scenario.resolved.toml), run again side by side, labelled by directory.
    #[arg(long, num_args = 1.., conflicts_with_all = ["world", "controllers"])]
    pub runs: Vec<PathBuf>,
    /// Vehicle: a file, or a name in vehicles/ (default: the world's vehicle).
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
    /// Estimator of every run.
    #[arg(long, default_value = "hinf-kf", value_parser = parse_estimator)]
    pub estimator: EstimatorArg,
    /// Truth plant.
    #[arg(long, value_enum, default_value_t = PlantChoice::Rapier)]
    pub plant: PlantChoice,
    /// Seed (default: the world's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output directory (default: `out/compare/<world name>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Recording.
    #[command(flatten)]
    pub rerun: RerunArgs,
}

/// The runs' labels: the controller's name (`exec:CMD` as `exec_1`, …), made unique.
fn labels(controllers: &[ControllerArg]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for (i, c) in controllers.iter().enumerate() {
        let base = if c.exec.is_some() {
            format!("exec_{}", i + 1)
        } else {
            c.choice.as_str().replace('-', "_")
        };
        let mut label = base.clone();
        let mut n = 2;
        while out.contains(&label) {
            label = format!("{base}_{n}");
            n += 1;
        }
        out.push(label);
    }
    out
}

/// `agvlab compare`: controllers on one world, or earlier runs again (`--runs`).
pub(super) fn command(a: &CompareArgs) -> Result<String, CliError> {
    let Some(world) = &a.world else {
        let out = a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out/compare/runs"));
        return compare_runs(&a.runs, &out, &a.rerun);
    };
    let world =
        files::resolve(files::params::FileKind::World, world).map_err(ScenarioError::from)?;
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("out/compare").join(world.file_stem().unwrap_or_default())
    });
    compare(
        &world,
        a.vehicle.as_deref(),
        &a.controllers,
        &a.estimator,
        a.plant,
        a.seed,
        &out,
        &a.rerun,
    )
}

#[allow(clippy::too_many_arguments)]
pub(super) fn compare(
    world: &Path,
    vehicle: Option<&Path>,
    controllers: &[ControllerArg],
    estimator: &EstimatorArg,
    plant: PlantChoice,
    seed: Option<u64>,
    out: &Path,
    rerun: &RerunArgs,
) -> Result<String, CliError> {
    let labels = labels(controllers);
    let mut scenarios = Vec::with_capacity(controllers.len());
    for c in controllers {
        let mut s = Scenario::load(world, vehicle, c.choice, estimator.choice, plant, seed)?;
        s.run.controller_exec.clone_from(&c.exec);
        s.run.estimator_exec.clone_from(&estimator.exec);
        scenarios.push(s);
    }
    compare_scenarios(&labels, &scenarios, out, rerun)
}

/// `agvlab compare --runs DIR…`: the runs of earlier run directories or sweep cases
/// (each holding `scenario.resolved.toml`) again, side by side; labelled by their
/// directories' names.
pub(super) fn compare_runs(
    dirs: &[PathBuf],
    out: &Path,
    rerun: &RerunArgs,
) -> Result<String, CliError> {
    let mut labels: Vec<String> = Vec::new();
    let mut scenarios = Vec::with_capacity(dirs.len());
    for d in dirs {
        scenarios.push(load_resolved(&d.join("scenario.resolved.toml"), None)?);
        let base: String = d
            .file_name()
            .map_or_else(|| "run".to_owned(), |n| n.to_string_lossy().into_owned())
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let mut label = base.clone();
        let mut n = 2;
        while labels.contains(&label) {
            label = format!("{base}_{n}");
            n += 1;
        }
        labels.push(label);
    }
    compare_scenarios(&labels, &scenarios, out, rerun)
}

fn compare_scenarios(
    labels: &[String],
    scenarios: &[Scenario],
    out: &Path,
    rerun: &RerunArgs,
) -> Result<String, CliError> {
    for s in scenarios {
        if s.world.reference.path == crate::reference::PathKind::Velocity {
            return Err(CliError::Scenario(ScenarioError::Unavailable(format!(
                "{}: compare runs path worlds (a velocity world's flatness loop has its own report: agvlab run)",
                s.world.world.name
            ))));
        }
    }
    let labels = labels.to_vec();
    let rec = match rerun.sink(None) {
        Some(sink) => {
            let name = format!("compare {}", labels.join(" "));
            Some(telemetry::open(&sink, &name)?)
        }
        None => None,
    };
    let mut results = Vec::with_capacity(scenarios.len());
    let mut dirs = Vec::with_capacity(scenarios.len());
    for (i, (s, label)) in scenarios.iter().zip(&labels).enumerate() {
        let dir = out.join(label);
        let r = match &rec {
            None => sim::Run::new(s).out(&dir).stream_series().go()?,
            Some(rec) => {
                let (cr, cg, cb) = RUN_COLOURS[i % RUN_COLOURS.len()];
                let recorder = RerunRecorder::in_comparison(
                    rec.clone(),
                    s,
                    rerun.rerun_hz,
                    label,
                    [cr, cg, cb],
                )?;
                let (mut recorder, realtime) = match rerun.sink(None) {
                    Some(Sink::Spawn | Sink::Connect(_)) => (recorder.live(), rerun.realtime),
                    _ => (recorder, None),
                };
                let mut run = sim::Run::new(s).observer(&mut recorder).out(&dir);
                if let Some(factor) = realtime {
                    run = run.paced(factor);
                }
                let r = run.go()?;
                recorder.finish(&r)?;
                r
            }
        };
        dirs.push(dir);
        results.push(r);
    }
    let figure = telemetry::plots::plot_compare(&dirs, out)?;
    if let (Some(rec), Some(first), Some(s)) = (&rec, results.first(), scenarios.first()) {
        let xy: Vec<[f64; 2]> = std::fs::read_to_string(dirs[0].join("series.csv"))
            .ok()
            .and_then(|t| telemetry::plots::Series::parse(&t).ok())
            .and_then(|series| {
                let names = series.with_prefix("ref_");
                let (x, y) = (names.first()?, names.get(1)?);
                let (x, y) = (
                    series.get(&format!("ref_{x}"))?,
                    series.get(&format!("ref_{y}"))?,
                );
                Some(x.iter().zip(y).map(|(a, b)| [*a, *b]).collect())
            })
            .unwrap_or_default();
        let ch = &s.vehicle.chassis;
        let length = ch.lf_m
            + ch.lr_m
            + 1.2
            + s.vehicle
                .trailer
                .as_ref()
                .map_or(0.0, |t| t.hitch_to_axle_m + 1.0);
        telemetry::send_comparison_layout(
            rec,
            &labels,
            &first.state_names,
            &first.input_names,
            &xy,
            length,
        )?;
        rec.flush_blocking()
            .map_err(|e| TelemetryError::Rerun(e.to_string()))?;
    }
    let first = scenarios.first();
    let mut text = format!(
        "{} on {} ({} plant), estimator {}\n\n| run | outcome | RMSE X (m) | RMSE Y (m) | heading (rad) | position (m) | cross-track (m) | Riccati failures |\n|---|---|---|---|---|---|---|---|\n",
        labels.join(", "),
        first.map_or("", |s| s.world.world.name.as_str()),
        first.map_or("", |s| s.run.plant.as_str()),
        first.map_or("", |s| s.run.estimator.as_str())
    );
    for (label, r) in labels.iter().zip(&results) {
        let s = path_summary(r, "compare")?;
        let _ = writeln!(
            text,
            "| {label} | {} | {:.4} | {:.4} | {:.5} | {:.4} | {:.4} | {} |",
            s.outcome.kind(),
            s.rmse.x_m,
            s.rmse.y_m,
            s.rmse.heading_rad,
            s.rmse.x_m.hypot(s.rmse.y_m),
            s.cross_track_rmse_m,
            s.riccati.failures
        );
    }
    let _ = writeln!(
        text,
        "\nruns in {}/{{{}}}; figure {}",
        out.display(),
        labels.join(","),
        out.join(figure).display()
    );
    Ok(text)
}
