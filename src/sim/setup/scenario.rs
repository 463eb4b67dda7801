//! A resolved scenario: vehicle and world files plus the run's choices, and the blocks
//! built from them (design and truth models, reference, initial states).

use std::path::{Path, PathBuf};

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::control::InputLimits;
use crate::control::hinf::{ControlLaw, HinfTuning};
use crate::estimate::fusion::FusionConfig;
use crate::estimate::hinf_kf::FilterConfig;
use crate::model::ModelForm;
use crate::model::any::AnyModel;
use crate::model::car::{CarModel, CarParams};
use crate::model::truck_trailer::{TrailerAxleModel, TruckTrailerModel};
use crate::model::velocity3::Velocity3Model;
use crate::model::ws4::Ws4Model;
use crate::reference::flat::{self, FlatSetpoints};
use crate::reference::{self, Reference};
use crate::road::{FrictionOverride, Leg, RoadTrack, TrackError};
use crate::sensors::Coordinates;
use crate::spec::SpecError;
use crate::spec::overrides::Override;
use crate::spec::params::FileKind;
use crate::spec::vehicle::{VehicleKind, VehicleSpec};
use crate::spec::world::WorldSpec;

/// Which controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerChoice {
    /// Nonlinear H∞ with feed-forward `u = u_d − K e`.
    Hinf,
    /// The chapter's literal law `u = −K e` (no feed-forward).
    HinfLiteral,
    /// LQR: the same block with ρ = ∞.
    Lqr,
    /// Flatness-based velocity control (§8.5; worlds with `path = "velocity"`, car).
    Flatness,
    /// Baseline: pure pursuit lateral control with a speed loop (`control::geometric`).
    PurePursuit,
    /// Baseline: Stanley lateral control with a speed loop (`control::geometric`).
    Stanley,
}

/// Which estimator runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum EstimatorChoice {
    /// H∞ Kalman filter with the vehicle file's θ.
    HinfKf,
    /// The same filter with θ = 0 (the EKF; equal to the textbook EKF to 1e-15).
    Ekf,
    /// Perfect state feedback (the estimator is bypassed; for diagnosis only).
    Truth,
    /// The derivative-free Kalman filter disturbance observer (with `flatness`).
    Dfkf,
}

/// Which truth plant runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PlantChoice {
    /// The design model (full form, the file's parameters) integrated by RK4.
    Model,
    /// The Rapier multibody plant (the default).
    Rapier,
}

impl ControllerChoice {
    /// Name in outputs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Hinf => "hinf",
            Self::HinfLiteral => "hinf-literal",
            Self::Lqr => "lqr",
            Self::Flatness => "flatness",
            Self::PurePursuit => "pure-pursuit",
            Self::Stanley => "stanley",
        }
    }
}

impl EstimatorChoice {
    /// Name in outputs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::HinfKf => "hinf-kf",
            Self::Ekf => "ekf",
            Self::Truth => "truth",
            Self::Dfkf => "dfkf",
        }
    }
}

impl PlantChoice {
    /// Name in outputs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Model => "model",
            Self::Rapier => "rapier",
        }
    }
}

/// The run's choices besides the files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Choices {
    /// Controller.
    pub controller: ControllerChoice,
    /// Estimator.
    pub estimator: EstimatorChoice,
    /// Plant.
    pub plant: PlantChoice,
    /// Seed of every random stream (the world's unless overridden).
    pub seed: u64,
    /// Flatness control: subtract the observer's disturbance estimate (`--compensate`).
    #[serde(default = "yes")]
    pub compensate: bool,
    /// An external controller: the shell command of `--controller exec:CMD` (it
    /// replaces the built-in controller; see `control::exec`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_exec: Option<String>,
    /// A controller registered by name (`sim::registry`; `lib:NAME` in sweep files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_lib: Option<String>,
    /// An external estimator: the shell command of `--estimator exec:CMD`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator_exec: Option<String>,
    /// Per-step answer timeout of an external controller or estimator, s.
    #[serde(default = "default_exec_timeout")]
    pub exec_timeout_s: f64,
}

