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

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::vehicle::VehicleKind;
use super::{Check, SpecError, parse, read};
use crate::reference::{PathKind, ReferenceSpec};
use crate::sensors::SensorKind;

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

/// One leg of a road world's route: a lane of a road (`route = [{ road = "1", lane =
/// -1 }, …]`), driven the way its traffic goes (right-hand traffic).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteLeg {
    /// The road's id in the map.
    pub road: String,
    /// The lane's id (< 0: right of the reference line, driven along it).
    pub lane: i32,
}

/// A friction override of a road world (`[[road.friction]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadFriction {
    /// The road's id.
    pub road: String,
    /// The lane (absent: every lane of the road).
    pub lane: Option<i32>,
    /// Tire–road friction coefficient μ there.
    pub friction_coefficient: f64,
}

/// `[road]`: an OpenDRIVE map and a route through it (with `[reference] path =
/// "road"`; `speed_mps` is the speed on straights, `max_accel_mps2` the acceleration
/// out of curves).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadSpec {
    /// The `.xodr` file: relative to the directory that holds `worlds/` (else to the
    /// working directory), or absolute.
    pub opendrive: String,
    /// The lanes driven, in order.
    pub route: Vec<RouteLeg>,
    /// Where on the route the run starts, m of arc length.
    #[serde(default)]
    pub start_m: f64,
    /// Lateral-acceleration limit of the speed profile, m/s².
    #[serde(default = "default_lateral_accel")]
    pub lateral_accel_mps2: f64,
    /// Deceleration limit of the speed profile (braking into curves), m/s².
    #[serde(default = "default_road_decel")]
    pub decel_mps2: f64,
    /// Width of the plant's surface beyond the outermost lanes on each side, m.
    #[serde(default = "default_shoulder")]
    pub shoulder_m: f64,
    /// Friction overrides per road and lane (`[[road.friction]]`; the last listed wins,
    /// over the map's `<material>` friction).
    #[serde(default)]
    pub friction: Vec<RoadFriction>,
}

fn default_lateral_accel() -> f64 {
    2.0
}
fn default_road_decel() -> f64 {
    2.0
}
fn default_shoulder() -> f64 {
    2.0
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

#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

#[allow(clippy::float_cmp)]
fn is_zero3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

fn default_bias_time() -> f64 {
    300.0
}

#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_default_bias_time(v: &f64) -> bool {
    *v == default_bias_time()
}

fn default_outage_mean() -> f64 {
    5.0
}

#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_default_outage_mean(v: &f64) -> bool {
    *v == default_outage_mean()
}

