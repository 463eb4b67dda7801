//! Sensors as vehicles have them: what each reads of the truth plant, how it errs, and
//! when its reading arrives.
//!
//! A sensor reads the *truth* (the plant's state, or the chassis as a body:
//! [`truth`]) at its own rate, on the control grid; it offers the estimator a
//! measurement model on the *design* state ([`model`]; for the truck the two
//! coordinates differ). Each reading carries its **time of validity** and arrives
//! `latency_s` (plus jitter) later, at the first control instant after that: a
//! time-ordered estimator re-applies it where it belongs. Beyond white noise a sensor
//! may have a constant bias, a wandering one (first-order Gauss–Markov), outages
//! (listed windows and seeded random ones) and multipath outliers ([`errors`]).
//!
//! Streams are ChaCha8 seeded with the run's seed: the white noise of sensor `i` is
//! stream `i` (as it always was), each other process its own stream, so runs are
//! bit-identical for a seed, a sensor's noise does not depend on the sensors before it,
//! and turning a process on does not change the others' draws.

pub mod errors;
pub mod kind;
pub mod model;
pub mod truth;

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::estimate::MeasurementModel;
use crate::files::world::SensorSpec;
use crate::model::any::AnyModel;
use crate::plant::{BodyMotion, Plant};
use errors::{Delay, GaussMarkov, Outages, Outliers};
pub use kind::SensorKind;
pub use model::{Coordinates, Geometry, SensorModel, Tilt};

/// One sensor with its schedule, noise and error processes.
#[derive(Debug, Clone)]
pub struct Sensor {
    /// Measurement model (design coordinates).
    pub model: SensorModel,
    every_steps: usize,
    period_s: f64,
    /// White noise per channel.
    noise: Vec<f64>,
    bias: f64,
    r: DMatrix<f64>,
    rng: ChaCha8Rng,
    /// Control steps `[from, to)` without readings.
    dropout: (usize, usize),
    wander: GaussMarkov,
    outages: Outages,
    outliers: Outliers,
    delay: Delay,
    ticks_per_rev: f64,
    /// The wheels' angles at the last sample (encoders).
    angles: Option<Vec<f64>>,
    /// The body's velocity and angular velocity at the last sample (IMU: it reports
    /// the mean acceleration over its period, as a real one integrates its samples).
    rates: Option<[nalgebra::Vector3<f64>; 2]>,
}

impl Sensor {
    /// The random outage windows drawn so far.
    #[must_use]
    pub fn random_outages(&self) -> &[[f64; 2]] {
        &self.outages.drawn
    }
}

/// A reading: the sensor's index, the measured vector, the instant it is valid for,
/// and its model (at the input applied then).
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    /// Index of the sensor in the suite.
    pub sensor: usize,
    /// The reading.
    pub y: DVector<f64>,
    /// The instant the reading is valid for, s.
    pub t_valid_s: f64,
    /// When it arrived (the control instant it was handed over), s.
    pub t_arrival_s: f64,
    /// Its model on the design state.
    pub model: SensorModel,
    /// Whether it was made an outlier (the truth of the record; the estimator is not
    /// told).
    pub outlier: bool,
}

/// What the sensors read at a control instant: the truth state (plant coordinates),
/// the chassis' motion (when a sensor needs it) and the input applied over the last
/// period.
#[derive(Debug, Clone, Copy)]
pub struct Body<'a> {
    /// The truth state.
    pub truth: &'a DVector<f64>,
    /// The chassis as a body.
    pub motion: Option<&'a BodyMotion>,
    /// The applied input.
    pub input: &'a DVector<f64>,
    /// The road-wheel steer angles `(front, rear)`, rad, when the plant has steering
    /// servos (else the encoders take them from the input).
    pub steer: Option<(f64, f64)>,
}

/// A reading on its way: due at control step `arrival`.
#[derive(Debug, Clone)]
struct Pending {
    arrival: usize,
    reading: Reading,
}