fn default_exec_timeout() -> f64 {
    10.0
}

fn yes() -> bool {
    true
}

/// Everything a run needs, fully resolved (this is what `scenario.resolved.toml` holds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The run's choices.
    pub run: Choices,
    /// Where the vehicle came from (informational).
    pub vehicle_file: String,
    /// Where the world came from (informational).
    pub world_file: String,
    /// The vehicle, as loaded.
    pub vehicle: VehicleSpec,
    /// The world, as loaded.
    pub world: WorldSpec,
    /// A road world's map and route, read from `[road] opendrive` (not in the resolved
    /// file: the world names it).
    #[serde(skip)]
    pub road: Option<std::sync::Arc<RoadTrack>>,
    /// A road world's `duration_s` as the file asked, when the route ended before it
    /// and the run was shortened to the route ([`Scenario::fit_road_duration`]).
    #[serde(skip)]
    pub road_duration_asked_s: Option<f64>,
}

/// Why a scenario could not be resolved.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ScenarioError {
    /// A file is bad.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// A choice is not available.
    #[error("{0}")]
    Unavailable(String),
}

impl Scenario {
    /// Loads a world and its vehicle (`vehicle` overrides the world's default, which is
    /// looked up as `vehicles/<stem>.toml` next to the world's `worlds/` directory, or in
    /// `./vehicles/`). Both arguments are paths or names ([`crate::spec::resolve`]).
    ///
    /// # Errors
    /// [`ScenarioError`].
    pub fn load(
        world_path: &Path,
        vehicle: Option<&Path>,
        controller: ControllerChoice,
        estimator: EstimatorChoice,
        plant: PlantChoice,
        seed: Option<u64>,
    ) -> Result<Self, ScenarioError> {
        Self::load_with(
            world_path,
            vehicle,
            controller,
            estimator,
            plant,
            seed,
            &Overrides::default(),
        )
    }

    /// [`Scenario::load`] with `overrides` applied to the world and vehicle files'
    /// text before they are parsed and validated exactly like the files (a bad value
    /// is the file's located error, at the edited line).
    ///
    /// # Errors
    /// [`ScenarioError`].
    pub fn load_with(
        world_path: &Path,
        vehicle: Option<&Path>,
        controller: ControllerChoice,
        estimator: EstimatorChoice,
        plant: PlantChoice,
        seed: Option<u64>,
        overrides: &Overrides,
    ) -> Result<Self, ScenarioError> {
        let edited = |path: &Path, list: &[Override]| -> Result<String, ScenarioError> {
            let text = crate::spec::read(path)?;
            Ok(crate::spec::overrides::apply(path, &text, list)?)
        };
        let world_path = &crate::spec::resolve(FileKind::World, world_path)?;
        let world = WorldSpec::from_text(world_path, &edited(world_path, &overrides.world)?)?;
        let vehicle_path = match vehicle {
            Some(p) => crate::spec::resolve(FileKind::Vehicle, p)?,
            None => {
                let p = default_vehicle_path(world_path, &world.world.vehicle);
                if !p.is_file() {
                    // A name the world gives: the error is the world file's, at its line.
                    let text = crate::spec::read(world_path)?;
                    let dir = p.parent().unwrap_or_else(|| Path::new("vehicles"));
                    let mut c = crate::spec::Check::new(world_path, &text);
                    c.fail(
                        "world",
                        "vehicle",
                        &world.world.vehicle,
                        format!(
                            "no vehicle file {} (available in {}/: {})",
                            p.display(),
                            dir.display(),
                            crate::spec::names_in(dir).join(", ")
                        ),
                    );
                    c.finish()?;
                }
                p
            }
        };
        let mut vehicle_spec =
            VehicleSpec::from_text(&vehicle_path, &edited(&vehicle_path, &overrides.vehicle)?)?;
        world.estimator.apply_to(
            world_path,
            vehicle_spec.design_dims().0,
            &mut vehicle_spec.estimator,
        )?;
        world.check_vehicle(world_path, vehicle_spec.vehicle.kind)?;
        if world.plant.process_noise_scale > 0.0 {
            let why = if plant == PlantChoice::Rapier {
                Some(
                    "drives the design-model plant (--plant model); the Rapier plant's errors are its physics",
                )
            } else if vehicle_spec.vehicle.kind == crate::spec::vehicle::VehicleKind::TruckTrailer {
                Some(
                    "is for the car and the 4WS vehicle, whose plant and design states are the same",
                )
            } else {
                None
            };
            if let Some(why) = why {
                let text = crate::spec::read(world_path)?;
                let mut c = crate::spec::Check::new(world_path, &text);
                c.fail(
                    "plant",
                    "process_noise_scale",
                    world.plant.process_noise_scale,
                    why,
                );
                c.finish()?;
            }
        }
        let seed = seed.unwrap_or(world.world.seed);
        let velocity = world.reference.path == crate::spec::world::PathKind::Velocity;
        let flatness = controller == ControllerChoice::Flatness;
        if flatness != (estimator == EstimatorChoice::Dfkf) {
            return Err(ScenarioError::Unavailable(
                "--controller flatness runs with --estimator dfkf (and dfkf only with flatness)"
                    .to_owned(),
            ));
        }
        if flatness && !velocity {
            return Err(ScenarioError::Unavailable(format!(
                "--controller flatness needs velocity setpoints: {} has path = \"{}\", not \"velocity\"",
                world_path.display(),
                world.reference.path.as_str()
            )));
        }
        let mut scenario = Self {
            run: Choices {
                controller,
                estimator,
                plant,
                seed,
                compensate: true,
                controller_exec: None,
                controller_lib: None,
                estimator_exec: None,
                exec_timeout_s: default_exec_timeout(),
            },
            road: load_road(world_path, &world)?,
            road_duration_asked_s: None,
            vehicle_file: vehicle_path.display().to_string(),
            world_file: world_path.display().to_string(),
            vehicle: vehicle_spec,
            world,
        };
        scenario.fit_road_duration();
        Ok(scenario)
    }

