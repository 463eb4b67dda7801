//! `worlds/*.toml`: what a run does.
//!
//! ```toml
//! [world]           name, description, vehicle (a file stem in vehicles/), duration_s, seed
//! [rates]           physics_hz, control_hz (physics_hz a multiple of control_hz)
//! [reference]       path = straight | circle | lane_change | slalom | figure_eight | parallel_shift | turn | road,
//!                   speed_mps, and the path's own keys (radius_m, lateral_offset_m, ...)
//! [initial_offset]  x_m, y_m, heading_rad, speed_mps (truth minus reference at t = 0)
//! [[sensors]]       kind = velocity | heading | yaw_rate | gnss | hitch | imu | wheel_speed,
//!                   rate_hz, noise_std, bias, dropout_start_s, dropout_s; and as real
//!                   sensors have them: latency_s, latency_jitter_s, lever_arm_m,
//!                   bias_std, bias_time_s (a wandering bias), outages, outage_rate_per_min,
//!                   outage_mean_s, outlier_probability, outlier_m; the IMU's
//!                   accel_noise_std, accel_bias_std, accel_bias_time_s; the encoders'
//!                   ticks_per_rev
//! [mismatch]        iz_scale, mass_scale, cf_scale, cr_scale (design model = file × scale)
//! [ground]          the Rapier plant's terrain: roughness_amplitude_m (> 0: a heightfield),
//!                   roughness_wavelength_m, size_m, cell_m, center_x_m, center_y_m
//! [[ground.patches]] x_min_m, x_max_m, y_min_m, y_max_m, friction_coefficient,
//!                   cornering_scale (wet or icy areas)
//! [road]            a road world: opendrive (a .xodr map), route = [{ road, lane }], start_m,
//!                   lateral_accel_mps2, decel_mps2, shoulder_m; [[road.friction]] road, lane,
//!                   friction_coefficient
//! [actuators]       the Rapier plant's actuator dynamics: lag_s (first order), delay_s
//! [[disturbances]]  unmodelled forces on the Rapier chassis: kind = step | sine | ramp |
//!                   noise, channel = fx | fy | mz (body frame), magnitude, start_s, end_s,
//!                   period_s (sine), ramp_s (ramp), bandwidth_hz (noise)
//! [[events]]        changes of the Rapier plant mid-run: t_s, payload_kg (mass added at
//!                   the chassis CoM), cornering_scale (all tires' slip stiffness from then)
//! ```
//!
//! This file holds the whole file ([`WorldSpec`]), its `[world]`, `[rates]` and
//! `[initial_offset]` tables and the loading; `sensors` the `[[sensors]]` entries;
//! `plant` what the truth plant and the design model take from the world; `road` a
//! road world's map and route; `validate` the checks of a loaded file.

mod plant;
mod road;
mod sensors;
mod validate;

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::vehicle::VehicleKind;
use super::{Check, SpecError, parse, read};
use crate::reference::manoeuvre::{PathKind, ReferenceSpec};
use crate::sensors::kind::SensorKind;

pub use plant::{
    ActuatorSpec, DisturbanceChannel, DisturbanceKind, DisturbanceSpec, EstimatorRetune, Fidelity,
    GroundSpec, Mismatch, PlantEvent, PlantSpec, SurfacePatch,
};
pub use road::{RoadFriction, RoadSpec, RouteLeg};
pub use sensors::SensorSpec;

/// `[world]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldHeader {
    /// Short name (used for run directories).
    pub name: String,
    /// One line on what the world tests.
    pub description: String,
    /// Default vehicle: a file stem under `vehicles/` (e.g. `car`).
    pub vehicle: String,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Seed of every random stream of the run.
    pub seed: u64,
}

/// `[rates]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    /// Physics (plant integration) rate, Hz.
    pub physics_hz: f64,
    /// Control and estimation rate, Hz.
    pub control_hz: f64,
}

/// `[initial_offset]`: truth minus reference at t = 0 (world frame for positions).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialOffset {
    /// X (or trailer x) offset, m.
    #[serde(default)]
    pub x_m: f64,
    /// Y (or trailer y) offset, m.
    #[serde(default)]
    pub y_m: f64,
    /// Heading offset, rad.
    #[serde(default)]
    pub heading_rad: f64,
    /// Speed offset, m/s (car, ws4).
    #[serde(default)]
    pub speed_mps: f64,
}

/// A whole world file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// `[world]`.
    pub world: WorldHeader,
    /// `[rates]`.
    pub rates: Rates,
    /// `[reference]`.
    pub reference: ReferenceSpec,
    /// `[initial_offset]`.
    #[serde(default)]
    pub initial_offset: InitialOffset,
    /// `[[sensors]]`.
    pub sensors: Vec<SensorSpec>,
    /// `[plant]`.
    #[serde(default, skip_serializing_if = "PlantSpec::is_empty")]
    pub plant: PlantSpec,
    /// `[estimator]`: the vehicle's filter retuned for this world's sensors.
    #[serde(default, skip_serializing_if = "EstimatorRetune::is_empty")]
    pub estimator: EstimatorRetune,
    /// `[mismatch]`.
    #[serde(default)]
    pub mismatch: Mismatch,
    /// `[road]`: the map and route of a road world.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub road: Option<RoadSpec>,
    /// `[ground]`.
    #[serde(default)]
    pub ground: GroundSpec,
    /// `[actuators]`.
    #[serde(default)]
    pub actuators: ActuatorSpec,
    /// `[[disturbances]]`.
    #[serde(default)]
    pub disturbances: Vec<DisturbanceSpec>,
    /// `[[events]]`.
    #[serde(default)]
    pub events: Vec<PlantEvent>,
}

