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
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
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

fn gnss(s: &mut Scenario) -> &mut agvlab::files::world::SensorSpec {
    s.world
        .sensors
        .iter_mut()
        .find(|s| s.kind == agvlab::sensors::SensorKind::Gnss)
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
fn the_car_holds_its_lane_change_with_latency_an_outage_and_outliers() {
    acceptance("car_agv_lane_change", 1.25, 0.3, 1.5, [4.0, 9.0]);
}

#[test]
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
    use agvlab::sensors::SensorKind;
    use agvlab::sensors::{Coordinates, SensorModel};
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
    use agvlab::files::vehicle::VehicleSpec;
    use agvlab::plant::Plant;
    use agvlab::plant::rapier::RapierPlant;
    use agvlab::sensors::SensorKind;
    use agvlab::sensors::truth;
    use agvlab::sensors::{Coordinates, SensorModel};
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

/// The realistic car (or 4WS) lane change on the design-model plant, driven by the
/// process noise the filter assumes, with sensors whose errors are the white noise the
/// filter assumes: GNSS with its 100 ms latency but no bias, the IMU's gyro and
/// accelerometers (`accel_std`: the accelerations' `filter_std`), encoders without
/// quantization. The design form is the truth's (full), no parameter error.
fn consistent_world(base: &str, seed: u64, accel_std: f64) -> Scenario {
    use agvlab::files::overrides::Override;
    use agvlab::sim::setup::Overrides;
    let set = |key: &str, value: &str| Override {
        key: key.to_owned(),
        value: value.to_owned(),
    };
    let filter_std = format!("[0.001, {accel_std}, {accel_std}]");
    agvlab::sim::setup::Scenario::load_with(
        &common::root().join("worlds").join(format!("{base}.toml")),
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Model,
        Some(seed),
        &Overrides {
            world: vec![
                set("plant.process_noise_scale", "1.0"),
                set("sensors[0].bias_std", "0.0"),
                set("sensors[0].gate_probability", "0.0"),
                set("sensors[1].bias_std", "0.0"),
                set("sensors[1].accel_bias_std", "0.0"),
                set("sensors[1].accel_noise_std", "0.05"),
                set("sensors[1].filter_std", &filter_std),
                set("sensors[2].ticks_per_rev", "0.0"),
                set("sensors[2].noise_std", "0.05"),
            ],
            vehicle: vec![set("model.form", "\"full\"")],
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// What a Monte-Carlo campaign of `runs` seeds found: the time-averaged NEES of each
/// run, and per sensor the NIS pooled over every reading of every run with its band.
struct Campaign {
    nees: Vec<f64>,
    /// Sensor name → (pooled NIS mean, its 95 % band).
    nis: Vec<(String, f64, [f64; 2])>,
}

impl Campaign {
    fn of(base: &str, accel_std: f64, runs: u64) -> Self {
        let mut nees = Vec::new();
        let mut pooled: std::collections::BTreeMap<String, (f64, u64, usize)> =
            std::collections::BTreeMap::new();
        for seed in 1..=runs {
            let r = run(&consistent_world(base, seed, accel_std));
            assert_eq!(*r.summary.outcome(), sim::Outcome::Completed, "{base}");
            let c = r
                .summary
                .expect_path()
                .consistency
                .clone()
                .expect("consistency");
            nees.push(c.nees_mean.expect("NEES"));
            for (name, s) in c.sensors {
                let ny = match name.rsplit(':').next() {
                    Some("gnss") => 2,
                    Some("imu") => 3,
                    Some("wheel_speed") => 4,
                    other => panic!("{other:?}"),
                };
                let e = pooled.entry(name).or_insert((0.0, 0, ny));
                #[allow(clippy::cast_precision_loss)]
                let n = s.used as f64;
                e.0 += s.nis_mean.expect("NIS") * n;
                e.1 += s.used;
            }
        }
        let nis = pooled
            .into_iter()
            .map(|(name, (sum, n, ny))| {
                #[allow(clippy::cast_precision_loss)]
                let mean = sum / n as f64;
                #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation)]
                let band = agvlab::math::chi2::average_band(0.95, ny as f64, n as usize);
                (name, mean, band)
            })
            .collect();
        Self { nees, nis }
    }

    /// The mean NEES over the runs and its standard error (the runs are independent;
    /// the steps within a run are not, so the spread comes from the runs).
    fn nees(&self) -> (f64, f64) {
        #[allow(clippy::cast_precision_loss)]
        let m = self.nees.len() as f64;
        let mean = self.nees.iter().sum::<f64>() / m;
        let var = self.nees.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0);
        (mean, (var / m).sqrt())
    }

    fn report(&self, what: &str) -> String {
        let (m, se) = self.nees();
        format!(
            "{what}: NEES {m:.2} ± {se:.2} (6 states); {}",
            self.nis
                .iter()
                .map(|(n, v, b)| format!("{n} NIS {v:.3} in [{:.3}, {:.3}]", b[0], b[1]))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// Consistency as estimation engineers test it, on the design-model plant with the
/// noise the filter assumes, over 20 seeds: every sensor's NIS, pooled over the runs,
/// inside its 95 % χ² band, and the NEES, averaged over the runs, within two standard
/// errors of the state count — when the accelerometers are left out (their
/// `filter_std` 100 m/s²). With them in (at `√(q/T)`, the process noise they sense
/// over their sample period) the NEES is about 17 % high and the GNSS NIS just above
/// its band: the accelerometers read the very accelerations the process noise stands
/// for, and the filter takes the two as independent (printed, not asserted).
#[test]
fn the_filter_is_consistent_on_the_design_model_with_the_noise_it_assumes() {
    const RUNS: u64 = 20;
    // q = 0.05 (m/s)²/s on V_x, V_y; the IMU at 100 Hz: √(q/T) = 2.24 m/s².
    let sensed = 2.24;
    for base in ["car_agv_lane_change", "ws4_agv_lane_change"] {
        let without = Campaign::of(base, 100.0, RUNS);
        let with = Campaign::of(base, sensed, RUNS);
        eprintln!("{}", without.report(&format!("{base}, accelerometers out")));
        eprintln!("{}", with.report(&format!("{base}, accelerometers in")));
        let (m, se) = without.nees();
        assert!((m - 6.0).abs() <= 2.1 * se, "{base}: NEES {m} ± {se}");
        for (name, v, band) in &without.nis {
            // Out, the accelerometers' NIS terms are ~0: the gyro's is one degree of
            // freedom.
            let band = if name.ends_with(":imu") {
                let n = RUNS as usize * 2001;
                &agvlab::math::chi2::average_band(0.95, 1.0, n)
            } else {
                band
            };
            assert!(
                *v >= band[0] && *v <= band[1],
                "{base}: {name} NIS {v} outside {band:?}"
            );
        }
    }
}