/// One `[[sensors]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// What it measures.
    pub kind: SensorKind,
    /// Sample rate, Hz (the control rate must be a multiple of it).
    pub rate_hz: f64,
    /// White-noise standard deviation per channel (m/s, rad, rad/s or m).
    pub noise_std: f64,
    /// Constant bias added to every channel, same unit.
    #[serde(default)]
    pub bias: f64,
    /// Start of a dropout (no readings for `dropout_s` from here; e.g. GNSS under a
    /// bridge), s.
    #[serde(default)]
    pub dropout_start_s: f64,
    /// Length of the dropout, s (0: none).
    #[serde(default)]
    pub dropout_s: f64,
    /// Time from a reading's instant of validity to its delivery, s (GNSS: 0.05–0.2).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub latency_s: f64,
    /// Extra delivery delay, uniform in `[0, latency_jitter_s]`, s.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub latency_jitter_s: f64,
    /// Where the sensor sits on the chassis, m, forward/left/up from the reference
    /// point (car, 4WS: the CoG; truck: the tractor's rear-axle centre): a GNSS antenna
    /// or an IMU off the reference point sees the rotation too.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub lever_arm_m: [f64; 3],
    /// Stationary standard deviation of a wandering bias per channel (first-order
    /// Gauss–Markov; the IMU: the gyro's), same unit as the reading (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub bias_std: f64,
    /// Its correlation time, s (long against the run: close to a random walk).
    #[serde(
        default = "default_bias_time",
        skip_serializing_if = "is_default_bias_time"
    )]
    pub bias_time_s: f64,
    /// Windows `[start_s, end_s]` without readings (a tunnel, a bridge).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outages: Vec<[f64; 2]>,
    /// Seeded random outages: how many start per minute on average (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub outage_rate_per_min: f64,
    /// Their mean length (exponentially distributed), s.
    #[serde(
        default = "default_outage_mean",
        skip_serializing_if = "is_default_outage_mean"
    )]
    pub outage_mean_s: f64,
    /// Probability that a reading is a multipath outlier (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub outlier_probability: f64,
    /// The outlier's size: its offset has this length, in a uniformly random
    /// direction (m for GNSS).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub outlier_m: f64,
    /// IMU: white noise of each specific-force channel per sample, m/s² (`noise_std` is
    /// the gyro's, rad/s).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub accel_noise_std: f64,
    /// IMU: the accelerometers' wandering bias (stationary std), m/s².
    #[serde(default, skip_serializing_if = "is_zero")]
    pub accel_bias_std: f64,
    /// IMU: its correlation time, s.
    #[serde(
        default = "default_bias_time",
        skip_serializing_if = "is_default_bias_time"
    )]
    pub accel_bias_time_s: f64,
    /// Wheel speed: encoder ticks per revolution (0: an ideal, continuous reading).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ticks_per_rev: f64,
    /// This sensor's innovation gate probability (absent: the vehicle's
    /// `[estimator] gate_probability`; 0: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gate_probability: Option<f64>,
    /// The standard deviation the estimator assumes per channel (one value: every
    /// channel; absent: the white noise). Raise it for what the design model leaves
    /// out of the reading: an accelerometer reads the plant's acceleration, the model
    /// predicts its own.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub filter_std: Vec<f64>,
}

impl SensorSpec {
    /// A `kind` sensor at `rate_hz` with white noise `noise_std` and nothing else: no
    /// bias, latency, outage or outlier, at the reference point.
    #[must_use]
    pub fn new(kind: SensorKind, rate_hz: f64, noise_std: f64) -> Self {
        Self {
            kind,
            rate_hz,
            noise_std,
            bias: 0.0,
            dropout_start_s: 0.0,
            dropout_s: 0.0,
            latency_s: 0.0,
            latency_jitter_s: 0.0,
            lever_arm_m: [0.0; 3],
            bias_std: 0.0,
            bias_time_s: default_bias_time(),
            outages: Vec::new(),
            outage_rate_per_min: 0.0,
            outage_mean_s: default_outage_mean(),
            outlier_probability: 0.0,
            outlier_m: 0.0,
            accel_noise_std: 0.0,
            accel_bias_std: 0.0,
            accel_bias_time_s: default_bias_time(),
            ticks_per_rev: 0.0,
            gate_probability: None,
            filter_std: Vec::new(),
        }
    }
}

/// `[plant]`: how the truth plant is driven beyond the world's disturbances.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// The design-model plant (`--plant model`) only: white process noise of this
    /// multiple of the filter's process-noise density is added to its state at every
    /// physics step (1: the noise the filter assumes, the setting of a consistency
    /// check; 0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub process_noise_scale: f64,
    /// Which Rapier plant: the multibody (the default, the one the Tables are
    /// measured on) or the reduced one (one rigid chassis, ray-cast suspension).
    #[serde(default, skip_serializing_if = "Fidelity::is_multibody")]
    pub fidelity: Fidelity,
}

/// The fidelity of the Rapier truth plant (see docs/src/fidelity.md for the ladder
/// and what each costs and disagrees on).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
pub enum Fidelity {
    /// Every corner a body on a prismatic strut of the chassis' multibody.
    #[default]
    Multibody,
    /// One rigid body per chassis; each corner's suspension a spring–damper along its
    /// contact ray, the unsprung mass's travel a state the plant integrates.
    Reduced,
}