impl WorldSpec {
    /// The names of the world's sensors in a run's outputs, the estimator's
    /// measurements and the fusion's gates: `sensors[0]:gnss`, `sensors[1]:imu`, ….
    #[must_use]
    pub fn sensor_names(&self) -> Vec<String> {
        self.sensors
            .iter()
            .enumerate()
            .map(|(i, s)| format!("sensors[{i}]:{}", s.kind.as_str()))
            .collect()
    }

    /// Loads and validates a world file (vehicle-independent checks).
    ///
    /// # Errors
    /// [`SpecError`] naming file, key, value and line.
    pub fn load(path: &Path) -> Result<Self, SpecError> {
        let text = read(path)?;
        Self::from_text(path, &text)
    }

    /// Parses and validates `text` as if read from `path`.
    ///
    /// # Errors
    /// [`SpecError`].
    pub fn from_text(path: &Path, text: &str) -> Result<Self, SpecError> {
        let spec: Self = parse(path, text)?;
        let mut c = Check::new(path, text);
        spec.validate(&mut c);
        c.finish()?;
        Ok(spec)
    }

    /// Checks that the world suits `kind` (paths and sensors).
    ///
    /// # Errors
    /// [`SpecError`] naming the offending key.
    pub fn check_vehicle(&self, path: &Path, kind: VehicleKind) -> Result<(), SpecError> {
        let text = read(path).unwrap_or_default();
        let mut c = Check::new(path, &text);
        let r = &self.reference;
        let allowed: &[PathKind] = match kind {
            VehicleKind::Car => &[
                PathKind::Velocity,
                PathKind::Straight,
                PathKind::Circle,
                PathKind::LaneChange,
                PathKind::Slalom,
                PathKind::FigureEight,
                PathKind::Road,
            ],
            VehicleKind::Ws4 => &[
                PathKind::Straight,
                PathKind::Circle,
                PathKind::LaneChange,
                PathKind::Slalom,
                PathKind::FigureEight,
                PathKind::ParallelShift,
                PathKind::Road,
            ],
            VehicleKind::TruckTrailer => &[
                PathKind::Straight,
                PathKind::Turn,
                PathKind::Circle,
                PathKind::Road,
            ],
        };
        if !allowed.contains(&r.path) {
            c.fail(
                "reference",
                "path",
                format!("{:?}", r.path.as_str()),
                format!(
                    "is not a path for a {} (allowed: {})",
                    kind.as_str(),
                    allowed
                        .iter()
                        .map(|p| p.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
        }
        for (i, s) in self.sensors.iter().enumerate() {
            let ok = match kind {
                VehicleKind::Car | VehicleKind::Ws4 => s.kind != SensorKind::Hitch,
                VehicleKind::TruckTrailer => matches!(
                    s.kind,
                    SensorKind::Gnss | SensorKind::Hitch | SensorKind::Heading
                ),
            };
            if !ok {
                let why = match s.kind {
                    // The trailer-axle model's state has no speed or yaw rate: they
                    // are its inputs, so these readings say nothing about its state.
                    SensorKind::Imu
                    | SensorKind::WheelSpeed
                    | SensorKind::Velocity
                    | SensorKind::YawRate => format!(
                        "no such sensor on a {}: its design state [x_i, y_i, θ, ψ] has no \
                         speed or yaw rate to measure (GNSS, heading and hitch map onto it)",
                        kind.as_str()
                    ),
                    _ => format!("no such sensor on a {}", kind.as_str()),
                };
                c.fail(
                    &format!("sensors[{i}]"),
                    "kind",
                    format!("{:?}", s.kind.as_str()),
                    why,
                );
            }
        }
        c.finish()
    }

    /// Control steps in the run.
    #[must_use]
    pub fn control_steps(&self) -> usize {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = (self.world.duration_s * self.rates.control_hz).round() as usize;
        n
    }

    /// The physics step, s: the control period over [`Self::substeps`] (so a control
    /// period is a whole number of physics steps).
    #[must_use]
    pub fn physics_step_s(&self) -> f64 {
        let dt = 1.0 / self.rates.control_hz;
        dt / f64::from(u32::try_from(self.substeps()).unwrap_or(u32::MAX))
    }

    /// Physics steps per control step.
    #[must_use]
    pub fn substeps(&self) -> usize {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = (self.rates.physics_hz / self.rates.control_hz).round() as usize;
        n.max(1)
    }
}
