//! What an FMU of the truth plant is ([`Definition`]): the vehicle and world files it
//! was made of ([`UnitFile`]), its variables in value-reference order, their defaults,
//! the GUID that fingerprints it, and the plant it builds for an instance.

use std::path::{Path, PathBuf};

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use super::vocabulary::{Causality, Params, Type, Variable};
use crate::files::vehicle::{VehicleKind, VehicleSpec};
use crate::files::world::WorldSpec;
use crate::plant::rapier::{PlantWorld, RapierPlant};
use crate::sim::setup::{
    Choices, ControllerChoice, EstimatorChoice, PlantChoice, Scenario, Setup, plant_world,
};

/// What `resources/agvlab-unit.toml` holds: the vehicle and world as loaded (the files
/// the FMU was made of, self-contained; a road world's map beside it under
/// `resources/roads/`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitFile {
    /// `[fmu]`: what the unit is.
    pub fmu: UnitHeader,
    /// The vehicle, as loaded.
    pub vehicle: VehicleSpec,
    /// The world, as loaded (terrain, road, actuator dynamics, disturbances, events,
    /// the initial state); `None`: flat ground, nothing else.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<WorldSpec>,
}

/// `[fmu]` of [`UnitFile`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitHeader {
    /// The GUID of the model description (the instance checks the master's against it).
    pub guid: String,
    /// The agvlab version that wrote it.
    pub agvlab_version: String,
    /// Where the vehicle came from (informational).
    pub vehicle_file: String,
    /// Where the world came from (informational).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world_file: Option<String>,
    /// The world's sensors' readings are outputs too (`agvlab fmu --sensors`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub sensors: bool,
}

/// What an FMU of the plant is: the vehicle, the world's part of the plant, the
/// variables and their defaults.
#[derive(Debug, Clone)]
pub struct Definition {
    /// The unit file it was made of.
    pub file: UnitFile,
    pub(super) kind: VehicleKind,
    pub(super) world: PlantWorld,
    /// The world's physics rate and step (a run's exact step: the control period over
    /// its substeps), when there is a world.
    pub(super) world_step: Option<(f64, f64)>,
    pub(super) defaults: Params,
    pub(super) variables: Vec<Variable>,
    /// Names of the Real outputs in the order [`Instance`] computes them.
    pub(super) n_real_outputs: usize,
    /// A suggested stop time (the world's duration) and step (its control period).
    pub(super) experiment: Option<(f64, f64)>,
    /// A road world's map file (the unit file names it `roads/NAME.xodr`).
    pub(super) map_source: Option<PathBuf>,
    /// The world's scenario and setup, for its sensors (`--sensors`).
    pub(super) world_scenario: Option<Box<(Scenario, Setup)>>,
    /// Integer outputs.
    pub(super) n_int_outputs: usize,
}

/// Why a definition could not be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct DefinitionError(pub String);

/// The parameters' ranges: positions and headings any finite value; speed, friction,
/// physics rate and seed as below.
pub(super) const SPEED_RANGE: (f64, f64) = (0.0, 60.0);
pub(super) const FRICTION_RANGE: (f64, f64) = (0.05, 2.0);
pub(super) const PHYSICS_HZ_RANGE: (f64, f64) = (100.0, 20_000.0);

