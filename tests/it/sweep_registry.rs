//! Contract: a controller registered by name (`sim::setup::registry`) runs in a sweep as
//! `lib:NAME` beside the built-in ones, and an unregistered name is a located error.

use crate::example;

use crate::common::root;
use agvlab::sim::setup::registry;
use agvlab::sweep::{SeriesPolicy, Sweep, SweepOptions};

#[test]
fn a_registered_controller_runs_in_a_sweep_beside_hinf() {
    registry::register("lqr-integral", |scenario, _setup| {
        let dt = 1.0 / scenario.world.rates.control_hz;
        Box::new(example::LqrIntegral::new(scenario.design_car_params(), dt))
    });
    let dir = std::env::temp_dir().join(format!("agvlab-registry-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("mine.toml");
    let body = |controller: &str| {
        format!(
            "[sweep]\nname = \"mine\"\nseed = 9\nworlds = [\"{}\"]\n\
             controllers = [\"hinf\", \"{controller}\"]\nplant = \"model\"\nduration_s = 4.0\n\
             mode = \"one-at-a-time\"\n\n[[axis]]\nparameter = \"actuator_lag_s\"\nvalues = [0.05]\n",
            root().join("worlds/car_path_3.toml").display()
        )
    };
    std::fs::write(&file, body("lib:lqr-integral")).expect("write");
    let sweep = Sweep::load(&file).expect("loads");
    let out = dir.join("out");
    let report = agvlab::sweep::run(
        &sweep,
        &SweepOptions {
            jobs: 1,
            shard: None,
            out: out.clone(),
            series: SeriesPolicy::None,
            progress: false,
            rerun_save: None,
        },
    )
    .expect("runs");
    let mine: Vec<_> = report
        .records
        .iter()
        .filter(|r| r.controller == "lib:lqr-integral")
        .collect();
    assert_eq!(mine.len(), 2, "{:?}", report.records);
    assert!(mine.iter().all(|r| r.outcome == "completed"), "{mine:?}");
    assert!(
        report.summary.contains("| lib:lqr-integral | car |"),
        "{}",
        report.summary
    );
    // An unregistered name: the sweep file's error, at its line.
    std::fs::write(&file, body("lib:nobody")).expect("write");
    let err = Sweep::load(&file).expect_err("unregistered").to_string();
    assert!(
        err.contains("sweep.controllers")
            && err.contains("no controller is registered as \"nobody\"")
            && err.contains(":5:"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
