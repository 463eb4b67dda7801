//! Contract (transient rollover): the Rapier car in the standard open-loop
//! rollover manoeuvres at 50 mph — NHTSA's fishhook and FMVSS 126's sine with dwell,
//! both directions, at 6.5 × the road-wheel steer of 0.3 g. Independent fact: a
//! passenger car of static stability factor `t/(2h)` = 1.42 on μ = 1 does not tip up in
//! them; one of SSF below μ (0.97: the CoG raised to 0.8 m) does. The roll angle is a
//! `series.csv` column.

use agvlab::files::vehicle::VehicleSpec;
use agvlab::files::world::Fidelity;
use agvlab::model::GRAVITY_MPS2;
use agvlab::plant::handling::{
    ROLLOVER_TEST_SPEED_MPS, fishhook, sine_with_dwell, steer_at_lateral_accel,
};

use crate::common;

const MB: Fidelity = Fidelity::Multibody;

fn car() -> VehicleSpec {
    VehicleSpec::load(&common::root().join("vehicles/car.toml")).expect("car")
}

#[test]
fn the_shipped_car_does_not_tip_up_in_the_fishhook_or_the_sine_with_dwell() {
    let spec = car();
    let v = ROLLOVER_TEST_SPEED_MPS;
    let d03 = steer_at_lateral_accel(&spec, MB, v, 0.3 * GRAVITY_MPS2);
    // The single-track model's steer at 0.3 g: l a/V² + K a (the plant adds its roll).
    let a = 0.3 * GRAVITY_MPS2;
    let p = spec.car_params();
    let theory = p.wheelbase_m() * a / (v * v) + p.understeer_gradient() * a;
    assert!((d03 - theory).abs() < 0.15 * theory, "{d03} vs {theory}");
    let amplitude = 6.5 * d03;
    let runs = [
        fishhook(&spec, MB, v, amplitude, true),
        fishhook(&spec, MB, v, amplitude, false),
        sine_with_dwell(&spec, MB, v, amplitude, true),
        sine_with_dwell(&spec, MB, v, amplitude, false),
    ];
    for m in &runs {
        eprintln!(
            "{}: peak a_y {:.3} g, roll {:.2}°, two-wheel lift {:.0} ms, tipped {}",
            m.name,
            m.peak_lateral_accel_mps2 / GRAVITY_MPS2,
            m.peak_roll_rad.to_degrees(),
            m.two_wheel_lift_s * 1e3,
            m.rolled_over
        );
        assert!(!m.rolled_over, "{}", m.name);
        assert!(m.two_wheel_lift_s == 0.0, "{}", m.name);
        // The manoeuvre does reach the tires' limit, and the body rolls as a car does.
        assert!(m.peak_lateral_accel_mps2 > 0.9 * GRAVITY_MPS2, "{}", m.name);
        let roll = m.peak_roll_rad.to_degrees();
        assert!((4.0..12.0).contains(&roll), "{}: {roll}", m.name);
    }
    // Mirror images.
    assert!((runs[0].peak_roll_rad - runs[1].peak_roll_rad).abs() < 1e-3);
    assert!((runs[2].peak_roll_rad - runs[3].peak_roll_rad).abs() < 1e-3);
}

#[test]
fn a_car_whose_stability_factor_is_below_the_friction_tips_up() {
    let mut spec = car();
    spec.chassis.cog_height_m = 0.8;
    let ssf = spec.chassis.track_m / (2.0 * spec.chassis.cog_height_m);
    assert!(ssf < spec.tires.friction_coefficient);
    let v = ROLLOVER_TEST_SPEED_MPS;
    let d03 = steer_at_lateral_accel(&spec, MB, v, 0.3 * GRAVITY_MPS2);
    let m = fishhook(&spec, MB, v, 6.5 * d03, true);
    eprintln!(
        "SSF {ssf:.2}: {} tipped {}, lift {:.0} ms",
        m.name,
        m.rolled_over,
        m.two_wheel_lift_s * 1e3
    );
    assert!(m.rolled_over && m.two_wheel_lift_s > 0.1);
}

#[test]
fn the_roll_angle_is_in_the_series() {
    let s = common::scenario(
        "car_path_3",
        agvlab::sim::setup::ControllerChoice::Hinf,
        agvlab::sim::setup::EstimatorChoice::HinfKf,
        agvlab::sim::setup::PlantChoice::Rapier,
    );
    let r = agvlab::sim::run(&s).expect("runs");
    let csv = agvlab::sim::report::output::series_csv(&r);
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "roll_rad")
        .expect("roll_rad column");
    assert!(header.contains(&"pitch_rad") && header.contains(&"wheels_lifted"));
    // In the lane change's left turn the body rolls to the right side (positive), back
    // in its right turn, by a degree or so at 0.09 g.
    let roll: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .nth(col)
                .expect("cell")
                .parse()
                .expect("number")
        })
        .collect();
    let (lo, hi) = roll
        .iter()
        .fold((0.0_f64, 0.0_f64), |(a, b), v| (a.min(*v), b.max(*v)));
    eprintln!(
        "lane change roll {:.3}° … {:.3}°",
        lo.to_degrees(),
        hi.to_degrees()
    );
    assert!(
        hi > 0.002 && lo < -0.002 && hi < 0.05 && lo > -0.05,
        "{lo} {hi}"
    );
}
