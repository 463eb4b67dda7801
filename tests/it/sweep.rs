//! Contract: `agvlab sweep` on the shipped smoke sweep (every controller on
//! the three vehicles and the velocity world, Rapier plant) —
//! - results do not depend on `--jobs` or on sharding: three shards run on one worker
//!   and merged give the same `cases.csv` and summary as the whole sweep on two;
//! - an interrupted sweep resumes: lost or half-written cases are run again, finished
//!   ones are not, and nothing is lost or duplicated;
//! - an output directory of another sweep is refused;
//! - every case is classified, none panics, the summaries hold no NaN, and failing cases
//!   keep their series;
//! - a Monte-Carlo draw is the same for every controller (common random numbers) and
//!   within its distribution's range.

use std::path::{Path, PathBuf};

use crate::common::root;
use agvlab::sweep::{self, SeriesPolicy, Sweep, SweepError, SweepOptions};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("agvlab-sweep-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn options(out: &Path, jobs: usize, shard: Option<(usize, usize)>) -> SweepOptions {
    SweepOptions {
        jobs,
        shard,
        out: out.to_owned(),
        series: SeriesPolicy::Failed,
        progress: false,
        rerun_save: None,
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn smoke_sweep_is_independent_of_jobs_and_shards_and_resumes() {
    let sweep = Sweep::load(&root().join("worlds/sweeps/smoke.toml")).expect("loads");
    let n = sweep.cases.len();
    assert!((30..=100).contains(&n), "a few dozen cases: {n}");

    // The whole sweep on two workers.
    let full = temp_dir("full");
    let report = sweep::run(&sweep, &options(&full, 2, None)).expect("runs");
    assert_eq!(report.records.len(), n);
    assert_eq!((report.ran_now, report.missing), (n, 0));
    let cases_csv = read(&full.join("cases.csv"));
    let summary_md = read(&full.join("summary.md"));
    assert_eq!(cases_csv.lines().count(), n + 1);

    // Classified, no panic, no NaN; failures keep their files.
    let kinds = [
        "completed",
        "diverged",
        "rollover",
        "stuck",
        "non_finite_state",
        "flatness_singular",
        "riccati_infeasible",
        "estimator_inconsistent",
    ];
    for r in &report.records {
        assert!(
            kinds.contains(&r.outcome.as_str()),
            "case {}: {}",
            r.index,
            r.outcome
        );
        let dir = full.join(format!("cases/{:06}", r.index));
        assert!(dir.join("summary.json").exists() && dir.join("scenario.resolved.toml").exists());
        assert_eq!(
            dir.join("series.csv").exists(),
            r.broken,
            "case {}",
            r.index
        );
    }
    for text in [&cases_csv, &summary_md, &read(&full.join("summary.json"))] {
        let non_finite = ["NaN", ",inf", ",-inf", "Infinity"];
        assert!(!non_finite.iter().any(|b| text.contains(b)), "{text}");
    }
    // Every controller on every vehicle it applies to, and something broke (the smoke
    // sweep's stresses are chosen to find limits).
    for c in ["hinf", "lqr", "pure-pursuit", "stanley"] {
        for v in ["car", "ws4", "truck_trailer"] {
            assert!(summary_md.contains(&format!("| {c} | {v} |")), "{c} {v}");
        }
    }
    assert!(summary_md.contains("| flatness | car |"));
    assert!(report.records.iter().any(|r| r.broken));
    assert!(report.records.iter().any(|r| !r.broken));

    // Three shards on one worker each, merged: the same bytes.
    let shards: Vec<PathBuf> = (0..3)
        .map(|i| {
            let d = temp_dir(&format!("shard{i}"));
            let r = sweep::run(&sweep, &options(&d, 1, Some((i, 3)))).expect("shard runs");
            assert!(r.records.iter().all(|c| c.index % 3 == i));
            d
        })
        .collect();
    let merged = temp_dir("merged");
    let m = sweep::merge(&shards, &merged).expect("merges");
    assert_eq!((m.records.len(), m.missing), (n, 0));
    assert_eq!(read(&merged.join("cases.csv")), cases_csv);
    assert_eq!(read(&merged.join("summary.md")), summary_md);
    // Merging a shard twice duplicates nothing; a partial merge says what is missing.
    let again =
        sweep::merge(&[shards[0].clone(), shards[0].clone()], &temp_dir("m2")).expect("merges");
    assert_eq!(again.records.len() + again.missing, n);
    assert!(again.missing > 0);

    // Interrupted: three cases lost their marker, one is half-written.
    for i in [0, 7, n - 1] {
        std::fs::remove_file(full.join(format!("cases/{i:06}/case.json"))).expect("rm");
    }
    std::fs::write(full.join("cases/000003/case.json"), "{\"index\": 3, \"fin").expect("w");
    let resumed = sweep::run(&sweep, &options(&full, 2, None)).expect("resumes");
    assert_eq!(resumed.ran_now, 4);
    assert_eq!(read(&full.join("cases.csv")), cases_csv);
    // Nothing left to do.
    assert_eq!(
        sweep::run(&sweep, &options(&full, 2, None))
            .expect("runs")
            .ran_now,
        0
    );

    // Another sweep into the same directory is refused.
    let mut other = sweep.clone();
    other.fingerprint = "0000000000000000".to_owned();
    match sweep::run(&other, &options(&full, 1, None)) {
        Err(SweepError::Mismatch(msg)) => assert!(msg.contains("another sweep"), "{msg}"),
        other => panic!("{other:?}"),
    }
    for d in shards.iter().chain([&full, &merged]) {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn monte_carlo_draws_are_common_to_controllers_and_in_range() {
    let sweep = Sweep::load(&root().join("worlds/sweeps/monte_carlo.toml")).expect("loads");
    assert!(sweep.cases.len() >= 1000, "{}", sweep.cases.len());
    let spec = &sweep.spec;
    for r in &spec.random {
        let (lo, hi) = r.parameter.range();
        let (a, b) = (r.min.unwrap_or(lo), r.max.unwrap_or(hi));
        let draws: Vec<f64> = sweep
            .cases
            .iter()
            .filter_map(|c| c.params.get(&r.parameter).copied())
            .collect();
        assert!(
            draws.iter().all(|v| *v >= a && *v <= b),
            "{:?}",
            r.parameter
        );
        // Not constant: a real draw.
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        assert!(draws.iter().any(|v| (v - mean).abs() > 1e-6 * (b - a)));
    }
    // Same world and point: same parameters and seed whatever the controller.
    for c in &sweep.cases {
        for d in sweep
            .cases
            .iter()
            .filter(|d| d.world == c.world && d.point == c.point)
        {
            assert_eq!((&c.params, c.seed), (&d.params, d.seed));
        }
    }
    // Different points: different seeds.
    let mut seeds: Vec<(usize, usize, u64)> = sweep
        .cases
        .iter()
        .map(|c| (c.world, c.point, c.seed))
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut only: Vec<u64> = seeds.iter().map(|s| s.2).collect();
    only.sort_unstable();
    only.dedup();
    assert_eq!(only.len(), seeds.len());
}

#[test]
fn the_cli_runs_a_sweep_and_rejects_a_bad_shard() {
    let exe = env!("CARGO_BIN_EXE_agvlab");
    let out = std::process::Command::new(exe)
        .args(["sweep", "worlds/sweeps/smoke.toml", "--shard", "3/3"])
        .current_dir(root())
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("3/3") && err.contains("0 <= i < N"), "{err}");
    let missing = std::process::Command::new(exe)
        .args(["sweep", "worlds/sweeps/nope.toml"])
        .current_dir(root())
        .output()
        .expect("runs");
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nope.toml"));
    // A world that does not exist, named once; a sweep where nothing applies.
    let dir = temp_dir("bad");
    std::fs::create_dir_all(&dir).expect("dir");
    let head = "[sweep]\nname = \"x\"\nseed = 1\n";
    let axis = "\n[[axis]]\nparameter = \"speed_mps\"\nvalues = [10.0]\n";
    for (name, body, expect) in [
        (
            "no_world.toml",
            "worlds = [\"no_such_world\"]\ncontrollers = [\"hinf\"]\n",
            "sweep.worlds = [\"no_such_world\"]: no world file worlds/no_such_world.toml (available in worlds/: car_agv_circle,",
        ),
        (
            "nothing.toml",
            "worlds = [\"car_path_1\"]\ncontrollers = [\"flatness\"]\n",
            "sweep.controllers: no controller applies to any world",
        ),
    ] {
        let f = dir.join(name);
        std::fs::write(&f, format!("{head}{body}{axis}")).expect("write");
        let out = std::process::Command::new(exe)
            .arg("sweep")
            .arg(&f)
            .arg("--out")
            .arg(dir.join("out"))
            .current_dir(root())
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(expect), "{name}: {err}");
        // The world file is named once, not twice.
        assert!(err.matches("no_such_world.toml").count() <= 1, "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
    // `agvlab list` shows the shipped sweeps, every one valid.
    let list = std::process::Command::new(exe)
        .arg("list")
        .current_dir(root())
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&list.stdout);
    assert!(
        text.contains("sweeps (worlds/sweeps)") && text.contains("smoke.toml"),
        "{text}"
    );
    assert!(!text.contains("INVALID"), "{text}");
}

#[test]
fn every_shipped_sweep_loads_with_its_cases() {
    let dir = root().join("worlds/sweeps");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("dir").filter_map(Result::ok) {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "toml") {
            let s = Sweep::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert!(!s.cases.is_empty(), "{}", p.display());
            // Indices are 0..n in order, and seeds are per point.
            assert!(s.cases.iter().enumerate().all(|(i, c)| c.index == i));
            n += 1;
        }
    }
    assert!(n >= 7, "{n} sweeps");
}

/// Random draws are full-precision floats: a finished case must be recognised as
/// finished when its record is read back (it was not: serde_json's default float
/// parser is not round-trip exact, so most Monte-Carlo cases counted as missing and a
/// resume ran them again).
#[test]
fn monte_carlo_cases_read_back_as_finished_and_resume_runs_none() {
    let dir = temp_dir("mc-roundtrip");
    std::fs::create_dir_all(&dir).expect("dir");
    let world = root().join("worlds/car_path_3.toml");
    let file = dir.join("mc.toml");
    std::fs::write(
        &file,
        format!(
            "[sweep]\nname = \"mc\"\nworlds = [{:?}]\ncontrollers = [\"lqr\"]\nplant = \"model\"\nduration_s = 0.5\nsamples = 24\nseed = 5\n\n\
             [[random]]\nparameter = \"design_mass_scale\"\ndistribution = \"uniform\"\nmin = 0.7\nmax = 1.3\n\n\
             [[random]]\nparameter = \"actuator_lag_s\"\ndistribution = \"uniform\"\nmin = 0.0\nmax = 0.05\n",
            world.to_string_lossy()
        ),
    )
    .expect("write");
    let sweep = Sweep::load(&file).expect("loads");
    assert_eq!(sweep.cases.len(), 24);
    let out = dir.join("out");
    let first = sweep::run(&sweep, &options(&out, 2, None)).expect("runs");
    assert_eq!(
        (first.ran_now, first.missing, first.records.len()),
        (24, 0, 24)
    );
    let again = sweep::run(&sweep, &options(&out, 2, None)).expect("resumes");
    assert_eq!((again.ran_now, again.missing), (0, 0));
}

#[test]
fn rerun_save_keeps_the_recordings_of_the_broken_cases_named_by_case() {
    let dir = temp_dir("rrd");
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("delay.toml");
    std::fs::write(
        &file,
        format!(
            "[sweep]\nname = \"delay\"\nseed = 1\nworlds = [\"{}\"]\ncontrollers = [\"hinf\"]\nduration_s = 4.0\n\n[[axis]]\nparameter = \"actuator_delay_s\"\nvalues = [0.5]\n",
            root().join("worlds/car_path_3.toml").display()
        ),
    )
    .expect("write");
    let sweep = Sweep::load(&file).expect("loads");
    let rrd = dir.join("rrd");
    let mut opts = options(&dir.join("out"), 2, None);
    opts.rerun_save = Some(rrd.clone());
    let report = sweep::run(&sweep, &opts).expect("runs");
    let csv = std::fs::read_to_string(dir.join("out/cases.csv")).expect("cases");
    // The nominal case holds, the 0.5 s delay breaks H∞: one recording, that case's.
    assert_eq!(report.records.len(), 2, "{csv}");
    let broken: Vec<_> = report.records.iter().filter(|r| r.broken).collect();
    assert_eq!(broken.len(), 1, "{csv}");
    let mut files: Vec<String> = std::fs::read_dir(&rrd)
        .expect("rrd dir")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        vec![format!("case-{:06}-hinf-car_path_3.rrd", broken[0].index)]
    );
    let size = std::fs::metadata(rrd.join(&files[0]))
        .map(|m| m.len())
        .unwrap_or(0);
    assert!(size > 10_000, "{size} bytes");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `estimators` runs each path controller with each estimator (flatness keeps its
/// observer), one group per controller and estimator; `estimator_theta` sets the H∞
/// KF's θ (the EKF keeps θ = 0), so the two differ; `dfkf` in the list is refused.
#[test]
fn estimators_make_their_own_groups_and_theta_reaches_the_h_inf_filter() {
    let dir = temp_dir("estimators");
    std::fs::create_dir_all(&dir).expect("dir");
    let world = root().join("worlds/car_agv_lane_change.toml");
    let file = dir.join("est.toml");
    let text = |extra: &str| {
        format!(
            "[sweep]\nname = \"est\"\nworlds = [{:?}]\ncontrollers = [\"hinf\", \"lqr\"]\n{extra}\nduration_s = 4.0\nseed = 5\n\n\
             [[axis]]\nparameter = \"gnss_latency_s\"\nvalues = [0.1, 0.3]\n",
            world.to_string_lossy()
        )
    };
    std::fs::write(
        &file,
        text("estimators = [\"hinf-kf\", \"ekf\"]\nestimator_theta = 10.0"),
    )
    .expect("write");
    let sweep = Sweep::load(&file).expect("loads");
    // Two controllers × two estimators × (the world as is and the two values).
    assert_eq!(sweep.cases.len(), 2 * 2 * 3);
    let out = dir.join("out");
    let done = sweep::run(&sweep, &options(&out, 2, None)).expect("runs");
    let summary = read(&out.join("summary.md"));
    for label in [
        "| hinf | car |",
        "| hinf + ekf | car |",
        "| lqr + ekf | car |",
    ] {
        assert!(summary.contains(label), "{label}: {summary}");
    }
    let rmse = |estimator: &str| -> Vec<Option<f64>> {
        done.records
            .iter()
            .filter(|r| r.estimator == estimator)
            .map(|r| r.rmse_pos_m)
            .collect()
    };
    assert_ne!(rmse("hinf-kf"), rmse("ekf"), "θ = 10 changes the filter");
    std::fs::write(&file, text("estimators = [\"dfkf\"]")).expect("write");
    let err = Sweep::load(&file).expect_err("refused").to_string();
    assert!(
        err.contains("estimators") && err.contains("flatness"),
        "{err}"
    );
}
