//! Contract (world features and failures): what the world file adds to the
//! Rapier plant acts like the physics says — an icy patch caps the lateral acceleration at
//! its own μ g, rough ground (a heightfield) modulates the tire loads and the loop still
//! tracks, actuator delay and lag hold back the response, a vehicle that rolls over ends
//! its run with a classified `rollover` outcome and its files written; an unknown GNSS
//! bias is classified `estimator_inconsistent`.

use crate::common::SummaryOf as _;
use std::path::Path;

use crate::common::root;
use agvlab::files::vehicle::VehicleSpec;
use agvlab::files::world::{ActuatorSpec, GroundSpec, SurfacePatch};
use agvlab::model::GRAVITY_MPS2;
use agvlab::plant::rapier::{PlantWorld, RapierPlant};
use agvlab::plant::{Plant, PlantFault};
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use agvlab::sim::{self, Outcome};
use nalgebra::DVector;

fn car() -> VehicleSpec {
    VehicleSpec::load(&root().join("vehicles/car.toml")).expect("car.toml")
}

/// Drives the car from `v0` with constant torque `torque` and steer `steer` (after
/// 0.2 s) for `secs`; the truths, or the fault.
fn drive(
    spec: &VehicleSpec,
    world: &PlantWorld,
    v0: f64,
    torque: f64,
    steer: f64,
    secs: f64,
) -> (Vec<DVector<f64>>, Option<PlantFault>) {
    let x0 = DVector::from_column_slice(&[0.0, 0.0, v0, 0.0, 0.0, 0.0]);
    let mut p = RapierPlant::with_world(spec, world, &x0, 0.0, 0.001);
    let mut out = Vec::new();
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (secs / 0.001) as usize;
    for k in 0..n {
        #[allow(clippy::cast_precision_loss)]
        let d = if k as f64 * 0.001 > 0.2 { steer } else { 0.0 };
        if let Err(e) = p.step(&DVector::from_column_slice(&[torque, d]), 0.001) {
            return (out, Some(e));
        }
        out.push(p.truth().clone());
    }
    (out, None)
}

fn patch(mu: f64, x: (f64, f64)) -> SurfacePatch {
    SurfacePatch {
        x_min_m: x.0,
        x_max_m: x.1,
        y_min_m: -1000.0,
        y_max_m: 1000.0,
        friction_coefficient: mu,
        cornering_scale: 1.0,
    }
}

