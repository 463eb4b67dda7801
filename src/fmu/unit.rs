//! The co-simulation unit in safe Rust: what an FMU of the truth plant is
//! ([`Definition`]: the vehicle, the world, the variables and their defaults) and one
//! instance of it ([`Instance`]: FMI 2.0's co-simulation state machine over a
//! [`RapierPlant`]).
//!
//! The unit is the plant alone, as `agvlab run` steps it: the inputs are the applied
//! inputs (`series.csv`'s `u_*` columns, after the loop's actuator block), held over a
//! communication step that is a whole number of physics steps; the outputs are the
//! truth (`truth_*`, the plant's diagnostics `roll_rad`, `pitch_rad`, `wheels_lifted`)
//! and what the plant shows of itself (tire forces and slips, servo angles). The
//! plant's own actuators — the steering servos with their rate limits, the world's lag
//! and delay, the truck's `(v, ω)` adapter — are inside, as in a run.
//!
//! Every operation returns a [`Status`] and leaves what the master should read in
//! [`Instance::take_messages`]; nothing here panics on what a master passes.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::model::DynamicModel;
use crate::model::ModelForm;
use crate::model::car::CarModel;
use crate::model::truck_trailer::TrailerAxleModel;
use crate::model::ws4::Ws4Model;
use crate::plant::rapier::{PlantWorld, RapierPlant};
use crate::plant::{Plant, PlantFault};
use crate::sim::blocks::plant_world;
use crate::sim::scenario::{
    Choices, ControllerChoice, EstimatorChoice, PlantChoice, Scenario, Setup,
};
use crate::spec::vehicle::{VehicleKind, VehicleSpec};
use crate::spec::world::WorldSpec;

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

/// An FMI status, in the standard's order of severity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// All is well.
    Ok,
    /// Done, with something the master should know (an input clamped to its range).
    Warning,
    /// The step could not be completed and the plant has ended (rollover): outputs
    /// hold the last state; `fmi2Terminated` is true.
    Discard,
    /// The call was refused (bad value, wrong mode); the instance is still usable.
    Error,
    /// The instance cannot go on (a panic inside, caught at the boundary).
    Fatal,
}

/// Base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer`.
    Integer,
}

/// Causality of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set before the plant is built (`variability = "fixed"`).
    Parameter,
    /// Set by the master at any communication point.
    Input,
    /// Read by the master.
    Output,
}

/// Where a variable's value lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    Param(Param),
    Input(usize),
    /// Index into the instance's Real outputs.
    Output(usize),
    /// Index into the instance's Integer outputs.
    IntOutput(usize),
}

/// The parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Param {
    X,
    Y,
    Heading,
    TrailerHeading,
    Speed,
    Friction,
    PhysicsHz,
    Seed,
}

/// One variable of the unit (its value reference is its index in
/// [`Definition::variables`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name (`series.csv`'s column name where it has one).
    pub name: String,
    /// Base type.
    pub ty: Type,
    /// Causality.
    pub causality: Causality,
    /// Unit (`m`, `rad/s`, `N.m`; empty: dimensionless).
    pub unit: &'static str,
    /// Description.
    pub description: String,
    /// Start value (parameters and inputs).
    pub start: Option<f64>,
    /// Range (parameters and inputs).
    pub range: Option<(f64, f64)>,
    slot: Slot,
}

/// The parameters' values.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Params {
    x_m: f64,
    y_m: f64,
    heading_rad: f64,
    trailer_heading_rad: f64,
    speed_mps: f64,
    friction: f64,
    physics_hz: f64,
    seed: i32,
}

/// What an FMU of the plant is: the vehicle, the world's part of the plant, the
/// variables and their defaults.
#[derive(Debug, Clone)]
pub struct Definition {
    /// The unit file it was made of.
    pub file: UnitFile,
    kind: VehicleKind,
    world: PlantWorld,
    /// The world's physics rate and step (a run's exact step: the control period over
    /// its substeps), when there is a world.
    world_step: Option<(f64, f64)>,
    defaults: Params,
    variables: Vec<Variable>,
    /// Names of the Real outputs in the order [`Instance`] computes them.
    n_real_outputs: usize,
    /// A suggested stop time (the world's duration) and step (its control period).
    experiment: Option<(f64, f64)>,
    /// A road world's map file (the unit file names it `roads/NAME.xodr`).
    map_source: Option<PathBuf>,
    /// The world's scenario and setup, for its sensors (`--sensors`).
    world_scenario: Option<Box<(Scenario, Setup)>>,
    /// Integer outputs.
    n_int_outputs: usize,
}

