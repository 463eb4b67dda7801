//! The world's sensors as a run mounts them ([`sensor_suite`]): the loop samples them,
//! and the FMU samples the same suite for its sensor outputs.

use super::design::Setup;
use super::scenario::Scenario;
use crate::files::vehicle::VehicleKind;
use crate::sensors::{Geometry, SensorSuite, Tilt};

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
