//! `vehicles/*.toml`: one table per subsystem.
//!
//! ```toml
//! [vehicle]     kind = "car" | "truck_trailer" | "ws4", name
//! [chassis]     mass_kg, iz_kgm2, cog_height_m, lf_m, lr_m, track_m
//! [tires]       cornering stiffness (car: N/rad per axle; ws4: per unit load, 1/rad), friction
//! [wheels]      radius_m, inertia_kgm2
//! [steering]    max_steer_deg, max_rate_degps (+ rear for ws4)
//! [drive]       layout, max_torque_nm | max_traction_n | max_speed_mps, max_yaw_rate_radps
//! [trailer]     hitch_to_axle_m, mass_kg, and for the Rapier plant cog_to_axle_m,
//!               cornering_stiffness_n_per_rad (axle), cog_height_m (truck_trailer)
//! [hitch]       offset_m (truck_trailer)
//! [aero]        drag_kg_per_m (ws4)
//! [model]       form = "affine" | "full", min_speed_mps, steering = "input" | "servo",
//!               servo_time_constant_s, steer_rate_weight
//! [controller]  q_diag, r, r_weights, rho (inf or omitted for LQR is not allowed: use
//!               --controller lqr), tuning = "fixed" | "scheduled" | "chapter"
//! [[controller.schedule]] speed_mps, q_diag, r_weights, rho (optional)
//! [estimator]   process_noise_density, initial_variance, theta, servo_noise_density,
//!               latency_compensation, gate_probability
//! ```
//!
//! This file holds the tables and the loading (with the `.tir` files a Magic Formula
//! table names); `validate` the checks of a loaded file; `design` what the design
//! models, controllers and filters take from it.

mod design;
mod validate;

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Check, SpecError, is_zero, parse, read};
use crate::control::InputLimits;
use crate::control::hinf::{DisturbanceInput, HinfTuning, Schedule, SchedulePoint};
use crate::estimate::hinf_kf::FilterConfig;
use crate::model::ModelForm;
use crate::model::car::CarParams;
use crate::model::truck_trailer::TruckTrailerParams;
use crate::model::ws4::Ws4Params;
use crate::plant::tire::Coefficients;
use crate::plant::tire::magic_formula::COEFFICIENTS;

/// Which vehicle a file describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VehicleKind {
    /// Four-wheel car, front steering, front-wheel drive (§8.2).
    Car,
    /// Truck with a single-axle trailer on a hitch (§8.3).
    TruckTrailer,
    /// Four-wheel-steering vehicle (§8.4).
    Ws4,
}

impl VehicleKind {
    /// The file-format name.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Car => "car",
            Self::TruckTrailer => "truck_trailer",
            Self::Ws4 => "ws4",
        }
    }

    /// The indices in the path loop's design state of the tracked point's position and
    /// heading, `[X, Y, ψ]` (car and 4WS: the CoG's; truck: the trailer axle's `x_i,
    /// y_i` and the tractor's heading θ).
    #[must_use]
    pub fn pose_states(self) -> [usize; 3] {
        match self {
            Self::Car | Self::Ws4 => [0, 1, 4],
            Self::TruckTrailer => [0, 1, 2],
        }
    }
}

/// `[vehicle]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// Vehicle kind.
    pub kind: VehicleKind,
    /// Human-readable name.
    pub name: String,
}

/// `[chassis]` (for the truck–trailer: the truck).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Chassis {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Yaw inertia about the CoG, kg·m².
    pub iz_kgm2: f64,
    /// CoG height above ground, m.
    pub cog_height_m: f64,
    /// CoG to front axle, m.
    pub lf_m: f64,
    /// CoG to rear axle, m.
    pub lr_m: f64,
    /// Track width, m.
    pub track_m: f64,
}

/// `[tires]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tires {
    /// Front-axle cornering stiffness, N/rad (car, truck).
    pub front_cornering_stiffness_n_per_rad: Option<f64>,
    /// Rear-axle cornering stiffness, N/rad (car, truck).
    pub rear_cornering_stiffness_n_per_rad: Option<f64>,
    /// Front cornering stiffness per unit load, 1/rad (ws4).
    pub front_cornering_coeff_per_rad: Option<f64>,
    /// Rear cornering stiffness per unit load, 1/rad (ws4).
    pub rear_cornering_coeff_per_rad: Option<f64>,
    /// Tire–road friction coefficient μ (the Magic Formula: the road's factor on its
    /// own `μ_x`, `μ_y`).
    pub friction_coefficient: f64,
    /// The truth plant's tire model (the design models are linear either way).
    #[serde(default, skip_serializing_if = "TireModelName::is_linear")]
    pub model: TireModelName,
    /// Linear model: lateral relaxation length, m (0 or absent: no lag).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateral_relaxation_length_m: Option<f64>,
    /// Linear model: longitudinal relaxation length, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub longitudinal_relaxation_length_m: Option<f64>,
    /// `[tires.magic_formula]`: the coefficients per axle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magic_formula: Option<MagicFormulaTable>,
}

