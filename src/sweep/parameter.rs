//! The parameters a sweep can vary, as one table: each [`Parameter`] has one [`Row`]
//! with its name in files, its admissible range, its neutral value, its codes when it
//! chooses between alternatives, which way it makes the task harder, the file key it
//! sets, the sentence that documents it, and how it edits a scenario. A new parameter is
//! a variant and a row; the table's order is [`Parameter::ALL`]'s (checked when the
//! crate compiles).

use serde::{Deserialize, Serialize};

use crate::files::vehicle::{SteeringName, TireModelName, TuningName};
use crate::files::world::{DisturbanceChannel, DisturbanceKind, DisturbanceSpec, PlantEvent};
use crate::sensors::kind::SensorKind;
use crate::sim::setup::Scenario;

/// A parameter a sweep varies (its [`Row`] says what it does). Parameters a design
/// model lacks (the truck has no `I_z`) leave its design unchanged; `plant only` ones
/// are unknown to the controller and estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)] // each variant is documented by its row's `what`
pub enum Parameter {
    DesignIzScale,
    DesignMassScale,
    DesignCfScale,
    DesignCrScale,
    PayloadKg,
    CogHeightM,
    CorneringScale,
    FrictionCoefficient,
    WindGustN,
    RoughnessM,
    SensorNoiseScale,
    GnssBiasM,
    GnssDropoutS,
    ActuatorLagS,
    ActuatorDelayS,
    SpeedMps,
    TireModel,
    Tuning,
    SteeringModel,
    GnssLatencyS,
    GnssOutlierProbability,
    GnssOutlierM,
    ImuGyroBiasStd,
    WheelTicksPerRev,
    LatencyCompensation,
    GateProbability,
    RoadLateralAccelMps2,
    Fidelity,
}

/// Which way a parameter makes the task harder (for the breaking point: the first
/// value, going from the neutral one this way, at which a case breaks).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Harder {
    /// Larger values.
    Up,
    /// Smaller values.
    Down,
    /// Away from the neutral value, either way.
    Both,
}

/// What a parameter sets in the files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sets {
    /// One value of a file key (`(table, key)` in `spec::params`).
    Key(&'static str, &'static str),
    /// Every sensor's `noise_std`, scaled.
    SensorNoise,
}

/// Everything about one parameter.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    /// The parameter.
    pub parameter: Parameter,
    /// The name in files and CSV columns.
    pub name: &'static str,
    /// What it does (the docs' sentence).
    pub what: &'static str,
    /// The admissible range `[lo, hi]` of a value (inside the documented range of the
    /// file key it edits, so every case is a scenario the files could describe).
    pub range: (f64, f64),
    /// The value that changes nothing (`None`: the world's own, e.g. its speed).
    pub neutral: Option<f64>,
    /// The codes 0, 1, … of a parameter that chooses between alternatives (its values
    /// must be one of them, and it is swept on axes, never drawn).
    pub choices: Option<&'static [f64]>,
    /// Which way it makes the task harder.
    pub harder: Harder,
    /// What it sets in the files.
    pub sets: Sets,
    /// Applies a value to a scenario (a resolved world and vehicle).
    pub apply: fn(&mut Scenario, f64),
}

/// A lateral wind gust on the plant: body-y force for 2 s from t = 2 s.
fn wind_gust(s: &mut Scenario, value: f64) {
    if value != 0.0 {
        s.world.disturbances.push(DisturbanceSpec {
            kind: DisturbanceKind::Step,
            channel: DisturbanceChannel::Fy,
            magnitude: value,
            start_s: 2.0,
            end_s: Some(4.0),
            period_s: None,
            ramp_s: None,
            bandwidth_hz: None,
        });
    }
}

/// A plant event at t = 0 (payload or cornering-stiffness scale).
fn event_at_start(s: &mut Scenario, payload_kg: Option<f64>, cornering_scale: Option<f64>) {
    s.world.events.push(PlantEvent {
        t_s: 0.0,
        payload_kg,
        cornering_scale,
    });
}