impl Fidelity {
    /// Name in files and outputs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Multibody => "multibody",
            Self::Reduced => "reduced",
        }
    }

    fn is_multibody(&self) -> bool {
        *self == Self::Multibody
    }
}

impl PlantSpec {
    /// Whether the world says nothing of the plant.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }
}

/// `[estimator]`: the world retunes the vehicle's filter for its sensor set. The
/// vehicle file's `[estimator]` is tuned for the chapter's sensors (every design state
/// measured directly, so the process noise can be generous); a world whose sensors
/// leave states to the model (heading and position between GNSS fixes from the
/// gyro's yaw rate) says how little the kinematics err. Each key given replaces the
/// vehicle's; `scenario.resolved.toml` holds the result.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorRetune {
    /// Diagonal of the continuous process-noise density, (state unit)²/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub process_noise_density: Option<Vec<f64>>,
    /// Diagonal of the initial covariance, (state unit)².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_variance: Option<Vec<f64>>,
    /// H∞ parameter θ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta: Option<f64>,
    /// Apply late readings at their instant of validity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latency_compensation: Option<bool>,
    /// The innovation gate of every sensor without its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gate_probability: Option<f64>,
}

impl EstimatorRetune {
    /// Whether the world retunes nothing.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Writes the keys given into the vehicle's `[estimator]`, checking the lists'
    /// lengths against its design state (`n` states).
    ///
    /// # Errors
    /// [`SpecError`] naming the world file, the key and its line.
    pub fn apply_to(
        &self,
        path: &Path,
        n: usize,
        est: &mut super::vehicle::EstimatorTable,
    ) -> Result<(), SpecError> {
        let text = read(path).unwrap_or_default();
        let mut c = Check::new(path, &text);
        if let Some(v) = &self.process_noise_density {
            c.range_list("estimator", "process_noise_density", v, Some(n));
            est.process_noise_density.clone_from(v);
        }
        if let Some(v) = &self.initial_variance {
            c.range_list("estimator", "initial_variance", v, Some(n));
            est.initial_variance.clone_from(v);
        }
        if let Some(v) = self.theta {
            est.theta = v;
        }
        if let Some(v) = self.latency_compensation {
            est.latency_compensation = v;
        }
        if let Some(v) = self.gate_probability {
            est.gate_probability = v;
        }
        c.finish()
    }
}

/// `[mismatch]`: the design model's parameters are the vehicle file's times these.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mismatch {
    /// Yaw inertia scale (Tables 8.2/8.4: 1 + Δa).
    #[serde(default = "one")]
    pub iz_scale: f64,
    /// Mass scale.
    #[serde(default = "one")]
    pub mass_scale: f64,
    /// Front cornering stiffness scale.
    #[serde(default = "one")]
    pub cf_scale: f64,
    /// Rear cornering stiffness scale.
    #[serde(default = "one")]
    pub cr_scale: f64,
}

fn one() -> f64 {
    1.0
}

/// `[ground]`: the terrain of the Rapier plant (the design-model plant has none).
///
/// Flat by default. With `roughness_amplitude_m > 0` a heightfield of `size_m` × `size_m`
/// centred on (`center_x_m`, `center_y_m`) carries a seeded, band-limited bump profile
/// (wavelengths from `roughness_wavelength_m` to 4× that, heights from 0 to the
/// amplitude, tapering to the plane at the edges).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundSpec {
    /// Peak bump height, m (0: flat ground).
    #[serde(default)]
    pub roughness_amplitude_m: f64,
    /// Shortest bump wavelength, m.
    #[serde(default = "default_wavelength")]
    pub roughness_wavelength_m: f64,
    /// Side of the rough square, m.
    #[serde(default = "default_ground_size")]
    pub size_m: f64,
    /// Heightfield cell size, m.
    #[serde(default = "default_cell")]
    pub cell_m: f64,
    /// Centre of the rough square, x, m.
    #[serde(default)]
    pub center_x_m: f64,
    /// Centre of the rough square, y, m.
    #[serde(default)]
    pub center_y_m: f64,
    /// Areas with their own surface (`[[ground.patches]]`); the last listed wins.
    #[serde(default)]
    pub patches: Vec<SurfacePatch>,
}