    /// Reads a road world's map again (a scenario read back from its resolved file,
    /// which names the map but does not hold it) and fits its duration.
    ///
    /// # Errors
    /// As [`Scenario::load`] for the `[road]` table.
    pub fn attach_road(&mut self) -> Result<(), ScenarioError> {
        self.road = load_road(Path::new(&self.world_file), &self.world)?;
        self.fit_road_duration();
        Ok(())
    }

    /// A road world's run ends where its route does: a `duration_s` longer than the
    /// route takes from `start_m` at its speed profile (less 50 ms, on the control
    /// grid) is shortened to it, and [`Scenario::warnings`] says so. Called at load and
    /// again after a sweep's parameters change the speeds.
    pub fn fit_road_duration(&mut self) {
        let (Some(track), Some(spec)) = (&self.road, &self.world.road) else {
            return;
        };
        let profile = reference::road::speed_profile(track, &self.world.reference, spec);
        let needed = reference::road::time_to_end(track, &profile, spec.start_m);
        let dt = 1.0 / self.world.rates.control_hz;
        let fit = ((needed - 0.05) / dt).floor().max(1.0) * dt;
        let asked = self
            .road_duration_asked_s
            .unwrap_or(self.world.world.duration_s);
        if asked > fit {
            self.road_duration_asked_s = Some(asked);
            self.world.world.duration_s = fit;
        } else {
            self.road_duration_asked_s = None;
            self.world.world.duration_s = asked;
        }
    }

    /// The controller tuning for the chosen controller.
    #[must_use]
    pub fn tuning(&self) -> HinfTuning {
        let mut t = self.vehicle.tuning();
        match self.run.controller {
            ControllerChoice::Hinf => {}
            ControllerChoice::HinfLiteral => t.law = ControlLaw::Literal,
            ControllerChoice::Lqr => t = t.lqr(),
            ControllerChoice::Flatness
            | ControllerChoice::PurePursuit
            | ControllerChoice::Stanley => {}
        }
        t
    }

