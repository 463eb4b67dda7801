//! Contract: the Magic Formula tires of the truth plant — the shipped MF vehicles load
//! from their `.tir` file and inline coefficients, pass their `validate-plant` checks
//! (the car's include the small-slip gain against the linear plant, the steady-state
//! circular test, the relaxation lag and braking in a turn), track in closed loop on
//! the Rapier plant, rerun bit-identically from `scenario.resolved.toml` without the
//! `.tir` file, and a sweep that asks for MF tires on a linear vehicle is a located
//! input error.

use crate::common::SummaryOf as _;
use std::path::PathBuf;

use crate::common::root;
use agvlab::files::vehicle::{TireModelName, VehicleSpec};
use agvlab::plant::tire::tir;
use agvlab::plant::validate;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};

#[test]
fn the_shipped_tir_file_reads_strictly_and_fills_every_axle() {
    let f = tir::load(&root().join("vehicles/tires/tno_205_60R15.tir")).expect("tir");
    assert_eq!(f.model, "MF 6.2 at zero camber and nominal pressure");
    assert_eq!(f.coefficients["p_Ky1"], -15.314);
    assert_eq!(f.coefficients["c_y"], 157_632.5);
    let spec = VehicleSpec::load(&root().join("vehicles/car_mf.toml")).expect("car_mf");
    assert_eq!(spec.tires.model, TireModelName::MagicFormula);
    let mf = spec.tires.magic_formula.as_ref().expect("table");
    assert!(
        mf.tir_file.is_none(),
        "the file is read into the axle tables"
    );
    for axle in [&mf.front, &mf.rear] {
        let a = axle.as_ref().expect("axle");
        assert_eq!(a.coefficients["p_Dy1"], 0.8784);
        assert!(
            a.source
                .as_deref()
                .is_some_and(|s| s.contains("tno_205_60R15.tir"))
        );
    }
    // The truck's inline coefficients reach all three axles.
    let truck = VehicleSpec::load(&root().join("vehicles/truck_trailer_mf.toml")).expect("truck");
    let t = truck.tires.magic_formula.as_ref().expect("table");
    assert_eq!(
        t.trailer.as_ref().expect("trailer").coefficients["p_Ky1"],
        -21.92
    );
}

#[test]
fn the_mf_vehicles_pass_their_validation() {
    for (file, at_least) in [
        ("vehicles/car_mf.toml", 16),
        ("vehicles/ws4_mf.toml", 4),
        ("vehicles/truck_trailer_mf.toml", 5),
    ] {
        let spec = VehicleSpec::load(&root().join(file)).expect("vehicle");
        let checks = match spec.vehicle.kind {
            agvlab::files::vehicle::VehicleKind::Car => validate::validate_car(&spec),
            agvlab::files::vehicle::VehicleKind::Ws4 => validate::validate_ws4(&spec),
            agvlab::files::vehicle::VehicleKind::TruckTrailer => validate::validate_truck(&spec),
        };
        assert!(checks.len() >= at_least, "{file}: {} checks", checks.len());
        let failing: Vec<_> = checks.iter().filter(|c| !c.pass).collect();
        assert!(failing.is_empty(), "{file}: {failing:?}");
    }
}

fn scenario(world: &str, vehicle: &str) -> Scenario {
    Scenario::load(
        &root().join("worlds").join(world),
        Some(&root().join("vehicles").join(vehicle)),
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
        None,
    )
    .expect("scenario")
}

