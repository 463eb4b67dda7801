//! A resolved scenario: the vehicle and world files, as loaded and validated, with the
//! run's choices ([`Scenario`]), and the configurations of the blocks they give (the
//! controller's tuning, the filter's, the fusion's, the design parameters).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::choices::{Choices, ControllerChoice, EstimatorChoice, PlantChoice};
use crate::control::InputLimits;
use crate::control::hinf::{ControlLaw, HinfTuning};
use crate::estimate::fusion::FusionConfig;
use crate::estimate::hinf_kf::FilterConfig;
use crate::files::SpecError;
use crate::files::overrides::Override;
use crate::files::params::FileKind;
use crate::files::vehicle::VehicleSpec;
use crate::files::world::WorldSpec;
use crate::model::car::CarParams;
use crate::model::ws4::Ws4Params;
use crate::reference;
use crate::road::{FrictionOverride, Leg, RoadTrack, TrackError};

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
    /// `./vehicles/`). Both arguments are paths or names ([`crate::files::resolve`]).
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
            let text = crate::files::read(path)?;
            Ok(crate::files::overrides::apply(path, &text, list)?)
        };
        let world_path = &crate::files::resolve(FileKind::World, world_path)?;
        let world = WorldSpec::from_text(world_path, &edited(world_path, &overrides.world)?)?;
        let vehicle_path = match vehicle {
            Some(p) => crate::files::resolve(FileKind::Vehicle, p)?,
            None => {
                let p = default_vehicle_path(world_path, &world.world.vehicle);
                if !p.is_file() {
                    // A name the world gives: the error is the world file's, at its line.
                    let text = crate::files::read(world_path)?;
                    let dir = p.parent().unwrap_or_else(|| Path::new("vehicles"));
                    let mut c = crate::files::Check::new(world_path, &text);
                    c.fail(
                        "world",
                        "vehicle",
                        &world.world.vehicle,
                        format!(
                            "no vehicle file {} (available in {}/: {})",
                            p.display(),
                            dir.display(),
                            crate::files::names_in(dir).join(", ")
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
            } else if vehicle_spec.vehicle.kind == crate::files::vehicle::VehicleKind::TruckTrailer
            {
                Some(
                    "is for the car and the 4WS vehicle, whose plant and design states are the same",
                )
            } else {
                None
            };
            if let Some(why) = why {
                let text = crate::files::read(world_path)?;
                let mut c = crate::files::Check::new(world_path, &text);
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
        let velocity = world.reference.path == crate::reference::PathKind::Velocity;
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
        Self::of_specs(
            Choices::new(controller, estimator, plant, seed),
            vehicle_spec,
            vehicle_path.display().to_string(),
            world,
            world_path.display().to_string(),
        )
    }

    /// The scenario of a vehicle and a world already read (an FMU's resources, a
    /// program's own specs) with `run`'s choices: the road world's map is read from
    /// beside `world_file`'s folder ([`road_file`]) and the duration fitted to its route.
    ///
    /// # Errors
    /// As [`Scenario::load`] for the `[road]` table.
    pub fn of_specs(
        run: Choices,
        vehicle: VehicleSpec,
        vehicle_file: String,
        world: WorldSpec,
        world_file: String,
    ) -> Result<Self, ScenarioError> {
        let mut scenario = Self {
            run,
            road: load_road(Path::new(&world_file), &world)?,
            road_duration_asked_s: None,
            vehicle_file,
            world_file,
            vehicle,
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
        let profile = reference::road::speed_profile(
            track,
            &self.world.reference,
            spec.lateral_accel_mps2,
            spec.decel_mps2,
        );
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
                .sensor_names()
                .into_iter()
                .zip(&w.sensors)
                .map(|(name, s)| (name, s.gate_probability.unwrap_or(e.gate_probability)))
                .collect(),
        }
    }

    /// The car's design parameters: the vehicle file's times the world's mismatch.
    #[must_use]
    pub fn design_car_params(&self) -> CarParams {
        let mut p = self.vehicle.car_params();
        [p.iz_kgm2, p.mass_kg, p.cf_n_per_rad, p.cr_n_per_rad] =
            self.mismatched([p.iz_kgm2, p.mass_kg, p.cf_n_per_rad, p.cr_n_per_rad]);
        p
    }

    /// The 4WS vehicle's design parameters: the vehicle file's times the world's
    /// mismatch.
    #[must_use]
    pub fn design_ws4_params(&self) -> Ws4Params {
        let mut p = self.vehicle.ws4_params();
        [p.iz_kgm2, p.mass_kg, p.cf_per_rad, p.cr_per_rad] =
            self.mismatched([p.iz_kgm2, p.mass_kg, p.cf_per_rad, p.cr_per_rad]);
        p
    }

    /// `[I_z, m, C_f, C_r]` times the world's `[mismatch]` scales (the one place the
    /// design model's parameter errors are applied).
    fn mismatched(&self, [iz, mass, cf, cr]: [f64; 4]) -> [f64; 4] {
        let m = &self.world.mismatch;
        [
            iz * m.iz_scale,
            mass * m.mass_scale,
            cf * m.cf_scale,
            cr * m.cr_scale,
        ]
    }

    /// Input limits of the design model's inputs.
    #[must_use]
    pub fn limits(&self) -> InputLimits {
        self.vehicle.input_limits()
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
                    crate::files::params::show(bound)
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
        let text = crate::files::read(world_path).unwrap_or_default();
        let mut c = crate::files::Check::new(world_path, &text);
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

/// Edits of the world and vehicle files ([`crate::files::overrides`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Overrides {
    /// Edits of the world file.
    pub world: Vec<Override>,
    /// Edits of the vehicle file.
    pub vehicle: Vec<Override>,
}
