//! What the truth plant and the design model take from a world: `[plant]` (process
//! noise, the Rapier plant's fidelity), `[estimator]` (the filter retuned for the
//! world's sensors), `[mismatch]`, `[ground]` and its patches, `[actuators]`,
//! `[[disturbances]]` and `[[events]]`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::files::is_zero;
use crate::files::vehicle::EstimatorTable;
use crate::files::{Check, SpecError, read};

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
        est: &mut EstimatorTable,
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
