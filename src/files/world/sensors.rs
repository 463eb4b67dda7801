//! `[[sensors]]`: one entry per sensor, with what real sensors have (latency, lever arm,
//! wandering bias, outages, outliers, the IMU's accelerometers, the encoders' ticks) and
//! the defaults a file may leave out.

use serde::{Deserialize, Serialize};

use crate::files::is_zero;
use crate::sensors::kind::SensorKind;

#[allow(clippy::float_cmp)]
fn is_zero3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

fn default_bias_time() -> f64 {
    300.0
}

#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_default_bias_time(v: &f64) -> bool {
    *v == default_bias_time()
}

fn default_outage_mean() -> f64 {
    5.0
}

#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_default_outage_mean(v: &f64) -> bool {
    *v == default_outage_mean()
}

/// One `[[sensors]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// What it measures.
    pub kind: SensorKind,
    /// Sample rate, Hz (the control rate must be a multiple of it).
    pub rate_hz: f64,
    /// White-noise standard deviation per channel (m/s, rad, rad/s or m).
    pub noise_std: f64,
    /// Constant bias added to every channel, same unit.
    #[serde(default)]
    pub bias: f64,
    /// Start of a dropout (no readings for `dropout_s` from here; e.g. GNSS under a
    /// bridge), s.
    #[serde(default)]
    pub dropout_start_s: f64,
    /// Length of the dropout, s (0: none).
    #[serde(default)]
    pub dropout_s: f64,
    /// Time from a reading's instant of validity to its delivery, s (GNSS: 0.05–0.2).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub latency_s: f64,
    /// Extra delivery delay, uniform in `[0, latency_jitter_s]`, s.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub latency_jitter_s: f64,
    /// Where the sensor sits on the chassis, m, forward/left/up from the reference
    /// point (car, 4WS: the CoG; truck: the tractor's rear-axle centre): a GNSS antenna
    /// or an IMU off the reference point sees the rotation too.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub lever_arm_m: [f64; 3],
    /// Stationary standard deviation of a wandering bias per channel (first-order
    /// Gauss–Markov; the IMU: the gyro's), same unit as the reading (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub bias_std: f64,
    /// Its correlation time, s (long against the run: close to a random walk).
    #[serde(
        default = "default_bias_time",
        skip_serializing_if = "is_default_bias_time"
    )]
    pub bias_time_s: f64,
    /// Windows `[start_s, end_s]` without readings (a tunnel, a bridge).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outages: Vec<[f64; 2]>,
    /// Seeded random outages: how many start per minute on average (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub outage_rate_per_min: f64,
    /// Their mean length (exponentially distributed), s.
    #[serde(
        default = "default_outage_mean",
        skip_serializing_if = "is_default_outage_mean"
    )]
    pub outage_mean_s: f64,
    /// Probability that a reading is a multipath outlier (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub outlier_probability: f64,
    /// The outlier's size: its offset has this length, in a uniformly random
    /// direction (m for GNSS).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub outlier_m: f64,
    /// IMU: white noise of each specific-force channel per sample, m/s² (`noise_std` is
    /// the gyro's, rad/s).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub accel_noise_std: f64,
    /// IMU: the accelerometers' wandering bias (stationary std), m/s².
    #[serde(default, skip_serializing_if = "is_zero")]
    pub accel_bias_std: f64,
    /// IMU: its correlation time, s.
    #[serde(
        default = "default_bias_time",
        skip_serializing_if = "is_default_bias_time"
    )]
    pub accel_bias_time_s: f64,
    /// Wheel speed: encoder ticks per revolution (0: an ideal, continuous reading).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ticks_per_rev: f64,
    /// This sensor's innovation gate probability (absent: the vehicle's
    /// `[estimator] gate_probability`; 0: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gate_probability: Option<f64>,
    /// The standard deviation the estimator assumes per channel (one value: every
    /// channel; absent: the white noise). Raise it for what the design model leaves
    /// out of the reading: an accelerometer reads the plant's acceleration, the model
    /// predicts its own.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub filter_std: Vec<f64>,
}

impl SensorSpec {
    /// A `kind` sensor at `rate_hz` with white noise `noise_std` and nothing else: no
    /// bias, latency, outage or outlier, at the reference point.
    #[must_use]
    pub fn new(kind: SensorKind, rate_hz: f64, noise_std: f64) -> Self {
        Self {
            kind,
            rate_hz,
            noise_std,
            bias: 0.0,
            dropout_start_s: 0.0,
            dropout_s: 0.0,
            latency_s: 0.0,
            latency_jitter_s: 0.0,
            lever_arm_m: [0.0; 3],
            bias_std: 0.0,
            bias_time_s: default_bias_time(),
            outages: Vec::new(),
            outage_rate_per_min: 0.0,
            outage_mean_s: default_outage_mean(),
            outlier_probability: 0.0,
            outlier_m: 0.0,
            accel_noise_std: 0.0,
            accel_bias_std: 0.0,
            accel_bias_time_s: default_bias_time(),
            ticks_per_rev: 0.0,
            gate_probability: None,
            filter_std: Vec::new(),
        }
    }
}