    /// The filter configuration for the chosen estimator.
    #[must_use]
    pub fn filter_config(&self) -> FilterConfig {
        let mut c = self.vehicle.filter_config();
        if self.run.estimator == EstimatorChoice::Ekf {
            c.theta = 0.0;
        }
        c
    }

    /// How the H∞ KF block fuses the world's sensors: the vehicle's latency
    /// compensation, a history as long as the largest delay (plus two control
    /// periods; none without latency), and each sensor's gate (its own, else the
    /// vehicle's).
    #[must_use]
    pub fn fusion_config(&self) -> FusionConfig {
        let w = &self.world;
        let e = &self.vehicle.estimator;
        let delay = w
            .sensors
            .iter()
            .map(|s| s.latency_s + s.latency_jitter_s)
            .fold(0.0, f64::max);
        FusionConfig {
            latency_compensation: e.latency_compensation,
            history_s: if delay > 0.0 {
                delay + 2.0 / w.rates.control_hz
            } else {
                0.0
            },
            gates: w
                .sensors
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    (
                        format!("sensors[{i}]:{}", s.kind.as_str()),
                        s.gate_probability.unwrap_or(e.gate_probability),
                    )
                })
                .collect(),
        }
    }

    /// The car's design parameters: the vehicle file's times the world's mismatch.
    #[must_use]
    pub fn design_car_params(&self) -> CarParams {
        let m = &self.world.mismatch;
        let mut p = self.vehicle.car_params();
        p.iz_kgm2 *= m.iz_scale;
        p.mass_kg *= m.mass_scale;
        p.cf_n_per_rad *= m.cf_scale;
        p.cr_n_per_rad *= m.cr_scale;
        p
    }

    /// Input limits of the design model's inputs.
    #[must_use]
    pub fn limits(&self) -> InputLimits {
        self.vehicle.input_limits()
    }

    /// The design model and reference with `[model] steering = "servo"`: the
    /// actuator-aware model over `base` and its reference
    /// ([`reference::with_servo`]); else `base` and `reference` as they are.
    fn steering_design(&self, base: AnyModel, reference: Reference) -> (AnyModel, Reference) {
        match base.with_servo(self.vehicle.steering_servo_s()) {
            AnyModel::Actuated(m) => (AnyModel::Actuated(m), reference::with_servo(&reference, &m)),
            other => (other, reference),
        }
    }
}

/// `vehicles/<stem>.toml` beside the world's directory, else under the current directory.
impl Scenario {
    /// Values that are legal but make the run meaningless or less than it seems: the
    /// CLI prints them on stderr and `summary.json` lists them.
    #[must_use]
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(asked) = self.road_duration_asked_s {
            out.push(format!(
                "{}: world.duration_s = {asked} is longer than the route takes at its speed \
                 profile: the run ends with the route, at {:.2} s",
                self.world_file, self.world.world.duration_s
            ));
        }
        let est = &self.vehicle.estimator;
        if self.run.estimator == EstimatorChoice::HinfKf && est.theta > 0.0 {
            // The filter needs P⁻¹ − θ I + CᵀR⁻¹C ≻ 0; at P₀, without the measurements'
            // information, that is θ < 1 / λ_max(P₀).
            let p_max = est.initial_variance.iter().copied().fold(0.0_f64, f64::max);
            let bound = 1.0 / p_max;
            if est.theta >= bound {
                out.push(format!(
                    "{}: estimator.theta = {} is at or above the H-inf filter's bound at the \
                     initial covariance, 1/max(initial_variance) = {}: updates where \
                     P^-1 - theta I + C^T R^-1 C is not positive definite fall back to \
                     theta = 0 (the EKF; counted in theta_bound_violations)",
                    self.vehicle_file,
                    est.theta,
                    crate::spec::params::show(bound)
                ));
            }
        }
        if self.run.plant == PlantChoice::Rapier {
            // The tire's vertical (wheel-hop) mode is integrated explicitly: below ten
            // steps per period its forces are not resolved.
            let su = &self.vehicle.suspension;
            let unsprung = su.wheel_mass_kg + 8.0;
            let hop_hz =
                (su.tire_vertical_stiffness_n_per_m / unsprung).sqrt() / std::f64::consts::TAU;
            if self.world.rates.physics_hz < 10.0 * hop_hz {
                out.push(format!(
                    "{}: rates.physics_hz = {} is below 10x the tire's wheel-hop frequency \
                     ({:.1} Hz from tire_vertical_stiffness_n_per_m and the unsprung mass): \
                     the Rapier plant's tire loads are not resolved",
                    self.world_file, self.world.rates.physics_hz, hop_hz
                ));
            }
        }
        out
    }
}

