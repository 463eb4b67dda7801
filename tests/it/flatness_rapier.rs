//! Contract: flatness-based velocity control with the DFKF disturbance
//! observer on the Rapier plant, under the four disturbance profiles (real forces and
//! torques on the chassis, unknown to the controller). Asserted: every run completes;
//! compensating the observer's estimate cuts the `V_x` tracking RMSE at least 3× on
//! every profile; on the step and ramp profiles (1, 3) it cuts the yaw-rate RMSE at
//! least 2× (the lateral force and yaw torque enter `ẏ₂`, where the steering cannot
//! cancel them, and the `y₂` reference moves to hold `r`; `V_y` then cannot also be
//! held: see `model::velocity3::Velocity3Model::unmatched_y2_shift`); the `f_a`
//! estimate is within 25 % RMS of the truth measured from the plant on the
//! deterministic profiles; with an IMU whose longitudinal specific force the observer
//! also uses, the `f_a` error falls by at least a quarter on every profile; the true
//! `f_a`, from the plant's momentum, steps by the injected force over the vehicle's
//! mass; the runs are byte-identical for a seed. A 3× cut on `V_y` and `r` everywhere
//! and `f_a` within 10 % everywhere are not met: see docs/src/flatness-and-dfkf.md.

use crate::common::SummaryOf as _;
use std::path::PathBuf;

use agvlab::sim::Outcome;
use agvlab::sim::report::output;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use agvlab::sim::{self};

use crate::common;

fn scenario(profile: u32, compensate: bool) -> Scenario {
    world(&format!("disturbance_profile_{profile}"), compensate)
}

fn world(name: &str, compensate: bool) -> Scenario {
    let mut s = common::scenario(
        name,
        ControllerChoice::Flatness,
        EstimatorChoice::Dfkf,
        PlantChoice::Rapier,
    );
    s.run.compensate = compensate;
    s
}

#[test]
fn compensation_cuts_the_speed_error_on_every_profile() {
    for profile in 1..=4 {
        let on = sim::run(&scenario(profile, true))
            .expect("runs")
            .summary
            .into_velocity();
        let off = sim::run(&scenario(profile, false))
            .expect("runs")
            .summary
            .into_velocity();
        let d_rms = on
            .disturbance_rms
            .expect("a long run has the true disturbance");
        let d_err = on.disturbance_rmse.expect("and its estimation error");
        eprintln!(
            "profile {profile}: RMSE V_x {:.4}/{:.4}, V_y {:.4}/{:.4}, r {:.4}/{:.4} (on/off); f_a RMS {:.3}, est. RMSE {:.3}",
            on.rmse.vx_mps,
            off.rmse.vx_mps,
            on.rmse.vy_mps,
            off.rmse.vy_mps,
            on.rmse.yaw_rate_radps,
            off.rmse.yaw_rate_radps,
            d_rms.f_a,
            d_err.f_a
        );
        assert_eq!(on.outcome, Outcome::Completed, "profile {profile}");
        assert_eq!(off.outcome, Outcome::Completed, "profile {profile}");
        assert!(
            3.0 * on.rmse.vx_mps < off.rmse.vx_mps,
            "profile {profile}: {} vs {}",
            on.rmse.vx_mps,
            off.rmse.vx_mps
        );
        if profile == 1 || profile == 3 {
            assert!(
                2.0 * on.rmse.yaw_rate_radps < off.rmse.yaw_rate_radps,
                "profile {profile}: r {} vs {}",
                on.rmse.yaw_rate_radps,
                off.rmse.yaw_rate_radps
            );
        }
        if profile < 4 {
            assert!(
                d_err.f_a < 0.25 * d_rms.f_a,
                "profile {profile}: {d_err:?} vs {d_rms:?}"
            );
        }
    }
}

/// The IMU's longitudinal specific force measures `f_a` itself (no derivative of a
/// noisy speed): on each profile, the observer with it errs at most three quarters as
/// much.
#[test]
fn the_imu_s_specific_force_sharpens_the_f_a_estimate() {
    for profile in 1..=4 {
        let f_a = |name: String| {
            let s = sim::run(&world(&name, true))
                .expect("runs")
                .summary
                .into_velocity();
            assert_eq!(s.outcome, Outcome::Completed, "{name}");
            let (e, m) = (
                s.disturbance_rmse.expect("error"),
                s.disturbance_rms.expect("truth"),
            );
            (e.f_a, m.f_a)
        };
        let (without, rms) = f_a(format!("disturbance_profile_{profile}"));
        let (with, _) = f_a(format!("disturbance_profile_{profile}_imu"));
        eprintln!(
            "profile {profile}: f_a RMS {rms:.3}; estimation RMSE {without:.4} ({:.1} %), with the IMU {with:.4} ({:.1} %)",
            100.0 * without / rms,
            100.0 * with / rms
        );
        assert!(
            with < 0.75 * without,
            "profile {profile}: {with} vs {without}"
        );
    }
}

