//! `agvlab run`: one scenario, its outputs and report, behind the panic boundary.

use super::*;
use crate::sim::report::velocity::VelocitySummary;
use crate::sim::{PathSummary, Rerun, Run};

/// The arguments of `agvlab run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// World: a file, or a name in worlds/ (car_path_3). Omit when giving --resolved.
    #[arg(required_unless_present = "resolved")]
    pub world: Option<PathBuf>,
    /// Vehicle: a file, or a name in vehicles/ (default: the world's vehicle).
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
    /// Controller: hinf, hinf-literal, lqr, pure-pursuit, stanley, flatness, or
    /// exec:CMD — an external controller speaking JSON lines on stdin/stdout (see
    /// docs/src/bring-your-own-block.md).
    #[arg(long, default_value = "hinf", value_parser = parse_controller)]
    pub controller: ControllerArg,
    /// Per-step answer timeout of an exec: controller or estimator, s.
    #[arg(long, default_value_t = 10.0)]
    pub exec_timeout_s: f64,
    /// Estimator: hinf-kf, ekf, truth, dfkf, or exec:CMD — an external estimator
    /// speaking JSON lines (see docs/src/bring-your-own-block.md).
    #[arg(long, default_value = "hinf-kf", value_parser = parse_estimator)]
    pub estimator: EstimatorArg,
    /// Truth plant.
    #[arg(long, value_enum, default_value_t = PlantChoice::Rapier)]
    pub plant: PlantChoice,
    /// The Rapier plant's fidelity (default: the world's `[plant] fidelity`, else
    /// multibody).
    #[arg(long, value_enum)]
    pub fidelity: Option<Fidelity>,
    /// Seed (default: the world's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output directory (default: `out/<world name>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Rerun a scenario.resolved.toml written by an earlier run (world, vehicle and
    /// choices all come from it; --seed and --out still apply).
    #[arg(long, conflicts_with_all = ["world", "vehicle"])]
    pub resolved: Option<PathBuf>,
    /// Also write the static figures (as `agvlab plot`).
    #[arg(long)]
    pub plots: bool,
    /// Flatness control: compensate the observer's disturbance estimate.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    pub compensate: OnOff,
    /// H∞ and LQR weights (default: the vehicle file's `[controller] tuning`).
    #[arg(long, value_enum)]
    pub tuning: Option<TuningName>,
    /// rerun sinks.
    #[command(flatten)]
    pub rerun: RerunArgs,
}

/// `agvlab run`: the scenario of the files (or of `--resolved`) with the command line's
/// choices, run and written behind the panic boundary.
pub(super) fn command(a: &RunArgs) -> Result<String, CliError> {
    let scenario = scenario_of(a)?;
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scenario.world.world.name));
    guarded(&scenario, &dir, || {
        run_one(&scenario, &dir, &a.rerun, a.plots)
    })
}

/// The scenario `agvlab run` runs: a resolved file's as it was (but for `--seed`), or
/// the world's and vehicle's files with the command line's choices.
fn scenario_of(a: &RunArgs) -> Result<Scenario, CliError> {
    if let Some(path) = &a.resolved {
        return load_resolved(path, a.seed);
    }
    let world = a.world.as_deref().unwrap_or_else(|| Path::new(""));
    let mut scenario = Scenario::load(
        world,
        a.vehicle.as_deref(),
        a.controller.choice,
        a.estimator.choice,
        a.plant,
        a.seed,
    )?;
    set_fidelity(&mut scenario, a.fidelity)?;
    scenario.run.compensate = a.compensate == OnOff::On;
    scenario.run.controller_exec.clone_from(&a.controller.exec);
    scenario.run.estimator_exec.clone_from(&a.estimator.exec);
    scenario.run.exec_timeout_s = a.exec_timeout_s;
    if let Some(t) = a.tuning {
        set_tuning(&mut scenario.vehicle, t)?;
    }
    Ok(scenario)
}