/// `[tires] model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TireModelName {
    /// Linear in the slips on the friction circle.
    #[default]
    Linear,
    /// Pacejka's Magic Formula (MF 5.2).
    MagicFormula,
}

impl TireModelName {
    /// Whether this is the linear model (the default, not written out).
    #[must_use]
    pub fn is_linear(&self) -> bool {
        *self == Self::Linear
    }

    /// `"linear"` or `"magic_formula"`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::MagicFormula => "magic_formula",
        }
    }
}

/// `[tires.magic_formula]`: a `.tir` file and coefficients for every axle, and tables
/// per axle that override them. Once loaded, every axle's table holds its complete set
/// (resolved files are self-contained).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct MagicFormulaTable {
    /// A `.tir` property file for every axle, relative to the vehicle file. Once loaded
    /// its coefficients are in the axle tables and this is empty (resolved files are
    /// self-contained).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tir_file: Option<String>,
    /// Scale each axle's `lambda_Ky` so that its cornering stiffness at the static load
    /// equals the linear file's axle stiffness (per tire): the design model is then
    /// exact at small slip.
    #[serde(default)]
    pub match_cornering_stiffness: bool,
    /// `[tires.magic_formula.front]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front: Option<AxleTire>,
    /// `[tires.magic_formula.rear]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rear: Option<AxleTire>,
    /// `[tires.magic_formula.trailer]` (truck_trailer).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trailer: Option<AxleTire>,
    /// Coefficients for every axle, by book name (moved into the axle tables on load).
    #[serde(flatten)]
    pub coefficients: std::collections::BTreeMap<String, f64>,
}

/// One axle's Magic Formula tire: an optional `.tir` file, then coefficients by the
/// book's names (`p_Cy1 = 1.3`, `lambda_muy = 0.9`) that override the file's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct AxleTire {
    /// A `.tir` file for this axle (instead of the table's), relative to the vehicle file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tir_file: Option<String>,
    /// Where the coefficients came from (set when a file is read).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// The side of the vehicle the data describe, `"left"` (default) or `"right"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tyre_side: Option<String>,
    /// Coefficients by book name.
    #[serde(flatten)]
    pub coefficients: std::collections::BTreeMap<String, f64>,
}

/// The axles a vehicle kind has: `(name, table)`.
#[must_use]
pub fn axle_names(kind: VehicleKind) -> &'static [&'static str] {
    match kind {
        VehicleKind::TruckTrailer => &["front", "rear", "trailer"],
        _ => &["front", "rear"],
    }
}

impl MagicFormulaTable {
    /// The table of axle `name`.
    #[must_use]
    pub fn axle(&self, name: &str) -> Option<&AxleTire> {
        match name {
            "front" => self.front.as_ref(),
            "rear" => self.rear.as_ref(),
            "trailer" => self.trailer.as_ref(),
            _ => None,
        }
    }

    fn axle_mut(&mut self, name: &str) -> &mut Option<AxleTire> {
        match name {
            "front" => &mut self.front,
            "rear" => &mut self.rear,
            _ => &mut self.trailer,
        }
    }
}

impl AxleTire {
    /// The coefficient set: defaults, then this table's values.
    #[must_use]
    pub fn coefficient_set(&self) -> Coefficients {
        let mut c = Coefficients::defaults();
        for (k, v) in &self.coefficients {
            if let Some(slot) = c.by_book_name(k) {
                *slot = *v;
            }
        }
        c
    }

    /// Whether the data describe a right-hand tire.
    #[must_use]
    pub fn right_handed(&self) -> bool {
        self.tyre_side.as_deref() == Some("right")
    }
}

/// `[wheels]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wheels {
    /// Rolling radius, m.
    pub radius_m: f64,
    /// Spin inertia of one wheel, kg·m².
    pub inertia_kgm2: f64,
}

