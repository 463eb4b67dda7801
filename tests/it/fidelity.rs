//! Contract (the reduced-fidelity plant): the reduced Rapier plant — one rigid body per
//! chassis, each corner's suspension a spring–damper along its contact ray with the
//! unsprung mass's travel as a state — against the multibody, which it must stand in
//! for: every `validate-plant` check passes on it with figures within a few per cent of
//! the multibody's; the rollover manoeuvres' peak roll within 1° with the same verdicts;
//! closed loops track as on the multibody; the trailer's hitch holds.

use agvlab::files::vehicle::VehicleKind;
use agvlab::files::world::Fidelity;
use agvlab::model::GRAVITY_MPS2;
use agvlab::plant::Plant;
use agvlab::plant::handling::{ROLLOVER_TEST_SPEED_MPS, fishhook, steer_at_lateral_accel};
use agvlab::plant::rapier::assembly::HitchJoint;
use agvlab::plant::rapier::{PlantWorld, RapierPlant};
use agvlab::plant::validate::{self, CheckResult, Rig};
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice};
use nalgebra::DVector;

use crate::common::{self, SummaryOf};

const REDUCED: Rig = Rig {
    dt: validate::DT,
    fidelity: Fidelity::Reduced,
};

fn checks(stem: &str, rig: Rig) -> Vec<CheckResult> {
    let spec = common::vehicle(stem);
    match spec.vehicle.kind {
        VehicleKind::Car => validate::validate_car_at(&spec, rig),
        VehicleKind::Ws4 => validate::validate_ws4_at(&spec, rig),
        VehicleKind::TruckTrailer => validate::validate_truck_at(&spec, rig),
    }
}

#[test]
fn every_validate_plant_check_passes_on_the_reduced_plant_and_agrees_with_the_multibody() {
    for stem in ["car", "car_mf", "ws4", "truck_trailer"] {
        let multibody = checks(stem, Rig::DEFAULT);
        let reduced = checks(stem, REDUCED);
        common::assert_checks_pass(&reduced);
        assert_eq!(multibody.len(), reduced.len(), "{stem}");
        for (m, r) in multibody.iter().zip(&reduced) {
            // (A name may quote a measured figure: the braking test's slip κ.)
            let stem_of = |n: &str| n.split(" at κ").next().unwrap_or(n).to_owned();
            assert_eq!(stem_of(&m.name), stem_of(&r.name));
            // 3 % of the figure, or 2 ms / 2 mm / 0.002 of a unit near zero (the
            // relaxation delay is 9 against 10 ms: one physics step).
            let d = (r.measured - m.measured).abs();
            eprintln!(
                "{stem}: {}: multibody {:.5}, reduced {:.5}",
                m.name, m.measured, r.measured
            );
            assert!(
                d <= 0.03 * m.measured.abs() + 2e-3,
                "{stem}: {}: {} vs {}",
                m.name,
                r.measured,
                m.measured
            );
        }
    }
}

#[test]
fn the_rollover_manoeuvres_roll_the_reduced_car_as_the_multibody_with_the_same_verdicts() {
    let car = common::vehicle("car");
    let mut tall = car.clone();
    tall.chassis.cog_height_m = 0.8;
    let v = ROLLOVER_TEST_SPEED_MPS;
    for spec in [&car, &tall] {
        let runs = [Fidelity::Multibody, Fidelity::Reduced].map(|f| {
            let d03 = steer_at_lateral_accel(spec, f, v, 0.3 * GRAVITY_MPS2);
            (d03, fishhook(spec, f, v, 6.5 * d03, true))
        });
        let [(d_mb, mb), (d_rd, rd)] = &runs;
        eprintln!(
            "CoG {} m: steer of 0.3 g {:.4}° / {:.4}°; peak roll {:.3}° / {:.3}°; lift {:.0} / {:.0} ms; tipped {} / {}",
            spec.chassis.cog_height_m,
            d_mb.to_degrees(),
            d_rd.to_degrees(),
            mb.peak_roll_rad.to_degrees(),
            rd.peak_roll_rad.to_degrees(),
            mb.two_wheel_lift_s * 1e3,
            rd.two_wheel_lift_s * 1e3,
            mb.rolled_over,
            rd.rolled_over
        );
        assert!((d_mb - d_rd).abs() < 0.02 * d_mb);
        assert_eq!(mb.rolled_over, rd.rolled_over);
        assert_eq!(mb.two_wheel_lift_s > 0.0, rd.two_wheel_lift_s > 0.0);
        if !mb.rolled_over {
            assert!((mb.peak_roll_rad - rd.peak_roll_rad).abs().to_degrees() < 1.0);
        }
    }
}