/// Every sensor of `kind` in the world.
fn sensors_of(
    s: &mut Scenario,
    kind: SensorKind,
) -> impl Iterator<Item = &mut crate::files::world::SensorSpec> {
    s.world.sensors.iter_mut().filter(move |s| s.kind == kind)
}

/// Every GNSS sensor of the world.
fn gnss(s: &mut Scenario) -> impl Iterator<Item = &mut crate::files::world::SensorSpec> {
    s.world
        .sensors
        .iter_mut()
        .filter(|s| s.kind == SensorKind::Gnss)
}

const DESIGN_SCALE: (f64, f64) = (0.1, 10.0);

/// The table, in [`Parameter::ALL`]'s order.
pub const TABLE: [Row; 28] = [
    Row {
        parameter: Parameter::DesignIzScale,
        name: "design_iz_scale",
        what: "the design model's yaw inertia is the vehicle's times this (Tables 8.2/8.4)",
        range: DESIGN_SCALE,
        neutral: Some(1.0),
        choices: None,
        harder: Harder::Both,
        sets: Sets::Key("mismatch", "iz_scale"),
        apply: |s, v| s.world.mismatch.iz_scale = v,
    },
    Row {
        parameter: Parameter::DesignMassScale,
        name: "design_mass_scale",
        what: "the design model's mass is the vehicle's times this",
        range: DESIGN_SCALE,
        neutral: Some(1.0),
        choices: None,
        harder: Harder::Both,
        sets: Sets::Key("mismatch", "mass_scale"),
        apply: |s, v| s.world.mismatch.mass_scale = v,
    },
    Row {
        parameter: Parameter::DesignCfScale,
        name: "design_cf_scale",
        what: "the design model's front cornering stiffness is the vehicle's times this",
        range: DESIGN_SCALE,
        neutral: Some(1.0),
        choices: None,
        harder: Harder::Both,
        sets: Sets::Key("mismatch", "cf_scale"),
        apply: |s, v| s.world.mismatch.cf_scale = v,
    },
    Row {
        parameter: Parameter::DesignCrScale,
        name: "design_cr_scale",
        what: "the design model's rear cornering stiffness is the vehicle's times this",
        range: DESIGN_SCALE,
        neutral: Some(1.0),
        choices: None,
        harder: Harder::Both,
        sets: Sets::Key("mismatch", "cr_scale"),
        apply: |s, v| s.world.mismatch.cr_scale = v,
    },
    Row {
        parameter: Parameter::PayloadKg,
        name: "payload_kg",
        what: "payload at the chassis CoM from t = 0, kg (plant only)",
        range: (0.0, 20_000.0),
        neutral: Some(0.0),
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("events", "payload_kg"),
        apply: |s, v| {
            if v != 0.0 {
                event_at_start(s, Some(v), None);
            }
        },
    },
    Row {
        parameter: Parameter::CogHeightM,
        name: "cog_height_m",
        what: "the plant's CoG height, m (plant only: no design model has it)",
        range: (0.05, 3.0),
        neutral: None,
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("chassis", "cog_height_m"),
        apply: |s, v| s.vehicle.chassis.cog_height_m = v,
    },
    Row {
        parameter: Parameter::CorneringScale,
        name: "cornering_scale",
        what: "the plant's tire cornering stiffness times this from t = 0 (plant only)",
        range: (0.05, 5.0),
        neutral: Some(1.0),
        choices: None,
        harder: Harder::Both,
        sets: Sets::Key("events", "cornering_scale"),
        apply: |s, v| {
            if v != 1.0 {
                event_at_start(s, None, Some(v));
            }
        },
    },
    Row {
        parameter: Parameter::FrictionCoefficient,
        name: "friction_coefficient",
        what: "the plant's tire friction coefficient μ (plant only)",
        range: (0.05, 2.0),
        neutral: None,
        choices: None,
        harder: Harder::Down,
        sets: Sets::Key("tires", "friction_coefficient"),
        apply: |s, v| s.vehicle.tires.friction_coefficient = v,
    },
    Row {
        parameter: Parameter::WindGustN,
        name: "wind_gust_n",
        what: "a lateral wind gust: body-y force for 2 s from t = 2 s, N (plant only)",
        range: (-1e5, 1e5),
        neutral: Some(0.0),
        choices: None,
        harder: Harder::Both,
        sets: Sets::Key("disturbances", "magnitude"),
        apply: wind_gust,
    },
    Row {
        parameter: Parameter::RoughnessM,
        name: "roughness_m",
        what: "road roughness: heightfield amplitude over the path, m (plant only)",
        range: (0.0, 0.5),
        neutral: Some(0.0),
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("ground", "roughness_amplitude_m"),
        apply: |s, v| s.world.ground.roughness_amplitude_m = v,
    },
    Row {
        parameter: Parameter::SensorNoiseScale,
        name: "sensor_noise_scale",
        what: "every sensor's noise standard deviation times this",
        range: (0.0, 1000.0),
        neutral: Some(1.0),
        choices: None,
        harder: Harder::Up,
        sets: Sets::SensorNoise,
        apply: |s, v| {
            for sensor in &mut s.world.sensors {
                sensor.noise_std *= v;
            }
        },
    },
    Row {
        parameter: Parameter::GnssBiasM,
        name: "gnss_bias_m",
        what: "bias on every GNSS channel, m (unknown to the filter)",
        range: (-100.0, 100.0),
        neutral: Some(0.0),
        choices: None,
        harder: Harder::Both,
        sets: Sets::Key("sensors", "bias"),
        apply: |s, v| {
            for sensor in gnss(s) {
                sensor.bias = v;
            }
        },
    },
    Row {
        parameter: Parameter::GnssDropoutS,
        name: "gnss_dropout_s",
        what: "a GNSS dropout of this length from t = 2 s, s",
        range: (0.0, 60.0),
        neutral: Some(0.0),
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("sensors", "dropout_s"),
        apply: |s, v| {
            if v > 0.0 {
                for sensor in gnss(s) {
                    sensor.dropout_start_s = 2.0;
                    sensor.dropout_s = v;
                }
            }
        },
    },
    Row {
        parameter: Parameter::ActuatorLagS,
        name: "actuator_lag_s",
        what: "first-order lag on every actuator, s",
        range: (0.0, 2.0),
        neutral: Some(0.0),
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("actuators", "lag_s"),
        apply: |s, v| s.world.actuators.lag_s = v,
    },
    Row {
        parameter: Parameter::ActuatorDelayS,
        name: "actuator_delay_s",
        what: "transport delay on every actuator, s",
        range: (0.0, 1.0),
        neutral: Some(0.0),
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("actuators", "delay_s"),
        apply: |s, v| s.world.actuators.delay_s = v,
    },
    Row {
        parameter: Parameter::SpeedMps,
        name: "speed_mps",
        what: "the reference speed, m/s (path worlds)",
        range: (0.5, 60.0),
        neutral: None,
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("reference", "speed_mps"),
        apply: |s, v| s.world.reference.speed_mps = v,
    },
    Row {
        parameter: Parameter::TireModel,
        name: "tire_model",
        what: "the plant's tire model: 0 the vehicle file's linear tires, 1 its Magic \
               Formula tires (the vehicle needs a `[tires.magic_formula]` table) (plant only)",
        range: (0.0, 1.0),
        neutral: None,
        choices: Some(&[0.0, 1.0]),
        harder: Harder::Up,
        sets: Sets::Key("tires", "model"),
        // Checked when the sweep loads: 1 only where the vehicle has MF tires.
        apply: |s, v| {
            let tires = &mut s.vehicle.tires;
            if v == 0.0 {
                tires.model = TireModelName::Linear;
                tires.magic_formula = None;
            } else {
                tires.model = TireModelName::MagicFormula;
            }
        },
    },
    Row {
        parameter: Parameter::Tuning,
        name: "tuning",
        what: "the H∞/LQR tuning: 0 the vehicle file's fixed weights, 1 its speed schedule \
               (the vehicle needs `[[controller.schedule]]`), 2 the chapter's `Q = I`, \
               `R = 0.01 I`",
        range: (0.0, 2.0),
        neutral: None,
        choices: Some(&[0.0, 1.0, 2.0]),
        harder: Harder::Up,
        sets: Sets::Key("controller", "tuning"),
        // Checked when the sweep loads: 1 only where the vehicle has a schedule.
        apply: |s, v| {
            s.vehicle.controller.tuning = match v {
                0.0 => TuningName::Fixed,
                1.0 => TuningName::Scheduled,
                _ => TuningName::Chapter,
            };
        },
    },
    Row {
        parameter: Parameter::SteeringModel,
        name: "steering_model",
        what: "the design model's steering: 0 an input (the chapter's), 1 the servo as \
               design states and the rate as the input (`[model] steering = \"servo\"`; \
               car and 4WS)",
        range: (0.0, 1.0),
        neutral: None,
        choices: Some(&[0.0, 1.0]),
        harder: Harder::Up,
        sets: Sets::Key("model", "steering"),
        apply: |s, v| {
            s.vehicle.model.steering = if v == 0.0 {
                SteeringName::Input
            } else {
                SteeringName::Servo
            };
        },
    },
    Row {
        parameter: Parameter::GnssLatencyS,
        name: "gnss_latency_s",
        what: "every GNSS receiver's latency, from a reading's instant of validity to its delivery, s",
        range: (0.0, 2.0),
        neutral: None,
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("sensors", "latency_s"),
        apply: |s, v| {
            for sensor in gnss(s) {
                sensor.latency_s = v;
            }
        },
    },
    Row {
        parameter: Parameter::GnssOutlierProbability,
        name: "gnss_outlier_probability",
        what: "every GNSS receiver's chance of a multipath outlier per reading (of `gnss_outlier_m`, else the world's size, else 5 m)",
        range: (0.0, 1.0),
        neutral: Some(0.0),
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("sensors", "outlier_probability"),
        apply: |s, v| {
            for sensor in gnss(s) {
                sensor.outlier_probability = v;
                if v > 0.0 && sensor.outlier_m == 0.0 {
                    sensor.outlier_m = 5.0;
                }
            }
        },
    },
    Row {
        parameter: Parameter::GnssOutlierM,
        name: "gnss_outlier_m",
        what: "the size of every GNSS receiver's multipath outliers, m",
        range: (0.0, 1000.0),
        neutral: None,
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("sensors", "outlier_m"),
        apply: |s, v| {
            for sensor in gnss(s) {
                sensor.outlier_m = v;
            }
        },
    },
    Row {
        parameter: Parameter::ImuGyroBiasStd,
        name: "imu_gyro_bias_std",
        what: "every IMU's wandering gyro bias (stationary std of its Gauss–Markov process), rad/s",
        range: (0.0, 100.0),
        neutral: None,
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("sensors", "bias_std"),
        apply: |s, v| {
            for sensor in sensors_of(s, SensorKind::Imu) {
                sensor.bias_std = v;
            }
        },
    },
    Row {
        parameter: Parameter::WheelTicksPerRev,
        name: "wheel_ticks_per_rev",
        what: "every wheel encoder's ticks per revolution (fewer: coarser; 0: continuous)",
        range: (0.0, 1e6),
        neutral: None,
        choices: None,
        harder: Harder::Down,
        sets: Sets::Key("sensors", "ticks_per_rev"),
        apply: |s, v| {
            for sensor in sensors_of(s, SensorKind::WheelSpeed) {
                sensor.ticks_per_rev = v.round();
            }
        },
    },
    Row {
        parameter: Parameter::LatencyCompensation,
        name: "latency_compensation",
        what: "the filter's latency compensation: 0 off (a late reading applied when it arrives), 1 on",
        range: (0.0, 1.0),
        neutral: None,
        choices: Some(&[0.0, 1.0]),
        harder: Harder::Down,
        sets: Sets::Key("estimator", "latency_compensation"),
        apply: |s, v| s.vehicle.estimator.latency_compensation = v > 0.5,
    },
    Row {
        parameter: Parameter::GateProbability,
        name: "gate_probability",
        what: "every sensor's innovation gate probability (0: no gate)",
        range: (0.0, 1.0),
        neutral: None,
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("sensors", "gate_probability"),
        apply: |s, v| {
            for sensor in &mut s.world.sensors {
                sensor.gate_probability = Some(v);
            }
        },
    },
    Row {
        parameter: Parameter::RoadLateralAccelMps2,
        name: "road_lateral_accel_mps2",
        what: "a road world's lateral-acceleration limit, m/s²: the speed in its curves, \
               v = √(a_y/|κ|) (road worlds)",
        range: (0.1, 10.0),
        neutral: None,
        choices: None,
        harder: Harder::Up,
        sets: Sets::Key("road", "lateral_accel_mps2"),
        apply: |s, v| {
            if let Some(r) = s.world.road.as_mut() {
                r.lateral_accel_mps2 = v;
            }
        },
    },
    Row {
        parameter: Parameter::Fidelity,
        name: "fidelity",
        what: "the Rapier truth plant's fidelity: 0 the multibody, 1 the reduced plant (one \
               rigid chassis, ray-cast suspension), to compare the two or to run a campaign \
               on the faster one (plant only)",
        range: (0.0, 1.0),
        neutral: None,
        choices: Some(&[0.0, 1.0]),
        harder: Harder::Up,
        sets: Sets::Key("plant", "fidelity"),
        apply: |s, v| {
            s.world.plant.fidelity = if v == 0.0 {
                crate::files::world::Fidelity::Multibody
            } else {
                crate::files::world::Fidelity::Reduced
            };
        },
    },
];