/// Why a definition could not be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct DefinitionError(pub String);

/// The parameters' ranges: positions and headings any finite value; speed, friction,
/// physics rate and seed as below.
const SPEED_RANGE: (f64, f64) = (0.0, 60.0);
const FRICTION_RANGE: (f64, f64) = (0.05, 2.0);
const PHYSICS_HZ_RANGE: (f64, f64) = (100.0, 20_000.0);

/// The model's state and input names for a vehicle kind (the base design model's:
/// `series.csv`'s `truth_*` and `u_*` columns without the prefix).
fn design_names(vehicle: &VehicleSpec) -> (&'static [&'static str], &'static [&'static str]) {
    match vehicle.vehicle.kind {
        VehicleKind::Car => {
            let m = CarModel::new(vehicle.car_params(), ModelForm::Full);
            (m.state_names(), m.input_names())
        }
        VehicleKind::Ws4 => {
            let m = Ws4Model::new(vehicle.ws4_params(), ModelForm::Full);
            (m.state_names(), m.input_names())
        }
        VehicleKind::TruckTrailer => {
            let m = TrailerAxleModel {
                params: vehicle.truck_params(),
            };
            (m.state_names(), m.input_names())
        }
    }
}

/// The unit of a variable name's suffix (agvlab's names end in their unit).
fn unit_of(name: &str) -> &'static str {
    const SUFFIXES: [(&str, &str); 9] = [
        ("_mps2", "m/s2"),
        ("_mps", "m/s"),
        ("_radps", "rad/s"),
        ("_rad", "rad"),
        ("_nm", "N.m"),
        ("_n", "N"),
        ("_m", "m"),
        ("_hz", "Hz"),
        ("_s", "s"),
    ];
    SUFFIXES
        .iter()
        .find(|(s, _)| name.ends_with(s))
        .map_or("", |(_, u)| u)
}

/// What a design state is, for the description.
fn describe_state(kind: VehicleKind, name: &str) -> String {
    let truck = kind == VehicleKind::TruckTrailer;
    let what = match name {
        "x_m" => "X of the CoG, world frame",
        "y_m" => "Y of the CoG, world frame",
        "vx_mps" => "longitudinal velocity of the CoG, body frame",
        "vy_mps" => "lateral velocity of the CoG, body frame",
        "r_radps" => "yaw rate",
        "xi_m" => "X of the trailer axle's centre, world frame",
        "yi_m" => "Y of the trailer axle's centre, world frame",
        "theta_rad" if truck => "heading of the tractor",
        "psi_rad" if truck => "heading of the trailer",
        "psi_rad" | "theta_rad" => "heading (yaw angle), continuous over turns",
        _ => "",
    };
    if what.is_empty() {
        format!("truth: {name}")
    } else {
        format!("truth: {what}")
    }
}

