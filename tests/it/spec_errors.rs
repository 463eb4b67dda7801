//! Contract: bad vehicle, world and sweep files give one clear error naming the file, the key,
//! the value and the line — never a panic — and `agvlab run` exits with code 2.
//!
//! The corpus is `tests/data/bad/*.toml`; each file's first line is
//! `# expect: fragment | fragment | …`, fragments that the error message must contain
//! (the file name is always required too).

use std::path::{Path, PathBuf};
use std::process::Command;

use agvlab::files::vehicle::VehicleSpec;
use agvlab::files::world::WorldSpec;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario, ScenarioError};
use agvlab::sweep::spec::SweepSpec;

fn corpus() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("corpus dir")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .collect();
    files.sort();
    files
}

fn expectations(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).expect("readable");
    let first = text.lines().next().unwrap_or_default();
    let list = first
        .strip_prefix("# expect:")
        .unwrap_or_else(|| panic!("{}: first line must be '# expect: …'", path.display()));
    list.split('|')
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .collect()
}

#[test]
fn every_bad_file_gives_a_precise_error() {
    let files = corpus();
    assert!(
        files.len() >= 20,
        "the corpus must hold at least 20 bad files, has {}",
        files.len()
    );
    for path in &files {
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default();
        let err = if name.ends_with(".vehicle.toml") {
            VehicleSpec::load(path).err().map(|e| e.to_string())
        } else if name.ends_with(".sweep.toml") {
            SweepSpec::load(path).err().map(|e| e.to_string())
        } else {
            WorldSpec::load(path).err().map(|e| e.to_string())
        };
        let msg = err.unwrap_or_else(|| panic!("{name}: accepted a bad file"));
        assert!(
            msg.contains(name),
            "{name}: error does not name the file: {msg}"
        );
        for fragment in expectations(path) {
            assert!(
                msg.contains(&fragment),
                "{name}: error lacks {fragment:?}:\n  {msg}"
            );
        }
        // One line: a user reads it in a terminal.
        assert!(
            !msg.trim_end().contains('\n') || msg.starts_with(&path.display().to_string()),
            "{name}: {msg}"
        );
    }
}

#[test]
fn errors_carry_line_numbers() {
    for path in corpus() {
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default()
            .to_owned();
        let err = if name.ends_with(".vehicle.toml") {
            VehicleSpec::load(&path).err()
        } else if name.ends_with(".sweep.toml") {
            SweepSpec::load(&path).err()
        } else {
            WorldSpec::load(&path).err()
        };
        match err {
            Some(agvlab::files::SpecError::Invalid { line, .. }) => {
                assert!(line.is_some(), "{name}: no line number");
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

fn write_temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("agvlab-spec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

#[test]
fn world_and_vehicle_must_fit_together() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let car = root.join("vehicles/car.toml");
    // A 4WS-only path on the car.
    let w = std::fs::read_to_string(root.join("worlds/ws4_path_6.toml")).expect("world");
    let p = write_temp(
        "shift_on_car.toml",
        &w.replace("vehicle = \"ws4\"", "vehicle = \"car\""),
    );
    let err = Scenario::load(
        &p,
        Some(&car),
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Model,
        None,
    )
    .expect_err("path");
    let msg = err.to_string();
    assert!(
        msg.contains("reference.path")
            && msg.contains("parallel_shift")
            && msg.contains("shift_on_car.toml"),
        "{msg}"
    );
    // A hitch sensor on the car.
    let w = std::fs::read_to_string(root.join("worlds/car_path_1.toml")).expect("world");
    let p = write_temp(
        "hitch_on_car.toml",
        &w.replacen("kind = \"heading\"", "kind = \"hitch\"", 1),
    );
    let err = Scenario::load(
        &p,
        Some(&car),
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Model,
        None,
    )
    .expect_err("sensor");
    assert!(err.to_string().contains("sensors[1].kind"), "{err}");
    // A missing vehicle file.
    let err = Scenario::load(
        &p,
        Some(Path::new("no/such/vehicle.toml")),
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Model,
        None,
    )
    .expect_err("missing");
    assert!(
        matches!(
            err,
            ScenarioError::Spec(agvlab::files::SpecError::NotFound { .. })
        ),
        "{err:?}"
    );
    assert!(
        err.to_string()
            .contains("available: car, car_mf, truck_trailer, truck_trailer_mf, ws4, ws4_mf"),
        "{err}"
    );
}

#[test]
fn the_cli_exits_with_code_2_and_one_line_on_stderr() {
    let bin = env!("CARGO_BIN_EXE_agvlab");
    let bad = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad/negative_rate.world.toml");
    let out = Command::new(bin)
        .arg("run")
        .arg(&bad)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("negative_rate.world.toml") && stderr.contains("rates.control_hz"),
        "{stderr}"
    );
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bad_vehicle = root.join("tests/data/bad/negative_mass.vehicle.toml");
    let out = Command::new(bin)
        .arg("run")
        .arg(root.join("worlds/car_path_1.toml"))
        .arg("--vehicle")
        .arg(&bad_vehicle)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let out = Command::new(bin)
        .args(["run", "no-such-world.toml"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-world.toml"));
}

#[test]
fn every_shipped_file_loads_and_meets_the_sensor_noise_floor() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for entry in std::fs::read_dir(root.join("worlds")).expect("worlds") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let world = WorldSpec::load(&path).unwrap_or_else(|e| panic!("{e}"));
        Scenario::load(
            &path,
            None,
            ControllerChoice::Hinf,
            EstimatorChoice::HinfKf,
            PlantChoice::Model,
            None,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        use agvlab::sensors::SensorKind;
        for s in &world.sensors {
            let floor = match s.kind {
                SensorKind::Velocity => 0.02,
                SensorKind::Heading | SensorKind::Hitch => 0.002,
                // RTK-class receivers reach a centimetre or two.
                SensorKind::Gnss => 0.01,
                SensorKind::YawRate => 0.002,
                // A MEMS gyro: ~0.3 °/√h at 100 Hz is 1 mrad/s per sample.
                SensorKind::Imu => 0.000_5,
                // An encoder's noise is its quantization, when it has ticks.
                SensorKind::WheelSpeed if s.ticks_per_rev > 0.0 => 0.0,
                SensorKind::WheelSpeed => 0.01,
            };
            assert!(
                s.noise_std >= floor,
                "{}: {:?} noise {} below {floor}",
                path.display(),
                s.kind,
                s.noise_std
            );
        }
    }
}