#[test]
fn closed_loops_track_on_the_reduced_plant_as_on_the_multibody() {
    for world in ["car_path_3", "ws4_path_3", "truck_setpoint_1"] {
        let rmse = |fidelity: Fidelity| {
            let mut s = common::scenario(
                world,
                ControllerChoice::Hinf,
                EstimatorChoice::HinfKf,
                PlantChoice::Rapier,
            );
            s.world.plant.fidelity = fidelity;
            let r = agvlab::sim::run(&s).expect("runs");
            let m = r.summary.expect_path();
            assert_eq!(m.outcome, agvlab::sim::Outcome::Completed, "{world}");
            [m.rmse.x_m, m.rmse.y_m, m.rmse.heading_rad]
        };
        let (mb, rd) = (rmse(Fidelity::Multibody), rmse(Fidelity::Reduced));
        eprintln!("{world}: RMSE multibody {mb:?}, reduced {rd:?}");
        for (m, r) in mb.iter().zip(&rd) {
            assert!(
                (m - r).abs() <= 0.10 * m.abs() || (m - r).abs() <= 2e-3,
                "{world}: {rd:?} vs {mb:?}"
            );
        }
    }
}

#[test]
fn the_run_names_the_reduced_plant_and_the_resolved_world_keeps_it() {
    let dir = std::env::temp_dir().join(format!("agvlab-fidelity-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .args(["run", "car_path_3", "--fidelity", "reduced", "--out"])
        .arg(&dir)
        .current_dir(common::root())
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = std::fs::read_to_string(dir.join("summary.json")).expect("summary");
    assert!(
        summary.contains("\"plant\": \"rapier-reduced\""),
        "{summary}"
    );
    let resolved = std::fs::read_to_string(dir.join("scenario.resolved.toml")).expect("resolved");
    assert!(resolved.contains("fidelity = \"reduced\""), "{resolved}");
    // The resolved file runs the same plant again, bit for bit.
    let again = dir.join("again");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .arg("run")
        .arg("--resolved")
        .arg(dir.join("scenario.resolved.toml"))
        .arg("--out")
        .arg(&again)
        .current_dir(common::root())
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read(dir.join("series.csv")).expect("series"),
        std::fs::read(again.join("series.csv")).expect("series")
    );
    // The design-model plant has no fidelity.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .args([
            "run",
            "car_path_3",
            "--plant",
            "model",
            "--fidelity",
            "reduced",
        ])
        .arg("--out")
        .arg(dir.join("model"))
        .current_dir(common::root())
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--fidelity"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The truck on a 12 m circle at 2 m/s for 20 s, then straight for 10 s, on the plant of
/// `fidelity` with the reduced plant's trailer on `hitch`: the largest hitch gap and the
/// final state.
fn truck_on(fidelity: Fidelity, hitch: HitchJoint) -> (f64, DVector<f64>) {
    let spec = common::vehicle("truck_trailer");
    let li = spec.truck_params().hitch_to_axle_m;
    let world = PlantWorld {
        fidelity,
        hitch_joint: hitch,
        ..PlantWorld::default()
    };
    let x0 = DVector::from_column_slice(&[0.0, 0.0, 0.0, -li, 0.0, 0.0]);
    let mut p = RapierPlant::with_world(&spec, &world, &x0, 2.0, 1e-3);
    let mut gap = 0.0_f64;
    for k in 0..30_000 {
        let omega = if k < 20_000 { 2.0 / 12.0 } else { 0.0 };
        p.step(&DVector::from_column_slice(&[2.0, omega]), 1e-3)
            .expect("steps");
        gap = gap.max(p.hitch_gap_m().expect("a hitch"));
    }
    (gap, p.truth().clone())
}

#[test]
fn the_reduced_trailer_hitch_holds_and_an_impulse_hitch_lands_where_the_multibody_does() {
    let (gap_mb, x_mb) = truck_on(Fidelity::Multibody, HitchJoint::Multibody);
    let (gap_link, x_link) = truck_on(Fidelity::Reduced, HitchJoint::Multibody);
    let (gap_impulse, x_impulse) = truck_on(Fidelity::Reduced, HitchJoint::Impulse);
    let apart = |a: &DVector<f64>, b: &DVector<f64>| {
        (a[0] - b[0])
            .hypot(a[1] - b[1])
            .max((a[3] - b[3]).hypot(a[4] - b[4]))
    };
    let (d_link, d_impulse) = (apart(&x_link, &x_mb), apart(&x_impulse, &x_mb));
    eprintln!(
        "hitch gap: multibody {gap_mb:.2e} m, reduced with a multibody link {gap_link:.2e} m, \
         with an impulse joint {gap_impulse:.2e} m; after 60 m the reduced truck and trailer \
         axles lie {d_link:.4} m (link) and {d_impulse:.4} m (impulse) from the multibody's"
    );
    // Reduced coordinates: the hitch is exact.
    assert!(gap_mb < 1e-9 && gap_link < 1e-9);
    // The impulse joint drifts but holds; both reduced trucks end near the multibody's.
    assert!(gap_impulse < 1e-3, "{gap_impulse}");
    assert!(d_link < 0.05 && d_impulse < 0.05, "{d_link} {d_impulse}");
}
