//! The measurements that arrive at each control step: the world's sensors (each reading
//! with its time of validity), or the true design state for an estimator that asks
//! for it (`--estimator truth`).

use nalgebra::{DMatrix, DVector};

use super::scenario::{Scenario, Setup};
use crate::estimate::measurement::LinearMeasurement;
use crate::estimate::{Estimator, Measurement, Source};
use crate::model::DynamicModel;
use crate::plant::{BodyMotion, Plant};
use crate::sensors::{Body, Coordinates, Geometry, Reading, SensorSuite, Tilt};
use crate::spec::vehicle::VehicleKind;

/// The measurements due at step `k`: the world's sensors, or the true design state for
/// an estimator that asks for it.
pub(crate) struct Measurements {
    sensors: SensorSuite,
    names: Vec<String>,
    coords: Coordinates,
    /// The readings handed over at the last step (for the recorders).
    pub(crate) last: Vec<Reading>,
    full_state: LinearMeasurement,
    zero: DMatrix<f64>,
}

impl Measurements {
    /// The readings handed over at the last step, with what `estimator` did with them.
    pub(crate) fn arrived<'a>(&'a self, estimator: &'a dyn Estimator) -> super::Arrived<'a> {
        let verdicts = estimator.verdicts();
        super::Arrived {
            names: &self.names,
            readings: &self.last,
            verdicts: if verdicts.len() == self.last.len() {
                verdicts
            } else {
                &[]
            },
        }
    }

    /// The measurements of `scenario`; `body`: the plant has a body that rolls and
    /// pitches (the IMU's model then includes the tilt of its suspension).
    pub(crate) fn new(scenario: &Scenario, setup: &Setup, body: bool) -> Self {
        let w = &scenario.world;
        let design = &setup.design;
        let nx = design.nx();
        let all: Vec<usize> = (0..nx).collect();
        Self {
            sensors: sensor_suite(scenario, setup, body),
            coords: setup.coords,
            last: Vec::new(),
            names: w
                .sensors
                .iter()
                .enumerate()
                .map(|(i, s)| format!("sensors[{i}]:{}", s.kind.as_str()))
                .collect(),
            full_state: LinearMeasurement::select(
                nx,
                &all,
                design.state_names(),
                design.angle_states(),
            ),
            zero: DMatrix::zeros(nx, nx),
        }
    }

    /// Hands the estimator what arrives at step `k` (time `t`): the sensors read the
    /// plant (its truth in plant coordinates, its body when a sensor is mounted off
    /// the reference point or reads the body, `u` the input applied over the last
    /// period); `design_truth` is the truth in design coordinates.
    pub(crate) fn correct(
        &mut self,
        estimator: &mut dyn Estimator,
        k: usize,
        t: f64,
        plant: &dyn Plant,
        u: &DVector<f64>,
        design_truth: &DVector<f64>,
    ) {
        if estimator.wants_full_state() {
            estimator.correct(&[Measurement {
                source: Source::FullState,
                name: "full_state",
                model: &self.full_state,
                y: design_truth,
                covariance: &self.zero,
                t_valid_s: t,
            }]);
            return;
        }
        let truth = plant.truth();
        let motion = self.sensors.needs_motion().then(|| {
            plant
                .motion()
                .unwrap_or_else(|| planar_motion(self.coords, truth, &plant.derivative(u)))
        });
        let steer = plant
            .steer_servos()
            .map(|(angles, _)| (angles[0], angles[1]));
        self.last = self.sensors.sample_body(
            k,
            &Body {
                truth,
                motion: motion.as_ref(),
                input: u,
                steer,
            },
        );
        let sensors = self.sensors.sensors();
        let due: Vec<Measurement<'_>> = self
            .last
            .iter()
            .map(|r| Measurement {
                source: Source::Sensor(sensors[r.sensor].model.kind()),
                name: &self.names[r.sensor],
                model: &r.model,
                y: &r.y,
                covariance: self.sensors.covariance(r.sensor),
                t_valid_s: r.t_valid_s,
            })
            .collect();
        estimator.correct(&due);
    }
}

/// The world's sensors of `scenario` as a run mounts them (seeded with the run's seed,
/// on its control grid); `body`: the plant has a body that rolls and pitches (the
/// IMU's model then includes the tilt of its suspension, and a road world's grade and
/// bank).
#[must_use]
pub fn sensor_suite(scenario: &Scenario, setup: &Setup, body: bool) -> SensorSuite {
    let w = &scenario.world;
    let v = &scenario.vehicle;
    let geometry =
        matches!(v.vehicle.kind, VehicleKind::Car | VehicleKind::Ws4).then(|| Geometry {
            lf_m: v.chassis.lf_m,
            lr_m: v.chassis.lr_m,
            track_m: v.chassis.track_m,
            wheel_radius_m: v.wheels.radius_m,
        });
    SensorSuite::mounted(
        &w.sensors,
        setup.coords,
        w.rates.control_hz,
        scenario.run.seed,
        geometry,
        setup.design,
    )
    .with_tilt(if body {
        Tilt::of_vehicle(v)
    } else {
        Tilt::default()
    })
    .with_road(
        scenario.road.clone().filter(|_| body),
        w.road.as_ref().map_or(0.0, |r| r.start_m),
    )
}

/// The chassis' motion of a plant without a body (the design-model plant, a user's
/// plant): its truth state and derivative on the ground plane.
fn planar_motion(coords: Coordinates, x: &DVector<f64>, dx: &DVector<f64>) -> BodyMotion {
    match coords {
        Coordinates::Planar => {
            BodyMotion::planar(x[0], x[1], x[4], x[2], x[3], x[5], dx[2], dx[3], dx[5])
        }
        // The truck's tractor: rear-axle centre and heading θ, its velocity from the
        // derivative (the kinematic model has no accelerations to speak of).
        Coordinates::Truck { .. } => {
            let (s, c) = x[2].sin_cos();
            let (vx, vy) = (c * dx[0] + s * dx[1], -s * dx[0] + c * dx[1]);
            BodyMotion::planar(x[0], x[1], x[2], vx, vy, dx[2], 0.0, 0.0, 0.0)
        }
    }
}