fn default_wavelength() -> f64 {
    4.0
}
fn default_ground_size() -> f64 {
    400.0
}
fn default_cell() -> f64 {
    0.5
}

impl Default for GroundSpec {
    fn default() -> Self {
        Self {
            roughness_amplitude_m: 0.0,
            roughness_wavelength_m: default_wavelength(),
            size_m: default_ground_size(),
            cell_m: default_cell(),
            center_x_m: 0.0,
            center_y_m: 0.0,
            patches: Vec::new(),
        }
    }
}

/// One `[[ground.patches]]` entry: an axis-aligned area with its own tire–road surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfacePatch {
    /// Lower x bound, m.
    pub x_min_m: f64,
    /// Upper x bound, m.
    pub x_max_m: f64,
    /// Lower y bound, m.
    pub y_min_m: f64,
    /// Upper y bound, m.
    pub y_max_m: f64,
    /// Tire–road friction coefficient μ on the patch (replaces the vehicle file's).
    pub friction_coefficient: f64,
    /// Factor on every tire's cornering and slip stiffness on the patch.
    #[serde(default = "one")]
    pub cornering_scale: f64,
}

impl SurfacePatch {
    /// Whether `(x, y)` lies on the patch.
    #[must_use]
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.x_min_m..=self.x_max_m).contains(&x) && (self.y_min_m..=self.y_max_m).contains(&y)
    }
}

/// Shape of a disturbance in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DisturbanceKind {
    /// `magnitude` from `start_s` to `end_s`.
    Step,
    /// `magnitude · sin(2π (t − start_s) / period_s)`.
    Sine,
    /// From 0 at `start_s` to `magnitude` over `ramp_s`, then held.
    Ramp,
    /// Seeded band-limited noise (flat spectrum up to `bandwidth_hz`), standard
    /// deviation `magnitude`.
    Noise,
}

/// Where a disturbance acts on the (first) chassis, body frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DisturbanceChannel {
    /// Longitudinal force, N.
    Fx,
    /// Lateral force, N.
    Fy,
    /// Yaw torque, N·m.
    Mz,
}

/// One `[[disturbances]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// Time shape.
    pub kind: DisturbanceKind,
    /// Force or torque channel.
    pub channel: DisturbanceChannel,
    /// Level, amplitude, final value or standard deviation (N or N·m).
    pub magnitude: f64,
    /// Start, s.
    #[serde(default)]
    pub start_s: f64,
    /// End, s (default: the end of the run).
    pub end_s: Option<f64>,
    /// Sine period, s.
    pub period_s: Option<f64>,
    /// Ramp duration, s.
    pub ramp_s: Option<f64>,
    /// Noise bandwidth, Hz.
    pub bandwidth_hz: Option<f64>,
}

/// One `[[events]]` entry: the plant changes at `t_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantEvent {
    /// When, s.
    pub t_s: f64,
    /// Payload added to the (first) chassis at its CoM, kg (inertia grows in proportion).
    pub payload_kg: Option<f64>,
    /// Factor on every tire's cornering and slip stiffness from `t_s` on.
    pub cornering_scale: Option<f64>,
}

/// Sinusoids in the band-limited noise.
const NOISE_COMPONENTS: usize = 24;