/// The truth of `f_a` is the plant's force balance: profile 1's −900 N head wind from
/// 3 s (alone until the yaw torque at 5 s) moves the true `f_a` by −900 N over the
/// vehicle's mass against the same run without it (the controller's extra torque is in
/// `v₁`, so only the unmodelled force shows).
#[test]
fn the_true_f_a_moves_by_the_injected_force_over_the_mass() {
    let with = scenario(1, true);
    let mut without = with.clone();
    without.world.disturbances.clear();
    let mass = with.vehicle.chassis.mass_kg;
    let mean_f_a = |s: &Scenario| {
        let c = sim::run(s).expect("runs").columns();
        let (t, f) = (
            c.column("t_s").expect("t"),
            c.column("f_a_true").expect("f_a"),
        );
        let v: Vec<f64> = t
            .iter()
            .zip(&f)
            .filter(|(t, _)| **t >= 3.5 && **t < 4.95)
            .map(|(_, f)| *f)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let moved = mean_f_a(&with) - mean_f_a(&without);
    eprintln!("f_a moves by {moved:.4} m/s² against {:.4}", -900.0 / mass);
    assert!(
        (moved + 900.0 / mass).abs() < 0.02 * 900.0 / mass,
        "{moved}"
    );
}

#[test]
fn velocity_runs_are_deterministic_and_refuse_path_worlds() {
    let s = scenario(4, true);
    let a = sim::run(&s).expect("runs");
    let b = sim::run(&s).expect("runs");
    assert_eq!(output::series_csv(&a), output::series_csv(&b));
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("worlds/car_path_1.toml");
    let err = Scenario::load(
        &path,
        None,
        ControllerChoice::Flatness,
        EstimatorChoice::Dfkf,
        PlantChoice::Rapier,
        None,
    )
    .expect_err("a path world");
    assert!(err.to_string().contains("velocity"), "{err}");
}

#[test]
fn hinf_on_the_same_profiles_tracks_the_path_built_from_the_setpoints() {
    use agvlab::sim;
    for profile in 1..=4 {
        let s = common::scenario(
            &format!("disturbance_profile_{profile}"),
            ControllerChoice::Hinf,
            EstimatorChoice::HinfKf,
            PlantChoice::Rapier,
        );
        let r = sim::run(&s).expect("runs");
        assert_eq!(
            r.summary.outcome().clone(),
            Outcome::Completed,
            "profile {profile}"
        );
        #[allow(clippy::cast_precision_loss)]
        let n = r.rows.len() as f64;
        let rms = |i: usize| {
            (r.rows
                .iter()
                .map(|row| (row.truth[i] - row.reference[i]).powi(2))
                .sum::<f64>()
                / n)
                .sqrt()
        };
        let (vx, vy, yaw) = (rms(2), rms(3), rms(5));
        eprintln!("profile {profile}: H∞ velocity RMSE V_x {vx:.4} V_y {vy:.4} r {yaw:.4}");
        // The reference is consistent (the design model under the flatness law), so the
        // path-tracking loop follows the setpoints' velocities too.
        assert!(
            vx < 0.05 && vy < 0.1 && yaw < 0.03,
            "profile {profile}: {vx} {vy} {yaw}"
        );
        let p = r.summary.expect_path();
        assert!(p.rmse.x_m < 0.1 && p.rmse.y_m < 0.1);
    }
}

#[test]
fn a_velocity_run_plots_states_inputs_and_the_disturbance_estimate() {
    use agvlab::telemetry::plots;
    let dir = std::env::temp_dir().join(format!("agvlab-flat-plots-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut s = scenario(1, true);
    s.world.world.duration_s = 5.0;
    let r = sim::run(&s).expect("runs");
    output::write_run(&dir, &s, &r).expect("outputs");
    let files = plots::plot_run(&dir).expect("figures");
    assert_eq!(files.len(), 4);
    for f in plots::VELOCITY_FIGURES {
        assert!(files.iter().any(|x| x == f), "{f}: {files:?}");
        let svg = std::fs::read_to_string(dir.join(f)).expect("figure");
        assert!(svg.matches(',').count() > 500, "{f}");
    }
    let d = std::fs::read_to_string(dir.join("fig_disturbance.svg")).expect("figure");
    assert!(d.contains("f_a") && d.contains("truth (from the plant)"));
    assert!(
        !dir.join("fig_xy.svg").exists(),
        "a velocity run has no path figure"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