/// All sensors of a run.
#[derive(Debug, Clone)]
pub struct SensorSuite {
    sensors: Vec<Sensor>,
    control_hz: f64,
    queue: Vec<Pending>,
    coords: Coordinates,
}

/// The floor of a declared noise (a zero `noise_std` would make `R` singular).
const NOISE_FLOOR: f64 = 1e-6;

impl SensorSuite {
    /// Builds the suite from the world's sensor list for the kinds that read the
    /// state alone (the IMU and the encoders need [`Self::mounted`]). The estimator's
    /// `R` is the declared noise (a bias is unknown to it); a zero `noise_std` gets a
    /// floor of 1e-6 in `R` so the update stays well posed.
    #[must_use]
    pub fn new(specs: &[SensorSpec], coords: Coordinates, control_hz: f64, seed: u64) -> Self {
        Self::build(specs, coords, control_hz, seed, None, None)
    }

    /// The suite on a vehicle: the design model the IMU's and the encoders' models go
    /// through, and the wheels' geometry (car, 4WS).
    #[must_use]
    pub fn mounted(
        specs: &[SensorSpec],
        coords: Coordinates,
        control_hz: f64,
        seed: u64,
        geometry: Option<Geometry>,
        design: AnyModel,
    ) -> Self {
        Self::build(specs, coords, control_hz, seed, geometry, Some(design))
    }

    /// The suite with the chassis' `tilt` in the IMUs' models.
    #[must_use]
    pub fn with_tilt(mut self, tilt: Tilt) -> Self {
        for s in &mut self.sensors {
            s.model = s.model.clone().with_tilt(tilt);
        }
        self
    }

    /// The suite on a road world's map (the IMUs read gravity through its grade and
    /// bank; `None`: no change).
    #[must_use]
    pub fn with_road(
        mut self,
        road: Option<std::sync::Arc<crate::road::RoadTrack>>,
        start_m: f64,
    ) -> Self {
        if road.is_some() {
            for s in &mut self.sensors {
                s.model = s.model.clone().with_road(road.clone(), start_m);
            }
        }
        self
    }