/// `[steering]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Steering {
    /// Front steering angle limit, degrees.
    pub max_steer_deg: f64,
    /// Front steering rate limit, degrees/s.
    pub max_rate_degps: f64,
    /// Rear steering angle limit, degrees (ws4).
    pub max_rear_steer_deg: Option<f64>,
}

/// `[drive]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Drive layout: "fwd", "rwd" or "awd".
    pub layout: String,
    /// Net wheel torque limit, N·m (car).
    pub max_torque_nm: Option<f64>,
    /// Traction force limit per axle, N (ws4).
    pub max_traction_n: Option<f64>,
    /// Speed command limit, m/s (truck).
    pub max_speed_mps: Option<f64>,
    /// Yaw-rate command limit, rad/s (truck).
    pub max_yaw_rate_radps: Option<f64>,
}

/// `[trailer]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trailer {
    /// Hitch point to trailer axle centre, m.
    pub hitch_to_axle_m: f64,
    /// Trailer mass, kg.
    pub mass_kg: f64,
    /// Trailer CoG ahead of its axle, m (the tongue carries `mass · g · this / L_i`).
    #[serde(default = "default_trailer_cog")]
    pub cog_to_axle_m: f64,
    /// Trailer axle cornering stiffness, N/rad (default: the truck's rear axle's).
    pub cornering_stiffness_n_per_rad: Option<f64>,
    /// Trailer CoG height, m (default: the truck's).
    pub cog_height_m: Option<f64>,
}

fn default_trailer_cog() -> f64 {
    0.4
}

/// `[hitch]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hitch {
    /// Hitch point behind the truck's rear axle, m (0: on the axle, as in (8.70)).
    pub offset_m: f64,
}

/// `[aero]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aero {
    /// Drag coefficient `½ρC_dA`, kg/m.
    pub drag_kg_per_m: f64,
}

/// `[suspension]` (optional): the truth plant's suspension and tire vertical properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Suspension {
    /// Wheel mass (rim, tire, hub, brake) per corner, kg; strut and knuckle add 4 kg each.
    pub wheel_mass_kg: f64,
    /// Natural frequency of the sprung mass on one corner's spring, Hz.
    pub natural_frequency_hz: f64,
    /// Damping ratio of that corner.
    pub damping_ratio: f64,
    /// Travel each way from ride height, m.
    pub travel_m: f64,
    /// Tire vertical stiffness, N/m.
    pub tire_vertical_stiffness_n_per_m: f64,
    /// Tire vertical damping, N·s/m.
    pub tire_vertical_damping_ns_per_m: f64,
}

impl Default for Suspension {
    fn default() -> Self {
        Self {
            wheel_mass_kg: 18.0,
            natural_frequency_hz: 1.4,
            damping_ratio: 0.35,
            travel_m: 0.12,
            tire_vertical_stiffness_n_per_m: 250_000.0,
            tire_vertical_damping_ns_per_m: 1_500.0,
        }
    }
}

/// Design-model form as written in files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FormName {
    /// Trigonometric, all input products kept.
    Full,
    /// The chapter's input-affine form.
    Affine,
}

/// How the design model sees the steering, as written in files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SteeringName {
    /// The steer angle is an input (the chapter's models).
    #[default]
    Input,
    /// The steering command and the servo's angle are states, the steering rate the
    /// input ([`crate::model::actuated::ActuatedModel`]).
    Servo,
}

/// `[model]`: how the design model is built from this file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelTable {
    /// Form of the design model the controller and estimator use.
    pub form: FormName,
    /// Speed below which slip angles hold `V_x` at this value, m/s.
    pub min_speed_mps: f64,
    /// Steering as an input, or as servo states with the rate as the input.
    #[serde(default, skip_serializing_if = "SteeringName::is_input")]
    pub steering: SteeringName,
    /// The design's servo time constant, s (`steering = "servo"`; default: the Rapier
    /// plant's, its servo damping over stiffness).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo_time_constant_s: Option<f64>,
    /// `steering = "servo"`: the steering rate's weight in `R` (times `r`).
    #[serde(
        default = "default_steer_rate_weight",
        skip_serializing_if = "is_default_steer_rate_weight"
    )]
    pub steer_rate_weight: f64,
}

fn default_steer_rate_weight() -> f64 {
    1.0
}
#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_default_steer_rate_weight(v: &f64) -> bool {
    *v == default_steer_rate_weight()
}

impl SteeringName {
    #[allow(clippy::trivially_copy_pass_by_ref)]
    fn is_input(&self) -> bool {
        *self == Self::Input
    }
}