impl DisturbanceSpec {
    /// The value at time `t` (the noise phases and frequencies come from `seed` and the
    /// entry's index `index`, so a run is reproducible).
    #[must_use]
    pub fn value(&self, t: f64, seed: u64, index: usize) -> f64 {
        if t < self.start_s || self.end_s.is_some_and(|e| t > e) {
            return 0.0;
        }
        let tau = t - self.start_s;
        match self.kind {
            DisturbanceKind::Step => self.magnitude,
            DisturbanceKind::Sine => {
                let p = self.period_s.unwrap_or(1.0);
                self.magnitude * (std::f64::consts::TAU * tau / p).sin()
            }
            DisturbanceKind::Ramp => {
                let r = self.ramp_s.unwrap_or(1.0);
                self.magnitude * (tau / r).min(1.0)
            }
            DisturbanceKind::Noise => {
                use rand::{Rng, SeedableRng};
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
                    seed ^ 0xd157_0c4b_a5e1_u64.wrapping_mul(index as u64 + 1),
                );
                let band = self.bandwidth_hz.unwrap_or(1.0);
                // Equal-power sinusoids at random frequencies in (0, band]: the sum has
                // standard deviation `magnitude`.
                #[allow(clippy::cast_precision_loss)]
                let amp = self.magnitude * (2.0 / NOISE_COMPONENTS as f64).sqrt();
                (0..NOISE_COMPONENTS)
                    .map(|_| {
                        let f = band * (1.0 - rng.random::<f64>());
                        let ph = std::f64::consts::TAU * rng.random::<f64>();
                        amp * (std::f64::consts::TAU * f * tau + ph).sin()
                    })
                    .sum()
            }
        }
    }
}

/// `[actuators]`: actuator dynamics of the Rapier plant, on every input channel (steer
/// angles and drive torque or force), unknown to the controllers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// First-order lag time constant, s (0: none).
    #[serde(default)]
    pub lag_s: f64,
    /// Pure transport delay, s (0: none; rounded to physics steps).
    #[serde(default)]
    pub delay_s: f64,
}

impl Default for Mismatch {
    fn default() -> Self {
        Self {
            iz_scale: 1.0,
            mass_scale: 1.0,
            cf_scale: 1.0,
            cr_scale: 1.0,
        }
    }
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

