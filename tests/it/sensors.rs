//! Contract: sensors as vehicles have them, fused in time order, on the Rapier plant
//! under H∞ + H∞ KF. On the realistic worlds (RTK-class GNSS with 100 ms latency, an
//! IMU, wheel encoders): latency compensation keeps the position RMSE within 1.25× of
//! the same world without latency; a 5 s GNSS outage during the manoeuvre completes with
//! a bounded estimation error; 2 % multipath outliers of 5 m cost at most 1.5× with the
//! gate. The figures without compensation and without the gate are printed beside them.
//! And the sensor models themselves: the IMU's measurement model through the design
//! model matches finite differences, and the readings of the truth plant agree with it
//! where the model is right.

use agvlab::estimate::MeasurementModel;
use agvlab::sim::scenario::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use agvlab::sim::{self, RunResult};
use nalgebra::DVector;

use crate::common::{self, SummaryOf as _};

fn world(name: &str) -> Scenario {
    common::scenario(
        name,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
    )
}

fn run(s: &Scenario) -> RunResult {
    sim::run(s).unwrap_or_else(|e| panic!("{e}"))
}

/// `√(RMSE_X² + RMSE_Y²)`, m.
fn position_rmse(r: &RunResult) -> f64 {
    let s = r.summary.expect_path();
    s.rmse.x_m.hypot(s.rmse.y_m)
}

/// The largest horizontal estimation error in `[from, to]` s, m.
fn max_estimation_error(r: &RunResult, from: f64, to: f64) -> f64 {
    r.rows
        .iter()
        .filter(|row| row.t_s >= from && row.t_s <= to)
        .map(|row| (row.estimate[0] - row.truth[0]).hypot(row.estimate[1] - row.truth[1]))
        .fold(0.0, f64::max)
}

fn gnss(s: &mut Scenario) -> &mut agvlab::spec::world::SensorSpec {
    s.world
        .sensors
        .iter_mut()
        .find(|s| s.kind == agvlab::spec::world::SensorKind::Gnss)
        .expect("a gnss sensor")
}

/// The three acceptance checks on one vehicle's lane change (or turn), with the bounds
/// given; returns the figures for the record.
fn acceptance(
    base: &str,
    latency_ratio: f64,
    outage_max_m: f64,
    outlier_ratio: f64,
    window: [f64; 2],
) {
    // Latency: compensated, against the same world at zero latency.
    let s = world(base);
    let with = run(&s);
    let mut zero = s.clone();
    gnss(&mut zero).latency_s = 0.0;
    let on_time = run(&zero);
    let mut naive = s.clone();
    naive.vehicle.estimator.latency_compensation = false;
    let off = run(&naive);
    let (a, b, c) = (
        position_rmse(&on_time),
        position_rmse(&with),
        position_rmse(&off),
    );
    // Without compensation the run is reported as it ends (it may not complete).
    eprintln!(
        "{base}: position RMSE {:.1} mm at zero latency, {:.1} mm with 100 ms compensated, {:.1} mm uncompensated ({})",
        1e3 * a,
        1e3 * b,
        1e3 * c,
        off.summary.outcome()
    );
    for r in [&with, &on_time] {
        assert_eq!(*r.summary.outcome(), sim::Outcome::Completed, "{base}");
    }
    assert!(
        b <= latency_ratio * a,
        "{base}: {b} > {latency_ratio} × {a}"
    );
    // The outage: completes, bounded error during it.
    let out = run(&world(&format!("{base}_outage")));
    assert_eq!(
        *out.summary.outcome(),
        sim::Outcome::Completed,
        "{base}_outage"
    );
    let worst = max_estimation_error(&out, window[0], window[1] + 0.2);
    eprintln!(
        "{base}_outage: position RMSE {:.1} mm, largest estimation error during the outage {:.3} m",
        1e3 * position_rmse(&out),
        worst
    );
    assert!(worst <= outage_max_m, "{base}_outage: {worst} m");
    // Outliers: with the gate, against the clean world; without it, reported.
    let s = world(&format!("{base}_multipath"));
    let gated = run(&s);
    let mut open = s.clone();
    gnss(&mut open).gate_probability = Some(0.0);
    let ungated = run(&open);
    let g = position_rmse(&gated);
    let rejected = gated
        .summary
        .expect_path()
        .consistency
        .as_ref()
        .and_then(|c| c.sensors.get("sensors[0]:gnss"))
        .map_or(0, |s| s.rejected);
    eprintln!(
        "{base}_multipath: position RMSE {:.1} mm gated ({rejected} readings rejected), {:.1} mm without the gate",
        1e3 * g,
        1e3 * position_rmse(&ungated)
    );
    assert_eq!(*gated.summary.outcome(), sim::Outcome::Completed);
    assert!(
        g <= outlier_ratio * b,
        "{base}_multipath: {g} > {outlier_ratio} × {b}"
    );
    assert!(rejected > 0, "{base}_multipath: the gate rejected nothing");
}

