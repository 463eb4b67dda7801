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
//! [estimator]   process_noise_density, initial_variance, theta, servo_noise_density
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Check, SpecError, parse, read};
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

    fn validate_magic_formula(&self, c: &mut Check<'_>) {
        let kind = self.vehicle.kind;
        let Some(mf) = &self.tires.magic_formula else {
            if self.tires.model == TireModelName::MagicFormula {
                c.fail(
                    "tires",
                    "model",
                    "\"magic_formula\"",
                    "needs a [tires.magic_formula] table (a tir_file, or coefficients per axle)",
                );
            }
            return;
        };
        if self.tires.model != TireModelName::MagicFormula {
            c.fail(
                "tires",
                "model",
                format!("\"{}\"", self.tires.model.as_str()),
                "[tires.magic_formula] is given: set model = \"magic_formula\" (or remove the table)",
            );
            return;
        }
        if kind != VehicleKind::TruckTrailer && mf.trailer.is_some() {
            c.fail(
                "tires.magic_formula.trailer",
                "",
                "",
                format!("not used by kind = \"{}\"; remove it", kind.as_str()),
            );
            return;
        }
        for &axle in axle_names(kind) {
            let table = format!("tires.magic_formula.{axle}");
            let Some(a) = mf.axle(axle) else {
                c.fail(
                    "tires.magic_formula",
                    "",
                    "",
                    format!("no coefficients for the {axle} axle: give tir_file or [{table}]"),
                );
                return;
            };
            if let Some(side) = &a.tyre_side
                && side != "left"
                && side != "right"
            {
                c.fail(&table, "tyre_side", side, "must be \"left\" or \"right\"");
                return;
            }
            // Reported in the axle's table if it is written, else in the common one.
            let at = |c: &Check<'_>, key: &str| {
                if c.has_key(&table, key)
                    || (c.has_table(&table) && !c.has_key("tires.magic_formula", key))
                {
                    table.clone()
                } else {
                    "tires.magic_formula".to_owned()
                }
            };
            for (k, v) in &a.coefficients {
                let table = at(c, k);
                let Some(info) = COEFFICIENTS.iter().find(|i| i.book == k) else {
                    let hint = COEFFICIENTS
                        .iter()
                        .find(|i| i.book.eq_ignore_ascii_case(k) || i.tir.eq_ignore_ascii_case(k))
                        .map_or(String::new(), |i| format!(" (did you mean {}?)", i.book));
                    c.fail(
                        &table,
                        k,
                        v,
                        format!("unknown Magic Formula coefficient{hint}"),
                    );
                    return;
                };
                let positive = matches!(
                    info.book,
                    "F_z0"
                        | "R_0"
                        | "p_Cx1"
                        | "p_Dx1"
                        | "p_Kx1"
                        | "p_Cy1"
                        | "p_Dy1"
                        | "r_Cx1"
                        | "r_Cy1"
                );
                if !v.is_finite() || (positive && *v <= 0.0) {
                    c.fail(
                        &table,
                        k,
                        v,
                        if positive {
                            "must be a finite number > 0"
                        } else {
                            "must be finite"
                        },
                    );
                    return;
                }
                if info.book.starts_with("lambda_") && *v < 0.0 {
                    c.fail(&table, k, v, "a scaling factor must be >= 0");
                    return;
                }
            }
            if let Some(missing) = COEFFICIENTS
                .iter()
                .find(|i| i.default.is_none() && !a.coefficients.contains_key(i.book))
            {
                let t = at(c, missing.book);
                c.fail(
                    &t,
                    missing.book,
                    "",
                    format!(
                        "required for the {axle} axle: {} (or give a tir_file)",
                        missing.doc.trim_end_matches('.')
                    ),
                );
                return;
            }
            let set = a.coefficient_set();
            let road = crate::plant::tire::Road::NOMINAL;
            let ky = set.cornering_stiffness(set.f_z0, &road);
            if !(ky < 0.0) {
                let t = at(c, "p_Ky1");
                c.fail(
                    &t,
                    "p_Ky1",
                    set.p_ky1,
                    format!(
                        "the cornering stiffness at F_z0 is {ky:.0} N/rad: in the ISO-W convention of .tir files it is negative (p_Ky1 < 0), the force opposing the slip"
                    ),
                );
                return;
            }
        }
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

    #[allow(clippy::too_many_lines)]
    fn validate(&self, c: &mut Check<'_>) {
        let ch = &self.chassis;
        c.range("chassis", "mass_kg", ch.mass_kg);
        c.range("chassis", "iz_kgm2", ch.iz_kgm2);
        c.range("chassis", "cog_height_m", ch.cog_height_m);
        c.range("chassis", "lf_m", ch.lf_m);
        c.range("chassis", "lr_m", ch.lr_m);
        c.range("chassis", "track_m", ch.track_m);
        // The dynamic index k² = I_z / (m l_f l_r) of real vehicles is near 1 (0.8–1.2
        // for cars); outside [0.3, 3] the inertia does not belong to this body.
        let index = ch.iz_kgm2 / (ch.mass_kg * ch.lf_m * ch.lr_m);
        if !c.failed() && !(0.3..=3.0).contains(&index) {
            c.fail(
                "chassis",
                "iz_kgm2",
                ch.iz_kgm2,
                format!(
                    "the dynamic index iz_kgm2 / (mass_kg lf_m lr_m) = {index:.3} must be within [0.3, 3]"
                ),
            );
        }
        c.range(
            "tires",
            "friction_coefficient",
            self.tires.friction_coefficient,
        );
        for (key, v) in [
            (
                "lateral_relaxation_length_m",
                self.tires.lateral_relaxation_length_m,
            ),
            (
                "longitudinal_relaxation_length_m",
                self.tires.longitudinal_relaxation_length_m,
            ),
        ] {
            if let Some(v) = v {
                c.range("tires", key, v);
            }
        }
        self.validate_magic_formula(c);
        c.range("wheels", "radius_m", self.wheels.radius_m);
        c.range("wheels", "inertia_kgm2", self.wheels.inertia_kgm2);
        c.range("steering", "max_steer_deg", self.steering.max_steer_deg);
        c.range("steering", "max_rate_degps", self.steering.max_rate_degps);
        if !["fwd", "rwd", "awd"].contains(&self.drive.layout.as_str()) {
            c.fail(
                "drive",
                "layout",
                format!("{:?}", self.drive.layout),
                "must be one of \"fwd\", \"rwd\", \"awd\"",
            );
        }
        c.range("model", "min_speed_mps", self.model.min_speed_mps);
        let su = &self.suspension;
        for (key, v) in [
            ("wheel_mass_kg", su.wheel_mass_kg),
            ("natural_frequency_hz", su.natural_frequency_hz),
            ("damping_ratio", su.damping_ratio),
            ("travel_m", su.travel_m),
            (
                "tire_vertical_stiffness_n_per_m",
                su.tire_vertical_stiffness_n_per_m,
            ),
            (
                "tire_vertical_damping_ns_per_m",
                su.tire_vertical_damping_ns_per_m,
            ),
        ] {
            c.range("suspension", key, v);
        }
        if 4.0 * (su.wheel_mass_kg + 8.0) >= 0.5 * self.chassis.mass_kg {
            c.fail(
                "suspension",
                "wheel_mass_kg",
                su.wheel_mass_kg,
                "four corners (wheel + 8 kg strut and knuckle) must weigh under half the vehicle",
            );
        }
        let kind = self.vehicle.kind;
        let need = |c: &mut Check<'_>, table: &str, key: &str, v: Option<f64>| match v {
            Some(v) => c.range(table, key, v),
            None => c.fail(
                table,
                key,
                "",
                format!("required for kind = \"{}\"", kind.as_str()),
            ),
        };
        let forbid = |c: &mut Check<'_>, table: &str, key: &str, present: bool| {
            if present {
                c.fail(
                    table,
                    key,
                    "",
                    format!("not used by kind = \"{}\"; remove it", kind.as_str()),
                );
            }
        };
        match kind {
            VehicleKind::Car => {
                need(
                    c,
                    "tires",
                    "front_cornering_stiffness_n_per_rad",
                    self.tires.front_cornering_stiffness_n_per_rad,
                );
                need(
                    c,
                    "tires",
                    "rear_cornering_stiffness_n_per_rad",
                    self.tires.rear_cornering_stiffness_n_per_rad,
                );
                need(c, "drive", "max_torque_nm", self.drive.max_torque_nm);
                forbid(c, "trailer", "", self.trailer.is_some());
                forbid(c, "aero", "", self.aero.is_some());
            }
            VehicleKind::Ws4 => {
                need(
                    c,
                    "tires",
                    "front_cornering_coeff_per_rad",
                    self.tires.front_cornering_coeff_per_rad,
                );
                need(
                    c,
                    "tires",
                    "rear_cornering_coeff_per_rad",
                    self.tires.rear_cornering_coeff_per_rad,
                );
                need(c, "drive", "max_traction_n", self.drive.max_traction_n);
                need(
                    c,
                    "steering",
                    "max_rear_steer_deg",
                    self.steering.max_rear_steer_deg,
                );
                match &self.aero {
                    Some(a) => c.range("aero", "drag_kg_per_m", a.drag_kg_per_m),
                    None => c.fail(
                        "vehicle",
                        "kind",
                        "",
                        "needs an [aero] table (drag_kg_per_m)",
                    ),
                }
                forbid(c, "trailer", "", self.trailer.is_some());
            }
            VehicleKind::TruckTrailer => {
                need(
                    c,
                    "tires",
                    "front_cornering_stiffness_n_per_rad",
                    self.tires.front_cornering_stiffness_n_per_rad,
                );
                need(
                    c,
                    "tires",
                    "rear_cornering_stiffness_n_per_rad",
                    self.tires.rear_cornering_stiffness_n_per_rad,
                );
                need(c, "drive", "max_speed_mps", self.drive.max_speed_mps);
                need(
                    c,
                    "drive",
                    "max_yaw_rate_radps",
                    self.drive.max_yaw_rate_radps,
                );
                match &self.trailer {
                    Some(t) => {
                        c.range("trailer", "hitch_to_axle_m", t.hitch_to_axle_m);
                        c.range("trailer", "mass_kg", t.mass_kg);
                        c.range("trailer", "cog_to_axle_m", t.cog_to_axle_m);
                        if t.cog_to_axle_m > 0.9 * t.hitch_to_axle_m {
                            c.fail(
                                "trailer",
                                "cog_to_axle_m",
                                t.cog_to_axle_m,
                                format!(
                                    "must be within [0, {}] (0.9 hitch_to_axle_m)",
                                    0.9 * t.hitch_to_axle_m
                                ),
                            );
                        }
                        if let Some(v) = t.cornering_stiffness_n_per_rad {
                            c.range("trailer", "cornering_stiffness_n_per_rad", v);
                        }
                        if let Some(v) = t.cog_height_m {
                            c.range("trailer", "cog_height_m", v);
                        }
                    }
                    None => c.fail(
                        "vehicle",
                        "kind",
                        "",
                        "needs a [trailer] table (hitch_to_axle_m, mass_kg)",
                    ),
                }
                if let Some(h) = &self.hitch {
                    c.range("hitch", "offset_m", h.offset_m);
                }
                forbid(c, "aero", "", self.aero.is_some());
            }
        }
        let (n, m) = self.design_dims();
        let ctl = &self.controller;
        c.range_list("controller", "q_diag", &ctl.q_diag, Some(n));
        c.range("controller", "r", ctl.r);
        c.range_list("controller", "r_weights", &ctl.r_weights, Some(m));
        c.range("controller", "rho", ctl.rho);
        let mut last = f64::NEG_INFINITY;
        for (i, p) in ctl.schedule.iter().enumerate() {
            let t = format!("controller.schedule[{i}]");
            c.range(&t, "speed_mps", p.speed_mps);
            if p.speed_mps <= last {
                c.fail(
                    &t,
                    "speed_mps",
                    p.speed_mps,
                    "must increase from point to point",
                );
            }
            last = p.speed_mps;
            c.range_list(&t, "q_diag", &p.q_diag, Some(n));
            c.range_list(&t, "r_weights", &p.r_weights, Some(m));
            if let Some(rho) = p.rho {
                c.range(&t, "rho", rho);
            }
        }
        if ctl.tuning == TuningName::Scheduled {
            if self.vehicle.kind == VehicleKind::TruckTrailer {
                c.fail(
                    "controller",
                    "tuning",
                    "\"scheduled\"",
                    "the truck's design model has no forward speed to schedule on",
                );
            } else if ctl.schedule.is_empty() {
                c.fail(
                    "controller",
                    "tuning",
                    "\"scheduled\"",
                    "needs [[controller.schedule]] points (speed_mps, q_diag, r_weights)",
                );
            }
        }
        if self.model.steering == SteeringName::Servo
            && self.vehicle.kind == VehicleKind::TruckTrailer
        {
            c.fail(
                "model",
                "steering",
                "\"servo\"",
                "the truck's design inputs are speed and yaw rate; it has no steering servo",
            );
        }
        if let Some(tau) = self.model.servo_time_constant_s {
            c.range("model", "servo_time_constant_s", tau);
        }
        c.range("model", "steer_rate_weight", self.model.steer_rate_weight);
        let est = &self.estimator;
        c.range_list(
            "estimator",
            "process_noise_density",
            &est.process_noise_density,
            Some(n),
        );
        c.range_list(
            "estimator",
            "initial_variance",
            &est.initial_variance,
            Some(n),
        );
        c.range("estimator", "theta", est.theta);
        c.range("estimator", "servo_noise_density", est.servo_noise_density);
        let fl = &self.flatness;
        c.range_list("flatness", "poles", &fl.poles, None);
        c.range_list(
            "flatness",
            "disturbance_jerk_density",
            &fl.disturbance_jerk_density,
            None,
        );
        c.range("flatness", "unmatched_filter_s", fl.unmatched_filter_s);
    }

    /// The design-model form.
    #[must_use]
    pub fn form(&self) -> ModelForm {
        match self.model.form {
            FormName::Full => ModelForm::Full,
            FormName::Affine => ModelForm::Affine,
        }
    }

    /// Car parameters (kind = car; for other kinds the tire stiffness fields are 0).
    #[must_use]
    pub fn car_params(&self) -> CarParams {
        CarParams {
            mass_kg: self.chassis.mass_kg,
            iz_kgm2: self.chassis.iz_kgm2,
            lf_m: self.chassis.lf_m,
            lr_m: self.chassis.lr_m,
            wheel_radius_m: self.wheels.radius_m,
            cf_n_per_rad: self
                .tires
                .front_cornering_stiffness_n_per_rad
                .unwrap_or(0.0),
            cr_n_per_rad: self.tires.rear_cornering_stiffness_n_per_rad.unwrap_or(0.0),
            min_speed_mps: self.model.min_speed_mps,
        }
    }

    /// 4WS parameters.
    #[must_use]
    pub fn ws4_params(&self) -> Ws4Params {
        Ws4Params {
            mass_kg: self.chassis.mass_kg,
            iz_kgm2: self.chassis.iz_kgm2,
            lf_m: self.chassis.lf_m,
            lr_m: self.chassis.lr_m,
            cf_per_rad: self.tires.front_cornering_coeff_per_rad.unwrap_or(0.0),
            cr_per_rad: self.tires.rear_cornering_coeff_per_rad.unwrap_or(0.0),
            drag_kg_per_m: self.aero.as_ref().map_or(0.0, |a| a.drag_kg_per_m),
            min_speed_mps: self.model.min_speed_mps,
        }
    }

    /// Truck–trailer parameters.
    #[must_use]
    pub fn truck_params(&self) -> TruckTrailerParams {
        TruckTrailerParams {
            truck_wheelbase_m: self.chassis.lf_m + self.chassis.lr_m,
            hitch_to_axle_m: self.trailer.as_ref().map_or(1.0, |t| t.hitch_to_axle_m),
        }
    }

    /// The design's servo time constant when `[model] steering = "servo"`, s.
    #[must_use]
    pub fn steering_servo_s(&self) -> Option<f64> {
        (self.model.steering == SteeringName::Servo).then(|| {
            self.model.servo_time_constant_s.unwrap_or(
                crate::plant::rapier::assembly::STEER_DAMPING
                    / crate::plant::rapier::assembly::STEER_STIFFNESS,
            )
        })
    }

    /// The design inputs that are steering angles (car: δ; 4WS: δ_f, δ_r).
    #[must_use]
    pub fn steer_inputs(&self) -> &'static [usize] {
        match self.vehicle.kind {
            VehicleKind::Car => &[1],
            VehicleKind::Ws4 => &[1, 2],
            VehicleKind::TruckTrailer => &[],
        }
    }

    /// The controller tuning `[controller] tuning` names: the fixed weights, the
    /// speed schedule, or the chapter's `Q = I`, `R = 0.01 I`. With
    /// `[model] steering = "servo"` the weights are the actuator-aware model's: per
    /// steering channel `Q` gains 0 on the command `δ_c` and `r·w_δ` on the servo angle
    /// `δ` (the input form's steering cost, moved to the state), the rate `ν` takes
    /// `w_δ`'s place in `R` with weight `steer_rate_weight`, and the disturbance input
    /// `L` has no channel on the commands (they are the controller's own integrators).
    #[must_use]
    pub fn tuning(&self) -> HinfTuning {
        let c = &self.controller;
        let (n, m) = self.design_dims();
        let mut t = match c.tuning {
            TuningName::Fixed | TuningName::Scheduled => {
                HinfTuning::new(c.q_diag.clone(), c.r, c.r_weights.clone(), c.rho)
            }
            TuningName::Chapter => HinfTuning::new(vec![1.0; n], 0.01, vec![1.0; m], c.rho),
        };
        if c.tuning == TuningName::Scheduled && !c.schedule.is_empty() {
            let schedule = Schedule {
                speed_state: 2,
                points: c
                    .schedule
                    .iter()
                    .map(|p| SchedulePoint {
                        speed_mps: p.speed_mps,
                        q_diag: p.q_diag.clone(),
                        r_weights: p.r_weights.clone(),
                        rho: p.rho.unwrap_or(c.rho),
                    })
                    .collect(),
            };
            // The fixed weights in force before the first step: the schedule's lowest.
            (t.q_diag, t.r_weights, t.rho) = schedule.at(0.0);
            t.schedule = Some(schedule);
        }
        if self.steering_servo_s().is_some() {
            let channels = self.steer_inputs();
            let rate_w = self.model.steer_rate_weight;
            let r = t.r;
            let augment = |q: &mut Vec<f64>, w: &mut Vec<f64>| {
                if w.is_empty() {
                    *w = vec![1.0; m];
                }
                for &ch in channels {
                    q.extend([0.0, r * w[ch]]);
                    w[ch] = rate_w;
                }
            };
            augment(&mut t.q_diag, &mut t.r_weights);
            // The commands are the controller's own integrators: no disturbance enters
            // them (L has no column there); the servo angles keep theirs.
            let mut l = vec![1.0; n];
            for _ in channels {
                l.extend([0.0, 1.0]);
            }
            t.disturbance_input = DisturbanceInput::Diagonal(l);
            if let Some(s) = &mut t.schedule {
                for p in &mut s.points {
                    augment(&mut p.q_diag, &mut p.r_weights);
                }
            }
        }
        t
    }

    /// Box limits of the design model's inputs: the actuators' (with
    /// `steering = "servo"`, the steering-rate limit on each rate input).
    #[must_use]
    pub fn input_limits(&self) -> InputLimits {
        let mut lim = self.base_input_limits();
        if self.steering_servo_s().is_some() {
            for (&ch, rate) in self.steer_inputs().iter().zip(self.steer_rate_limits()) {
                lim.lower[ch] = -rate;
                lim.upper[ch] = rate;
            }
        }
        lim
    }

    /// The steering-rate limit of each steering input, rad/s.
    fn steer_rate_limits(&self) -> Vec<f64> {
        let rate = self.steering.max_rate_degps.to_radians();
        vec![rate; self.steer_inputs().len()]
    }

    /// Actuator limits of the base model's inputs (the steer angles' box; what the
    /// geometric baselines saturate against).
    #[must_use]
    pub fn base_input_limits(&self) -> InputLimits {
        let steer = self.steering.max_steer_deg.to_radians();
        match self.vehicle.kind {
            VehicleKind::Car => {
                InputLimits::symmetric(&[self.drive.max_torque_nm.unwrap_or(0.0), steer])
            }
            VehicleKind::Ws4 => InputLimits::symmetric(&[
                self.drive.max_traction_n.unwrap_or(0.0),
                steer,
                self.steering.max_rear_steer_deg.unwrap_or(0.0).to_radians(),
            ]),
            VehicleKind::TruckTrailer => {
                let v = self.drive.max_speed_mps.unwrap_or(0.0);
                let w = self.drive.max_yaw_rate_radps.unwrap_or(0.0);
                InputLimits {
                    lower: nalgebra::DVector::from_column_slice(&[-v, -w]),
                    upper: nalgebra::DVector::from_column_slice(&[v, w]),
                }
            }
        }
    }

    /// Steering-rate limits per design input, units/s (`None` for non-steering inputs).
    #[must_use]
    pub fn rate_limits(&self) -> Vec<Option<f64>> {
        let rate = self.steering.max_rate_degps.to_radians();
        if self.steering_servo_s().is_some() {
            // The rates are the inputs: their box is the limit.
            return vec![None; self.design_dims().1];
        }
        match self.vehicle.kind {
            VehicleKind::Car => vec![None, Some(rate)],
            VehicleKind::Ws4 => vec![None, Some(rate), Some(rate)],
            VehicleKind::TruckTrailer => vec![None, None],
        }
    }

    /// Default filter configuration.
    #[must_use]
    pub fn filter_config(&self) -> FilterConfig {
        let e = &self.estimator;
        let (mut noise, mut var) = (e.process_noise_density.clone(), e.initial_variance.clone());
        if self.steering_servo_s().is_some() {
            // Per channel: the command is the integral of the applied rate (exact); the
            // servo angle follows it with the servo's lag and this noise.
            for _ in self.steer_inputs() {
                noise.extend([0.0, e.servo_noise_density]);
                var.extend([1e-12, 1e-6]);
            }
        }
        FilterConfig::diagonal(&noise, &var, e.theta)
    }
}