/// The map of a road world: `[road] opendrive` relative to the directory that holds
/// the world's `worlds/` (else to the working directory), or absolute.
#[must_use]
pub fn road_file(world_path: &Path, name: &str) -> PathBuf {
    let given = Path::new(name);
    if given.is_absolute() {
        return given.to_path_buf();
    }
    if let Some(root) = world_path.parent().and_then(Path::parent) {
        let candidate = root.join(given);
        if candidate.exists() {
            return candidate;
        }
    }
    given.to_path_buf()
}

/// Reads a road world's map and builds its route; the errors are the world file's, at
/// `road.opendrive` (the map's own located message inside) or `road.route`, and a
/// duration longer than the route takes at its speed profile is refused.
fn load_road(
    world_path: &Path,
    world: &WorldSpec,
) -> Result<Option<std::sync::Arc<RoadTrack>>, ScenarioError> {
    let Some(spec) = &world.road else {
        return Ok(None);
    };
    let fail = |key: &str, value: String, message: String| -> ScenarioError {
        let text = crate::spec::read(world_path).unwrap_or_default();
        let mut c = crate::spec::Check::new(world_path, &text);
        c.fail("road", key, value, message);
        match c.finish() {
            Err(e) => ScenarioError::Spec(e),
            Ok(()) => ScenarioError::Unavailable("road".to_owned()),
        }
    };
    let file = road_file(world_path, &spec.opendrive);
    let legs: Vec<Leg> = spec
        .route
        .iter()
        .map(|l| Leg {
            road: l.road.clone(),
            lane: l.lane,
        })
        .collect();
    let friction = spec
        .friction
        .iter()
        .map(|f| FrictionOverride {
            road: f.road.clone(),
            lane: f.lane,
            friction_coefficient: f.friction_coefficient,
        })
        .collect();
    let track = RoadTrack::load(&file, legs, friction).map_err(|e| match e {
        TrackError::Map(m) => fail(
            "opendrive",
            format!("{:?}", spec.opendrive),
            format!("the map: {m}"),
        ),
        TrackError::Route(r) => fail("route", String::new(), r.to_string()),
    })?;
    for (i, f) in spec.friction.iter().enumerate() {
        let known = track.network.roads.get(&f.road).is_some_and(|r| {
            f.lane.is_none_or(|l| {
                r.lane_sections
                    .iter()
                    .any(|s| s.lanes.iter().any(|x| x.id == l))
            })
        });
        if !known {
            return Err(fail(
                &format!("friction[{i}].road"),
                format!("{:?}", f.road),
                format!(
                    "the map has no road {:?}{}",
                    f.road,
                    f.lane
                        .map(|l| format!(" with lane {l}"))
                        .unwrap_or_default()
                ),
            ));
        }
    }
    let length = track.route.length();
    if spec.start_m >= length {
        return Err(fail(
            "start_m",
            spec.start_m.to_string(),
            format!("must be before the route's end ({length:.1} m)"),
        ));
    }
    Ok(Some(std::sync::Arc::new(track)))
}

fn default_vehicle_path(world_path: &Path, stem: &str) -> PathBuf {
    let file = format!("{stem}.toml");
    if let Some(root) = world_path.parent().and_then(Path::parent) {
        let candidate = root.join("vehicles").join(&file);
        if candidate.exists() {
            return candidate;
        }
    }
    PathBuf::from("vehicles").join(file)
}