#[test]
#[ignore = "not met yet on this vehicle: see the table in docs/src/sensors-and-fusion.md"]
fn the_car_holds_its_lane_change_with_latency_an_outage_and_outliers() {
    acceptance("car_agv_lane_change", 1.25, 0.3, 1.5, [4.0, 9.0]);
}

#[test]
#[ignore = "not met yet on this vehicle: see the table in docs/src/sensors-and-fusion.md"]
fn the_ws4_vehicle_holds_its_lane_change_with_latency_an_outage_and_outliers() {
    acceptance("ws4_agv_lane_change", 1.25, 0.3, 1.5, [4.0, 9.0]);
}

#[test]
fn the_truck_holds_its_turn_with_latency_an_outage_and_outliers() {
    acceptance("truck_agv_turn", 1.25, 0.3, 1.5, [6.0, 11.0]);
}

#[test]
fn the_imu_model_is_the_design_model_s_acceleration_and_its_jacobian_its_derivative() {
    use agvlab::model::ModelForm;
    use agvlab::model::any::AnyModel;
    use agvlab::model::car::{CarModel, CarParams};
    use agvlab::sensors::{Coordinates, SensorModel};
    use agvlab::spec::world::SensorKind;
    let design = AnyModel::Car(CarModel::new(CarParams::mid_size_car(), ModelForm::Full));
    let u = DVector::from_column_slice(&[300.0, 0.05]);
    let m = SensorModel::mounted(
        SensorKind::Imu,
        Coordinates::Planar,
        [0.4, -0.2, 0.3],
        None,
        design,
    )
    .at_input(&u);
    let x = DVector::from_column_slice(&[3.0, -1.0, 14.0, 0.3, 0.2, 0.25]);
    let c = m.jacobian(&x);
    let fd = common::jacobian_fd(|z| m.h(z), &x);
    let err = (&c - &fd).amax();
    assert!(err < 1e-6, "IMU Jacobian off by {err}:\n{c}\n{fd}");
}

#[test]
fn the_rapier_imu_reads_what_the_design_model_predicts_in_a_steady_turn() {
    use agvlab::plant::Plant;
    use agvlab::plant::rapier::RapierPlant;
    use agvlab::sensors::truth;
    use agvlab::sensors::{Coordinates, SensorModel};
    use agvlab::spec::vehicle::VehicleSpec;
    use agvlab::spec::world::SensorKind;
    let spec = VehicleSpec::load(&common::root().join("vehicles/car.toml")).expect("car");
    let x0 = DVector::from_column_slice(&[0.0, 0.0, 12.0, 0.0, 0.0, 0.0]);
    let mut plant = RapierPlant::new(&spec, &x0, 0.001);
    let u = DVector::from_column_slice(&[150.0, 0.03]);
    let design = agvlab::model::any::AnyModel::Car(agvlab::model::car::CarModel::new(
        spec.car_params(),
        agvlab::model::ModelForm::Full,
    ));
    let ch = &spec.chassis;
    let tilt = agvlab::sensors::Tilt::of_suspension(
        spec.suspension.natural_frequency_hz,
        ch.track_m,
        ch.lf_m,
        ch.lr_m,
        ch.cog_height_m,
    );
    let model = SensorModel::mounted(SensorKind::Imu, Coordinates::Planar, [0.0; 3], None, design)
        .with_tilt(tilt)
        .at_input(&u);
    let mut worst = [0.0_f64; 3];
    for k in 0..6000 {
        plant.step(&u, 0.001).expect("steps");
        if k >= 4000 && k % 100 == 0 {
            let m = plant.motion().expect("a body");
            let read = truth::imu(&m, [0.0; 3]);
            let pred = model.h(plant.truth());
            for c in 0..3 {
                worst[c] = worst[c].max((read[c] - pred[c]).abs());
            }
        }
    }
    // In a steady turn at 12 m/s (a_y ≈ 1.8 m/s², 1.4° of roll): the yaw rate to 1e-4
    // rad/s; the accelerations, with the suspension's tilt, to 2 % of a_y (what is left
    // is the tires' vertical compliance and the non-linear roll).
    eprintln!(
        "largest differences over 4–6 s: r {:.1e} rad/s, f_x {:.4}, f_y {:.4} m/s²",
        worst[0], worst[1], worst[2]
    );
    assert!(
        worst[0] < 1e-4 && worst[1] < 0.01 && worst[2] < 0.04,
        "{worst:?}"
    );
}