#[test]
fn hinf_tracks_on_mf_tires_and_the_resolved_file_reruns_identically() {
    let s = scenario("car_path_3.toml", "car_mf.toml");
    let r = agvlab::sim::run(&s).expect("runs");
    assert_eq!(r.summary.outcome().clone(), agvlab::sim::Outcome::Completed);
    let lin = agvlab::sim::run(&scenario("car_path_3.toml", "car.toml")).expect("runs");
    let (mf_y, lin_y) = (
        r.summary.expect_path().rmse.y_m,
        lin.summary.expect_path().rmse.y_m,
    );
    // The lane change stays in the linear range: the MF tires cost under 3 mm.
    assert!(
        mf_y < 0.025 && (mf_y - lin_y).abs() < 0.003,
        "{mf_y} vs {lin_y}"
    );
    // The resolved scenario holds the coefficients: it reruns to the same bits.
    let text = toml::to_string(&s).expect("serializes");
    assert!(!text.contains("tir_file") && text.contains("p_Cy1"));
    let back: Scenario = toml::from_str(&text).expect("reads back");
    let again = agvlab::sim::run(&back).expect("runs");
    assert_eq!(
        serde_json::to_string(&again.summary).expect("json"),
        serde_json::to_string(&r.summary).expect("json")
    );
}

fn write_temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("agvlab-mf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

#[test]
fn magic_formula_tires_on_a_linear_vehicle_are_a_located_sweep_error() {
    let text = std::fs::read_to_string(root().join("worlds/sweeps/robustness_mf.toml"))
        .expect("sweep")
        .replace("vehicle = \"car_mf\"\n", "")
        .replace(
            "worlds = [\"car_path_6\"]",
            &format!(
                "worlds = [\"{}\"]",
                root().join("worlds/car_path_6.toml").display()
            ),
        );
    let p = write_temp("mf_on_linear.toml", &text);
    let err = agvlab::sweep::Sweep::load(&p)
        .expect_err("linear car")
        .to_string();
    assert!(
        err.contains("axis[0].values") && err.contains("tire_model = 1 needs Magic Formula tires"),
        "{err}"
    );
    let drawn = text.replace(
        "[[axis]]\nparameter = \"tire_model\"\nvalues = [0.0, 1.0]",
        "[[axis]]\nparameter = \"tire_model\"\nvalues = [0.5]",
    );
    let p = write_temp("mf_half.toml", &drawn);
    let err = agvlab::sweep::Sweep::load(&p).expect_err("0.5").to_string();
    assert!(err.contains("tire_model is 0 (linear tires) or 1"), "{err}");
}

#[test]
fn tire_curves_writes_the_curves_and_the_understeer_characteristic() {
    let out = std::env::temp_dir().join(format!("agvlab-tc-{}", std::process::id()));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .args(["tire-curves", "car_mf", "--out"])
        .arg(&out)
        .current_dir(root())
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        text.contains("| front | 4203 | magic_formula | 39993 |"),
        "{text}"
    );
    let csv = std::fs::read_to_string(out.join("tire_curves.csv")).expect("csv");
    assert!(csv.starts_with("curve,axle,model,load_n,alpha_deg,slip_ratio,fx_n,fy_n\n"));
    for curve in ["lateral", "longitudinal", "combined"] {
        for model in ["linear", "magic_formula"] {
            assert!(
                csv.contains(&format!("\n{curve},front,{model},")),
                "{curve} {model}"
            );
        }
    }
    let us = std::fs::read_to_string(out.join("understeer.csv")).expect("csv");
    assert!(
        us.lines()
            .filter(|l| l.starts_with("magic_formula,"))
            .count()
            > 100
    );
    for svg in ["tire_curves.svg", "understeer.svg"] {
        let s = std::fs::read_to_string(out.join(svg)).expect("svg");
        assert!(s.contains("<svg") && s.contains("Magic Formula"), "{svg}");
    }
    // A linear vehicle has no MF curves, and no error.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .args(["tire-curves", "truck_trailer", "--out"])
        .arg(out.join("truck"))
        .current_dir(root())
        .output()
        .expect("runs");
    assert!(o.status.success());
    let csv = std::fs::read_to_string(out.join("truck/tire_curves.csv")).expect("csv");
    assert!(csv.contains(",trailer,linear,") && !csv.contains("magic_formula"));
    let _ = std::fs::remove_dir_all(&out);
}
