//! The measurements that arrive at each control step: the world's sensors (each reading
//! with its time of validity), or the true design state for an estimator that asks
//! for it (`--estimator truth`).

use nalgebra::{DMatrix, DVector};

use crate::estimate::measurement::LinearMeasurement;
use crate::estimate::{Estimator, Measurement, Source};
use crate::model::DynamicModel;
use crate::plant::Plant;
use crate::sensors::{Reading, SensorSuite};
use crate::sim::report::observer::Arrived;
use crate::sim::setup::{Scenario, Setup, sensor_suite};

/// The measurements due at step `k`: the world's sensors, or the true design state for
/// an estimator that asks for it.
pub(crate) struct Measurements {
    sensors: SensorSuite,
    names: Vec<String>,
    /// The readings handed over at the last step (for the recorders).
    pub(crate) last: Vec<Reading>,
    full_state: LinearMeasurement,
    zero: DMatrix<f64>,
}

impl Measurements {
    /// The readings handed over at the last step, with what `estimator` did with them.
    pub(crate) fn arrived<'a>(&'a self, estimator: &'a dyn Estimator) -> Arrived<'a> {
        let verdicts = estimator.verdicts();
        Arrived {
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
            last: Vec::new(),
            names: w.sensor_names(),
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
        self.last = self.sensors.sample_plant(k, plant, u);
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
