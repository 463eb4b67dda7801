//! Contract: overrides of file keys by dotted name are validated exactly like
//! the files: an edited value lands in the scenario, a bad one is the file's located
//! error at the edited line, with key and value.

use std::path::Path;

use agvlab::files::SpecError;
use agvlab::files::overrides::Override;
use agvlab::sim::setup::{
    ControllerChoice, EstimatorChoice, Overrides, PlantChoice, Scenario, ScenarioError,
};

use crate::common;

fn load(world: Vec<(&str, &str)>, vehicle: Vec<(&str, &str)>) -> Result<Scenario, ScenarioError> {
    let o = |v: Vec<(&str, &str)>| {
        v.into_iter()
            .map(|(key, value)| Override {
                key: key.to_owned(),
                value: value.to_owned(),
            })
            .collect()
    };
    Scenario::load_with(
        &common::root().join("worlds/car_path_3.toml"),
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Model,
        None,
        &Overrides {
            world: o(world),
            vehicle: o(vehicle),
        },
    )
}

#[test]
fn overrides_edit_the_scenario() {
    let s = load(
        vec![
            ("reference.speed_mps", "20"),
            ("sensors[0].noise_std", "0.05"),
        ],
        vec![("chassis.mass_kg", "1800.0")],
    )
    .expect("loads");
    assert_eq!(s.world.reference.speed_mps, 20.0);
    assert_eq!(s.world.sensors[0].noise_std, 0.05);
    assert_eq!(s.vehicle.car_params().mass_kg, 1800.0);
    // The resolved scenario records them (a rerun from it is the same run).
    let text = toml::to_string(&s).expect("toml");
    assert!(text.contains("speed_mps = 20.0"), "{text}");
}

#[test]
fn a_bad_override_is_the_files_located_error() {
    let e = load(vec![("reference.speed_mps", "-3.0")], vec![]).expect_err("rejected");
    let ScenarioError::Spec(SpecError::Invalid {
        file,
        line,
        key,
        value,
        ..
    }) = &e
    else {
        panic!("{e}");
    };
    assert!(file.ends_with(Path::new("worlds/car_path_3.toml")), "{e}");
    assert_eq!(key, "reference.speed_mps");
    assert_eq!(value, "-3.0");
    // The line of speed_mps in the file itself.
    let text =
        std::fs::read_to_string(common::root().join("worlds/car_path_3.toml")).expect("file");
    let at = text
        .lines()
        .position(|l| l.trim_start().starts_with("speed_mps"))
        .map(|i| i + 1);
    assert_eq!(*line, at, "{e}");
    // An unknown key is rejected by the strict parse, naming it.
    let e = load(vec![], vec![("chassis.mass_kgs", "1800.0")]).expect_err("rejected");
    assert!(e.to_string().contains("mass_kgs"), "{e}");
}
