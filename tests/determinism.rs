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