/// Largest lateral acceleration `V̇_y + V_x r` in a 1 kHz history (`V̇_y` over 10 ms),
/// m/s².
fn max_lateral(h: &[DVector<f64>]) -> f64 {
    h.windows(11)
        .map(|w| ((w[10][3] - w[0][3]) / 0.01 + w[5][2] * w[5][5]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn an_icy_patch_caps_lateral_acceleration_at_its_own_friction() {
    let spec = car();
    let icy = PlantWorld {
        ground: GroundSpec {
            patches: vec![patch(0.3, (-1000.0, 1000.0))],
            ..GroundSpec::default()
        },
        ..PlantWorld::default()
    };
    let far = PlantWorld {
        ground: GroundSpec {
            patches: vec![patch(0.3, (5000.0, 6000.0))],
            ..GroundSpec::default()
        },
        ..PlantWorld::default()
    };
    let (on_ice, f1) = drive(&spec, &icy, 15.0, 0.0, 0.2, 3.0);
    let (dry, f2) = drive(&spec, &far, 15.0, 0.0, 0.2, 3.0);
    assert_eq!((f1, f2), (None, None));
    let (a_ice, a_dry) = (max_lateral(&on_ice), max_lateral(&dry));
    eprintln!("max lateral acceleration: icy {a_ice:.3}, dry {a_dry:.3} m/s²");
    assert!(a_ice <= 1.05 * 0.3 * GRAVITY_MPS2, "{a_ice}");
    assert!(
        a_ice >= 0.9 * 0.3 * GRAVITY_MPS2,
        "saturated on ice: {a_ice}"
    );
    assert!(
        a_dry > 0.6 * GRAVITY_MPS2,
        "a patch elsewhere changes nothing: {a_dry}"
    );
}

#[test]
fn rough_ground_modulates_the_tire_loads() {
    let spec = car();
    let rough = PlantWorld {
        ground: GroundSpec {
            roughness_amplitude_m: 0.04,
            size_m: 200.0,
            center_x_m: 90.0,
            ..GroundSpec::default()
        },
        seed: 5,
        ..PlantWorld::default()
    };
    let load_spread = |world: &PlantWorld| {
        let x0 = DVector::from_column_slice(&[0.0, 0.0, 10.0, 0.0, 0.0, 0.0]);
        let mut p = RapierPlant::with_world(&spec, world, &x0, 0.0, 0.001);
        let mut loads = Vec::new();
        for _ in 0..8000 {
            p.step(&DVector::from_column_slice(&[150.0, 0.0]), 0.001)
                .expect("no fault");
            loads.push(p.normal_loads()[0]);
        }
        let tail = &loads[2000..];
        #[allow(clippy::cast_precision_loss)]
        let n = tail.len() as f64;
        let mean = tail.iter().sum::<f64>() / n;
        let var = tail.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / n;
        (var.sqrt() / mean, p.truth()[1])
    };
    let (flat, _) = load_spread(&PlantWorld::default());
    let (bumpy, drift) = load_spread(&rough);
    eprintln!("front-left load variation: flat {flat:.4}, rough {bumpy:.4}; drift {drift:.3} m");
    assert!(flat < 1e-3, "{flat}");
    assert!(bumpy > 0.01 && bumpy > 10.0 * flat, "{bumpy}");
}

#[test]
fn the_loop_still_tracks_on_rough_ground_with_actuator_lag() {
    let world = root().join("worlds/car_path_3.toml");
    let mut s = Scenario::load(
        &world,
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
        None,
    )
    .expect("car_path_3");
    let base = sim::run(&s).expect("runs").summary.into_path();
    s.world.ground.roughness_amplitude_m = 0.03;
    s.world.ground.size_m = 600.0;
    // (With lag 50 ms and delay 20 ms together this loop diverges: its delay margin.)
    s.world.actuators = ActuatorSpec {
        lag_s: 0.03,
        delay_s: 0.02,
    };
    let r = sim::run(&s).expect("runs").summary.into_path();
    eprintln!(
        "car_path_3: flat/ideal {:?}\n  rough + lag {:?}",
        base.rmse, r.rmse
    );
    assert_eq!(r.outcome, Outcome::Completed);
    assert!(r.rmse.x_m <= 0.10 && r.rmse.y_m <= 0.10 && r.rmse.heading_rad <= 0.03);
    // The unmodelled dynamics cost accuracy.
    assert!(
        r.rmse.y_m > base.rmse.y_m,
        "{:?} vs {:?}",
        r.rmse,
        base.rmse
    );
}

#[test]
fn actuator_delay_and_lag_hold_back_the_steering_response() {
    let spec = car();
    let with = |lag_s: f64, delay_s: f64| PlantWorld {
        actuators: ActuatorSpec { lag_s, delay_s },
        ..PlantWorld::default()
    };
    let (ideal, _) = drive(&spec, &with(0.0, 0.0), 15.0, 0.0, 0.02, 0.6);
    let (delayed, _) = drive(&spec, &with(0.0, 0.1), 15.0, 0.0, 0.02, 0.6);
    let (lagged, _) = drive(&spec, &with(0.1, 0.0), 15.0, 0.0, 0.02, 0.6);
    // 0.25 s: 50 ms after the step; 0.35 s: the delayed command has been on for 50 ms.
    let r = |h: &[DVector<f64>], t: f64| {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let i = (t / 0.001) as usize;
        h[i][5]
    };
    eprintln!(
        "yaw rate at 0.25 s: ideal {:.4}, delayed {:.4}, lagged {:.4}",
        r(&ideal, 0.25),
        r(&delayed, 0.25),
        r(&lagged, 0.25)
    );
    assert!(r(&ideal, 0.25) > 0.005);
    assert!(r(&delayed, 0.25).abs() < 1e-3, "nothing before the delay");
    assert!((r(&delayed, 0.35) - r(&ideal, 0.25)).abs() < 0.1 * r(&ideal, 0.25));
    assert!(r(&lagged, 0.25) < 0.7 * r(&ideal, 0.25));
}

#[test]
fn a_top_heavy_car_rolls_over_and_the_run_says_so() {
    let dir = std::env::temp_dir().join(format!("agvlab-rollover-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    // CoG at 2 m on a 1.56 m track: static rollover threshold t/(2h) = 0.39 g < μ = 1.
    let text = std::fs::read_to_string(root().join("vehicles/car.toml")).expect("car.toml");
    let tall = text.replace("cog_height_m = 0.55", "cog_height_m = 2.0");
    assert_ne!(tall, text);
    let vehicle = dir.join("tall_car.toml");
    std::fs::write(&vehicle, tall).expect("write");
    let spec = VehicleSpec::load(&vehicle).expect("tall car");
    let (_, fault) = drive(&spec, &PlantWorld::default(), 15.0, 0.0, 0.15, 4.0);
    assert_eq!(fault, Some(PlantFault::Rollover));

    // Through the CLI on a tight circle (R = 15 m at 14 m/s asks for 1.3 g): outcome
    // rollover, exit code 3, files written.
    let world = std::fs::read_to_string(root().join("worlds/car_path_2.toml"))
        .expect("world")
        .replace("radius_m = 40.0", "radius_m = 15.0")
        .replace("speed_mps = 10.0", "speed_mps = 14.0");
    let world_path = dir.join("tight.toml");
    std::fs::write(&world_path, world).expect("write");
    let out_dir = dir.join("run");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .args(["run"])
        .arg(&world_path)
        .arg("--vehicle")
        .arg(&vehicle)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .expect("runs");
    let summary = std::fs::read_to_string(out_dir.join("summary.json")).expect("summary.json");
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(Path::new(&out_dir.join("series.csv")).exists());
    assert!(summary.contains("\"rollover\""), "{summary}");
    assert_eq!(out.status.code(), Some(3));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_disturbance_force_pushes_the_chassis_as_newton_says() {
    use agvlab::files::world::{DisturbanceChannel, DisturbanceKind, DisturbanceSpec};
    let spec = car();
    let push = |fx: f64| PlantWorld {
        disturbances: vec![DisturbanceSpec {
            kind: DisturbanceKind::Step,
            channel: DisturbanceChannel::Fx,
            magnitude: fx,
            start_s: 0.5,
            end_s: None,
            period_s: None,
            ramp_s: None,
            bandwidth_hz: None,
        }],
        ..PlantWorld::default()
    };
    let (free, _) = drive(&spec, &push(0.0), 10.0, 0.0, 0.0, 1.5);
    let (pushed, _) = drive(&spec, &push(1000.0), 10.0, 0.0, 0.0, 1.5);
    let gain = |h: &[DVector<f64>]| h[1499][2] - h[499][2];
    let dv = gain(&pushed) - gain(&free);
    // Δv = F t / (m + ΣI_w/R²) over the second after the step.
    let (m, r, iw) = (
        spec.chassis.mass_kg,
        spec.wheels.radius_m,
        spec.wheels.inertia_kgm2,
    );
    let expected = 1000.0 * 1.0 / (m + 4.0 * iw / (r * r));
    eprintln!("Δv {dv:.4} vs {expected:.4} m/s");
    assert!(
        (dv - expected).abs() < 0.05 * expected,
        "{dv} vs {expected}"
    );
}

#[test]
fn band_limited_noise_has_its_standard_deviation_and_window() {
    use agvlab::files::world::{DisturbanceChannel, DisturbanceKind, DisturbanceSpec};
    let d = DisturbanceSpec {
        kind: DisturbanceKind::Noise,
        channel: DisturbanceChannel::Mz,
        magnitude: 300.0,
        start_s: 1.0,
        end_s: Some(201.0),
        period_s: None,
        ramp_s: None,
        bandwidth_hz: Some(2.0),
    };
    let samples: Vec<f64> = (0..20_000)
        .map(|k| d.value(1.0 + f64::from(k) * 0.01, 7, 0))
        .collect();
    #[allow(clippy::cast_precision_loss)]
    let n = samples.len() as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let std = (samples.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    eprintln!("noise mean {mean:.2}, std {std:.2}");
    assert!((std - 300.0).abs() < 0.15 * 300.0, "{std}");
    assert_eq!(d.value(0.5, 7, 0), 0.0);
    assert_eq!(d.value(202.0, 7, 0), 0.0);
    // Same seed, same values; another seed, others.
    assert_eq!(d.value(3.3, 7, 0), d.value(3.3, 7, 0));
    assert_ne!(d.value(3.3, 7, 0), d.value(3.3, 8, 0));
}

#[test]
fn payload_and_stiffness_events_change_the_plant_as_the_physics_says() {
    use agvlab::files::world::PlantEvent;
    let spec = car();
    let event = |payload: Option<f64>, scale: Option<f64>| PlantWorld {
        events: vec![PlantEvent {
            t_s: 0.5,
            payload_kg: payload,
            cornering_scale: scale,
        }],
        ..PlantWorld::default()
    };
    // Payload: the same torque accelerates 500 kg more by T/(R(m + Δm + ΣI_w/R²)).
    let accel = |w: &PlantWorld| {
        let (h, _) = drive(&spec, w, 10.0, 1000.0, 0.0, 3.0);
        (h[2999][2] - h[1499][2]) / 1.5
    };
    let (m, r, iw) = (
        spec.chassis.mass_kg,
        spec.wheels.radius_m,
        spec.wheels.inertia_kgm2,
    );
    let eff = m + 4.0 * iw / (r * r);
    let (a0, a1) = (
        accel(&PlantWorld::default()),
        accel(&event(Some(500.0), None)),
    );
    eprintln!(
        "acceleration {a0:.4} -> {a1:.4} m/s² (ratio {:.4} vs {:.4})",
        a1 / a0,
        eff / (eff + 500.0)
    );
    assert!((a1 / a0 - eff / (eff + 500.0)).abs() < 0.01, "{a0} {a1}");
    // Stiffness halved: steady yaw-rate gain V/(l + K V²) with K doubled (V the speed
    // reached: the car coasts).
    let (h, _) = drive(&spec, &event(None, Some(0.5)), 15.0, 0.0, 0.01, 6.0);
    let last = &h[h.len() - 1];
    let (v, g) = (last[2], last[5] / 0.01);
    let p = spec.car_params();
    let (l, k) = (p.wheelbase_m(), p.understeer_gradient());
    let expected = v / (l + 2.0 * k * v * v);
    eprintln!("yaw gain with half stiffness {g:.4} vs {expected:.4}");
    assert!((g - expected).abs() < 0.03 * expected, "{g} vs {expected}");
}

/// A GNSS bias the filter does not know pulls its estimate off the truth by far more
/// than its covariance admits: the run is classified `estimator_inconsistent` (the
/// loop itself survives: it tracks the biased fix), while the unbiased run is
/// consistent; a GNSS dropout alone is not an inconsistency.
#[test]
fn an_unknown_gnss_bias_is_classified_as_an_inconsistent_estimator() {
    use agvlab::sensors::SensorKind;
    let base = || {
        let mut s = Scenario::load(
            &root().join("worlds/truck_setpoint_1.toml"),
            None,
            ControllerChoice::Hinf,
            EstimatorChoice::HinfKf,
            PlantChoice::Rapier,
            None,
        )
        .expect("loads");
        s.world.world.duration_s = 20.0;
        s
    };
    let clean = sim::run(&base()).expect("runs");
    assert_eq!(clean.summary.outcome().clone(), Outcome::Completed);
    let mut biased = base();
    let mut dropped = base();
    for s in biased
        .world
        .sensors
        .iter_mut()
        .filter(|s| s.kind == SensorKind::Gnss)
    {
        s.bias = 2.0;
    }
    for s in dropped
        .world
        .sensors
        .iter_mut()
        .filter(|s| s.kind == SensorKind::Gnss)
    {
        s.dropout_start_s = 2.0;
        s.dropout_s = 3.0;
    }
    let r = sim::run(&biased).expect("runs");
    match r.summary.outcome().clone() {
        Outcome::EstimatorInconsistent { t_s, mean_nees } => {
            eprintln!("GNSS bias 2 m: inconsistent at {t_s} s, mean NEES {mean_nees:.0}");
            assert!(mean_nees > sim::report::outcome::NEES_LIMIT * 4.0);
            // It ran to the end: the classification does not stop the run.
            assert!((r.summary.sim_s() - 20.0).abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
    let d = sim::run(&dropped).expect("runs");
    assert_eq!(
        d.summary.outcome().clone(),
        Outcome::Completed,
        "{:?}",
        d.summary.expect_path().rmse
    );
}