/// What an input is, for the description.
fn describe_input(name: &str) -> String {
    match name {
        "torque_nm" => "drive torque, in all, split over the driven wheels (negative brakes)",
        "steer_rad" => "front road-wheel steer command (the steering servo tracks it)",
        "traction_n" => "traction force of each axle",
        "steer_front_rad" => "front road-wheel steer command (the steering servo tracks it)",
        "steer_rear_rad" => "rear road-wheel steer command (the steering servo tracks it)",
        "v_mps" => "speed command of the tractor (the plant's (v, omega) adapter turns it into drive torque)",
        "omega_radps" => "yaw-rate command of the tractor (the adapter turns it into a steer angle)",
        _ => name,
    }
    .to_owned()
}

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
            let source = crate::sim::scenario::road_file(Path::new(&s.world_file), &road.opendrive);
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

    fn set_variables(&mut self) -> Result<(), DefinitionError> {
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
    fn sensor_suite(&self, seed: i32) -> Option<crate::sensors::SensorSuite> {
        let b = self
            .world_scenario
            .as_ref()
            .filter(|_| self.file.fmu.sensors)?;
        let mut s = b.0.clone();
        s.run.seed = u64::try_from(seed).unwrap_or(0);
        Some(crate::sim::sensor_suite(&s, &b.1, true))
    }

    /// The definition of a unit file read from an FMU's `resources/` folder (a road
    /// world's map is read from `resources/roads/`).
    ///
    /// # Errors
    /// The file's or the map's error, as text.
    pub fn load(resources: &Path) -> Result<Self, DefinitionError> {
        let path = resources.join(super::UNIT_FILE);
        let text = crate::spec::read(&path).map_err(|e| DefinitionError(e.to_string()))?;
        let file: UnitFile =
            crate::spec::parse(&path, &text).map_err(|e| DefinitionError(e.to_string()))?;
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
    fn physics_step(&self, hz: f64) -> f64 {
        match self.world_step {
            #[allow(clippy::float_cmp)]
            Some((rate, h)) if rate == hz => h,
            _ => 1.0 / hz,
        }
    }

    /// The plant with parameters `p`.
    fn build(&self, p: &Params) -> RapierPlant {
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

    #[allow(clippy::too_many_lines)]
    fn make_variables(&self) -> Result<Vec<Variable>, DefinitionError> {
        let d = &self.defaults;
        let truck = self.kind == VehicleKind::TruckTrailer;
        let mut v = Vec::new();
        let mut param = |name: &str,
                         ty: Type,
                         description: &str,
                         start: f64,
                         range: Option<(f64, f64)>,
                         p: Param| {
            v.push(Variable {
                name: name.to_owned(),
                ty,
                causality: Causality::Parameter,
                unit: unit_of(name),
                description: description.to_owned(),
                start: Some(start),
                range,
                slot: Slot::Param(p),
            });
        };
        let (pos, heading) = if truck {
            (
                "the tractor's rear-axle centre",
                "initial heading of the tractor",
            )
        } else {
            ("the CoG", "initial heading")
        };
        param(
            "initial_x_m",
            Type::Real,
            &format!("initial X of {pos}, world frame"),
            d.x_m,
            None,
            Param::X,
        );
        param(
            "initial_y_m",
            Type::Real,
            &format!("initial Y of {pos}, world frame"),
            d.y_m,
            None,
            Param::Y,
        );
        param(
            "initial_heading_rad",
            Type::Real,
            heading,
            d.heading_rad,
            None,
            Param::Heading,
        );
        if truck {
            param(
                "initial_trailer_heading_rad",
                Type::Real,
                "initial heading of the trailer (on the hitch)",
                d.trailer_heading_rad,
                None,
                Param::TrailerHeading,
            );
        }
        param(
            "initial_speed_mps",
            Type::Real,
            "initial forward speed (rolling wheels, straight ahead)",
            d.speed_mps,
            Some(SPEED_RANGE),
            Param::Speed,
        );
        param(
            "friction_coefficient",
            Type::Real,
            "tire-road friction where no ground patch or road lane sets its own",
            d.friction,
            Some(FRICTION_RANGE),
            Param::Friction,
        );
        param(
            "physics_hz",
            Type::Real,
            "physics rate; a communication step must be a whole number of physics steps",
            d.physics_hz,
            Some(PHYSICS_HZ_RANGE),
            Param::PhysicsHz,
        );
        param(
            "seed",
            Type::Integer,
            "seed of the terrain's random profile and the disturbances' noise",
            f64::from(d.seed),
            Some((0.0, f64::from(i32::MAX))),
            Param::Seed,
        );
        let (states, inputs) = design_names(&self.file.vehicle);
        let limits = self.file.vehicle.base_input_limits();
        for (i, name) in inputs.iter().enumerate() {
            let full = format!("u_{name}");
            let start = if truck && i == 0 { d.speed_mps } else { 0.0 };
            v.push(Variable {
                unit: unit_of(&full),
                description: format!("{}; held over the step", describe_input(name)),
                name: full,
                ty: Type::Real,
                causality: Causality::Input,
                start: Some(start.clamp(limits.lower[i], limits.upper[i])),
                range: Some((limits.lower[i], limits.upper[i])),
                slot: Slot::Input(i),
            });
        }
        let (mut reals, mut ints) = (0, 0);
        let mut output = |v: &mut Vec<Variable>, name: String, description: String, ty: Type| {
            let slot = if ty == Type::Real {
                reals += 1;
                Slot::Output(reals - 1)
            } else {
                ints += 1;
                Slot::IntOutput(ints - 1)
            };
            v.push(Variable {
                unit: unit_of(&name),
                name,
                ty,
                causality: Causality::Output,
                description,
                start: None,
                range: None,
                slot,
            });
        };
        for name in states {
            output(
                &mut v,
                format!("truth_{name}"),
                describe_state(self.kind, name),
                Type::Real,
            );
        }
        if truck {
            output(
                &mut v,
                "tractor_x_m".into(),
                "X of the tractor's rear-axle centre".into(),
                Type::Real,
            );
            output(
                &mut v,
                "tractor_y_m".into(),
                "Y of the tractor's rear-axle centre".into(),
                Type::Real,
            );
            output(
                &mut v,
                "tractor_speed_mps".into(),
                "forward speed of the tractor's rear-axle centre".into(),
                Type::Real,
            );
            output(
                &mut v,
                "tractor_yaw_rate_radps".into(),
                "yaw rate of the tractor".into(),
                Type::Real,
            );
        }
        output(&mut v, "z_m".into(), "height of the reference point (car, 4WS: the CoG; truck: the tractor's rear-axle centre)".into(), Type::Real);
        output(
            &mut v,
            "roll_rad".into(),
            "chassis roll (Z-Y-X), positive right side down".into(),
            Type::Real,
        );
        output(
            &mut v,
            "pitch_rad".into(),
            "chassis pitch (Z-Y-X), positive nose down".into(),
            Type::Real,
        );
        output(
            &mut v,
            "servo_front_rad".into(),
            "front road-wheel steer angle (the steering servo's)".into(),
            Type::Real,
        );
        if self.kind == VehicleKind::Ws4 {
            output(
                &mut v,
                "servo_rear_rad".into(),
                "rear road-wheel steer angle (the steering servo's)".into(),
                Type::Real,
            );
        }
        let corners = self.build(&self.defaults).corner_names();
        let mut unique = corners.clone();
        unique.sort();
        unique.dedup();
        if unique.len() != corners.len() {
            return Err(DefinitionError(format!(
                "the plant's corners do not have distinct names: {}",
                corners.join(", ")
            )));
        }
        for c in &corners {
            for (q, what) in [
                ("fx_n", "longitudinal tire force (wheel frame)"),
                ("fy_n", "lateral tire force (wheel frame)"),
                ("fz_n", "normal load"),
                ("slip_angle_rad", "slip angle"),
                ("slip_ratio", "slip ratio"),
            ] {
                output(
                    &mut v,
                    format!("tire_{c}_{q}"),
                    format!("{what} of wheel {c}"),
                    Type::Real,
                );
            }
        }
        output(
            &mut v,
            "wheels_lifted".into(),
            "wheels without ground contact load".into(),
            Type::Integer,
        );
        if let (Some(suite), Some(b)) = (self.sensor_suite(d.seed), &self.world_scenario) {
            use crate::estimate::MeasurementModel as _;
            for (i, (sensor, spec)) in suite.sensors().iter().zip(&b.0.world.sensors).enumerate() {
                let kind = spec.kind.as_str();
                let at = format!("sensor{i}_{kind}");
                for channel in sensor.model.output_names() {
                    output(
                        &mut v,
                        format!("{at}_{channel}"),
                        format!(
                            "sensors[{i}] ({kind}): {channel} of the latest reading to arrive (NaN before the first)"
                        ),
                        Type::Real,
                    );
                }
                output(
                    &mut v,
                    format!("{at}_t_valid_s"),
                    format!(
                        "sensors[{i}] ({kind}): the instant the latest reading is valid for (its latency before it arrived)"
                    ),
                    Type::Real,
                );
                output(
                    &mut v,
                    format!("{at}_count"),
                    format!("sensors[{i}] ({kind}): readings arrived so far"),
                    Type::Integer,
                );
            }
        }
        Ok(v)
    }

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
    let mut s = Scenario {
        run: Choices {
            controller: ControllerChoice::Hinf,
            estimator: EstimatorChoice::HinfKf,
            plant: PlantChoice::Rapier,
            seed: world.world.seed,
            compensate: true,
            controller_exec: None,
            controller_lib: None,
            estimator_exec: None,
            exec_timeout_s: 10.0,
        },
        vehicle_file: String::new(),
        world_file: world_file.display().to_string(),
        vehicle: vehicle.clone(),
        world,
        road: None,
        road_duration_asked_s: None,
    };
    s.attach_road()
        .map_err(|e| DefinitionError(e.to_string()))?;
    Ok(s)
}

/// Where an instance is in FMI 2.0's co-simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Instantiated,
    Initialization,
    Stepping,
    /// The plant ended (rollover, non-finite state): the message says why.
    Ended,
    Terminated,
}

/// One instance of a unit: parameters, inputs, the plant, the clock.
#[derive(Debug, Clone)]
pub struct Instance {
    def: Arc<Definition>,
    phase: Phase,
    params: Params,
    inputs: Vec<f64>,
    plant: Option<RapierPlant>,
    start_time: f64,
    /// Physics steps taken since the start.
    steps: u64,
    /// The physics step of the built plant, s.
    h: f64,
    real_outputs: Vec<f64>,
    int_outputs: Vec<i32>,
    /// The world's sensors (`--sensors`), sampled on its control grid.
    sensors: Option<SensorRun>,
    /// Clamping warnings so far per input (the first few are logged).
    clamped: Vec<u32>,
    /// Why the plant ended.
    ended: Option<String>,
    messages: Vec<(Status, String)>,
    /// `AGVLAB_INJECT_PANIC_AT_S`: a step across this time panics (for the tests of
    /// the C boundary, as the loop's own).
    inject_panic_at: Option<f64>,
}

/// The world's sensors in an instance: the suite, each sensor's latest reading
/// (values, instant of validity) and count, and the control grid they sample on.
#[derive(Debug, Clone)]
struct SensorRun {
    suite: crate::sensors::SensorSuite,
    latest: Vec<(Vec<f64>, f64)>,
    count: Vec<i32>,
    /// Physics steps per control period.
    every: u64,
}

/// Clamping warnings logged per input; the rest are counted.
const CLAMP_WARNINGS: u32 = 5;

impl Instance {
    /// A new instance of `def` with the default parameters and start inputs.
    #[must_use]
    pub fn new(def: Arc<Definition>) -> Self {
        let inputs = def
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Input)
            .map(|v| v.start.unwrap_or(0.0))
            .collect::<Vec<_>>();
        Self {
            phase: Phase::Instantiated,
            params: def.defaults,
            clamped: vec![0; inputs.len()],
            inputs,
            plant: None,
            start_time: 0.0,
            steps: 0,
            h: 1.0 / def.defaults.physics_hz,
            real_outputs: vec![f64::NAN; def.n_real_outputs],
            int_outputs: vec![0; def.n_int_outputs],
            sensors: None,
            ended: None,
            messages: Vec::new(),
            inject_panic_at: crate::sim::guard::injected_panic_time(),
            def,
        }
    }

    /// The definition.
    #[must_use]
    pub fn definition(&self) -> &Arc<Definition> {
        &self.def
    }

    /// The messages since the last call, with their status.
    pub fn take_messages(&mut self) -> Vec<(Status, String)> {
        std::mem::take(&mut self.messages)
    }

    fn fail(&mut self, status: Status, message: String) -> Status {
        self.messages.push((status, message));
        status
    }

    fn variable(&mut self, vr: u32, ty: Type) -> Result<Variable, Status> {
        match self.def.variables.get(vr as usize) {
            Some(v) if v.ty == ty => Ok(v.clone()),
            Some(v) => {
                let name = |t: Type| match t {
                    Type::Real => "Real",
                    Type::Integer => "Integer",
                };
                Err(self.fail(
                    Status::Error,
                    format!(
                        "value reference {vr} is {} of type {}, not {}",
                        v.name,
                        name(v.ty),
                        name(ty)
                    ),
                ))
            }
            None => Err(self.fail(
                Status::Error,
                format!(
                    "no variable has value reference {vr} (this unit has {})",
                    self.def.variables.len()
                ),
            )),
        }
    }

    /// `fmi2SetupExperiment`: the start time (the world's timed disturbances and events
    /// count from it). Only before initialization.
    pub fn setup_experiment(&mut self, start_time: f64) -> Status {
        if self.phase != Phase::Instantiated {
            return self.fail(
                Status::Error,
                "fmi2SetupExperiment is only allowed before fmi2EnterInitializationMode".into(),
            );
        }
        if !start_time.is_finite() {
            return self.fail(
                Status::Error,
                format!("startTime = {start_time}: not a finite time"),
            );
        }
        self.start_time = start_time;
        Status::Ok
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Status {
        if self.phase != Phase::Instantiated {
            return self.fail(
                Status::Error,
                "fmi2EnterInitializationMode is only allowed once, after fmi2Instantiate".into(),
            );
        }
        self.phase = Phase::Initialization;
        Status::Ok
    }

    /// `fmi2ExitInitializationMode`: builds the plant from the parameters.
    pub fn exit_initialization(&mut self) -> Status {
        if self.phase != Phase::Initialization {
            return self.fail(
                Status::Error,
                "fmi2ExitInitializationMode is only allowed in initialization mode".into(),
            );
        }
        self.ensure_plant();
        self.phase = Phase::Stepping;
        Status::Ok
    }

    fn ensure_plant(&mut self) {
        if self.plant.is_none() {
            self.h = self.def.physics_step(self.params.physics_hz);
            self.plant = Some(self.def.build(&self.params));
            self.steps = 0;
            self.sensors = self.def.sensor_suite(self.params.seed).map(|suite| {
                let n = suite.sensors().len();
                let period = self
                    .def
                    .world_scenario
                    .as_ref()
                    .map_or(0.01, |b| 1.0 / b.0.world.rates.control_hz);
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let every = (period / self.h).round().max(1.0) as u64;
                SensorRun {
                    suite,
                    latest: vec![(Vec::new(), f64::NAN); n],
                    count: vec![0; n],
                    every,
                }
            });
            self.sample_sensors();
            self.refresh_outputs();
        }
    }

    /// `fmi2SetReal` of one variable.
    pub fn set_real(&mut self, vr: u32, value: f64) -> Status {
        let v = match self.variable(vr, Type::Real) {
            Ok(v) => v,
            Err(s) => return s,
        };
        if !value.is_finite() {
            return self.fail(
                Status::Error,
                format!(
                    "{} = {value}: not a finite number (the value is not taken)",
                    v.name
                ),
            );
        }
        match v.slot {
            Slot::Param(p) => self.set_param(&v, p, value),
            Slot::Input(i) => {
                if matches!(self.phase, Phase::Terminated) {
                    return self.fail(
                        Status::Error,
                        format!("{}: the instance is terminated", v.name),
                    );
                }
                let (lo, hi) = v.range.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                let clamped = value.clamp(lo, hi);
                self.inputs[i] = clamped;
                #[allow(clippy::float_cmp)]
                if clamped != value {
                    self.clamped[i] += 1;
                    let n = self.clamped[i];
                    if n <= CLAMP_WARNINGS {
                        let more = if n == CLAMP_WARNINGS {
                            " (further clampings of this input are not reported)"
                        } else {
                            ""
                        };
                        return self.fail(
                            Status::Warning,
                            format!(
                                "{} = {value} is outside [{lo}, {hi}]: clamped to {clamped}{more}",
                                v.name
                            ),
                        );
                    }
                }
                Status::Ok
            }
            Slot::Output(_) | Slot::IntOutput(_) => self.fail(
                Status::Error,
                format!("{} is an output: it cannot be set", v.name),
            ),
        }
    }

    fn set_param(&mut self, v: &Variable, p: Param, value: f64) -> Status {
        if !matches!(self.phase, Phase::Instantiated | Phase::Initialization) {
            return self.fail(
                Status::Error,
                format!(
                    "{} is a fixed parameter: set it before fmi2ExitInitializationMode",
                    v.name
                ),
            );
        }
        if let Some((lo, hi)) = v.range
            && !(lo..=hi).contains(&value)
        {
            return self.fail(
                Status::Error,
                format!(
                    "{} = {value} is outside [{lo}, {hi}] (the value is not taken)",
                    v.name
                ),
            );
        }
        let q = &mut self.params;
        match p {
            Param::X => q.x_m = value,
            Param::Y => q.y_m = value,
            Param::Heading => q.heading_rad = value,
            Param::TrailerHeading => q.trailer_heading_rad = value,
            Param::Speed => q.speed_mps = value,
            Param::Friction => q.friction = value,
            Param::PhysicsHz => q.physics_hz = value,
            Param::Seed => {
                // Integer-valued, set through fmi2SetInteger's range check.
                #[allow(clippy::cast_possible_truncation)]
                let seed = value as i32;
                q.seed = seed;
            }
        }
        // Built again when next needed.
        self.plant = None;
        Status::Ok
    }

    /// `fmi2SetInteger` of one variable.
    pub fn set_integer(&mut self, vr: u32, value: i32) -> Status {
        let v = match self.variable(vr, Type::Integer) {
            Ok(v) => v,
            Err(s) => return s,
        };
        match v.slot {
            Slot::Param(p) => self.set_param(&v, p, f64::from(value)),
            _ => self.fail(
                Status::Error,
                format!("{} is an output: it cannot be set", v.name),
            ),
        }
    }

    /// `fmi2GetReal` of one variable.
    ///
    /// # Errors
    /// The status of a bad value reference.
    pub fn get_real(&mut self, vr: u32) -> Result<f64, Status> {
        let v = self.variable(vr, Type::Real)?;
        Ok(match v.slot {
            Slot::Param(p) => {
                let q = &self.params;
                match p {
                    Param::X => q.x_m,
                    Param::Y => q.y_m,
                    Param::Heading => q.heading_rad,
                    Param::TrailerHeading => q.trailer_heading_rad,
                    Param::Speed => q.speed_mps,
                    Param::Friction => q.friction,
                    Param::PhysicsHz => q.physics_hz,
                    Param::Seed => f64::from(q.seed),
                }
            }
            Slot::Input(i) => self.inputs[i],
            Slot::Output(i) => {
                self.outputs_ready(&v.name)?;
                self.real_outputs[i]
            }
            // An Integer output's slot is never a Real's (the type is checked above).
            Slot::IntOutput(_) => f64::NAN,
        })
    }

    /// Outputs exist from initialization on (the plant built when first needed).
    fn outputs_ready(&mut self, name: &str) -> Result<(), Status> {
        if self.phase == Phase::Instantiated {
            return Err(self.fail(
                Status::Error,
                format!("{name}: outputs are available from fmi2EnterInitializationMode on"),
            ));
        }
        self.ensure_plant();
        Ok(())
    }

    /// `fmi2GetInteger` of one variable.
    ///
    /// # Errors
    /// The status of a bad value reference.
    pub fn get_integer(&mut self, vr: u32) -> Result<i32, Status> {
        let v = self.variable(vr, Type::Integer)?;
        match v.slot {
            Slot::Param(_) | Slot::Input(_) | Slot::Output(_) => Ok(self.params.seed),
            Slot::IntOutput(i) => {
                self.outputs_ready(&v.name)?;
                Ok(self.int_outputs[i])
            }
        }
    }

    /// The time of the plant, s.
    #[must_use]
    pub fn time(&self) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let t = self.start_time + self.steps as f64 * self.h;
        t
    }

    /// `fmi2DoStep`: advances from `t` by `step` with the inputs held, in whole physics
    /// steps.
    pub fn do_step(&mut self, t: f64, step: f64) -> Status {
        match self.phase {
            Phase::Stepping => {}
            Phase::Ended => {
                let why = self.ended.clone().unwrap_or_default();
                return self.fail(
                    Status::Error,
                    format!(
                        "fmi2DoStep: the plant has ended ({why}); restore a saved state or reset"
                    ),
                );
            }
            _ => {
                return self.fail(
                    Status::Error,
                    "fmi2DoStep is only allowed after fmi2ExitInitializationMode".into(),
                );
            }
        }
        let h = self.h;
        if !(step > 0.0) || !step.is_finite() {
            return self.fail(
                Status::Error,
                format!("communicationStepSize = {step}: must be a positive time"),
            );
        }
        let n = (step / h).round();
        #[allow(clippy::cast_precision_loss)]
        if n < 1.0 || (n * h - step).abs() > 1e-9 * step.max(h) || n > u32::MAX as f64 {
            return self.fail(
                Status::Error,
                format!(
                    "communicationStepSize = {step} s is not a whole number of physics steps of {h} s ({} Hz): use a multiple, or set physics_hz",
                    self.params.physics_hz
                ),
            );
        }
        let now = self.time();
        if (t - now).abs() > 0.01 * h + 1e-9 * now.abs() {
            return self.fail(
                Status::Error,
                format!("currentCommunicationPoint = {t} s, but the plant is at {now} s (steps must follow one another; restore a saved state to go back)"),
            );
        }
        if let Some(at) = self.inject_panic_at
            && (now..now + step).contains(&at)
        {
            panic!("injected panic at t = {at} s (AGVLAB_INJECT_PANIC_AT_S)");
        }
        let u = DVector::from_column_slice(&self.inputs);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = n as u64;
        if self.plant.is_none() {
            return self.fail(
                Status::Error,
                "fmi2DoStep: no plant (initialization did not complete)".into(),
            );
        }
        for _ in 0..n {
            let Some(plant) = self.plant.as_mut() else {
                break;
            };
            match plant.step(&u, h) {
                Ok(()) => {
                    self.steps += 1;
                    if self
                        .sensors
                        .as_ref()
                        .is_some_and(|s| self.steps.is_multiple_of(s.every))
                    {
                        self.sample_sensors();
                    }
                }
                Err(fault) => {
                    if fault == PlantFault::Rollover {
                        self.steps += 1;
                    }
                    self.refresh_outputs();
                    let why = match fault {
                        PlantFault::Rollover => format!("rollover at t = {} s", self.time()),
                        PlantFault::NonFinite => format!(
                            "the plant's state stopped being finite at t = {} s",
                            self.time() + h
                        ),
                    };
                    self.phase = Phase::Ended;
                    self.ended = Some(why.clone());
                    return self.fail(
                        Status::Discard,
                        format!("fmi2DoStep: {why}; the plant has ended (fmi2Terminated)"),
                    );
                }
            }
        }
        self.refresh_outputs();
        Status::Ok
    }

    /// The sensors due at the current physics step, a control instant `k`: they read
    /// the plant with the input held over the last period, as the loop's do.
    fn sample_sensors(&mut self) {
        let u = DVector::from_column_slice(&self.inputs);
        let start = self.start_time;
        let (Some(run), Some(plant)) = (self.sensors.as_mut(), self.plant.as_ref()) else {
            return;
        };
        let k = usize::try_from(self.steps / run.every).unwrap_or(usize::MAX);
        let motion = run.suite.needs_motion().then(|| plant.motion()).flatten();
        let steer = plant.steer_servos().map(|(a, _)| (a[0], a[1]));
        let readings = run.suite.sample_body(
            k,
            &crate::sensors::Body {
                truth: plant.truth(),
                motion: motion.as_ref(),
                input: &u,
                steer,
            },
        );
        for r in readings {
            run.latest[r.sensor] = (r.y.iter().copied().collect(), start + r.t_valid_s);
            run.count[r.sensor] += 1;
        }
    }

    fn refresh_outputs(&mut self) {
        let Some(plant) = self.plant.as_ref() else {
            return;
        };
        let truth = plant.truth();
        let mut out = Vec::with_capacity(self.real_outputs.len());
        let motion = plant.motion();
        match self.def.kind {
            VehicleKind::TruckTrailer => {
                out.extend(TrailerAxleModel::from_full(truth).iter());
                out.extend([truth[0], truth[1]]);
                let (speed, yaw_rate) = motion.as_ref().map_or((f64::NAN, f64::NAN), |m| {
                    let body = m.rotation.inverse() * m.velocity;
                    (body.x, m.angular_velocity.z)
                });
                out.extend([speed, yaw_rate]);
            }
            VehicleKind::Car | VehicleKind::Ws4 => out.extend(truth.iter()),
        }
        out.push(motion.as_ref().map_or(f64::NAN, |m| m.position.z));
        let diag = plant.diagnostics();
        out.extend([diag[0], diag[1]]);
        let servos = plant.steer_servos().map_or([f64::NAN; 2], |(a, _)| a);
        out.push(servos[0]);
        if self.def.kind == VehicleKind::Ws4 {
            out.push(servos[1]);
        }
        for (t, fz) in plant.tire_states().iter().zip(plant.normal_loads()) {
            out.extend([t.fx_n, t.fy_n, fz, t.slip_angle_rad, t.slip_ratio]);
        }
        #[allow(clippy::cast_possible_truncation)]
        let lifted = diag[2] as i32;
        let mut ints = vec![lifted];
        if let Some(run) = &self.sensors {
            use crate::estimate::MeasurementModel as _;
            for (i, sensor) in run.suite.sensors().iter().enumerate() {
                let (y, t_valid) = &run.latest[i];
                let channels = sensor.model.output_names().len();
                out.extend((0..channels).map(|j| y.get(j).copied().unwrap_or(f64::NAN)));
                out.push(*t_valid);
                ints.push(run.count[i]);
            }
        }
        debug_assert_eq!(ints.len(), self.int_outputs.len());
        ints.resize(self.int_outputs.len(), 0);
        self.int_outputs = ints;
        debug_assert_eq!(out.len(), self.real_outputs.len());
        out.resize(self.real_outputs.len(), f64::NAN);
        self.real_outputs = out;
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        self.phase = Phase::Terminated;
        Status::Ok
    }

    /// `fmi2Reset`: back to just after instantiation, with the default parameters.
    pub fn reset(&mut self) {
        let def = Arc::clone(&self.def);
        *self = Self::new(def);
    }

    /// Whether the plant has ended (`fmi2Terminated`).
    #[must_use]
    pub fn has_ended(&self) -> bool {
        self.phase == Phase::Ended
    }

    /// Why the plant ended, if it has.
    #[must_use]
    pub fn ended_because(&self) -> Option<&str> {
        self.ended.as_deref()
    }

    /// The plant (after initialization).
    #[must_use]
    pub fn plant(&self) -> Option<&RapierPlant> {
        self.plant.as_ref()
    }

    /// The Real outputs in value-reference order (after initialization).
    #[must_use]
    pub fn real_outputs(&self) -> &[f64] {
        &self.real_outputs
    }

    /// Pushes an informational message (the FFI layer logs it when logging is on).
    pub fn note(&mut self, message: String) {
        self.messages.push((Status::Ok, message));
    }

    /// Replaces this instance's state with a saved one (`fmi2SetFMUstate`), keeping
    /// the messages not yet taken.
    ///
    /// # Errors
    /// When the saved state is of another unit.
    pub fn restore(&mut self, saved: &Self) -> Status {
        if !Arc::ptr_eq(&self.def, &saved.def) && self.def.file.fmu.guid != saved.def.file.fmu.guid
        {
            return self.fail(
                Status::Error,
                "fmi2SetFMUstate: the state is of another FMU".into(),
            );
        }
        let messages = std::mem::take(&mut self.messages);
        *self = saved.clone();
        self.messages = messages;
        Status::Ok
    }
}
