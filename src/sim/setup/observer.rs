//! The §8.5 velocity loop's observer as the world's sensors give it: the derivative-free
//! Kalman filter's noise settings and the IMU it reads the longitudinal acceleration
//! from.

use super::choices::PlantChoice;
use super::scenario::Scenario;
use crate::estimate::dfkf::{DfkfConfig, ImuMount};
use crate::model::velocity3::Velocity3Model;
use crate::sensors::kind::SensorKind;

/// The observer's noise settings from the world's sensors and the design model.
pub(super) fn observer_config(scenario: &Scenario, model: &Velocity3Model) -> DfkfConfig {
    let p = &model.params;
    let sigma = |kind: SensorKind| {
        scenario
            .world
            .sensors
            .iter()
            .find(|s| s.kind == kind)
            .map_or(0.05, |s| s.noise_std.max(1e-4))
    };
    let (sv, sr) = (sigma(SensorKind::Velocity), sigma(SensorKind::YawRate));
    let lfm = p.lf_m * p.mass_kg;
    let q = scenario.vehicle.flatness.disturbance_jerk_density;
    DfkfConfig {
        // f_a in m/s², f_b in kg·m²/s³ (scaled by the flat output's size).
        disturbance_jerk_density: [q[0], q[1] * (lfm * lfm + p.iz_kgm2 * p.iz_kgm2)],
        output_density: 1e-4,
        measurement_variance: [
            sv * sv,
            lfm * lfm * sv * sv + p.iz_kgm2 * p.iz_kgm2 * sr * sr,
        ],
        initial_variance: 1.0,
    }
}

/// The world's IMU as the observer uses it, if it has one: its forward lever arm, the
/// pitch gain of the vehicle's suspension on the Rapier plant (1 on the design-model
/// plant, which does not pitch), and the variance of its accelerometer's white noise
/// (`accel_noise_std`; its `filter_std` is the path filter's).
pub(super) fn imu_mount(scenario: &Scenario) -> Option<ImuMount> {
    let imu = scenario
        .world
        .sensors
        .iter()
        .find(|s| s.kind == SensorKind::Imu)?;
    let pitch_gain = if scenario.run.plant == PlantChoice::Rapier {
        crate::sensors::Tilt::of_vehicle(&scenario.vehicle)
            .gains()
            .0
    } else {
        1.0
    };
    Some(ImuMount {
        lever_x_m: imu.lever_arm_m[0],
        pitch_gain,
        accel_variance: imu.accel_noise_std.max(1e-3).powi(2),
    })
}
