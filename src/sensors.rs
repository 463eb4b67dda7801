//! Sensors: rates, white noise, bias; one seeded random stream per sensor.
//!
//! A sensor reads the *truth* in the plant's coordinates and offers the estimator a
//! measurement model in the *design* coordinates (for the truck they differ: truth is the
//! 6-state (8.70), the design model the trailer-axle model). Streams are ChaCha8 seeded
//! with the run's seed, stream number = sensor index, so runs are bit-identical for a
//! seed and independent of how many other sensors there are before a given one's draws.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::estimate::MeasurementModel;
use crate::spec::world::{SensorKind, SensorSpec};

/// Which coordinates the vehicle's truth and design states use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Coordinates {
    /// Car and 4WS: truth and design both `[X, Y, V_x, V_y, ψ, r]`.
    Planar,
    /// Truck: truth `[x_t, y_t, θ, x_i, y_i, ψ]`, design `[x_i, y_i, θ, ψ]`.
    Truck {
        /// Hitch to trailer axle, m.
        hitch_to_axle_m: f64,
    },
}

/// The measurement model of one sensor on the design state.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorModel {
    kind: SensorKind,
    coords: Coordinates,
    angles: Vec<usize>,
}

impl SensorModel {
    /// The model of a `kind` sensor in `coords`.
    #[must_use]
    pub fn new(kind: SensorKind, coords: Coordinates) -> Self {
        let angles = if matches!(kind, SensorKind::Heading | SensorKind::Hitch) {
            vec![0]
        } else {
            Vec::new()
        };
        Self {
            kind,
            coords,
            angles,
        }
    }

    /// What it measures.
    #[must_use]
    pub fn kind(&self) -> SensorKind {
        self.kind
    }

    /// The noise-free reading of the truth state (plant coordinates).
    #[must_use]
    pub fn of_truth(&self, x: &DVector<f64>) -> DVector<f64> {
        match (self.coords, self.kind) {
            (Coordinates::Planar, _) => self.h(x),
            (Coordinates::Truck { .. }, SensorKind::Gnss) => {
                DVector::from_column_slice(&[x[0], x[1]])
            }
            (Coordinates::Truck { .. }, SensorKind::Heading) => DVector::from_column_slice(&[x[2]]),
            (Coordinates::Truck { .. }, _) => DVector::from_column_slice(&[x[2] - x[5]]),
        }
    }
}

impl MeasurementModel for SensorModel {
    fn ny(&self) -> usize {
        match self.kind {
            SensorKind::Velocity | SensorKind::Gnss => 2,
            SensorKind::Heading | SensorKind::YawRate | SensorKind::Hitch => 1,
        }
    }

    fn output_names(&self) -> Vec<String> {
        let names: &[&str] = match (self.coords, self.kind) {
            (_, SensorKind::Velocity) => &["vx_mps", "vy_mps"],
            (Coordinates::Planar, SensorKind::Heading) => &["psi_rad"],
            (_, SensorKind::YawRate) => &["r_radps"],
            (Coordinates::Planar, SensorKind::Gnss) => &["x_m", "y_m"],
            (Coordinates::Truck { .. }, SensorKind::Gnss) => &["xt_m", "yt_m"],
            (Coordinates::Truck { .. }, SensorKind::Heading) => &["theta_rad"],
            (_, SensorKind::Hitch) => &["hitch_rad"],
        };
        names.iter().map(|s| (*s).to_owned()).collect()
    }