    #[allow(clippy::too_many_lines)]
    fn validate(&self, c: &mut Check<'_>) {
        use super::params::{MAX_CONTROL_STEPS, MAX_PHYSICS_STEPS};
        c.range("world", "duration_s", self.world.duration_s);
        if self.world.vehicle.is_empty() || self.world.vehicle.contains(['/', '\\', '.']) {
            c.fail(
                "world",
                "vehicle",
                format!("{:?}", self.world.vehicle),
                "must be a file stem under vehicles/ (e.g. \"car\")",
            );
        }
        let rates = &self.rates;
        c.range("rates", "physics_hz", rates.physics_hz);
        c.range("rates", "control_hz", rates.control_hz);
        let ratio = rates.physics_hz / rates.control_hz;
        if ratio.is_finite() && (ratio < 1.0 || (ratio - ratio.round()).abs() > 1e-9) {
            c.fail(
                "rates",
                "control_hz",
                rates.control_hz,
                "physics_hz must be an integer multiple of control_hz",
            );
        }
        // Bounds that keep a run's memory and time finite (series rows, physics steps).
        let d = self.world.duration_s;
        if !c.failed() && d * rates.control_hz > MAX_CONTROL_STEPS {
            c.fail(
                "world",
                "duration_s",
                d,
                format!(
                    "duration_s × control_hz = {:.3e} control steps; at most {MAX_CONTROL_STEPS:e} (series memory)",
                    d * rates.control_hz
                ),
            );
        }
        if !c.failed() && d * rates.physics_hz > MAX_PHYSICS_STEPS {
            c.fail(
                "world",
                "duration_s",
                d,
                format!(
                    "duration_s × physics_hz = {:.3e} physics steps; at most {MAX_PHYSICS_STEPS:e}",
                    d * rates.physics_hz
                ),
            );
        }
        let r = &self.reference;
        c.range("reference", "speed_mps", r.speed_mps);
        c.range("reference", "speed_change_mps", r.speed_change_mps);
        let final_speed = r.speed_mps + r.speed_change_mps;
        if !(final_speed > 0.0 && final_speed <= 70.0) {
            c.fail(
                "reference",
                "speed_change_mps",
                r.speed_change_mps,
                "the final speed speed_mps + speed_change_mps must be > 0 and <= 70",
            );
        }
        c.range("reference", "max_accel_mps2", r.max_accel_mps2);
        c.range("reference", "start_s", r.start_s);
        c.range("reference", "ramp_s", r.ramp_s);
        let need = |c: &mut Check<'_>, key: &str, v: Option<f64>| match v {
            Some(v) => c.range("reference", key, v),
            None => c.fail(
                "reference",
                key,
                "",
                format!("required for path = \"{}\"", r.path.as_str()),
            ),
        };
        match r.path {
            PathKind::Straight => {}
            PathKind::Velocity => {
                c.range("reference", "setpoint_filter_s", r.setpoint_filter_s);
                let lists = [
                    ("setpoint_times_s", &r.setpoint_times_s),
                    ("setpoint_vx_mps", &r.setpoint_vx_mps),
                    ("setpoint_r_radps", &r.setpoint_r_radps),
                ];
                let mut len = None;
                for (key, v) in lists {
                    match v {
                        None => c.fail("reference", key, "", "required for path = \"velocity\""),
                        Some(v) if v.is_empty() => c.fail(
                            "reference",
                            key,
                            "[]",
                            "must be a non-empty list of finite numbers",
                        ),
                        Some(v) => {
                            c.range_list("reference", key, v, len);
                            len = len.or(Some(v.len()));
                        }
                    }
                }
                if let Some(t) = &r.setpoint_times_s
                    && (t.first().is_some_and(|t0| *t0 != 0.0)
                        || t.windows(2).any(|w| !(w[1] > w[0])))
                {
                    c.fail(
                        "reference",
                        "setpoint_times_s",
                        format!("{t:?}"),
                        "must start at 0 and increase",
                    );
                }
            }
            PathKind::Circle | PathKind::FigureEight => need(c, "radius_m", r.radius_m),
            PathKind::LaneChange | PathKind::ParallelShift => {
                need(c, "lateral_offset_m", r.lateral_offset_m);
                need(c, "period_s", r.period_s);
            }
            PathKind::Slalom => {
                need(c, "period_s", r.period_s);
                need(c, "heading_amplitude_deg", r.heading_amplitude_deg);
                match r.cycles {
                    Some(n) => c.range("reference", "cycles", f64::from(n)),
                    None => c.fail(
                        "reference",
                        "cycles",
                        "",
                        "required for path = \"slalom\", >= 1",
                    ),
                }
            }
            PathKind::Turn => need(c, "heading_change_deg", r.heading_change_deg),
            PathKind::Road => {
                if self.road.is_none() {
                    c.fail(
                        "reference",
                        "path",
                        "\"road\"",
                        "needs a [road] table: opendrive = \"roads/NAME.xodr\" and a route",
                    );
                }
            }
        }
        if let Some(road) = &self.road {
            if r.path != PathKind::Road {
                c.fail(
                    "reference",
                    "path",
                    format!("{:?}", r.path.as_str()),
                    "a world with a [road] table drives it: path = \"road\"",
                );
            }
            if road.opendrive.trim().is_empty() {
                c.fail("road", "opendrive", "\"\"", "must name a .xodr file");
            }
            if road.route.is_empty() {
                c.fail(
                    "road",
                    "route",
                    "[]",
                    "must list at least one leg, { road = \"ID\", lane = -1 }",
                );
            }
            c.range("road", "start_m", road.start_m);
            c.range("road", "lateral_accel_mps2", road.lateral_accel_mps2);
            c.range("road", "decel_mps2", road.decel_mps2);
            c.range("road", "shoulder_m", road.shoulder_m);
            for (i, f) in road.friction.iter().enumerate() {
                c.range(
                    &format!("road.friction[{i}]"),
                    "friction_coefficient",
                    f.friction_coefficient,
                );
            }
        }
        let o = &self.initial_offset;
        c.range("initial_offset", "x_m", o.x_m);
        c.range("initial_offset", "y_m", o.y_m);
        c.range("initial_offset", "heading_rad", o.heading_rad);
        c.range("initial_offset", "speed_mps", o.speed_mps);
        if r.speed_mps + o.speed_mps < 0.0 {
            c.fail(
                "initial_offset",
                "speed_mps",
                o.speed_mps,
                "the initial speed speed_mps + initial_offset.speed_mps must be >= 0",
            );
        }
        if self.sensors.is_empty() {
            c.fail(
                "",
                "sensors",
                "[]",
                "at least one [[sensors]] entry is required",
            );
        }
        for (i, s) in self.sensors.iter().enumerate() {
            let t = format!("sensors[{i}]");
            c.range(&t, "rate_hz", s.rate_hz);
            let div = rates.control_hz / s.rate_hz;
            if s.rate_hz > 0.0 && div.is_finite() && (div < 1.0 || (div - div.round()).abs() > 1e-9)
            {
                c.fail(
                    &t,
                    "rate_hz",
                    s.rate_hz,
                    "control_hz must be an integer multiple of the sensor rate",
                );
            }
            c.range(&t, "noise_std", s.noise_std);
            c.range(&t, "bias", s.bias);
            c.range(&t, "dropout_start_s", s.dropout_start_s);
            c.range(&t, "dropout_s", s.dropout_s);
            for (k, v) in [
                ("latency_s", s.latency_s),
                ("latency_jitter_s", s.latency_jitter_s),
                ("bias_std", s.bias_std),
                ("bias_time_s", s.bias_time_s),
                ("outage_rate_per_min", s.outage_rate_per_min),
                ("outage_mean_s", s.outage_mean_s),
                ("outlier_probability", s.outlier_probability),
                ("outlier_m", s.outlier_m),
                ("accel_noise_std", s.accel_noise_std),
                ("accel_bias_std", s.accel_bias_std),
                ("accel_bias_time_s", s.accel_bias_time_s),
                ("ticks_per_rev", s.ticks_per_rev),
            ] {
                c.range(&t, k, v);
            }
            for v in s.lever_arm_m {
                c.range(&t, "lever_arm_m", v);
            }
            if let Some(g) = s.gate_probability {
                c.range(&t, "gate_probability", g);
            }
            for v in &s.filter_std {
                c.range(&t, "filter_std", *v);
            }
            for (j, w) in s.outages.iter().enumerate() {
                let key = format!("outages[{j}]");
                c.range(&t, "outages", w[0]);
                c.range(&t, "outages", w[1]);
                if w[1] < w[0] {
                    c.fail(
                        &t,
                        &key,
                        format!("{w:?}"),
                        "a window is [start_s, end_s] with end_s >= start_s",
                    );
                }
            }
            if s.ticks_per_rev != s.ticks_per_rev.round() {
                c.fail(
                    &t,
                    "ticks_per_rev",
                    s.ticks_per_rev,
                    "a whole number of ticks",
                );
            }
            let accel_keys = s.accel_noise_std != 0.0 || s.accel_bias_std != 0.0;
            if accel_keys && s.kind != SensorKind::Imu {
                c.fail(
                    &t,
                    "accel_noise_std",
                    s.accel_noise_std,
                    "accel_* keys belong to an imu",
                );
            }
            if s.ticks_per_rev != 0.0 && s.kind != SensorKind::WheelSpeed {
                c.fail(
                    &t,
                    "ticks_per_rev",
                    s.ticks_per_rev,
                    "ticks_per_rev belongs to a wheel_speed sensor",
                );
            }
        }
        c.range(
            "plant",
            "process_noise_scale",
            self.plant.process_noise_scale,
        );
        let e = &self.estimator;
        for (k, v) in [("theta", e.theta), ("gate_probability", e.gate_probability)] {
            if let Some(v) = v {
                c.range("estimator", k, v);
            }
        }
        let m = &self.mismatch;
        for (k, v) in [
            ("iz_scale", m.iz_scale),
            ("mass_scale", m.mass_scale),
            ("cf_scale", m.cf_scale),
            ("cr_scale", m.cr_scale),
        ] {
            c.range("mismatch", k, v);
        }
        let g = &self.ground;
        for (k, v) in [
            ("roughness_amplitude_m", g.roughness_amplitude_m),
            ("roughness_wavelength_m", g.roughness_wavelength_m),
            ("size_m", g.size_m),
            ("cell_m", g.cell_m),
            ("center_x_m", g.center_x_m),
            ("center_y_m", g.center_y_m),
        ] {
            c.range("ground", k, v);
        }
        if g.roughness_amplitude_m > 0.0 && g.size_m / g.cell_m > 4000.0 {
            c.fail(
                "ground",
                "cell_m",
                g.cell_m,
                format!(
                    "size_m / cell_m = {:.0} cells per side; at most 4000 (memory)",
                    g.size_m / g.cell_m
                ),
            );
        }
        for (i, p) in g.patches.iter().enumerate() {
            let t = format!("ground.patches[{i}]");
            for (k, v) in [
                ("x_min_m", p.x_min_m),
                ("x_max_m", p.x_max_m),
                ("y_min_m", p.y_min_m),
                ("y_max_m", p.y_max_m),
                ("friction_coefficient", p.friction_coefficient),
                ("cornering_scale", p.cornering_scale),
            ] {
                c.range(&t, k, v);
            }
            if !(p.x_max_m > p.x_min_m) {
                c.fail(&t, "x_max_m", p.x_max_m, "must be > x_min_m");
            }
            if !(p.y_max_m > p.y_min_m) {
                c.fail(&t, "y_max_m", p.y_max_m, "must be > y_min_m");
            }
        }
        let a = &self.actuators;
        c.range("actuators", "lag_s", a.lag_s);
        c.range("actuators", "delay_s", a.delay_s);
        for (i, e) in self.events.iter().enumerate() {
            let t = format!("events[{i}]");
            c.range(&t, "t_s", e.t_s);
            if let Some(p) = e.payload_kg {
                c.range(&t, "payload_kg", p);
            }
            if let Some(k) = e.cornering_scale {
                c.range(&t, "cornering_scale", k);
            }
            if e.payload_kg.is_none() && e.cornering_scale.is_none() {
                c.fail(
                    &t,
                    "t_s",
                    e.t_s,
                    "an event needs payload_kg or cornering_scale",
                );
            }
        }
        for (i, d) in self.disturbances.iter().enumerate() {
            let t = format!("disturbances[{i}]");
            c.range(&t, "magnitude", d.magnitude);
            c.range(&t, "start_s", d.start_s);
            if let Some(e) = d.end_s {
                c.range(&t, "end_s", e);
                if !(e > d.start_s) {
                    c.fail(&t, "end_s", e, "must be > start_s");
                }
            }
            let need = |c: &mut Check<'_>, key: &str, v: Option<f64>, what: &str| match v {
                Some(v) => c.range(&t, key, v),
                None => c.fail(&t, key, "", format!("required for kind = \"{what}\"")),
            };
            match d.kind {
                DisturbanceKind::Step => {}
                DisturbanceKind::Sine => need(c, "period_s", d.period_s, "sine"),
                DisturbanceKind::Ramp => need(c, "ramp_s", d.ramp_s, "ramp"),
                DisturbanceKind::Noise => need(c, "bandwidth_hz", d.bandwidth_hz, "noise"),
            }
        }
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
