//! Contract: a controller and an estimator written only against the public API
//! (`examples/custom_controller.rs`: a discrete LQR with integral action and a linear
//! Kalman filter on a single-track model) run on the Rapier car through `Scenario` and
//! `sim::run_blocks`, writing the run directory `agvlab run` writes, and track.

use crate::common::SummaryOf as _;
use crate::example;

use crate::common::root;
use agvlab::sim::Outcome;

#[test]
fn the_example_controller_tracks_the_shipped_car_paths_on_the_rapier_plant() {
    let out = std::env::temp_dir().join(format!("agvlab-custom-{}", std::process::id()));
    // (world, bound on the X and Y RMSE, m): the straight, the lane change, the circle.
    for (world, bound) in [
        ("car_path_1", 0.1),
        ("car_path_3", 0.1),
        ("car_path_2", 0.2),
    ] {
        let dir = out.join(world);
        let r = example::run_on(&root().join("worlds").join(format!("{world}.toml")), &dir)
            .expect("runs");
        let s = r.summary.expect_path();
        eprintln!(
            "{world}: lqr-integral + linear-kf RMSE X {:.4} Y {:.4} heading {:.5}",
            s.rmse.x_m, s.rmse.y_m, s.rmse.heading_rad
        );
        assert_eq!(s.outcome, Outcome::Completed, "{world}");
        assert_eq!(
            (s.controller.as_str(), s.estimator.as_str()),
            ("lqr-integral", "linear-kf")
        );
        assert_eq!(s.plant, "rapier");
        assert!(
            s.rmse.x_m < bound && s.rmse.y_m < bound,
            "{world}: {:?}",
            s.rmse
        );
        assert!(s.rmse.heading_rad < 0.02, "{world}: {:?}", s.rmse);
        // No Riccati equation, no covariance handed to the loop: no H∞ bound.
        assert!(s.hinf_bound.is_none());
        // The run directory, with the controller's own diagnostics as columns (then the
        // Rapier plant's).
        for f in [
            "summary.json",
            "series.csv",
            "scenario.resolved.toml",
            "timing.json",
        ] {
            assert!(dir.join(f).is_file(), "{world}: {f}");
        }
        let header = std::fs::read_to_string(dir.join("series.csv"))
            .expect("series")
            .lines()
            .next()
            .unwrap_or_default()
            .to_owned();
        assert!(
            header.ends_with(
                ",u_torque_nm,u_steer_rad,lateral_error_m,gain_lateral,roll_rad,pitch_rad,wheels_lifted"
            ),
            "{header}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
