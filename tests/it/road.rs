//! Contract (real roads): the OpenDRIVE road on the truth plant acts as the physics
//! says — a banked circle needs the steer of a flat one at the lateral acceleration
//! less the bank's share, a car coasting up a grade slows by `g sin(grade)` more than
//! on the level — the route's reference is the map's geometry to 1 mm against an
//! independent evaluation of its equations, and the shipped road worlds run with H∞ +
//! H∞ KF on the Rapier plant inside their lanes.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::common::root;
use agvlab::files::vehicle::VehicleSpec;
use agvlab::model::GRAVITY_MPS2;
use agvlab::plant::Plant;
use agvlab::plant::rapier::{PlantWorld, RapierPlant};
use agvlab::road::{Leg, RoadTrack};
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use agvlab::sim::{self, Outcome, Summary};
use nalgebra::DVector;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("agvlab-road-{name}-{}", std::process::id()));
    std::fs::create_dir_all(d.join("worlds")).expect("dir");
    std::fs::create_dir_all(d.join("roads")).expect("dir");
    std::fs::create_dir_all(d.join("vehicles")).expect("dir");
    for v in ["car.toml", "car_mf.toml"] {
        let _ = std::fs::copy(root().join("vehicles").join(v), d.join("vehicles").join(v));
    }
    d
}

/// One road of `segments` (plan-view XML) with one lane each way of 3.5 m, the given
/// elevation and superelevation records.
fn one_road(length: f64, geometry: &str, elevation: &str, superelevation: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<OpenDRIVE><header revMajor="1" revMinor="6"/>
  <road id="1" length="{length}" junction="-1">
    <planView>{geometry}</planView>
    <elevationProfile>{elevation}</elevationProfile>
    <lateralProfile>{superelevation}</lateralProfile>
    <lanes><laneSection s="0">
      <left><lane id="1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane></left>
      <center><lane id="0" type="none"/></center>
      <right><lane id="-1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane></right>
    </laneSection></lanes>
  </road>
</OpenDRIVE>
"#
    )
}

/// The track of `file`'s road 1, lane -1.
fn lane_minus_one(file: &Path) -> Result<RoadTrack, agvlab::road::TrackError> {
    RoadTrack::load(
        file,
        vec![Leg {
            road: "1".to_owned(),
            lane: -1,
        }],
        Vec::new(),
    )
}

/// A car world on `roads/map.xodr`'s lane -1 at `speed` for `duration`.
fn road_world(dir: &Path, speed: f64, duration: f64) -> PathBuf {
    let text = format!(
        r#"[world]
name = "road_test"
description = "test"
vehicle = "car"
duration_s = {duration}
seed = 1

[rates]
physics_hz = 1000.0
control_hz = 100.0

[reference]
path = "road"
speed_mps = {speed}
max_accel_mps2 = 1.0

[road]
opendrive = "roads/map.xodr"
route = [{{ road = "1", lane = -1 }}]
lateral_accel_mps2 = 9.0

[[sensors]]
kind = "gnss"
rate_hz = 100.0
noise_std = 0.01
"#
    );
    let p = dir.join("worlds/road_test.toml");
    std::fs::write(&p, text).expect("write");
    p
}

fn run(world: &Path, estimator: EstimatorChoice) -> (sim::RunResult, Scenario) {
    let s = Scenario::load(
        world,
        None,
        ControllerChoice::Hinf,
        estimator,
        PlantChoice::Rapier,
        None,
    )
    .expect("scenario");
    (sim::run(&s).expect("run"), s)
}

/// Mean of a series column over rows with `t ≥ from`.
fn mean_after(r: &sim::RunResult, column: &str, from: f64) -> f64 {
    let i = r
        .diagnostic_names
        .iter()
        .position(|n| n == column)
        .map(|i| (true, i))
        .or_else(|| {
            r.input_names
                .iter()
                .position(|n| n == column)
                .map(|i| (false, i))
        })
        .expect("column");
    let v: Vec<f64> = r
        .rows
        .iter()
        .filter(|row| row.t_s >= from)
        .map(|row| {
            if i.0 {
                row.diagnostics[i.1]
            } else {
                row.input[i.1]
            }
        })
        .collect();
    #[allow(clippy::cast_precision_loss)]
    let n = v.len() as f64;
    v.iter().sum::<f64>() / n
}