    fn build(
        specs: &[SensorSpec],
        coords: Coordinates,
        control_hz: f64,
        seed: u64,
        geometry: Option<Geometry>,
        design: Option<AnyModel>,
    ) -> Self {
        let sensors = specs
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let model = match design {
                    Some(d) => SensorModel::mounted(s.kind, coords, s.lever_arm_m, geometry, d),
                    None => SensorModel::new(s.kind, coords),
                };
                let ny = model.ny();
                let noise: Vec<f64> = match s.kind {
                    SensorKind::Imu => vec![s.noise_std, s.accel_noise_std, s.accel_noise_std],
                    _ => vec![s.noise_std; ny],
                };
                // The white noise: stream i, as it always was.
                let rng = errors::stream(seed, i, 0);
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let every_steps = ((control_hz / s.rate_hz).round() as usize).max(1);
                #[allow(clippy::cast_precision_loss)]
                let period_s = every_steps as f64 / control_hz;
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let step_of = |t: f64| (t * control_hz).round().max(0.0) as usize;
                // Declared noise: the white noise, and an encoder's quantization
                // (uniform over one tick per period: variance q²/12).
                let quantization = if s.kind == SensorKind::WheelSpeed && s.ticks_per_rev > 0.0 {
                    let q = std::f64::consts::TAU / s.ticks_per_rev / period_s;
                    q * q / 12.0
                } else {
                    0.0
                };
                // What the estimator assumes: the white noise, or the world's own figure.
                let assumed: Vec<f64> = match s.filter_std.as_slice() {
                    [] => noise.clone(),
                    [one] => vec![*one; ny],
                    many => (0..ny)
                        .map(|c| many.get(c).copied().unwrap_or(noise[c]))
                        .collect(),
                };
                let var: Vec<f64> = assumed
                    .iter()
                    .map(|n| n.max(NOISE_FLOOR).powi(2) + quantization)
                    .collect();
                let (bias_std, bias_time) = match s.kind {
                    SensorKind::Imu => (
                        vec![s.bias_std, s.accel_bias_std, s.accel_bias_std],
                        vec![s.bias_time_s, s.accel_bias_time_s, s.accel_bias_time_s],
                    ),
                    _ => (vec![s.bias_std; ny], vec![s.bias_time_s; ny]),
                };
                Sensor {
                    dropout: (
                        step_of(s.dropout_start_s),
                        step_of(s.dropout_start_s + s.dropout_s),
                    ),
                    model,
                    every_steps,
                    period_s,
                    noise,
                    bias: s.bias,
                    r: DMatrix::from_diagonal(&DVector::from_vec(var)),
                    rng,
                    wander: GaussMarkov::new(bias_std, bias_time, errors::stream(seed, i, 1)),
                    outages: Outages::new(
                        s.outages.clone(),
                        s.outage_rate_per_min,
                        s.outage_mean_s,
                        errors::stream(seed, i, 2),
                    ),
                    outliers: Outliers::new(
                        s.outlier_probability,
                        s.outlier_m,
                        errors::stream(seed, i, 3),
                    ),
                    delay: Delay::new(s.latency_s, s.latency_jitter_s, errors::stream(seed, i, 4)),
                    ticks_per_rev: s.ticks_per_rev,
                    angles: None,
                    rates: None,
                }
            })
            .collect();
        Self {
            sensors,
            control_hz,
            queue: Vec::new(),
            coords,
        }
    }

    /// The sensors.
    #[must_use]
    pub fn sensors(&self) -> &[Sensor] {
        &self.sensors
    }

    /// Noise covariance `R` of sensor `i`.
    #[must_use]
    pub fn covariance(&self, i: usize) -> &DMatrix<f64> {
        &self.sensors[i].r
    }

    /// Whether some sensor reads the chassis as a body (an antenna or IMU off the
    /// reference point, an IMU, encoders).
    #[must_use]
    pub fn needs_motion(&self) -> bool {
        self.sensors.iter().any(|s| {
            let l = s.model.lever();
            matches!(s.model.kind(), SensorKind::Imu | SensorKind::WheelSpeed)
                || (s.model.kind() == SensorKind::Gnss
                    && (l[0] != 0.0 || l[1] != 0.0 || l[2] != 0.0))
        })
    }

    /// Readings due at control step `k` of the truth `x` (plant coordinates), for
    /// suites of the kinds that read the state alone.
    pub fn sample(&mut self, k: usize, x: &DVector<f64>) -> Vec<Reading> {
        let none = DVector::zeros(0);
        self.sample_body(
            k,
            &Body {
                truth: x,
                motion: None,
                input: &none,
                steer: None,
            },
        )
    }

    /// The readings that arrive at control step `k` of `plant`, driven by `u` (the
    /// input held over the last period): its truth, its chassis as a body (for a plant
    /// without one, the design-model plant or a user's, the truth and its derivative on
    /// the ground plane) and its steering servos, as [`Self::sample_body`] reads them.
    /// The loop's sensors and the FMU's sensor outputs are sampled here.
    pub fn sample_plant(&mut self, k: usize, plant: &dyn Plant, u: &DVector<f64>) -> Vec<Reading> {
        let truth = plant.truth();
        let motion = self.needs_motion().then(|| {
            plant
                .motion()
                .unwrap_or_else(|| planar_motion(self.coords, truth, &plant.derivative(u)))
        });
        let steer = plant
            .steer_servos()
            .map(|(angles, _)| (angles[0], angles[1]));
        self.sample_body(
            k,
            &Body {
                truth,
                motion: motion.as_ref(),
                input: u,
                steer,
            },
        )
    }

    /// The readings that arrive at control step `k`: each sensor due at `k` reads
    /// `body`, and every reading whose delivery falls on or before `k` is handed over,
    /// in order of arrival, then sensor, then validity.
    pub fn sample_body(&mut self, k: usize, body: &Body<'_>) -> Vec<Reading> {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 / self.control_hz;
        for i in 0..self.sensors.len() {
            if let Some(p) = self.read(i, k, t, body) {
                self.queue.push(p);
            }
        }
        let (now, later): (Vec<Pending>, Vec<Pending>) = std::mem::take(&mut self.queue)
            .into_iter()
            .partition(|p| p.arrival <= k);
        self.queue = later;
        let mut now = now;
        now.sort_by(|a, b| {
            (a.arrival, a.reading.sensor)
                .cmp(&(b.arrival, b.reading.sensor))
                .then(a.reading.t_valid_s.total_cmp(&b.reading.t_valid_s))
        });
        now.into_iter()
            .map(|mut p| {
                p.reading.t_arrival_s = t;
                p.reading
            })
            .collect()
    }

    /// Sensor `i`'s reading at step `k` (time `t`), on its way, if it is due and not
    /// out.
    fn read(&mut self, i: usize, k: usize, t: f64, body: &Body<'_>) -> Option<Pending> {
        let control_hz = self.control_hz;
        let s = &mut self.sensors[i];
        if !k.is_multiple_of(s.every_steps) || (s.dropout.0..s.dropout.1).contains(&k) {
            return None;
        }
        if s.outages.is_out(t) {
            return None;
        }
        let clean = clean_reading(s, body)?;
        let mut y = DVector::from_iterator(
            clean.len(),
            clean.iter().zip(&s.noise).map(|(v, std)| {
                let n: f64 = s.rng.sample(StandardNormal);
                v + s.bias + std * n
            }),
        );
        if s.wander.is_active() {
            for (v, b) in y.iter_mut().zip(s.wander.advance(s.period_s)) {
                *v += b;
            }
        }
        let offset = s.outliers.draw(y.len());
        let outlier = offset.is_some();
        if let Some(o) = offset {
            for (v, d) in y.iter_mut().zip(o) {
                *v += d;
            }
        }
        let delay = s.delay.draw();
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let arrival = if delay > 0.0 {
            ((t + delay) * control_hz - 1e-9).ceil().max(0.0) as usize
        } else {
            k
        };
        let model = if s.model.reads_input() {
            s.model.at_input(body.input)
        } else {
            s.model.clone()
        };
        Some(Pending {
            arrival: arrival.max(k),
            reading: Reading {
                sensor: i,
                y,
                t_valid_s: t,
                t_arrival_s: t,
                model,
                outlier,
            },
        })
    }
}