/// A run as `agvlab run` and `reproduce` make it, through the front door: the run
/// directory `dir` with the series streamed as the loop goes, the rerun sink if one is
/// asked (`case`: the file of one case inside a `--rerun-save` directory; paced to
/// `--realtime` when live), then the static figures when `plots`.
///
/// # Errors
/// [`CliError`]: bad scenario, unwritable outputs, a sink that cannot be opened.
pub fn execute(
    scenario: &Scenario,
    dir: &Path,
    rerun: &RerunArgs,
    case: Option<&str>,
    plots: bool,
) -> Result<sim::RunResult, CliError> {
    let mut run = Run::new(scenario).out(dir).stream_series();
    if let Some(sink) = rerun.sink(case) {
        run = run.rerun(Rerun {
            sink,
            poses_hz: rerun.rerun_hz,
            name: None,
        });
        if let Some(factor) = rerun.realtime {
            run = run.paced(factor);
        }
    }
    let result = run.go()?;
    if plots {
        telemetry::plots::plot_run(dir)?;
    }
    Ok(result)
}

/// Runs `scenario` into `dir` ([`execute`]) and returns what `agvlab run` prints of it.
///
/// # Errors
/// As [`execute`], and [`CliError::Incomplete`] for a run that did not complete.
fn run_one(
    scenario: &Scenario,
    dir: &Path,
    rerun: &RerunArgs,
    plots: bool,
) -> Result<String, CliError> {
    let result = execute(scenario, dir, rerun, None, plots)?;
    let outcome = result.summary.outcome();
    if *outcome != Outcome::Completed {
        return Err(incomplete(scenario, outcome, dir));
    }
    Ok(match &result.summary {
        sim::Summary::Path(s) => path_report(s, &result, dir),
        sim::Summary::Velocity(s) => velocity_report(s, &result, dir),
    })
}

/// The summary of a run a command needs to be a path run (compare, the tables, the
/// convergence study).
pub(super) fn path_summary<'r>(
    r: &'r sim::RunResult,
    command: &str,
) -> Result<&'r PathSummary, CliError> {
    r.summary.path().ok_or_else(|| {
        CliError::Scenario(ScenarioError::Unavailable(format!(
            "{command} runs path worlds (the flatness controller's velocity loop has its own report: agvlab run)"
        )))
    })
}

/// The disturbance figures for printing (NaN when the run was too short to have them).
#[derive(Clone, Copy)]
struct DisturbancePairView {
    f_a: f64,
    f_b: f64,
}

impl Default for DisturbancePairView {
    fn default() -> Self {
        Self {
            f_a: f64::NAN,
            f_b: f64::NAN,
        }
    }
}

impl From<sim::report::velocity::DisturbancePair> for DisturbancePairView {
    fn from(p: sim::report::velocity::DisturbancePair) -> Self {
        Self {
            f_a: p.f_a,
            f_b: p.f_b,
        }
    }
}

/// What `agvlab run` prints of a completed path run.
fn path_report(s: &PathSummary, result: &sim::RunResult, dir: &Path) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} / {} / {} / {} / plant {} / seed {}",
        s.world, s.vehicle, s.controller, s.estimator, s.plant, s.seed
    );
    let _ = writeln!(
        out,
        "RMSE  X {:.4} m  Y {:.4} m  heading {:.5} rad{}",
        s.rmse.x_m,
        s.rmse.y_m,
        s.rmse.heading_rad,
        s.rmse
            .hitch_rad
            .map_or_else(String::new, |h| format!("  hitch {h:.5} rad"))
    );
    let _ = writeln!(
        out,
        "max   X {:.4} m  Y {:.4} m  heading {:.5} rad",
        s.max_abs_error.x_m, s.max_abs_error.y_m, s.max_abs_error.heading_rad
    );
    if s.riccati.solves > 0 {
        let _ = writeln!(
            out,
            "Riccati: {} solves, {} failures, max residual {:.1e}",
            s.riccati.solves, s.riccati.failures, s.riccati.residual_max
        );
    }
    if let Some(b) = &s.hinf_bound {
        let _ = writeln!(
            out,
            "H-inf inequality (8.63): {:.4e} <= {:.4e}: {}",
            b.lhs,
            b.rhs,
            if b.holds { "holds" } else { "VIOLATED" }
        );
    }
    let _ = writeln!(
        out,
        "outputs in {} ({:.2} s wall)",
        dir.display(),
        result.timing.wall_s
    );
    out
}