// The table's rows are in the enum's order: `Parameter::row` indexes it.
const _: () = {
    let mut i = 0;
    while i < TABLE.len() {
        assert!(TABLE[i].parameter as usize == i);
        i += 1;
    }
};

impl Parameter {
    /// Every parameter, in column order.
    pub const ALL: [Self; 28] = {
        let mut all = [Self::DesignIzScale; 28];
        let mut i = 0;
        while i < TABLE.len() {
            all[i] = TABLE[i].parameter;
            i += 1;
        }
        all
    };

    /// The parameter's row of [`TABLE`].
    #[must_use]
    pub fn row(self) -> &'static Row {
        &TABLE[self as usize]
    }

    /// The name in files and CSV columns.
    #[must_use]
    pub fn name(self) -> &'static str {
        self.row().name
    }

    /// The codes of a parameter that chooses between alternatives.
    #[must_use]
    pub fn choices(self) -> Option<&'static [f64]> {
        self.row().choices
    }

    /// The value that changes nothing (`None`: the world's own).
    #[must_use]
    pub fn neutral(self) -> Option<f64> {
        self.row().neutral
    }

    /// The admissible range `[lo, hi]` of a value.
    #[must_use]
    pub fn range(self) -> (f64, f64) {
        self.row().range
    }

    /// Which way it makes the task harder.
    #[must_use]
    pub fn harder(self) -> Harder {
        self.row().harder
    }

    /// The file key this parameter sets, when it sets one value directly
    /// (`(table, key)` in `spec::params`).
    #[must_use]
    pub fn file_key(self) -> Option<(&'static str, &'static str)> {
        match self.row().sets {
            Sets::Key(table, key) => Some((table, key)),
            Sets::SensorNoise => None,
        }
    }

    /// Applies `value` to `scenario` (a resolved world and vehicle).
    pub fn apply(self, scenario: &mut Scenario, value: f64) {
        (self.row().apply)(scenario, value);
    }
}