/// A steady circle (lane centre R = 78.25 m) on an 8 % bank at 18 m/s against the flat
/// circle: single-track theory with the bank φ says the tires carry
/// `a_y cos φ − g sin φ`, so the banked circle needs the steer the flat one needs at that
/// lateral acceleration — less than at `a_y` by the understeer gradient times the
/// bank's share `a_y − (a_y cos φ − g sin φ)`. The gradient is the plant's own, from
/// two flat circles.
#[test]
fn a_banked_circle_needs_less_steer_by_the_banks_share() {
    let r_ref = 80.0;
    // The right lane of a right-hand curve: inside, 1.75 m from the reference line.
    let r = r_ref - 1.75;
    let length = 1400.0;
    let geometry = format!(
        r#"<geometry s="0" x="0" y="0" hdg="0" length="{length}"><arc curvature="{}"/></geometry>"#,
        -1.0 / r_ref
    );
    let flat = r#"<elevation s="0" a="0" b="0" c="0" d="0"/>"#;
    let bank = 0.08f64.atan();
    let steer = |superelevation: f64, speed: f64, name: &str| {
        let dir = scratch(name);
        let sup = format!(r#"<superelevation s="0" a="{superelevation}" b="0" c="0" d="0"/>"#);
        std::fs::write(
            dir.join("roads/map.xodr"),
            one_road(length, &geometry, flat, &sup),
        )
        .expect("map");
        let (res, _) = run(&road_world(&dir, speed, 25.0), EstimatorChoice::Truth);
        assert_eq!(res.summary.outcome(), &Outcome::Completed);
        let d = -mean_after(&res, "steer_rad", 15.0);
        let a = mean_after(&res, "lateral_accel_mps2", 15.0).abs();
        let _ = std::fs::remove_dir_all(&dir);
        (d, a)
    };
    let v = 18.0;
    let (d_flat, a_flat) = steer(0.0, v, "flat");
    // Right-hand curve: banked into it, the right side down (positive superelevation).
    let (d_bank, a_bank) = steer(bank, v, "bank");
    let a_eff = a_bank * bank.cos() - GRAVITY_MPS2 * bank.sin();
    let (d_slow, a_slow) = steer(0.0, (a_eff * r).sqrt(), "slow");
    let gradient = (d_flat - d_slow) / (a_flat - a_slow);
    let predicted = gradient * (a_bank - a_eff);
    let measured = d_flat - d_bank;
    eprintln!(
        "flat {d_flat:.5} rad at {a_flat:.3} m/s², banked {d_bank:.5} at {a_bank:.3} (tires {a_eff:.3}), \
         flat {d_slow:.5} at {a_slow:.3}; gradient {gradient:.5} rad/(m/s²); less steer {measured:.5} rad, \
         single-track {predicted:.5} rad"
    );
    assert!(measured > 0.0);
    assert!(
        (measured / predicted - 1.0).abs() < 0.05,
        "measured {measured} vs predicted {predicted}"
    );
}

/// Coasting (no torque, no steer) from 15 m/s up a 4 % grade slows by `g sin(grade)`
/// more than on the level (whose losses are the plant's own: drag, tire slip).
#[test]
fn coasting_up_a_grade_decelerates_by_g_sin_grade() {
    let car = VehicleSpec::load(&root().join("vehicles/car.toml")).expect("car");
    let geometry = r#"<geometry s="0" x="0" y="0" hdg="0" length="600"><line/></geometry>"#;
    let decel = |grade: f64, name: &str| {
        let dir = scratch(name);
        let file = dir.join("roads/map.xodr");
        let elevation = format!(r#"<elevation s="0" a="0" b="{grade}" c="0" d="0"/>"#);
        std::fs::write(&file, one_road(600.0, geometry, &elevation, "")).expect("map");
        let track = lane_minus_one(&file).expect("track");
        let world = PlantWorld {
            road: Some(Arc::new(track.surface_mesh(2.0))),
            ..PlantWorld::default()
        };
        let x0 = DVector::from_column_slice(&[20.0, -1.75, 15.0, 0.0, 0.0, 0.0]);
        let mut p = RapierPlant::with_world(&car, &world, &x0, 0.0, 0.001);
        let zero = DVector::zeros(2);
        // Settle for 1 s, then measure over 4 s.
        let mut v = Vec::new();
        for k in 0..5000 {
            p.step(&zero, 0.001).expect("step");
            if k == 999 || k == 4999 {
                v.push(p.truth()[2]);
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
        (v[0] - v[1]) / 4.0
    };
    let level = decel(0.0, "level");
    let grade = decel(0.04, "grade");
    let want = GRAVITY_MPS2 * 0.04f64.atan().sin() + level;
    eprintln!(
        "coasting: level {level:.4} m/s², 4 % grade {grade:.4} m/s², g sin + level {want:.4}"
    );
    assert!(level >= 0.0);
    assert!((grade / want - 1.0).abs() < 0.05, "{grade} vs {want}");
}

/// Independent evaluation of a clothoid (Fresnel integrals by their power series) and a
/// paramPoly3 (its polynomials): the route's centre line agrees within 1 mm all along.
#[test]
fn the_reference_is_the_maps_geometry_within_a_millimetre() {
    // A line, a clothoid from 0 to 1/50 over 80 m, an arc, and a paramPoly3.
    let (k1, ls): (f64, f64) = (1.0 / 50.0, 80.0);
    let fresnel = |l: f64| -> (f64, f64) {
        // ∫₀^l (cos, sin)(c s²/2) ds with c = k1 / ls, by the power series.
        let c: f64 = k1 / ls;
        let (mut x, mut y) = (0.0, 0.0);
        for n in 0..30 {
            let n = f64::from(n);
            let fact: f64 = (1..=(2.0 * n) as u64).map(|k| k as f64).product();
            let sign = if (n as i64) % 2 == 0 { 1.0 } else { -1.0 };
            x += sign * (c / 2.0).powf(2.0 * n) * l.powf(4.0 * n + 1.0) / (fact * (4.0 * n + 1.0));
            let fact1 = fact * (2.0 * n + 1.0);
            y += sign * (c / 2.0).powf(2.0 * n + 1.0) * l.powf(4.0 * n + 3.0)
                / (fact1 * (4.0 * n + 3.0));
        }
        (x, y)
    };
    let (fx, fy) = fresnel(ls);
    let h1 = 0.5 * k1 * ls;
    let arc = 30.0;
    let h2 = h1 + k1 * arc;
    let (ax, ay) = (
        100.0 + fx + (h2.sin() - h1.sin()) / k1,
        fy - (h2.cos() - h1.cos()) / k1,
    );
    // paramPoly3 (normalized p ∈ [0, 1]): u = 60p, v = 8p² − 3p³, its arc length long.
    let (bu, cv, dv): (f64, f64, f64) = (60.0, 8.0, -3.0);
    let pp_len: f64 = {
        let n = 2000;
        (0..n)
            .map(|i| {
                let p = (f64::from(i) + 0.5) / f64::from(n);
                bu.hypot(2.0 * cv * p + 3.0 * dv * p * p) / f64::from(n)
            })
            .sum()
    };
    let total = 100.0 + ls + arc + pp_len;
    let geometry = format!(
        r#"<geometry s="0" x="0" y="0" hdg="0" length="100"><line/></geometry>
<geometry s="100" x="100" y="0" hdg="0" length="{ls}"><spiral curvStart="0" curvEnd="{k1}"/></geometry>
<geometry s="{s2}" x="{x2}" y="{y2}" hdg="{h1}" length="{arc}"><arc curvature="{k1}"/></geometry>
<geometry s="{s3}" x="{ax}" y="{ay}" hdg="{h2}" length="{pp_len}"><paramPoly3 aU="0" bU="{bu}" cU="0" dU="0" aV="0" bV="0" cV="{cv}" dV="{dv}" pRange="normalized"/></geometry>"#,
        s2 = 100.0 + ls,
        x2 = 100.0 + fx,
        y2 = fy,
        s3 = 100.0 + ls + arc,
    );
    let dir = scratch("geometry");
    let file = dir.join("roads/map.xodr");
    let text = one_road(total, &geometry, "", "");
    std::fs::write(&file, &text).expect("map");
    let track = lane_minus_one(&file).expect("track");
    let _ = std::fs::remove_dir_all(&dir);
    // The independent reference line at s, and its heading.
    let reference = |s: f64| -> (f64, f64, f64) {
        if s <= 100.0 {
            (s, 0.0, 0.0)
        } else if s <= 100.0 + ls {
            let l = s - 100.0;
            let (x, y) = fresnel(l);
            (100.0 + x, y, 0.5 * k1 / ls * l * l)
        } else if s <= 100.0 + ls + arc {
            let a = s - 100.0 - ls;
            let h = h1 + k1 * a;
            (
                100.0 + fx + (h.sin() - h1.sin()) / k1,
                fy - (h.cos() - h1.cos()) / k1,
                h,
            )
        } else {
            // OpenDRIVE's normalized pRange: p = ds / length, linear in s.
            let p = (s - 100.0 - ls - arc) / pp_len;
            let (u, v) = (bu * p, cv * p * p + dv * p * p * p);
            let (du, dvv) = (bu, 2.0 * cv * p + 3.0 * dv * p * p);
            let (sn, cs) = h2.sin_cos();
            (
                ax + u * cs - v * sn,
                ay + u * sn + v * cs,
                h2 + dvv.atan2(du),
            )
        }
    };
    // Lane -1's centre is 1.75 m right of the reference line: compare the route's
    // point at each s (its station) with the independent one.
    let mut worst: f64 = 0.0;
    let n = 2000;
    for i in 0..=n {
        let a = track.route.length() * f64::from(i) / f64::from(n);
        let st = track.route.station(a);
        let p = track.route.pose(a);
        let (x, y, h) = reference(st.s);
        let (cx, cy) = (x + 1.75 * h.sin(), y - 1.75 * h.cos());
        worst = worst.max((p.x - cx).hypot(p.y - cy));
    }
    eprintln!("route vs independent evaluation: worst {worst:.2e} m over {total:.1} m");
    assert!(worst < 1e-3, "{worst}");
}

/// Every shipped road world runs with H∞ + H∞ KF on the Rapier plant to completion,
/// inside its lane, with its lane figures in the summary, the series and lanes.csv.
#[test]
fn shipped_road_worlds_run_inside_their_lanes() {
    let worlds: Vec<PathBuf> = std::fs::read_dir(root().join("worlds"))
        .expect("worlds")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("road_") && n.ends_with(".toml"))
        })
        .collect();
    assert!(worlds.len() >= 5, "{worlds:?}");
    for w in worlds {
        let (res, s) = run(&w, EstimatorChoice::HinfKf);
        let Summary::Path(sum) = &res.summary else {
            panic!("path summary");
        };
        eprintln!(
            "{}: RMSE x {:.3} y {:.3} m, max lane offset {:.3} m, departures {:?}, cross-track {:.3} m",
            w.display(),
            sum.rmse.x_m,
            sum.rmse.y_m,
            sum.max_lane_offset_m.unwrap_or(f64::NAN),
            sum.lane_departures,
            sum.cross_track_rmse_m
        );
        assert_eq!(sum.outcome, Outcome::Completed, "{}", w.display());
        assert_eq!(sum.lane_departures, Some(0), "{}", w.display());
        assert!(
            sum.max_lane_offset_m.expect("offset") < 0.5,
            "{}",
            w.display()
        );
        let lane = sum.lane.expect("lane");
        assert!(lane.route_driven_m > 200.0, "{}", w.display());
        assert!(res.diagnostic_names.iter().any(|n| n == "lane_offset_m"));
        let dir = std::env::temp_dir().join(format!("agvlab-road-out-{}", std::process::id()));
        sim::report::output::write_run(&dir, &s, &res).expect("write");
        let lanes = std::fs::read_to_string(dir.join("lanes.csv")).expect("lanes.csv");
        assert!(lanes.starts_with("line,x_m,y_m\n") && lanes.lines().count() > 400);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The shipped maps are what their generator writes (`python3 roads/generate.py
/// --check`), and each reads without an error and with every route's roads linked.
#[test]
fn the_shipped_maps_are_the_generators_and_read_cleanly() {
    let out = std::process::Command::new("python3")
        .arg(root().join("roads/generate.py"))
        .arg("--check")
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    for name in ["motorway_ramp", "rural_road", "test_track", "urban_grid"] {
        let file = root().join("roads").join(format!("{name}.xodr"));
        let net = agvlab::road::Network::load(&file).unwrap_or_else(|e| panic!("{e}"));
        assert!(net.warnings.is_empty(), "{name}: {:?}", net.warnings);
        assert!(!net.roads.is_empty());
    }
}

/// On a banked, graded road the Rapier IMU reads what its model predicts — the design
/// model's accelerations are its tires' forces per mass, what an accelerometer senses,
/// bank or no bank — and the GNSS antenna 1.2 m up sits where the map-aided model's
/// arm, tilted with the road's bank and grade and the suspension, puts it (without the
/// map it is centimetres off).
#[test]
fn the_imu_and_the_antenna_read_the_roads_grade_and_bank() {
    use agvlab::estimate::MeasurementModel as _;
    use agvlab::sensors::SensorKind;
    use agvlab::sensors::truth;
    use agvlab::sensors::{Coordinates, SensorModel, Tilt};
    let spec = VehicleSpec::load(&root().join("vehicles/car.toml")).expect("car");
    // A long left arc of R = 100 m banked 8 % (left side down) on a +3 % grade.
    let geometry =
        r#"<geometry s="0" x="0" y="0" hdg="0" length="600"><arc curvature="0.01"/></geometry>"#;
    let elevation = r#"<elevation s="0" a="0" b="0.03" c="0" d="0"/>"#;
    let sup = r#"<superelevation s="0" a="-0.08" b="0" c="0" d="0"/>"#;
    let dir = scratch("imu");
    let file = dir.join("roads/map.xodr");
    std::fs::write(&file, one_road(600.0, geometry, elevation, sup)).expect("map");
    let track = Arc::new(lane_minus_one(&file).expect("track"));
    let _ = std::fs::remove_dir_all(&dir);
    let world = PlantWorld {
        road: Some(Arc::new(track.surface_mesh(2.0))),
        ..PlantWorld::default()
    };
    let x0 = DVector::from_column_slice(&[0.0, -1.75, 15.0, 0.0, 0.0, 0.0]);
    let mut plant = RapierPlant::with_world(&spec, &world, &x0, 0.0, 0.001);
    let design = agvlab::model::any::AnyModel::Car(agvlab::model::car::CarModel::new(
        spec.car_params(),
        agvlab::model::ModelForm::Full,
    ));
    let tilt = Tilt::of_vehicle(&spec);
    // About what holds 15 m/s up the grade on the lane's circle.
    let u = DVector::from_column_slice(&[150.0, 0.035]);
    let imu = SensorModel::mounted(SensorKind::Imu, Coordinates::Planar, [0.0; 3], None, design)
        .with_tilt(tilt)
        .with_road(Some(track.clone()), 0.0)
        .at_input(&u);
    let flat_imu =
        SensorModel::mounted(SensorKind::Imu, Coordinates::Planar, [0.0; 3], None, design)
            .with_tilt(tilt)
            .at_input(&u);
    let lever = [-0.5, 0.0, 1.2];
    let gnss = SensorModel::mounted(SensorKind::Gnss, Coordinates::Planar, lever, None, design)
        .with_tilt(tilt)
        .with_road(Some(track.clone()), 0.0);
    let flat_gnss =
        SensorModel::mounted(SensorKind::Gnss, Coordinates::Planar, lever, None, design)
            .with_tilt(tilt);
    let (mut worst, mut worst_flat) = ([0.0_f64; 4], [0.0_f64; 4]);
    for k in 0..4000 {
        plant.step(&u, 0.001).expect("steps");
        if k >= 2000 && k % 100 == 0 {
            let m = plant.motion().expect("a body");
            let x = plant.truth().clone();
            let read = truth::imu(&m, [0.0; 3]);
            let antenna = truth::antenna(&m, lever);
            for (w, (i, g)) in [
                (&mut worst, (&imu, &gnss)),
                (&mut worst_flat, (&flat_imu, &flat_gnss)),
            ] {
                let p = i.h(&x);
                let a = g.h(&x);
                w[0] = w[0].max((read[1] - p[1]).abs());
                w[1] = w[1].max((read[2] - p[2]).abs());
                w[2] = w[2].max((antenna[0] - a[0]).abs());
                w[3] = w[3].max((antenna[1] - a[1]).abs());
            }
        }
    }
    eprintln!(
        "on the road: f_x {:.4}, f_y {:.4} m/s², antenna x {:.4}, y {:.4} m; without the map: f_x {:.4}, f_y {:.4}, antenna {:.4}, {:.4}",
        worst[0],
        worst[1],
        worst[2],
        worst[3],
        worst_flat[0],
        worst_flat[1],
        worst_flat[2],
        worst_flat[3]
    );
    assert!(worst[0] < 0.02 && worst[1] < 0.03, "{worst:?}");
    assert!(worst[2] < 0.01 && worst[3] < 0.01, "{worst:?}");
    assert!(worst_flat[2].max(worst_flat[3]) > 0.04, "{worst_flat:?}");
}
