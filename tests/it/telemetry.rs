//! Contract: telemetry observes and never changes a run; a recording holds the
//! documented entity tree with the expected rows per entity on the `sim_time` timeline;
//! a saved `.rrd` is non-empty and, where the `rerun` CLI is installed, verifies; the
//! static figures are written with real content; `--rerun-spawn` without a viewer fails
//! with an install hint.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::common::SummaryOf as _;
use crate::common::root;
use agvlab::sim::report::output;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use agvlab::sim::{self};
use agvlab::telemetry::{self, RerunRecorder, plots};

fn scenario(world: &str, secs: f64) -> Scenario {
    let mut s = Scenario::load(
        &root().join("worlds").join(format!("{world}.toml")),
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    s.world.world.duration_s = secs;
    s
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("agvlab-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Rows per entity of the recording store: (static rows, rows on `sim_time`).
fn rows_per_entity(msgs: &[rerun::log::LogMsg]) -> BTreeMap<String, (usize, usize)> {
    let mut out: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for msg in msgs {
        if let rerun::log::LogMsg::ArrowMsg(store, arrow) = msg {
            if store.kind() != rerun::StoreKind::Recording {
                continue;
            }
            let chunk = rerun::log::Chunk::from_arrow_msg(arrow).expect("chunk");
            let e = out.entry(chunk.entity_path().to_string()).or_default();
            if chunk.is_static() {
                e.0 += chunk.num_rows();
            } else {
                assert!(
                    chunk.timelines().keys().any(|t| t.as_str() == "sim_time"),
                    "{} is on sim_time",
                    chunk.entity_path()
                );
                e.1 += chunk.num_rows();
            }
        }
    }
    out
}

#[test]
fn telemetry_is_a_read_only_observer_and_logs_the_documented_tree() {
    let s = scenario("car_path_3", 3.0);
    let plain = sim::run(&s).expect("runs");
    let (rec, storage) = rerun::RecordingStreamBuilder::new("agvlab-test")
        .memory()
        .expect("memory sink");
    let mut recorder = RerunRecorder::new(rec, &s, 20.0).expect("recorder");
    let observed = sim::Run::new(&s)
        .observer(&mut recorder)
        .go()
        .expect("runs");
    recorder.finish(&observed).expect("finish");
    // Same numbers with and without a sink.
    assert_eq!(output::series_csv(&plain), output::series_csv(&observed));
    assert_eq!(
        serde_json::to_string(&plain.summary).ok(),
        serde_json::to_string(&observed.summary).ok()
    );

    let rows = rows_per_entity(&storage.take());
    let steps = observed.rows.len(); // 301 control steps at 100 Hz
    assert_eq!(steps, 301);
    for name in &observed.state_names {
        for leaf in ["truth", "reference", "estimate"] {
            let p = format!("/plots/state/{name}/{leaf}");
            assert_eq!(rows.get(&p), Some(&(0, steps)), "{p}: {rows:?}");
        }
        let p = format!("/plots/estimation_error/{name}");
        assert_eq!(rows.get(&p), Some(&(0, steps)), "{p}");
    }
    for name in &observed.input_names {
        let p = format!("/plots/input/{name}");
        assert_eq!(rows.get(&p), Some(&(0, steps)), "{p}");
    }
    for p in [
        "/plots/lyapunov_v",
        "/plots/hinf/lhs",
        "/plots/hinf/rhs",
        "/plots/riccati/residual",
        "/plots/riccati/failure",
        "/plots/riccati/solve_time_us",
    ] {
        assert_eq!(rows.get(p), Some(&(0, steps)), "{p}");
    }
    // Poses at 20 Hz of a 100 Hz loop: every 5th step, 61 frames, for the chassis and
    // four wheels (the Rapier plant's own bodies), and the tire-force arrows.
    let frames = steps.div_ceil(5);
    for p in [
        "/world/vehicle/chassis",
        "/world/vehicle/wheel_fl",
        "/world/vehicle/wheel_fr",
        "/world/vehicle/wheel_rl",
        "/world/vehicle/wheel_rr",
    ] {
        // A static shape and a transform per frame.
        assert_eq!(rows.get(p), Some(&(1, frames)), "{p}");
    }
    assert_eq!(rows.get("/world/forces/tires"), Some(&(0, frames)));
    for p in [
        "/world",
        "/world/ground",
        "/world/reference",
        "/world/trajectory/truth",
        "/world/trajectory/estimate",
    ] {
        assert!(
            rows.get(p).is_some_and(|r| r.0 > 0 && r.1 == 0),
            "{p} is static: {rows:?}"
        );
    }
}

#[test]
fn a_saved_recording_is_non_empty_and_verifies() {
    let dir = temp_dir("rrd");
    // Into a folder that does not exist yet: the sink makes it.
    let file = dir.join("new/sub/run.rrd");
    let s = scenario("truck_setpoint_2", 2.0);
    let rec = telemetry::open(&telemetry::Sink::Save(file.clone()), "truck").expect("save sink");
    let mut recorder = RerunRecorder::new(rec, &s, 30.0).expect("recorder");
    let r = sim::Run::new(&s)
        .observer(&mut recorder)
        .go()
        .expect("runs");
    recorder.finish(&r).expect("finish");
    let size = std::fs::metadata(&file).expect("written").len();
    assert!(size > 10_000, "{size} bytes");
    if telemetry::on_path("rerun") {
        let out = std::process::Command::new("rerun")
            .args(["rrd", "verify"])
            .arg(&file)
            .output()
            .expect("rerun runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    } else {
        eprintln!(
            "note: no `rerun` CLI on PATH; skipped `rerun rrd verify` (pip install rerun-sdk==0.36.3)"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plot_writes_the_chapter_figure_kinds() {
    let dir = temp_dir("plots");
    let s = scenario("car_path_2", 4.0);
    let r = sim::run(&s).expect("runs");
    output::write_run(&dir, &s, &r).expect("outputs");
    let files = plots::plot_run(&dir).expect("figures");
    assert_eq!(files, plots::FIGURES.to_vec());
    for f in plots::FIGURES {
        let svg = std::fs::read_to_string(dir.join(f)).expect("figure");
        assert!(svg.starts_with("<svg") || svg.contains("<svg"), "{f}");
        // Curves are polylines with hundreds of points, axes carry their labels.
        let points = svg.matches(',').count();
        assert!(points > 500, "{f}: {points}");
        assert!(svg.contains("t (s)") || f == "fig_xy.svg", "{f}");
    }
    let xy = std::fs::read_to_string(dir.join("fig_xy.svg")).expect("xy");
    assert!(xy.contains("reference") && xy.contains("actual") && xy.contains("estimate"));
    // A directory without a series names the missing file.
    let err = plots::plot_run(&dir.join("nothing")).expect_err("no series");
    assert!(err.to_string().contains("series.csv"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn spawn_without_a_viewer_says_how_to_install_one() {
    let dir = temp_dir("spawn");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .env("PATH", "")
        .arg("run")
        .arg(root().join("worlds/car_path_1.toml"))
        .args(["--rerun-spawn", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("pip install rerun-sdk"), "{err}");
    let _ = std::fs::remove_dir_all(Path::new(&dir));
}

#[test]
fn the_truck_recording_has_its_trailer_hitch_and_six_wheels() {
    let s = scenario("truck_setpoint_2", 1.0);
    let (rec, storage) = rerun::RecordingStreamBuilder::new("agvlab-test")
        .memory()
        .expect("memory sink");
    let mut recorder = RerunRecorder::new(rec, &s, 100.0).expect("recorder");
    let r = sim::Run::new(&s)
        .observer(&mut recorder)
        .go()
        .expect("runs");
    recorder.finish(&r).expect("finish");
    let rows = rows_per_entity(&storage.take());
    let frames = r.rows.len(); // poses at the control rate
    for p in [
        "/world/vehicle/chassis",
        "/world/vehicle/trailer",
        "/world/vehicle/wheel_tl",
        "/world/vehicle/wheel_tr",
    ] {
        assert_eq!(rows.get(p), Some(&(1, frames)), "{p}: {rows:?}");
    }
    assert_eq!(rows.get("/world/vehicle/hitch"), Some(&(0, frames)));
    // The truck's design states are the trailer axle's.
    assert!(rows.contains_key("/plots/state/psi_rad/truth"), "{rows:?}");
}

/// The §8.5 velocity loop streams too: velocities against setpoints and measurements,
/// inputs, the lumped disturbances against their estimates (the chapter's figure
/// kinds), the chassis with its poses and the disturbance arrows; the numbers are the
/// same as without a sink.
#[test]
fn velocity_runs_record_velocities_and_the_disturbance_estimate() {
    let mut s = scenario("disturbance_profile_1", 4.0);
    s.run.controller = ControllerChoice::Flatness;
    s.run.estimator = EstimatorChoice::Dfkf;
    let plain = sim::run(&s).expect("runs");
    let (rec, storage) = rerun::RecordingStreamBuilder::new("agvlab-test")
        .memory()
        .expect("memory sink");
    let mut recorder = RerunRecorder::new(rec, &s, 25.0).expect("recorder");
    let observed = sim::Run::new(&s)
        .observer(&mut recorder)
        .go()
        .expect("runs");
    recorder.finish(&observed).expect("finish");
    assert_eq!(output::series_csv(&plain), output::series_csv(&observed));

    let rows = rows_per_entity(&storage.take());
    let steps = observed.rows.len();
    assert_eq!(steps, 401);
    for name in ["vx_mps", "vy_mps", "r_radps"] {
        for leaf in ["truth", "reference", "estimate"] {
            let p = format!("/plots/state/{name}/{leaf}");
            assert_eq!(rows.get(&p), Some(&(0, steps)), "{p}: {rows:?}");
        }
    }
    for p in [
        "/plots/input/torque_nm",
        "/plots/disturbance/f_a/truth",
        "/plots/disturbance/f_a/estimate",
        "/plots/disturbance/f_b/truth",
        "/plots/disturbance/f_b/estimate",
    ] {
        assert_eq!(rows.get(p), Some(&(0, steps)), "{p}: {rows:?}");
    }
    // Poses at 25 Hz of a 100 Hz loop: every fourth step.
    let frames = steps.div_ceil(4);
    assert_eq!(
        rows.get("/world/vehicle/chassis").map(|r| r.1),
        Some(frames),
        "{rows:?}"
    );
    assert_eq!(
        rows.get("/world/forces/disturbance").map(|r| r.1),
        Some(frames)
    );
    assert_eq!(rows.get("/world/trajectory/truth").map(|r| r.0), Some(1));
}

/// Chunks per entity of the recording store (rows on `sim_time`).
fn chunks_per_entity(msgs: &[rerun::log::LogMsg]) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    for msg in msgs {
        if let rerun::log::LogMsg::ArrowMsg(store, arrow) = msg
            && store.kind() == rerun::StoreKind::Recording
        {
            let chunk = rerun::log::Chunk::from_arrow_msg(arrow).expect("chunk");
            if !chunk.is_static() {
                *out.entry(chunk.entity_path().to_string()).or_insert(0) += 1;
            }
        }
    }
    out
}

#[test]
fn live_streaming_sends_the_run_in_chunks_and_changes_no_number() {
    let s = scenario("car_path_3", 3.0);
    let plain = sim::run(&s).expect("runs");
    let (rec, storage) = rerun::RecordingStreamBuilder::new("agvlab-test")
        .memory()
        .expect("memory sink");
    // Every step: a chunk per control step (a viewer gets one every 0.1 s of wall time).
    let mut recorder = RerunRecorder::new(rec, &s, 20.0)
        .expect("recorder")
        .live_every(0.0);
    let observed = sim::Run::new(&s)
        .observer(&mut recorder)
        .go()
        .expect("runs");
    recorder.finish(&observed).expect("finish");
    assert_eq!(output::series_csv(&plain), output::series_csv(&observed));
    assert_eq!(
        serde_json::to_string(&plain.summary).ok(),
        serde_json::to_string(&observed.summary).ok()
    );
    let msgs = storage.take();
    let rows = rows_per_entity(&msgs);
    let chunks = chunks_per_entity(&msgs);
    let steps = observed.rows.len();
    // Every row arrives once, in many chunks, while the run goes.
    for p in [
        "/plots/state/y_m/truth",
        "/plots/input/steer_rad",
        "/world/vehicle/chassis",
    ] {
        let expect = if p.starts_with("/world") {
            steps.div_ceil(5)
        } else {
            steps
        };
        assert_eq!(rows.get(p).map(|r| r.1), Some(expect), "{p}: {rows:?}");
        assert!(chunks.get(p).copied().unwrap_or(0) > 50, "{p}: {chunks:?}");
    }
    // What is known only at the end comes at the end, once.
    assert_eq!(rows.get("/plots/lyapunov_v").map(|r| r.1), Some(steps));
    assert_eq!(chunks.get("/plots/lyapunov_v"), Some(&1));
}

#[test]
fn compare_records_every_run_in_its_subtree_and_changes_no_number() {
    let dir = temp_dir("compare");
    let exe = env!("CARGO_BIN_EXE_agvlab");
    let rrd = dir.join("cmp.rrd");
    let o = std::process::Command::new(exe)
        .args([
            "compare",
            "car_path_3",
            "--controllers",
            "hinf,stanley",
            "--out",
        ])
        .arg(dir.join("cmp"))
        .arg("--rerun-save")
        .arg(&rrd)
        .current_dir(root())
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("| hinf | completed |") && text.contains("| stanley | completed |"));
    assert!(dir.join("cmp/compare.svg").is_file());
    // Each run is the run `agvlab run` makes.
    let plain = std::process::Command::new(exe)
        .args(["run", "car_path_3", "--controller", "stanley", "--out"])
        .arg(dir.join("plain"))
        .current_dir(root())
        .output()
        .expect("runs");
    assert!(plain.status.success());
    for f in ["summary.json", "series.csv"] {
        assert_eq!(
            std::fs::read(dir.join("cmp/stanley").join(f)).ok(),
            std::fs::read(dir.join("plain").join(f)).ok(),
            "{f}"
        );
    }
    // One recording, a subtree per run.
    let msgs: Vec<rerun::log::LogMsg> = {
        let file = std::fs::File::open(&rrd).expect("rrd");
        rerun::external::re_log_encoding::DecoderApp::decode_eager(std::io::BufReader::new(file))
            .expect("decoder")
            .filter_map(Result::ok)
            .collect()
    };
    let rows = rows_per_entity(&msgs);
    for run in ["hinf", "stanley"] {
        for p in [
            format!("/world/runs/{run}/vehicle/chassis"),
            format!("/runs/{run}/plots/state/y_m/truth"),
        ] {
            assert!(rows.get(&p).is_some_and(|r| r.1 > 0), "{p}: {rows:?}");
        }
    }
    // plot DIR DIR overlays runs.
    let o = std::process::Command::new(exe)
        .arg("plot")
        .arg(dir.join("cmp/hinf"))
        .arg(dir.join("plain"))
        .arg("--out")
        .arg(dir.join("overlay"))
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(dir.join("overlay/compare.svg")).expect("svg");
    assert!(svg.contains("hinf") && svg.contains("plain"));
    // compare --runs: earlier run directories again, side by side, the same numbers.
    let o = std::process::Command::new(exe)
        .args(["compare", "--runs"])
        .arg(dir.join("cmp/hinf"))
        .arg(dir.join("plain"))
        .arg("--out")
        .arg(dir.join("again"))
        .current_dir(root())
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("| hinf | completed |") && text.contains("| plain | completed |"));
    assert_eq!(
        std::fs::read(dir.join("again/plain/summary.json")).ok(),
        std::fs::read(dir.join("plain/summary.json")).ok()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The sensors' readings: each GNSS output at its instant of validity and at its
/// arrival (100 ms later), the fixes the gate rejected marked as their own series and
/// points in the world, one row per reading; the IMU at its own rate.
#[test]
fn readings_are_recorded_at_validity_and_arrival_with_the_rejected_marked() {
    let s = scenario("car_agv_lane_change_multipath", 20.0);
    let (rec, storage) = rerun::RecordingStreamBuilder::new("agvlab-test")
        .memory()
        .expect("memory sink");
    let mut recorder = RerunRecorder::new(rec, &s, 10.0).expect("recorder");
    let r = sim::Run::new(&s)
        .observer(&mut recorder)
        .go()
        .expect("runs");
    recorder.finish(&r).expect("finish");
    let rows = rows_per_entity(&storage.take());
    let c = r
        .summary
        .expect_path()
        .consistency
        .clone()
        .expect("consistency");
    let g = &c.sensors["sensors[0]:gnss"];
    let readings = usize::try_from(g.used + g.rejected).expect("count");
    assert!(g.rejected > 0 && g.delayed > 0, "{g:?}");
    for output in ["x_m", "y_m"] {
        let at = |leaf: &str| {
            rows.get(&format!("/plots/sensors/gnss_0/{output}/{leaf}"))
                .copied()
        };
        assert_eq!(at("valid"), Some((1, readings)), "{rows:?}");
        assert_eq!(at("arrived"), Some((1, readings)));
        assert_eq!(
            at("rejected"),
            Some((1, usize::try_from(g.rejected).expect("count")))
        );
    }
    assert!(rows.contains_key("/world/sensors/gnss_0/fixes"), "{rows:?}");
    assert!(rows.contains_key("/world/sensors/gnss_0/rejected"));
    // The IMU is not delayed: no arrival series; 100 Hz over 20 s.
    assert_eq!(
        rows.get("/plots/sensors/imu_1/r_radps/valid"),
        Some(&(1, 2001))
    );
    assert!(!rows.contains_key("/plots/sensors/imu_1/r_radps/arrived"));
}
