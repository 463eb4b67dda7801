//! The world file's `[[sensors]]` keys, in the docs' order: rate, noise and bias, the
//! dropouts, latency, lever arm and wandering bias, outages and outliers, the IMU's
//! accelerometers, the encoders' ticks, the gate and the filter's noise.

use super::key::FileKind::World as W;
use super::key::Rule::{List, Range, Text};
use super::key::{MAX_DURATION_S, Param, p};

/// The world file's documented `[[sensors]]` keys, in the docs' order.
pub(super) const KEYS: &[Param] = &[
    p(
        W,
        "sensors",
        "kind",
        Text("`velocity`, `heading`, `yaw_rate`, `gnss`, `hitch`, `imu`, `wheel_speed`"),
        "what it measures",
    ),
    p(
        W,
        "sensors",
        "rate_hz",
        Range(0.01, 10_000.0),
        "sample rate; `control_hz` a multiple of it",
    ),
    p(
        W,
        "sensors",
        "noise_std",
        Range(0.0, 100.0),
        "white noise per channel per sample (m/s, rad, rad/s or m; imu: the gyro's, rad/s; wheel_speed: rad/s)",
    ),
    p(
        W,
        "sensors",
        "bias",
        Range(-100.0, 100.0),
        "optional (0): constant bias",
    ),
    p(
        W,
        "sensors",
        "dropout_start_s",
        Range(0.0, MAX_DURATION_S),
        "optional: start of a window without readings",
    ),
    p(
        W,
        "sensors",
        "dropout_s",
        Range(0.0, MAX_DURATION_S),
        "optional (0): its length",
    ),
    p(
        W,
        "sensors",
        "latency_s",
        Range(0.0, 5.0),
        "optional (0): time from a reading's instant of validity to its delivery",
    ),
    p(
        W,
        "sensors",
        "latency_jitter_s",
        Range(0.0, 1.0),
        "optional (0): extra delay, uniform in `[0, latency_jitter_s]`",
    ),
    p(
        W,
        "sensors",
        "lever_arm_m",
        List(-20.0, 20.0, "3: forward, left, up"),
        "optional (0): where the antenna or IMU sits, from the reference point (car, 4WS: CoG; truck: tractor rear axle)",
    ),
    p(
        W,
        "sensors",
        "bias_std",
        Range(0.0, 100.0),
        "optional (0): a wandering bias per channel, first-order Gauss–Markov, stationary std (IMU: the gyro's, rad/s)",
    ),
    p(
        W,
        "sensors",
        "bias_time_s",
        Range(0.1, 1e6),
        "optional (300): its correlation time",
    ),
    p(
        W,
        "sensors",
        "outages",
        List(0.0, MAX_DURATION_S, "windows `[start_s, end_s]`"),
        "optional: windows without readings",
    ),
    p(
        W,
        "sensors",
        "outage_rate_per_min",
        Range(0.0, 60.0),
        "optional (0): seeded random outages starting per minute on average",
    ),
    p(
        W,
        "sensors",
        "outage_mean_s",
        Range(0.01, 600.0),
        "optional (5): their mean length (exponential)",
    ),
    p(
        W,
        "sensors",
        "outlier_probability",
        Range(0.0, 1.0),
        "optional (0): chance that a reading is a multipath outlier",
    ),
    p(
        W,
        "sensors",
        "outlier_m",
        Range(0.0, 1000.0),
        "optional (0): the outlier's offset, in a random direction",
    ),
    p(
        W,
        "sensors",
        "accel_noise_std",
        Range(0.0, 100.0),
        "imu, optional (0): white noise of each specific-force channel per sample, m/s²",
    ),
    p(
        W,
        "sensors",
        "accel_bias_std",
        Range(0.0, 10.0),
        "imu, optional (0): the accelerometers' wandering bias, m/s²",
    ),
    p(
        W,
        "sensors",
        "accel_bias_time_s",
        Range(0.1, 1e6),
        "imu, optional (300): its correlation time",
    ),
    p(
        W,
        "sensors",
        "filter_std",
        List(0.0, 100.0, "one per channel, or one for all"),
        "optional (the white noise): the standard deviation the estimator assumes, raised for what its model of the reading leaves out",
    ),
    p(
        W,
        "sensors",
        "gate_probability",
        Range(0.0, 1.0),
        "optional (the vehicle's `[estimator] gate_probability`): this sensor's innovation gate; 0: none",
    ),
    p(
        W,
        "sensors",
        "ticks_per_rev",
        Range(0.0, 1e6),
        "wheel_speed, optional (0: continuous): encoder ticks per revolution",
    ),
];
