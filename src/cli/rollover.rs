//! `agvlab rollover VEHICLE`: open-loop rollover manoeuvres on the Rapier plant —
//! NHTSA's fishhook and FMVSS 126's sine with dwell at 50 mph, both directions, at
//! 6.5 × the road-wheel steer of 0.3 g (slowly increasing steer) — against the static
//! stability factor `t/(2h)`: peak lateral acceleration and roll, two-wheel lift, tip-up.
//! Writes `rollover.csv` (every manoeuvre's samples) and `rollover.svg`.

use std::fmt::Write as _;

use super::*;
use crate::model::GRAVITY_MPS2;
use crate::plant::handling::{self, Maneuver, ROLLOVER_TEST_SPEED_MPS};
use crate::telemetry::plots::{XyCurve, XyPanel, xy_figure};

/// The arguments of `agvlab rollover`.
#[derive(Debug, clap::Args)]
pub struct RolloverArgs {
    /// Vehicle: car or ws4 (a file, or a name in vehicles/).
    #[arg(default_value = "car")]
    pub vehicle: PathBuf,
    /// Entry speed, m/s (default: 50 mph).
    #[arg(long)]
    pub speed: Option<f64>,
    /// The Rapier plant's fidelity.
    #[arg(long, value_enum, default_value_t = Fidelity::Multibody)]
    pub fidelity: Fidelity,
    /// Output directory.
    #[arg(long, default_value = "out/rollover")]
    pub out: PathBuf,
}

/// The four manoeuvres of `spec` at speed `v`, and the steer of 0.3 g.
#[must_use]
pub fn manoeuvres(spec: &VehicleSpec, fidelity: Fidelity, v: f64) -> (f64, Vec<Maneuver>) {
    let d03 = handling::steer_at_lateral_accel(spec, fidelity, v, 0.3 * GRAVITY_MPS2);
    let a = (6.5 * d03).min(spec.steering.max_steer_deg.to_radians());
    let runs = vec![
        handling::fishhook(spec, fidelity, v, a, true),
        handling::fishhook(spec, fidelity, v, a, false),
        handling::sine_with_dwell(spec, fidelity, v, a, true),
        handling::sine_with_dwell(spec, fidelity, v, a, false),
    ];
    (d03, runs)
}

pub(super) fn rollover(
    vehicle: &Path,
    speed: Option<f64>,
    fidelity: Fidelity,
    out: &Path,
) -> Result<String, CliError> {
    let path =
        &files::resolve(files::params::FileKind::Vehicle, vehicle).map_err(ScenarioError::from)?;
    let spec = VehicleSpec::load(path).map_err(ScenarioError::from)?;
    if spec.vehicle.kind == crate::files::vehicle::VehicleKind::TruckTrailer {
        return Err(CliError::Input {
            what: "VEHICLE",
            value: path.display().to_string(),
            why: "the rollover manoeuvres steer a car or a 4WS vehicle (front steer)",
        });
    }
    let v = speed.unwrap_or(ROLLOVER_TEST_SPEED_MPS);
    let (d03, runs) = manoeuvres(&spec, fidelity, v);
    let ssf = spec.chassis.track_m / (2.0 * spec.chassis.cog_height_m);
    let mut text = format!(
        "Rollover manoeuvres of {} ({}) on the {} Rapier plant at {v} m/s, coasting\n\
         static stability factor t/(2h) = {ssf:.2} (quasi-static tip-up at {ssf:.2} g on a \
         rigid car); tire friction μ = {}; road-wheel steer of 0.3 g (slowly increasing \
         steer) {:.2}°, amplitude 6.5 × that = {:.2}°\n\n",
        spec.vehicle.name,
        path.display(),
        fidelity.as_str(),
        spec.tires.friction_coefficient,
        d03.to_degrees(),
        (6.5 * d03).to_degrees(),
    );
    text.push_str(
        "| manoeuvre | peak lateral acceleration (g) | peak roll (°) | two-wheel lift (ms) | tipped over |\n|---|---|---|---|---|\n",
    );
    let mut csv = String::from(
        "manoeuvre,t_s,steer_rad,speed_mps,yaw_rate_radps,lateral_accel_mps2,roll_rad,left_lifted,right_lifted,min_load_fraction\n",
    );
    for m in &runs {
        let _ = writeln!(
            text,
            "| {} | {:.3} | {:.2} | {:.0} | {} |",
            m.name,
            m.peak_lateral_accel_mps2 / GRAVITY_MPS2,
            m.peak_roll_rad.to_degrees(),
            m.two_wheel_lift_s * 1e3,
            if m.rolled_over { "yes" } else { "no" }
        );
        for s in &m.samples {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{}",
                m.name,
                s.t_s,
                s.steer_rad,
                s.speed_mps,
                s.yaw_rate_radps,
                s.lateral_accel_mps2,
                s.roll_rad,
                u8::from(s.left_lifted),
                u8::from(s.right_lifted),
                s.min_load_fraction
            );
        }
    }
    std::fs::create_dir_all(out).map_err(|source| OutputError::Io {
        path: out.to_owned(),
        source,
    })?;
    output::write_atomic(out, "rollover.csv", csv.as_bytes())?;
    let colours = [
        (31, 119, 180),
        (214, 39, 40),
        (44, 160, 44),
        (148, 103, 189),
    ];
    let panel = |title: &str, y: &str, f: &dyn Fn(&handling::ManeuverSample) -> f64| XyPanel {
        title: title.to_owned(),
        x_label: "time from the first steer (s)".to_owned(),
        y_label: y.to_owned(),
        curves: runs
            .iter()
            .zip(colours)
            .map(|(m, c)| -> XyCurve {
                (
                    m.name.clone(),
                    c,
                    m.samples.iter().map(|s| (s.t_s, f(s))).collect(),
                )
            })
            .collect(),
    };
    let svg = xy_figure(
        &format!(
            "Rollover manoeuvres of {} at {v} m/s (SSF {ssf:.2})",
            spec.vehicle.name
        ),
        &[
            panel("road-wheel steer", "steer (deg)", &|s| {
                s.steer_rad.to_degrees()
            }),
            panel("lateral acceleration", "a_y (g)", &|s| {
                s.lateral_accel_mps2 / GRAVITY_MPS2
            }),
            panel("chassis roll", "roll (deg)", &|s| s.roll_rad.to_degrees()),
            panel(
                "least loaded wheel (0: off the ground)",
                "normal load / load at the start",
                &|s| s.min_load_fraction,
            ),
        ],
        2,
    )
    .map_err(|e| OutputError::Io {
        path: out.join("rollover.svg"),
        source: std::io::Error::other(e),
    })?;
    output::write_atomic(out, "rollover.svg", svg.as_bytes())?;
    let _ = writeln!(
        text,
        "\nwrote rollover.csv, rollover.svg in {}",
        out.display()
    );
    Ok(text)
}
