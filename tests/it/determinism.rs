//! Contract: the same files and seed give byte-identical `summary.json` and
//! `series.csv`; another seed gives different noise; `scenario.resolved.toml` reruns
//! to the same bytes.

use std::path::{Path, PathBuf};
use std::process::Command;

fn run(args: &[&str], out: &Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .args(args)
        .arg("--out")
        .arg(out)
        .status()
        .expect("runs");
    assert!(status.success(), "{args:?}");
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("agvlab-det-{}-{name}", std::process::id()))
}

fn read(dir: &Path, f: &str) -> Vec<u8> {
    std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(f).display()))
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let world = Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds/car_path_3.toml");
    let w = world.to_str().expect("utf8");
    let (a, b, c) = (tmp("a"), tmp("b"), tmp("c"));
    run(&["run", w], &a);
    run(&["run", w], &b);
    run(&["run", w, "--seed", "99"], &c);
    for f in ["summary.json", "series.csv", "scenario.resolved.toml"] {
        assert_eq!(
            read(&a, f),
            read(&b, f),
            "{f} differs between identical runs"
        );
    }
    assert_ne!(read(&a, "series.csv"), read(&c, "series.csv"));
    for f in [
        "summary.json",
        "series.csv",
        "scenario.resolved.toml",
        "timing.json",
    ] {
        assert!(a.join(f).exists(), "{f} missing");
    }
    // No temporary files left behind by the atomic writes.
    let leftovers: Vec<_> = std::fs::read_dir(&a)
        .expect("dir")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty());
    // The resolved scenario reruns to the same outputs.
    let d = tmp("d");
    let resolved = a.join("scenario.resolved.toml");
    run(&["run", "--resolved", resolved.to_str().expect("utf8")], &d);
    assert_eq!(read(&a, "summary.json"), read(&d, "summary.json"));
    assert_eq!(read(&a, "series.csv"), read(&d, "series.csv"));
}

#[test]
fn truck_runs_are_deterministic_too() {
    let world = Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds/truck_setpoint_2.toml");
    let w = world.to_str().expect("utf8");
    let (a, b) = (tmp("ta"), tmp("tb"));
    run(&["run", w, "--estimator", "ekf"], &a);
    run(&["run", w, "--estimator", "ekf"], &b);
    assert_eq!(read(&a, "summary.json"), read(&b, "summary.json"));
    assert_eq!(read(&a, "series.csv"), read(&b, "series.csv"));
}

/// The headless CLI streams the series to disk as the loop runs; the library holds it.
/// Both give the same bytes, on a completed run and on one that ends early, and a
/// directory that cannot be written is an error that names it.
#[test]
fn streamed_series_is_the_held_series() {
    use agvlab::sim::report::output;
    use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
    use agvlab::sim::{self};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (world, controller, lag) in [
        ("car_path_3", ControllerChoice::Hinf, 0.0),
        ("truck_setpoint_2", ControllerChoice::Lqr, 0.0),
        // Diverges: the streamed series ends where the held one does.
        ("car_path_3", ControllerChoice::Hinf, 0.3),
    ] {
        let mut s = Scenario::load(
            &root.join(format!("worlds/{world}.toml")),
            None,
            controller,
            EstimatorChoice::HinfKf,
            PlantChoice::Rapier,
            None,
        )
        .expect("scenario");
        s.world.actuators.lag_s = lag;
        let (held, streamed) = (
            tmp(&format!("held-{world}-{lag}")),
            tmp(&format!("str-{world}-{lag}")),
        );
        let r = sim::run(&s).expect("runs");
        output::write_run(&held, &s, &r).expect("writes");
        let q = sim::Run::new(&s)
            .out(&streamed)
            .stream_series()
            .go()
            .expect("runs");
        assert!(q.rows.len() <= 1, "streamed rows are not held");
        assert_eq!(r.summary.outcome().clone(), q.summary.outcome().clone());
        for f in ["series.csv", "summary.json"] {
            assert_eq!(read(&held, f), read(&streamed, f), "{world} lag {lag}: {f}");
        }
        assert!(!sim::report::series::tmp_path(&streamed).exists());
        if lag > 0.0 {
            assert_ne!(r.summary.outcome().clone(), sim::Outcome::Completed);
        }
    }
    // A run directory under a file: the error names the directory's file.
    let file = tmp("a-file");
    std::fs::write(&file, b"x").expect("write");
    let s = Scenario::load(
        &root.join("worlds/car_path_3.toml"),
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Model,
        None,
    )
    .expect("scenario");
    let dir = file.join("run");
    let e = sim::Run::new(&s)
        .out(&dir)
        .stream_series()
        .go()
        .expect_err("cannot write");
    assert!(e.to_string().contains(&*file.to_string_lossy()), "{e}");
}
