//! `agvlab ros2 WORLD`: the world's truth plant, sensors, reference and metrics as a
//! ROS 2 node, the controller a node on the graph (see [`crate::ros2`]).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::*;
use crate::ros2::bridge::{BridgeConfig, Pacing, Ros2Controller, Ros2Tap, sensor_topics};
use crate::ros2::graph::Graph;
use crate::sim::Blocks;
use crate::sim::setup::Setup;

/// The arguments of `agvlab ros2`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("pacing").args(["lockstep", "realtime"])))]
pub struct Ros2Args {
    /// World: a file, or a name in worlds/ (car_path_3).
    pub world: PathBuf,
    /// Vehicle (default: the world's).
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
    /// Advance one control period when its command has arrived (the default).
    #[arg(long)]
    pub lockstep: bool,
    /// Pace to the wall clock instead, FACTOR simulated seconds per second
    /// [default: 1], holding the latest command.
    #[arg(long, value_name = "FACTOR", num_args = 0..=1, default_missing_value = "1", value_parser = parse_factor)]
    pub realtime: Option<f64>,
    /// The estimator whose estimate `/odom` carries (and that the sensors feed);
    /// `truth`: `/odom` is the truth and no sensor is sampled.
    #[arg(long, default_value = "hinf-kf", value_parser = parse_estimator)]
    pub estimator: EstimatorArg,
    /// How long a step waits for its command, s (then `controller_failed`).
    #[arg(long, default_value_t = 5.0)]
    pub timeout_s: f64,
    /// How long the first step waits (the controller's node discovering this one), s.
    #[arg(long, default_value_t = 30.0)]
    pub startup_timeout_s: f64,
    /// DDS domain [default: $ROS_DOMAIN_ID, else 0].
    #[arg(long)]
    pub domain: Option<u16>,
    /// The node's name.
    #[arg(long, default_value = "agvlab")]
    pub node_name: String,
    /// The local origin of `map` for sensor_msgs/NavSatFix: LAT,LON,ALT (degrees, m).
    #[arg(long, default_value = "0,0,0", value_parser = parse_origin)]
    pub origin: [f64; 3],
    /// Seed of every random stream (default: the world's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output directory [default: out/WORLD-ros2].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also save the run's rerun recording to this .rrd file.
    #[arg(long, value_name = "FILE")]
    pub rerun_save: Option<PathBuf>,
}

fn parse_factor(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(f) if f.is_finite() && f > 0.0 => Ok(f),
        _ => Err(format!("{s:?}: a positive factor (1: real time)")),
    }
}

fn parse_origin(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [lat, lon, alt]
            if (-90.0..=90.0).contains(lat)
                && (-180.0..=180.0).contains(lon)
                && alt.is_finite() =>
        {
            Ok([*lat, *lon, *alt])
        }
        _ => Err(format!("{s:?}: LAT,LON,ALT with |LAT| <= 90, |LON| <= 180")),
    }
}

/// `agvlab ros2`.
pub(super) fn command(a: &Ros2Args) -> Result<String, CliError> {
    for (what, v) in [
        ("--timeout-s", a.timeout_s),
        ("--startup-timeout-s", a.startup_timeout_s),
    ] {
        if !(v > 0.0) || !v.is_finite() {
            return Err(CliError::Input {
                what,
                value: v.to_string(),
                why: "a positive number of seconds",
            });
        }
    }
    let mut scenario = Scenario::load(
        &a.world,
        a.vehicle.as_deref(),
        ControllerChoice::Hinf,
        a.estimator.choice,
        PlantChoice::Rapier,
        a.seed,
    )?;
    scenario.run.estimator_exec.clone_from(&a.estimator.exec);
    let setup = Setup::new(&scenario);
    let domain = match a.domain {
        Some(d) => d,
        None => std::env::var("ROS_DOMAIN_ID")
            .ok()
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(0),
    };
    let kinds: Vec<_> = scenario.world.sensors.iter().map(|s| s.kind).collect();
    let topics = sensor_topics(&kinds);
    let graph = Graph::join(domain, &a.node_name, &topics).map_err(|e| CliError::Ros2(e.0))?;
    let node = graph.name();
    let graph = Arc::new(Mutex::new(graph));
    let config = BridgeConfig {
        pacing: match a.realtime {
            Some(f) => Pacing::Realtime(f),
            None => Pacing::Lockstep,
        },
        timeout: Duration::from_secs_f64(a.timeout_s),
        startup_timeout: Duration::from_secs_f64(a.startup_timeout_s),
        origin: a.origin,
        ..BridgeConfig::default()
    };
    let controller = Ros2Controller::new(
        Arc::clone(&graph),
        &scenario.vehicle,
        setup.design.input_names(),
        config,
    );
    let estimator = Blocks::estimator_of(&scenario, &setup)?;
    let blocks = Blocks {
        controller: Box::new(controller),
        estimator: Box::new(Ros2Tap::new(estimator, Arc::clone(&graph), a.origin)),
    };
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(format!("{}-ros2", scenario.world.world.name)));
    eprintln!(
        "agvlab: node {node} on ROS_DOMAIN_ID {domain}: waiting for /ackermann_cmd or /actuator_cmd ({})",
        if a.realtime.is_some() {
            "real time"
        } else {
            "lockstep"
        }
    );
    let mut run = sim::Run::new(&scenario).blocks(blocks).out(&dir);
    if let Some(file) = &a.rerun_save {
        run = run.rerun(sim::Rerun {
            sink: Sink::Save(file.clone()),
            poses_hz: 30.0,
            name: Some(format!("{}-ros2", scenario.world.world.name)),
        });
    }
    let result = run.go()?;
    let outcome = result.summary.outcome();
    if *outcome != Outcome::Completed {
        return Err(incomplete(&scenario, outcome, &dir));
    }
    let s = path_summary(&result, "ros2")?;
    Ok(format!(
        "{} / {} / ros2 ({node}) / {} / seed {}\nRMSE  X {:.4} m  Y {:.4} m  heading {:.5} rad\noutputs in {}\n",
        s.world,
        s.vehicle,
        s.estimator,
        s.seed,
        s.rmse.x_m,
        s.rmse.y_m,
        s.rmse.heading_rad,
        dir.display()
    ))
}