/// The path reference of a `velocity` world for the car: the design model under the
/// flatness law (no disturbance) along the flat reference of the setpoints.
fn velocity_reference(
    s: &Scenario,
    design: &CarModel,
    x0: &DVector<f64>,
    dt: f64,
    steps: usize,
    sub: usize,
) -> Reference {
    use crate::control::flatness::{FlatnessController, FlatnessGains};
    use crate::model::velocity3::Velocity3Model;
    let v3 = Velocity3Model::new(design.params, ModelForm::Affine);
    let flat = crate::reference::flat::build(&s.world.reference, &v3, dt, steps).ok();
    let poles = s.vehicle.flatness.poles;
    let ctl = FlatnessController::new(
        v3,
        FlatnessGains::from_poles(poles[0], poles[1]),
        Some(s.limits()),
    );
    let mut x = x0.clone();
    if let Some(first) = flat.as_ref().and_then(|f| f.states.first()) {
        x[2] = first[0];
        x[3] = first[1];
        x[5] = first[2];
    }
    let mut xs = Vec::with_capacity(steps + 1);
    let mut us = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let vel = DVector::from_column_slice(&[x[2], x[3], x[5]]);
        let fr = flat
            .as_ref()
            .and_then(|f| f.flat.get(k).copied())
            .unwrap_or_default();
        let u = ctl
            .step(&vel, None, &fr, [0.0, 0.0])
            .map_or_else(|_| DVector::zeros(2), |st| st.u);
        xs.push(x.clone());
        if k < steps {
            x = crate::math::integrate::rk4(design, &x, &u, dt, sub);
        }
        us.push(u);
    }
    Reference {
        dt_s: dt,
        x: xs,
        u: us,
    }
}

/// Edits of the world and vehicle files ([`crate::spec::overrides`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Overrides {
    /// Edits of the world file.
    pub world: Vec<Override>,
    /// Edits of the vehicle file.
    pub vehicle: Vec<Override>,
}

/// Which loop a scenario runs: the path loop (every controller but flatness) or the
/// §8.5 velocity loop (flatness control of `[V_x, V_y, r]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Pose tracking of the world's reference path.
    Path,
    /// Velocity tracking of the flat setpoints.
    Velocity,
}

/// The models and initial conditions built from a scenario.
#[derive(Debug, Clone)]
pub struct Setup {
    /// What the controller and estimator know (mismatched parameters, file's form).
    pub design: AnyModel,
    /// The truth model of the model plant (full form, the file's parameters).
    pub truth: AnyModel,
    /// Coordinates of truth and design states.
    pub coords: Coordinates,
    /// Initial truth state (plant coordinates).
    pub x0_truth: DVector<f64>,
    /// The reference.
    pub reference: Reference,
    /// The velocity loop's flat-output reference (the flatness law tracks it; `None`
    /// in the path loop).
    pub flat_reference: Option<FlatSetpoints>,
}

impl Setup {
    /// The setup of the loop the scenario's controller runs in: [`Setup::velocity`]
    /// for flatness control, [`Setup::new`] for every other.
    ///
    /// # Errors
    /// As [`Setup::velocity`].
    pub fn of(s: &Scenario) -> Result<Self, ScenarioError> {
        if s.run.controller == ControllerChoice::Flatness {
            Self::velocity(s)
        } else {
            Ok(Self::new(s))
        }
    }

    /// Which loop this setup is for.
    #[must_use]
    pub fn mode(&self) -> Mode {
        if self.flat_reference.is_some() {
            Mode::Velocity
        } else {
            Mode::Path
        }
    }

