//! Contract: one angle convention everywhere. Heading-like states are continuous in
//! every series (truth from either plant, reference, estimate), and every angle *error*
//! is wrapped before it enters a metric. Each vehicle turns through more than 4π here,
//! on both plants; the metrics in `summary.json` are recomputed from `series.csv` with
//! wrapped differences and must agree.

use crate::common::SummaryOf as _;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use crate::common::root;
use agvlab::math::angle::wrap_pi;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};

/// A shipped world with a longer duration, written to a temporary file.
fn long_world(world: &str, duration_s: f64, tag: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("worlds").join(format!("{world}.toml")))
        .expect("shipped world");
    let mut out = String::new();
    for line in text.lines() {
        if line.trim_start().starts_with("duration_s") {
            out.push_str(&format!("duration_s = {duration_s:?}\n"));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    let dir = std::env::temp_dir().join(format!("agvlab-angles-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(format!("{world}.toml"));
    std::fs::write(&path, out).expect("write world");
    path
}

/// `series.csv` as columns by name.
fn read_series(dir: &Path) -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(dir.join("series.csv")).expect("series.csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_owned)
        .collect();
    let mut cols: HashMap<String, Vec<f64>> =
        header.iter().map(|h| (h.clone(), Vec::new())).collect();
    for line in lines {
        for (h, v) in header.iter().zip(line.split(',')) {
            cols.get_mut(h)
                .expect("column")
                .push(v.parse::<f64>().expect("number"));
        }
    }
    cols
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0.0);
    for x in v {
        s += x * x;
        n += 1.0;
    }
    (s / n).sqrt()
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
        "{what}: summary {a} vs recomputed {b}"
    );
}

/// Runs `world` (turning through more than 4π) on `plant` and checks the convention.
fn check(world: &str, duration_s: f64, plant: PlantChoice) {
    let tag = format!("{world}-{}", plant.as_str());
    let path = long_world(world, duration_s, &tag);
    let vehicle_stem = if world.starts_with("truck") {
        "truck_trailer"
    } else if world.starts_with("ws4") {
        "ws4"
    } else {
        "car"
    };
    let vehicle = root().join("vehicles").join(format!("{vehicle_stem}.toml"));
    let scenario = Scenario::load(
        &path,
        Some(&vehicle),
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        plant,
        None,
    )
    .expect("loads");
    let dir = path.with_extension("out");
    let result = agvlab::sim::Run::new(&scenario)
        .out(&dir)
        .stream_series()
        .go()
        .expect("runs");
    let s = result.summary.expect_path();
    assert_eq!(s.outcome, agvlab::sim::Outcome::Completed, "{tag}");
    let cols = read_series(&dir);
    let names = &result.state_names;
    let angles: Vec<&String> = result.angle_states.iter().map(|&i| &names[i]).collect();
    assert!(!angles.is_empty());
    // Every heading series is continuous, and the vehicle turned through > 4π.
    for a in &angles {
        for prefix in ["truth", "ref", "est"] {
            let c = &cols[&format!("{prefix}_{a}")];
            let step = c
                .windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .fold(0.0, f64::max);
            assert!(step < 1.0, "{tag}: {prefix}_{a} jumps by {step} rad");
        }
        let truth = &cols[&format!("truth_{a}")];
        let turned = (truth[truth.len() - 1] - truth[0]).abs();
        assert!(turned > 4.0 * PI, "{tag}: {a} turned only {turned} rad");
    }
    // Estimation RMSE per state from the series (angles wrapped) equals the summary's;
    // the headings' is below 0.01 rad.
    for (i, n) in names.iter().enumerate() {
        let angle = result.angle_states.contains(&i);
        let (e, x) = (&cols[&format!("est_{n}")], &cols[&format!("truth_{n}")]);
        let again = rms(e.iter().zip(x).map(|(e, x)| {
            let d = e - x;
            if angle { wrap_pi(d) } else { d }
        }));
        close(
            s.estimation_rmse[n],
            again,
            &format!("{tag}: estimation_rmse.{n}"),
        );
        if angle {
            assert!(again < 0.01, "{tag}: heading {n} estimation RMSE {again}");
        }
    }
    // Tracking RMSE and maxima of the pose from the series, heading wrapped.
    let err = |n: &str, wrap: bool| -> Vec<f64> {
        cols[&format!("truth_{n}")]
            .iter()
            .zip(&cols[&format!("ref_{n}")])
            .map(|(t, r)| if wrap { wrap_pi(t - r) } else { t - r })
            .collect()
    };
    // The pose heading: car, 4WS ψ/θ (state 4); truck θ (state 2).
    let heading = &names[result.angle_states[0]];
    let (ex, ey) = (err(&names[0], false), err(&names[1], false));
    let eh = err(heading, true);
    close(
        s.rmse.x_m,
        rms(ex.iter().copied()),
        &format!("{tag}: rmse.x_m"),
    );
    close(
        s.rmse.y_m,
        rms(ey.iter().copied()),
        &format!("{tag}: rmse.y_m"),
    );
    close(
        s.rmse.heading_rad,
        rms(eh.iter().copied()),
        &format!("{tag}: rmse.heading_rad"),
    );
    let max = |v: &[f64]| v.iter().map(|x| x.abs()).fold(0.0, f64::max);
    close(
        s.max_abs_error.heading_rad,
        max(&eh),
        &format!("{tag}: max heading"),
    );
    if vehicle_stem == "truck_trailer" {
        let epsi = err(&names[result.angle_states[1]], true);
        let hitch: Vec<f64> = eh.iter().zip(&epsi).map(|(a, b)| wrap_pi(a - b)).collect();
        close(
            s.rmse.hitch_rad.expect("truck hitch"),
            rms(hitch.iter().copied()),
            &format!("{tag}: rmse.hitch_rad"),
        );
    }
    // The tracking itself is what the tables promise for these paths.
    assert!(
        s.rmse.heading_rad < 0.05,
        "{tag}: heading RMSE {}",
        s.rmse.heading_rad
    );
    let _ = std::fs::remove_dir_all(path.parent().expect("temp dir"));
}

#[test]
fn car_two_laps_of_the_circle_on_both_plants() {
    for plant in [PlantChoice::Model, PlantChoice::Rapier] {
        check("car_path_2", 60.0, plant);
    }
}

#[test]
fn ws4_two_laps_of_the_circle_on_both_plants() {
    for plant in [PlantChoice::Model, PlantChoice::Rapier] {
        check("ws4_path_2", 60.0, plant);
    }
}

#[test]
fn truck_a_full_circle_twice_on_both_plants() {
    for plant in [PlantChoice::Model, PlantChoice::Rapier] {
        check("truck_setpoint_3", 72.0, plant);
    }
}