/// What `agvlab run` prints of a completed velocity run (flatness + DFKF).
fn velocity_report(s: &VelocitySummary, result: &sim::RunResult, dir: &Path) -> String {
    let nan = DisturbancePairView::default();
    let (rms, err) = (
        s.disturbance_rms.map_or(nan, DisturbancePairView::from),
        s.disturbance_rmse.map_or(nan, DisturbancePairView::from),
    );
    format!(
        "{} / {} / flatness + dfkf / compensate {} / plant {} / seed {}\n\
         RMSE  V_x {:.4} m/s  V_y {:.4} m/s  r {:.5} rad/s\n\
         disturbance f_a: RMS {:.4}, estimation RMSE {:.4} ({:.1} %)\n\
         disturbance f_b: RMS {:.1}, estimation RMSE {:.1} ({:.1} %)\n\
         outputs in {} ({:.2} s wall)\n",
        s.world,
        s.vehicle,
        if s.compensate { "on" } else { "off" },
        s.plant,
        s.seed,
        s.rmse.vx_mps,
        s.rmse.vy_mps,
        s.rmse.yaw_rate_radps,
        rms.f_a,
        err.f_a,
        100.0 * err.f_a / rms.f_a,
        rms.f_b,
        err.f_b,
        100.0 * err.f_b / rms.f_b,
        dir.display(),
        result.timing.wall_s
    )
}

/// One line naming a scenario: world, files, choices and seed.
pub(super) fn scenario_label(s: &Scenario) -> String {
    format!(
        "{} (world {}, vehicle {}, {} / {}, plant {}, seed {})",
        s.world.world.name,
        s.world_file,
        s.vehicle_file,
        s.run.controller.as_str(),
        s.run.estimator.as_str(),
        s.run.plant.as_str(),
        s.run.seed
    )
}

/// The error of a run that did not complete: `internal_error` (exit 4) or an early end
/// (exit 3).
pub(super) fn incomplete(scenario: &Scenario, outcome: &Outcome, dir: &Path) -> CliError {
    match outcome {
        Outcome::InternalError { t_s, message } => CliError::Internal {
            scenario: format!("{} at t = {t_s:.2} s", scenario_label(scenario)),
            message: message.clone(),
            dir: dir.display().to_string(),
        },
        o => CliError::Incomplete {
            early: o.ends_run_early(),
            t_s: o.t_s().unwrap_or(f64::NAN),
            reason: o.reason(),
            dir: dir.display().to_string(),
        },
    }
}

/// Runs `f` (one scenario's run and outputs) behind the panic boundary: a panic
/// outside the loop's own boundary (setting up, writing) still gives the files that can
/// be written and [`CliError::Internal`].
pub(super) fn guarded(
    scenario: &Scenario,
    dir: &Path,
    f: impl FnOnce() -> Result<String, CliError>,
) -> Result<String, CliError> {
    for w in scenario.warnings() {
        eprintln!("agvlab: warning: {w}");
    }
    match sim::closed_loop::guard::catch(f) {
        Ok(r) => r,
        Err(caught) => {
            let _ = output::write_internal_error(dir, scenario, &caught);
            Err(CliError::Internal {
                scenario: scenario_label(scenario),
                message: caught.message,
                dir: dir.display().to_string(),
            })
        }
    }
}

/// Loads a `scenario.resolved.toml`, revalidating its vehicle and world.
pub(super) fn load_resolved(path: &Path, seed: Option<u64>) -> Result<Scenario, CliError> {
    let text = files::read(path).map_err(ScenarioError::from)?;
    let mut scenario: Scenario = files::parse(path, &text).map_err(ScenarioError::from)?;
    let vtext = toml::to_string(&scenario.vehicle).unwrap_or_default();
    VehicleSpec::from_text(path, &vtext).map_err(ScenarioError::from)?;
    let wtext = toml::to_string(&scenario.world).unwrap_or_default();
    WorldSpec::from_text(path, &wtext).map_err(ScenarioError::from)?;
    scenario.attach_road()?;
    if let Some(seed) = seed {
        scenario.run.seed = seed;
    }
    Ok(scenario)
}