    /// The path loop's models, reference and initial states.
    #[must_use]
    pub fn new(s: &Scenario) -> Self {
        let w = &s.world;
        let m = &w.mismatch;
        let dt = 1.0 / w.rates.control_hz;
        let steps = w.control_steps();
        let sub = w.substeps();
        let o = &w.initial_offset;
        // Car and 4WS: design state [X, Y, V_x, V_y, ψ, r], the reference starts at the
        // origin at its initial speed, the truth at the world's offset from it.
        let planar_x0 =
            DVector::from_column_slice(&[0.0, 0.0, w.reference.speed_mps, 0.0, 0.0, 0.0]);
        // The truth starts at the world's offset from the reference's first sample.
        let planar = |design: AnyModel, truth: AnyModel, reference: Reference| {
            let r0 = reference.x[0].clone();
            Self {
                design,
                truth,
                coords: Coordinates::Planar,
                x0_truth: DVector::from_column_slice(&[
                    r0[0] + o.x_m,
                    r0[1] + o.y_m,
                    r0[2] + o.speed_mps,
                    0.0,
                    r0[4] + o.heading_rad,
                    0.0,
                ]),
                reference,
                flat_reference: None,
            }
        };
        // A road world: the route's samples, shared by every vehicle's reference.
        let road = s.road.as_ref().zip(w.road.as_ref()).map(|(track, spec)| {
            let profile = reference::road::speed_profile(track, &w.reference, spec);
            reference::road::samples(track, &profile, spec.start_m, dt, steps, sub)
        });
        match s.vehicle.vehicle.kind {
            VehicleKind::Car => {
                let truth_p = s.vehicle.car_params();
                let p = s.design_car_params();
                let design = CarModel::new(p, s.vehicle.form());
                let reference = if let Some(samples) = &road {
                    reference::road::car(&p, samples, dt)
                } else if w.reference.path == crate::spec::world::PathKind::Velocity {
                    // Velocity setpoints: the design model driven by the flatness law
                    // along the flat reference gives a consistent (x_d, u_d) for the
                    // path-tracking controllers (their comparison with flatness control).
                    velocity_reference(s, &design, &planar_x0, dt, steps, sub)
                } else {
                    reference::build(
                        &design,
                        &w.reference,
                        planar_x0.clone(),
                        dt,
                        steps,
                        sub,
                        |prof, xd| reference::car_feedforward(&p, prof, xd),
                    )
                };
                let (design, reference) = s.steering_design(AnyModel::Car(design), reference);
                planar(
                    design,
                    AnyModel::Car(CarModel::new(truth_p, ModelForm::Full)),
                    reference,
                )
            }
            VehicleKind::Ws4 => {
                let truth_p = s.vehicle.ws4_params();
                let mut p = truth_p;
                p.iz_kgm2 *= m.iz_scale;
                p.mass_kg *= m.mass_scale;
                p.cf_per_rad *= m.cf_scale;
                p.cr_per_rad *= m.cr_scale;
                let design = Ws4Model::new(p, s.vehicle.form());
                let reference = if let Some(samples) = &road {
                    reference::road::ws4(&p, samples, dt)
                } else {
                    reference::build(
                        &design,
                        &w.reference,
                        planar_x0.clone(),
                        dt,
                        steps,
                        sub,
                        |prof, xd| reference::ws4_feedforward(&p, prof, xd),
                    )
                };
                let (design, reference) = s.steering_design(AnyModel::Ws4(design), reference);
                planar(
                    design,
                    AnyModel::Ws4(Ws4Model::new(truth_p, ModelForm::Full)),
                    reference,
                )
            }
            VehicleKind::TruckTrailer => {
                let params = s.vehicle.truck_params();
                let design = TrailerAxleModel { params };
                let reference = if let Some(samples) = &road {
                    reference::road::truck(params.hitch_to_axle_m, samples, dt)
                } else {
                    reference::build(
                        &design,
                        &w.reference,
                        DVector::zeros(4),
                        dt,
                        steps,
                        sub,
                        |prof, _| reference::truck_feedforward(prof),
                    )
                };
                let r0 = &reference.x[0];
                let start = DVector::from_column_slice(&[
                    r0[0] + o.x_m,
                    r0[1] + o.y_m,
                    r0[2] + o.heading_rad,
                    r0[3] + o.heading_rad,
                ]);
                Self {
                    design: AnyModel::TrailerAxle(design),
                    truth: AnyModel::TruckTrailer(TruckTrailerModel { params }),
                    coords: Coordinates::Truck {
                        hitch_to_axle_m: params.hitch_to_axle_m,
                    },
                    x0_truth: design.to_full(&start),
                    reference,
                    flat_reference: None,
                }
            }
        }
    }