/// The Markdown table of the sweep parameters: what each does, its range and the file
/// key it edits (docs/src/sweeps.md).
#[must_use]
pub fn parameters_markdown() -> String {
    use std::fmt::Write as _;
    let show = crate::files::params::show;
    let mut out = String::from("| parameter | what | range | sets |\n|---|---|---|---|\n");
    for row in &TABLE {
        let (lo, hi) = row.range;
        let sets = match row.sets {
            Sets::Key(t, k) => format!("`{t}.{k}`"),
            Sets::SensorNoise => "every `sensors.noise_std` × this".to_owned(),
        };
        let _ = writeln!(
            out,
            "| `{}` | {} | [{}, {}] | {sets} |",
            row.name,
            row.what,
            show(lo),
            show(hi)
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::setup::{ControllerChoice, PlantChoice};
    use std::path::Path;

    #[test]
    fn names_are_the_files_spelling() {
        for p in Parameter::ALL {
            let json = serde_json::to_string(&p).expect("serializes");
            assert_eq!(json, format!("\"{}\"", p.name()));
        }
    }

    #[test]
    fn neutral_values_and_codes_lie_in_the_range() {
        for row in &TABLE {
            let (lo, hi) = row.range;
            assert!(lo < hi, "{}", row.name);
            for v in row.neutral.iter().chain(row.choices.unwrap_or(&[])) {
                assert!((lo..=hi).contains(v), "{}: {v}", row.name);
            }
        }
    }

    #[test]
    fn every_parameter_edits_the_scenario_it_names() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let load = |world: &str| {
            Scenario::load(
                &root.join("worlds").join(world),
                None,
                ControllerChoice::Hinf,
                crate::sim::setup::EstimatorChoice::HinfKf,
                PlantChoice::Rapier,
                None,
            )
            .expect("loads")
        };
        // The truck (fixed tuning) for the chapter's parameters; a world with an IMU and
        // encoders for the sensors'.
        let (truck, agv) = (
            load("truck_setpoint_1.toml"),
            load("car_agv_lane_change.toml"),
        );
        for p in Parameter::ALL {
            let base = if p == Parameter::RoadLateralAccelMps2 {
                load("road_car_urban.toml")
            } else if matches!(p, Parameter::ImuGyroBiasStd | Parameter::WheelTicksPerRev) {
                agv.clone()
            } else {
                truck.clone()
            };
            let (lo, hi) = p.range();
            // A value off neutral inside the range.
            let v = p.neutral().map_or(0.5 * (lo + hi), |n| {
                if n + 0.5 <= hi {
                    n + 0.5
                } else {
                    0.5 * (lo + n)
                }
            });
            let mut s = base.clone();
            p.apply(&mut s, v);
            assert_ne!(s, base, "{} = {v} changed nothing", p.name());
            // And the neutral value changes nothing the run would see.
            if let Some(n) = p.neutral() {
                let mut s = base.clone();
                p.apply(&mut s, n);
                assert_eq!(s, base, "{} = {n} (neutral) changed the scenario", p.name());
            }
        }
    }

    #[test]
    fn every_parameter_range_lies_in_the_file_range_it_edits() {
        for p in Parameter::ALL {
            let Some((table, key)) = p.file_key() else {
                continue;
            };
            let rule = crate::files::params::lookup(table, key)
                .map(|r| r.rule)
                .unwrap_or_else(|| panic!("{table}.{key} is not registered"));
            let crate::files::params::Rule::Range(flo, fhi) = rule else {
                // A choice coded as a number (0 linear, 1 Magic Formula tires).
                assert!(p.choices().is_some(), "{table}.{key} is not a range");
                continue;
            };
            let (lo, hi) = p.range();
            assert!(
                flo <= lo && hi <= fhi,
                "{}: [{lo}, {hi}] is not inside {table}.{key} [{flo}, {fhi}]",
                p.name()
            );
        }
    }
}