/// Which tuning of `[controller]` the H∞ and LQR controllers use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum TuningName {
    /// The fixed weights `q_diag`, `r`, `r_weights`, `rho`.
    #[default]
    Fixed,
    /// The weights of `[[controller.schedule]]`, interpolated in the forward speed.
    Scheduled,
    /// The chapter's own: `Q = I`, `R = r I` with `r = 0.01`, and `rho`.
    Chapter,
}

impl TuningName {
    #[allow(clippy::trivially_copy_pass_by_ref)]
    fn is_fixed(&self) -> bool {
        *self == Self::Fixed
    }

    /// The name as in files and on the command line.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Fixed => "fixed",
            Self::Scheduled => "scheduled",
            Self::Chapter => "chapter",
        }
    }
}

/// One `[[controller.schedule]]` point: the weights at one forward speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SchedulePointTable {
    /// Forward speed of this point, m/s.
    pub speed_mps: f64,
    /// Diagonal of `Q` at this speed.
    pub q_diag: Vec<f64>,
    /// Per-input weights at this speed.
    pub r_weights: Vec<f64>,
    /// ρ at this speed (default: `[controller] rho`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho: Option<f64>,
}

/// `[controller]`: default H∞/LQR tuning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerTable {
    /// Diagonal of `Q`, one per design-model state.
    pub q_diag: Vec<f64>,
    /// Scalar input weight `r`.
    pub r: f64,
    /// Per-input weights (`R = r·diag(w)`).
    pub r_weights: Vec<f64>,
    /// Attenuation level ρ.
    pub rho: f64,
    /// Which tuning the controllers use.
    #[serde(default, skip_serializing_if = "TuningName::is_fixed")]
    pub tuning: TuningName,
    /// Weights by forward speed (`tuning = "scheduled"`), in increasing speed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub schedule: Vec<SchedulePointTable>,
}

/// `[estimator]`: default H∞ Kalman filter tuning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorTable {
    /// Diagonal of the continuous process-noise density, (state unit)²/s.
    pub process_noise_density: Vec<f64>,
    /// Diagonal of the initial covariance, (state unit)².
    pub initial_variance: Vec<f64>,
    /// H∞ parameter θ (0 = EKF).
    pub theta: f64,
    /// `[model] steering = "servo"`: process-noise density of the servo angles, rad²/s
    /// (the commands are exact integrators: none).
    #[serde(
        default = "default_servo_noise",
        skip_serializing_if = "is_default_servo_noise"
    )]
    pub servo_noise_density: f64,
    /// Apply a late reading at its instant of validity (the filter rewinds to it and
    /// predicts forward again); `false`: when it arrives, as if it were current.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub latency_compensation: bool,
    /// The innovation gate of every sensor: a reading whose NIS exceeds the χ²
    /// quantile of this probability is rejected (0: no gate; a world's sensor may set
    /// its own).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub gate_probability: f64,
}

fn yes() -> bool {
    true
}

#[allow(clippy::trivially_copy_pass_by_ref)]
fn is_true(v: &bool) -> bool {
    *v
}

fn default_servo_noise() -> f64 {
    1e-4
}
#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_default_servo_noise(v: &f64) -> bool {
    *v == default_servo_noise()
}

/// `[flatness]`: the flatness controller and its disturbance observer (car, §8.5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatnessTable {
    /// Error poles: `y₁` at `−poles[0]`, a double `y₂` pole at `−poles[1]`, 1/s.
    #[serde(default = "default_flat_poles")]
    pub poles: [f64; 2],
    /// Observer white-noise density on `f̈_a` ((m/s³)²·s) and on `f̈_b` per unit
    /// `(L_f m)² + I_z²`.
    #[serde(default = "default_flat_jerk")]
    pub disturbance_jerk_density: [f64; 2],
    /// Time constant of the low-pass on the `ẏ₂`-level (unmatched) disturbance
    /// estimate that moves the `y₂` reference to hold the yaw rate, s.
    #[serde(default = "default_unmatched_filter")]
    pub unmatched_filter_s: f64,
}

fn default_flat_poles() -> [f64; 2] {
    [2.0, 6.0]
}
fn default_flat_jerk() -> [f64; 2] {
    [1.0, 1e4]
}
fn default_unmatched_filter() -> f64 {
    0.3
}

impl Default for FlatnessTable {
    fn default() -> Self {
        Self {
            poles: default_flat_poles(),
            disturbance_jerk_density: default_flat_jerk(),
            unmatched_filter_s: default_unmatched_filter(),
        }
    }
}

