//! Contract: `agvlab convergence` runs a world at several physics rates and
//! reports the deviation from the finest: zero for the finest itself, shrinking as the
//! rate grows (the plant converges); the validate-plant checks pass at the default
//! 1 kHz through the rate-parametrized path as through `validate-plant`.

use std::process::Command;

use crate::common;

#[test]
fn the_trajectory_converges_as_the_physics_rate_grows() {
    let out = std::env::temp_dir().join(format!("agvlab-conv-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_agvlab"))
        .current_dir(common::root())
        .args([
            "convergence",
            "--only",
            "car_path_3",
            "--rates",
            "500,1000,4000",
            "--no-validate",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let csv = std::fs::read_to_string(out.join("convergence.csv")).expect("csv");
    let dev: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .nth(6)
                .and_then(|v| v.parse().ok())
                .expect("deviation")
        })
        .collect();
    assert_eq!(dev.len(), 3);
    assert_eq!(dev[2], 0.0, "the finest rate against itself");
    assert!(dev[0] > dev[1] && dev[1] > 0.0, "{dev:?}");
    // Within the chapter's error scale at 1 kHz: under 5 mm from the 4 kHz run.
    assert!(dev[1] < 5e-3, "{dev:?}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn validation_at_the_default_step_is_validate_plant() {
    use agvlab::plant::validate;
    let car = common::vehicle("car");
    let a = validate::validate_car(&car);
    let b = validate::validate_car_at(&car, validate::Rig::DEFAULT);
    assert_eq!(a, b);
    assert!(a.iter().all(|c| c.pass));
}