/// The noise-free reading of sensor `s` now (`None`: an encoder's first sample, which
/// only starts its count).
fn clean_reading(s: &mut Sensor, body: &Body<'_>) -> Option<DVector<f64>> {
    let lever = s.model.lever();
    let off_centre = lever.iter().any(|v| *v != 0.0);
    let nan = |n: usize| DVector::from_element(n, f64::NAN);
    match s.model.kind() {
        SensorKind::Gnss if off_centre => Some(body.motion.map_or_else(
            || s.model.of_truth(body.truth),
            |m| truth::antenna(m, lever),
        )),
        SensorKind::Imu => Some(body.motion.map_or_else(
            || nan(3),
            |m| {
                // The mean accelerations over the sample period (the first sample: the
                // plant's last step's).
                let now = [m.velocity, m.angular_velocity];
                let mut mean = m.clone();
                if let Some([v, w]) = s.rates.replace(now) {
                    mean.acceleration = (now[0] - v) / s.period_s;
                    mean.angular_acceleration = (now[1] - w) / s.period_s;
                }
                truth::imu(&mean, lever)
            },
        )),
        SensorKind::WheelSpeed => {
            let m = body.motion?;
            let now = match &m.wheel_angles_rad {
                Some(a) => a.clone(),
                // A plant without spinning wheels: the encoders turn with the rolling
                // speed of the body's motion (rectangle rule over the period).
                None => {
                    let g = s.model.geometry()?;
                    let steer = body
                        .steer
                        .unwrap_or_else(|| s.model.at_input(body.input).steer_angles(body.truth));
                    let rates = truth::rolling_rates(m, &g, steer);
                    let before = s.angles.clone().unwrap_or_else(|| vec![0.0; 4]);
                    before
                        .iter()
                        .zip(rates)
                        .map(|(a, w)| a + w * s.period_s)
                        .collect()
                }
            };
            let before = s.angles.replace(now.clone())?;
            Some(DVector::from_vec(truth::encoder_rates(
                &before,
                &now,
                s.ticks_per_rev,
                s.period_s,
            )))
        }
        _ => Some(s.model.of_truth(body.truth)),
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropout_silences_a_sensor_for_its_window_only() {
        let spec = SensorSpec {
            dropout_start_s: 1.0,
            dropout_s: 0.5,
            ..SensorSpec::new(SensorKind::Gnss, 10.0, 0.1)
        };
        let mut suite = SensorSuite::new(&[spec], Coordinates::Planar, 100.0, 3);
        let x = DVector::zeros(6);
        let due: Vec<usize> = (0..300)
            .filter(|&k| !suite.sample(k, &x).is_empty())
            .collect();
        // 10 Hz over 3 s is 30 readings; the 0.5 s dropout from 1 s removes 5 (k = 100..150).
        assert_eq!(due.len(), 25);
        assert!(due.iter().all(|k| !(100..150).contains(k)));
        assert!(due.contains(&90) && due.contains(&150));
    }

    #[test]
    fn a_late_reading_arrives_after_its_latency_with_its_instant_of_validity() {
        let spec = SensorSpec {
            latency_s: 0.15,
            ..SensorSpec::new(SensorKind::Gnss, 10.0, 0.1)
        };
        let mut suite = SensorSuite::new(&[spec], Coordinates::Planar, 100.0, 3);
        let x = DVector::zeros(6);
        let got: Vec<(usize, f64)> = (0..100)
            .flat_map(|k| {
                suite
                    .sample(k, &x)
                    .into_iter()
                    .map(move |r| (k, r.t_valid_s))
            })
            .collect();
        // Valid at 0.0, 0.1, …; delivered 15 steps later.
        assert_eq!(got.first().map(|g| g.0), Some(15));
        for (k, t) in &got {
            #[allow(clippy::cast_precision_loss)]
            let arrival = *k as f64 / 100.0;
            assert!((arrival - t - 0.15).abs() < 1e-9, "{k} {t}");
        }
        assert_eq!(got.len(), 9); // valid 0.0 … 0.8, delivered by 0.99
    }

    #[test]
    fn turning_an_error_process_on_leaves_the_white_noise_draws_alone() {
        let x = DVector::from_column_slice(&[1.0, 2.0, 0.0, 0.0, 0.0, 0.0]);
        let plain = SensorSpec::new(SensorKind::Gnss, 100.0, 0.1);
        let wandering = SensorSpec {
            bias_std: 0.5,
            ..plain.clone()
        };
        let mut a = SensorSuite::new(&[plain], Coordinates::Planar, 100.0, 8);
        let mut b = SensorSuite::new(&[wandering], Coordinates::Planar, 100.0, 8);
        let mut bias =
            errors::GaussMarkov::new(vec![0.5; 2], vec![300.0; 2], errors::stream(8, 0, 1));
        for k in 0..50 {
            let (ya, yb) = (&suite_y(&mut a, k, &x), &suite_y(&mut b, k, &x));
            let db = bias.advance(0.01);
            for c in 0..2 {
                assert!((yb[c] - ya[c] - db[c]).abs() < 1e-12);
            }
        }
    }

    fn suite_y(s: &mut SensorSuite, k: usize, x: &DVector<f64>) -> DVector<f64> {
        s.sample(k, x).pop().expect("a reading").y
    }
}