/// A 128-bit FNV-1a fingerprint of `parts`, as a GUID.
#[must_use]
pub fn fingerprint_guid(parts: &[&[u8]]) -> String {
    let mut a: u64 = 0xcbf2_9ce4_8422_2325;
    let mut b: u64 = 0x6c62_272e_07bb_0142;
    for part in parts {
        for &byte in part.iter().chain(&[0xff_u8]) {
            a = (a ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3);
            b = (b ^ u64::from(byte))
                .wrapping_mul(0x0000_0100_0000_01b3)
                .rotate_left(5);
        }
    }
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

impl Definition {
    /// The unit of `vehicle` alone (flat ground, ideal world actuators, seed 0, at rest
    /// at the origin) or in a world (`scenario`: its terrain, road, actuator dynamics,
    /// disturbances and events, the seed, and its initial state as the parameters'
    /// defaults). `origin` names the files for the unit file's header.
    ///
    /// # Errors
    /// [`DefinitionError`] when the world's seed does not fit an `fmi2Integer` or the
    /// plant's corners cannot be named.
    pub fn new(
        vehicle: &VehicleSpec,
        scenario: Option<&Scenario>,
        vehicle_file: &str,
    ) -> Result<Self, DefinitionError> {
        let kind = vehicle.vehicle.kind;
        let (mut defaults, world, world_step, experiment) = match scenario {
            Some(s) => {
                let setup = Setup::new(s);
                let x0 = &setup.x0_truth;
                let w = &s.world;
                let seed = i32::try_from(s.run.seed).map_err(|_| {
                    DefinitionError(format!(
                        "{}: world.seed = {} does not fit an FMI Integer (at most {})",
                        s.world_file,
                        s.run.seed,
                        i32::MAX
                    ))
                })?;
                let p = match kind {
                    VehicleKind::TruckTrailer => Params {
                        x_m: x0[0],
                        y_m: x0[1],
                        heading_rad: x0[2],
                        trailer_heading_rad: x0[5],
                        speed_mps: setup.initial_speed(),
                        friction: vehicle.tires.friction_coefficient,
                        physics_hz: w.rates.physics_hz,
                        seed,
                    },
                    VehicleKind::Car | VehicleKind::Ws4 => Params {
                        x_m: x0[0],
                        y_m: x0[1],
                        heading_rad: x0[4],
                        trailer_heading_rad: 0.0,
                        speed_mps: x0[2],
                        friction: vehicle.tires.friction_coefficient,
                        physics_hz: w.rates.physics_hz,
                        seed,
                    },
                };
                (
                    p,
                    plant_world(s),
                    Some((w.rates.physics_hz, w.physics_step_s())),
                    Some((w.world.duration_s, 1.0 / w.rates.control_hz)),
                )
            }
            None => (
                Params {
                    x_m: 0.0,
                    y_m: 0.0,
                    heading_rad: 0.0,
                    trailer_heading_rad: 0.0,
                    speed_mps: 0.0,
                    friction: vehicle.tires.friction_coefficient,
                    physics_hz: 1000.0,
                    seed: 0,
                },
                PlantWorld::default(),
                None,
                None,
            ),
        };
        defaults.speed_mps = defaults.speed_mps.clamp(SPEED_RANGE.0, SPEED_RANGE.1);
        // A road world's map travels in resources/roads/.
        let mut world_spec = scenario.map(|s| s.world.clone());
        let mut map_source = None;
        if let (Some(s), Some(road)) = (scenario, world_spec.as_mut().and_then(|w| w.road.as_mut()))
        {
            let source = crate::sim::setup::road_file(Path::new(&s.world_file), &road.opendrive);
            let name = source
                .file_name()
                .map_or_else(|| "map.xodr".into(), |n| n.to_string_lossy().into_owned());
            road.opendrive = format!("roads/{name}");
            map_source = Some(source);
        }
        let file = UnitFile {
            fmu: UnitHeader {
                guid: String::new(),
                agvlab_version: env!("CARGO_PKG_VERSION").to_owned(),
                vehicle_file: vehicle_file.to_owned(),
                world_file: scenario.map(|s| s.world_file.clone()),
                sensors: false,
            },
            vehicle: vehicle.clone(),
            world: world_spec,
        };
        let mut def = Self {
            file,
            kind,
            world,
            world_step,
            defaults,
            variables: Vec::new(),
            n_real_outputs: 0,
            experiment,
            map_source,
            world_scenario: scenario.map(|s| Box::new((s.clone(), Setup::new(s)))),
            n_int_outputs: 0,
        };
        def.set_variables()?;
        Ok(def)
    }

    pub(super) fn set_variables(&mut self) -> Result<(), DefinitionError> {
        self.variables = self.make_variables()?;
        let count = |ty: Type| {
            self.variables
                .iter()
                .filter(|v| v.causality == Causality::Output && v.ty == ty)
                .count()
        };
        self.n_real_outputs = count(Type::Real);
        self.n_int_outputs = count(Type::Integer);
        Ok(())
    }

    /// The same unit with the world's sensors' readings as outputs too: per sensor
    /// `i` of kind `K`, each channel `sensor<i>_<K>_<channel>` (the latest reading to
    /// arrive, NaN before the first), `sensor<i>_<K>_t_valid_s` (the instant it is
    /// valid for) and `sensor<i>_<K>_count` (readings so far), sampled on the world's
    /// control grid exactly as a run samples them (seeded by `seed`).
    ///
    /// # Errors
    /// Without a world, or a world without sensors.
    pub fn with_sensors(mut self) -> Result<Self, DefinitionError> {
        match &self.world_scenario {
            None => {
                return Err(DefinitionError(
                    "--sensors needs --world: the sensors are the world's".to_owned(),
                ));
            }
            Some(b) if b.0.world.sensors.is_empty() => {
                return Err(DefinitionError(format!(
                    "{}: the world has no [[sensors]]",
                    b.0.world_file
                )));
            }
            Some(_) => {}
        }
        self.file.fmu.sensors = true;
        self.set_variables()?;
        Ok(self)
    }

    /// The world's sensors as a run of seed `seed` mounts them.
    pub(super) fn sensor_suite(&self, seed: i32) -> Option<crate::sensors::SensorSuite> {
        let b = self
            .world_scenario
            .as_ref()
            .filter(|_| self.file.fmu.sensors)?;
        let mut s = b.0.clone();
        s.run.seed = u64::try_from(seed).unwrap_or(0);
        Some(crate::sim::setup::sensor_suite(&s, &b.1, true))
    }

    /// The definition of a unit file read from an FMU's `resources/` folder (a road
    /// world's map is read from `resources/roads/`).
    ///
    /// # Errors
    /// The file's or the map's error, as text.
    pub fn load(resources: &Path) -> Result<Self, DefinitionError> {
        let path = resources.join(super::UNIT_FILE);
        let text = crate::files::read(&path).map_err(|e| DefinitionError(e.to_string()))?;
        let file: UnitFile =
            crate::files::parse(&path, &text).map_err(|e| DefinitionError(e.to_string()))?;
        // Revalidated as the files are (a hand-edited resource is reported, not run).
        let vtext = toml::to_string(&file.vehicle).unwrap_or_default();
        let vehicle =
            VehicleSpec::from_text(&path, &vtext).map_err(|e| DefinitionError(e.to_string()))?;
        let scenario = match &file.world {
            Some(world) => {
                let wtext = toml::to_string(world).unwrap_or_default();
                let world = WorldSpec::from_text(&path, &wtext)
                    .map_err(|e| DefinitionError(e.to_string()))?;
                // The map is found from the world file's folder's parent: resources/.
                let world_file = resources
                    .join("worlds")
                    .join(format!("{}.toml", world.world.name));
                Some(unit_scenario(&vehicle, world, world_file)?)
            }
            None => None,
        };
        let mut def = Self::new(&vehicle, scenario.as_ref(), &file.fmu.vehicle_file)?;
        if file.fmu.sensors {
            def = def.with_sensors()?;
        }
        def.file.fmu = file.fmu;
        Ok(def)
    }

    /// The variables, in value-reference order.
    #[must_use]
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    /// The vehicle kind.
    #[must_use]
    pub fn kind(&self) -> VehicleKind {
        self.kind
    }

    /// The world's duration and control period, as a suggested experiment.
    #[must_use]
    pub fn experiment(&self) -> Option<(f64, f64)> {
        self.experiment
    }

    /// The physics step at physics rate `hz`: the world's own step at its rate (so the
    /// unit steps exactly as a run of the world), else `1/hz`.
    pub(super) fn physics_step(&self, hz: f64) -> f64 {
        match self.world_step {
            #[allow(clippy::float_cmp)]
            Some((rate, h)) if rate == hz => h,
            _ => 1.0 / hz,
        }
    }

    /// The plant with parameters `p`.
    pub(super) fn build(&self, p: &Params) -> RapierPlant {
        let mut vehicle = self.file.vehicle.clone();
        vehicle.tires.friction_coefficient = p.friction;
        let x0 = match self.kind {
            VehicleKind::TruckTrailer => DVector::from_column_slice(&[
                p.x_m,
                p.y_m,
                p.heading_rad,
                p.x_m,
                p.y_m,
                p.trailer_heading_rad,
            ]),
            VehicleKind::Car | VehicleKind::Ws4 => {
                DVector::from_column_slice(&[p.x_m, p.y_m, p.speed_mps, 0.0, p.heading_rad, 0.0])
            }
        };
        let world = PlantWorld {
            seed: u64::try_from(p.seed).unwrap_or(0),
            ..self.world.clone()
        };
        RapierPlant::with_world(
            &vehicle,
            &world,
            &x0,
            p.speed_mps,
            self.physics_step(p.physics_hz),
        )
    }
}

impl Definition {
    /// The GUID of this unit: a fingerprint of its unit file (without the GUID), a
    /// road world's map, and its variables (so a description and a library of another
    /// agvlab build are told apart at instantiation).
    #[must_use]
    pub fn guid(&self, map: Option<&[u8]>) -> String {
        let mut file = self.file.clone();
        file.fmu.guid = String::new();
        let text = toml::to_string(&file).unwrap_or_default();
        let vars: String = self
            .variables
            .iter()
            .map(|v| format!("{}:{:?}:{:?};", v.name, v.ty, v.causality))
            .collect();
        fingerprint_guid(&[text.as_bytes(), map.unwrap_or_default(), vars.as_bytes()])
    }

    /// A road world's map file, where this definition read it.
    #[must_use]
    pub fn map_source(&self) -> Option<&Path> {
        self.map_source.as_deref()
    }

    /// Checks the GUID a master passes against the unit file's and against this
    /// library's own fingerprint of the resources (a description and library of
    /// different agvlab builds, or edited resources, are refused).
    ///
    /// # Errors
    /// What differs, as a message.
    pub fn check_guid(&self, master: &str) -> Result<(), String> {
        let map = match &self.map_source {
            Some(p) => Some(std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()))?),
            None => None,
        };
        let own = self.guid(map.as_deref());
        let file = &self.file.fmu.guid;
        if master != file {
            return Err(format!(
                "fmuGUID {master} is not this FMU's ({file}): the modelDescription.xml and resources/ are of different FMUs"
            ));
        }
        if own != *file {
            return Err(format!(
                "the FMU's resources fingerprint to {own}, not {file}: resources/ were edited, or the library is of another agvlab build than the one that wrote them ({})",
                self.file.fmu.agvlab_version
            ));
        }
        Ok(())
    }

    /// The road map's path inside `resources/`, for a road world (`roads/NAME.xodr`).
    #[must_use]
    pub fn road_map(&self) -> Option<&str> {
        self.file
            .world
            .as_ref()
            .and_then(|w| w.road.as_ref())
            .map(|r| r.opendrive.as_str())
    }

    /// The value reference of the variable `name`.
    #[must_use]
    pub fn value_reference(&self, name: &str) -> Option<u32> {
        self.variables
            .iter()
            .position(|v| v.name == name)
            .and_then(|i| u32::try_from(i).ok())
    }
}

/// A world's scenario for a unit: the plant's choices, the world's seed, and its road
/// map read from beside `world_file`'s folder.
///
/// # Errors
/// The road map's error.
pub fn unit_scenario(
    vehicle: &VehicleSpec,
    world: WorldSpec,
    world_file: PathBuf,
) -> Result<Scenario, DefinitionError> {
    let run = Choices::new(
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
        world.world.seed,
    );
    let world_file = world_file.display().to_string();
    Scenario::of_specs(run, vehicle.clone(), String::new(), world, world_file)
        .map_err(|e| DefinitionError(e.to_string()))
}