/// A whole vehicle file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// `[vehicle]`.
    pub vehicle: Header,
    /// `[chassis]`.
    pub chassis: Chassis,
    /// `[tires]`.
    pub tires: Tires,
    /// `[wheels]`.
    pub wheels: Wheels,
    /// `[steering]`.
    pub steering: Steering,
    /// `[drive]`.
    pub drive: Drive,
    /// `[trailer]` (truck_trailer only).
    pub trailer: Option<Trailer>,
    /// `[hitch]` (truck_trailer only).
    pub hitch: Option<Hitch>,
    /// `[aero]` (ws4 only).
    pub aero: Option<Aero>,
    /// `[suspension]` (the truth plant's; defaults when absent).
    #[serde(default)]
    pub suspension: Suspension,
    /// `[model]`.
    pub model: ModelTable,
    /// `[controller]`.
    pub controller: ControllerTable,
    /// `[estimator]`.
    pub estimator: EstimatorTable,
    /// `[flatness]` (optional; car).
    #[serde(default)]
    pub flatness: FlatnessTable,
}

impl VehicleSpec {
    /// Loads and validates a vehicle file.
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
        let mut spec: Self = parse(path, text)?;
        spec.read_tir_files(path, text)?;
        let mut check = Check::new(path, text);
        spec.validate(&mut check);
        check.finish()?;
        Ok(spec)
    }

    /// Reads the `.tir` files the Magic Formula tables name (relative to `path`'s
    /// directory) into the axle tables, the table's own coefficients overriding the
    /// file's, and empties the file keys: the spec is then self-contained.
    fn read_tir_files(&mut self, path: &Path, text: &str) -> Result<(), SpecError> {
        let kind = self.vehicle.kind;
        let Some(mf) = self.tires.magic_formula.as_mut() else {
            return Ok(());
        };
        let dir = path.parent().unwrap_or_else(|| Path::new(""));
        // A file that cannot be read is reported at the key that names it.
        let read = |table: &str, file: &str| {
            crate::plant::tire::tir::load(&dir.join(file)).map_err(|e| match e {
                SpecError::Io { file: f, reason } => {
                    let mut c = Check::new(path, text);
                    c.fail(
                        table,
                        "tir_file",
                        format!("{file:?}"),
                        format!("cannot read {}: {reason}", f.display()),
                    );
                    c.finish()
                        .err()
                        .unwrap_or(SpecError::Io { file: f, reason })
                }
                other => other,
            })
        };
        // The common set: the file's, then the table's own.
        let common_file = mf.tir_file.take();
        let mut common = std::collections::BTreeMap::new();
        let mut common_source = None;
        let mut common_side = None;
        if let Some(file) = &common_file {
            let tir = read("tires.magic_formula", file)?;
            common = tir.coefficients;
            common_source = Some(format!("{file} ({})", tir.model));
            common_side = Some(tir.side.as_str().to_owned());
        }
        let inline = std::mem::take(&mut mf.coefficients);
        let has_common = common_file.is_some() || !inline.is_empty();
        if !inline.is_empty() {
            common_source.get_or_insert_with(|| "[tires.magic_formula]".to_owned());
        }
        common.extend(inline);
        for &axle in axle_names(kind) {
            let slot = mf.axle_mut(axle);
            if slot.is_none() && !has_common {
                continue;
            }
            let table = slot.get_or_insert_with(AxleTire::default);
            let mut merged = common.clone();
            let mut source = common_source.clone();
            let mut side = common_side.clone();
            if let Some(file) = table.tir_file.take() {
                let tir = read(&format!("tires.magic_formula.{axle}"), &file)?;
                merged.extend(tir.coefficients);
                source = Some(format!("{file} ({})", tir.model));
                side = Some(tir.side.as_str().to_owned());
            }
            merged.extend(std::mem::take(&mut table.coefficients));
            table.coefficients = merged;
            if table.source.is_none() {
                table.source = source;
            }
            if table.tyre_side.is_none() {
                table.tyre_side = side;
            }
        }
        Ok(())
    }

    /// Number of states and inputs of this kind's base design model (the lengths of
    /// the files' weight lists; `steering = "servo"` adds two states per steer input).
    #[must_use]
    pub fn design_dims(&self) -> (usize, usize) {
        match self.vehicle.kind {
            VehicleKind::Car => (6, 2),
            VehicleKind::TruckTrailer => (4, 2),
            VehicleKind::Ws4 => (6, 3),
        }
    }
}