    /// The velocity loop's models and reference (§8.5; `--controller flatness`): the
    /// 3-DOF design model `[V_x, V_y, r]` (affine form, the design parameters), the
    /// car's full model as the truth, the flat setpoint reference and its state
    /// reference; the truth starts at the first reference sample with the world's
    /// offset. The reference has no feed-forward input (`u_d = 0`): the flatness law
    /// computes its own.
    ///
    /// # Errors
    /// [`ScenarioError::Unavailable`] for a vehicle other than the car or setpoints the
    /// flat map cannot invert.
    pub fn velocity(s: &Scenario) -> Result<Self, ScenarioError> {
        let w = &s.world;
        if s.vehicle.vehicle.kind != VehicleKind::Car {
            return Err(ScenarioError::Unavailable(
                "flatness control is defined for the car's 3-DOF model".to_owned(),
            ));
        }
        let dt = 1.0 / w.rates.control_hz;
        let model = Velocity3Model::new(s.design_car_params(), ModelForm::Affine);
        let refs = flat::build(&w.reference, &model, dt, w.control_steps())
            .map_err(|e| ScenarioError::Unavailable(format!("velocity reference: {e}")))?;
        let r0 = refs
            .states
            .first()
            .copied()
            .unwrap_or([w.reference.speed_mps, 0.0, 0.0]);
        let o = &w.initial_offset;
        let x0_truth = DVector::from_column_slice(&[
            o.x_m,
            o.y_m,
            r0[0] + o.speed_mps,
            r0[1],
            o.heading_rad,
            r0[2],
        ]);
        let reference = Reference {
            dt_s: dt,
            x: refs
                .states
                .iter()
                .map(|x| DVector::from_column_slice(x))
                .collect(),
            u: vec![DVector::zeros(2)],
        };
        Ok(Self {
            design: AnyModel::Velocity3(model),
            truth: AnyModel::Car(CarModel::new(s.vehicle.car_params(), ModelForm::Full)),
            coords: Coordinates::Planar,
            x0_truth,
            reference,
            flat_reference: Some(refs),
        })
    }

    /// The speed the Rapier plant starts rolling at besides the truth state: the truck's
    /// kinematic state has none, so it starts at `v_d(0)` (the first input of its
    /// reference; unused for the car and the 4WS vehicle, whose state holds it).
    #[must_use]
    pub fn initial_speed(&self) -> f64 {
        self.reference.at(0).1.get(0).copied().unwrap_or(0.0)
    }

    /// The initial truth in design coordinates.
    #[must_use]
    pub fn x0_design(&self) -> DVector<f64> {
        self.design_state(&self.x0_truth)
    }

    /// The design-coordinate state of a plant-coordinate truth (the velocity loop's
    /// 3-DOF model: `[V_x, V_y, r]` of the car's state; the actuator-aware model: the
    /// truth of the rate-steered plant, [`crate::plant::actuated::RateSteered`], whose
    /// actuator states a base truth lacks and takes from the reference's start).
    #[must_use]
    pub fn design_state(&self, truth: &DVector<f64>) -> DVector<f64> {
        match (&self.coords, &self.design) {
            (Coordinates::Planar, AnyModel::Velocity3(_)) => {
                DVector::from_column_slice(&[truth[2], truth[3], truth[5]])
            }
            (Coordinates::Planar, AnyModel::Actuated(m))
                if truth.len() < crate::model::DynamicModel::nx(m) =>
            {
                let mut x = self.reference.at(0).0.clone();
                x.rows_mut(0, truth.len()).copy_from(truth);
                x
            }
            (Coordinates::Planar, _) => truth.clone(),
            (Coordinates::Truck { .. }, _) => TrailerAxleModel::from_full(truth),
        }
    }

    /// Whether design states 0 and 1 are the tracked point's position (the path
    /// loop's models; the divergence, stuck and cross-track figures use them).
    #[must_use]
    pub fn tracks_position(&self) -> bool {
        !matches!(self.design, AnyModel::Velocity3(_))
    }
}