    fn angle_outputs(&self) -> &[usize] {
        &self.angles
    }

    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        match (self.coords, self.kind) {
            (Coordinates::Planar, SensorKind::Velocity) => {
                DVector::from_column_slice(&[x[2], x[3]])
            }
            (Coordinates::Planar, SensorKind::Heading) => DVector::from_column_slice(&[x[4]]),
            (Coordinates::Planar, SensorKind::YawRate) => DVector::from_column_slice(&[x[5]]),
            (Coordinates::Planar, SensorKind::Gnss) => DVector::from_column_slice(&[x[0], x[1]]),
            (Coordinates::Planar, SensorKind::Hitch)
            | (Coordinates::Truck { .. }, SensorKind::Velocity | SensorKind::YawRate) => {
                DVector::zeros(self.ny())
            }
            (
                Coordinates::Truck {
                    hitch_to_axle_m: li,
                },
                SensorKind::Gnss,
            ) => DVector::from_column_slice(&[x[0] + li * x[3].cos(), x[1] + li * x[3].sin()]),
            (Coordinates::Truck { .. }, SensorKind::Heading) => DVector::from_column_slice(&[x[2]]),
            (Coordinates::Truck { .. }, SensorKind::Hitch) => {
                DVector::from_column_slice(&[x[2] - x[3]])
            }
        }
    }

    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let n = x.len();
        let mut c = DMatrix::zeros(self.ny(), n);
        match (self.coords, self.kind) {
            (Coordinates::Planar, SensorKind::Velocity) => {
                c[(0, 2)] = 1.0;
                c[(1, 3)] = 1.0;
            }
            (Coordinates::Planar, SensorKind::Heading) => c[(0, 4)] = 1.0,
            (Coordinates::Planar, SensorKind::YawRate) => c[(0, 5)] = 1.0,
            (Coordinates::Planar, SensorKind::Gnss) => {
                c[(0, 0)] = 1.0;
                c[(1, 1)] = 1.0;
            }
            (Coordinates::Planar, SensorKind::Hitch)
            | (Coordinates::Truck { .. }, SensorKind::Velocity | SensorKind::YawRate) => {}
            (
                Coordinates::Truck {
                    hitch_to_axle_m: li,
                },
                SensorKind::Gnss,
            ) => {
                c[(0, 0)] = 1.0;
                c[(0, 3)] = -li * x[3].sin();
                c[(1, 1)] = 1.0;
                c[(1, 3)] = li * x[3].cos();
            }
            (Coordinates::Truck { .. }, SensorKind::Heading) => c[(0, 2)] = 1.0,
            (Coordinates::Truck { .. }, SensorKind::Hitch) => {
                c[(0, 2)] = 1.0;
                c[(0, 3)] = -1.0;
            }
        }
        c
    }
}

/// One sensor with its schedule and noise stream.
#[derive(Debug, Clone)]
pub struct Sensor {
    /// Measurement model (design coordinates).
    pub model: SensorModel,
    every_steps: usize,
    noise_std: f64,
    bias: f64,
    r: DMatrix<f64>,
    rng: ChaCha8Rng,
    /// Control steps `[from, to)` without readings.
    dropout: (usize, usize),
}

/// A reading: the sensor's index, the measured vector and its noise covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    /// Index of the sensor in the suite.
    pub sensor: usize,
    /// The reading.
    pub y: DVector<f64>,
}

/// All sensors of a run.
#[derive(Debug, Clone)]
pub struct SensorSuite {
    sensors: Vec<Sensor>,
}

impl SensorSuite {
    /// Builds the suite from the world's sensor list. The estimator's `R` is the
    /// declared noise (bias is unknown to it); a zero `noise_std` gets a floor of 1e-6
    /// in `R` so the update stays well posed.
    #[must_use]
    pub fn new(specs: &[SensorSpec], coords: Coordinates, control_hz: f64, seed: u64) -> Self {
        let sensors = specs
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let model = SensorModel::new(s.kind, coords);
                let ny = model.ny();
                let var = s.noise_std.max(1e-6).powi(2);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(i as u64);
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let every_steps = ((control_hz / s.rate_hz).round() as usize).max(1);
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let step_of = |t: f64| (t * control_hz).round().max(0.0) as usize;
                Sensor {
                    dropout: (
                        step_of(s.dropout_start_s),
                        step_of(s.dropout_start_s + s.dropout_s),
                    ),
                    model,
                    every_steps,
                    noise_std: s.noise_std,
                    bias: s.bias,
                    r: DMatrix::identity(ny, ny) * var,
                    rng,
                }
            })
            .collect();
        Self { sensors }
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

    /// Readings due at control step `k` of the truth `x` (plant coordinates).
    pub fn sample(&mut self, k: usize, x: &DVector<f64>) -> Vec<Reading> {
        let mut out = Vec::new();
        for (i, s) in self.sensors.iter_mut().enumerate() {
            if !k.is_multiple_of(s.every_steps) || (s.dropout.0..s.dropout.1).contains(&k) {
                continue;
            }
            let clean = s.model.of_truth(x);
            let y = DVector::from_iterator(
                clean.len(),
                clean.iter().map(|v| {
                    let n: f64 = s.rng.sample(StandardNormal);
                    v + s.bias + s.noise_std * n
                }),
            );
            out.push(Reading { sensor: i, y });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropout_silences_a_sensor_for_its_window_only() {
        let spec = SensorSpec {
            kind: SensorKind::Gnss,
            rate_hz: 10.0,
            noise_std: 0.1,
            bias: 0.0,
            dropout_start_s: 1.0,
            dropout_s: 0.5,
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
}
