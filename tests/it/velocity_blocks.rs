//! Contract: the §8.5 velocity loop is the same loop as every run and takes
//! user blocks. A controller written here against the public traits (a PI speed loop
//! and a kinematic yaw-rate law) runs on the Rapier car under disturbance profile 1,
//! with perfect feedback and with the shipped DFKF (whose disturbance estimate it is
//! offered through `ControlContext::disturbance`), and tracks the setpoints to a bound;
//! the shipped blocks through `velocity::run_blocks` give `velocity::run`'s bytes.

use crate::common::SummaryOf as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use agvlab::control::{Command, ControlContext, Controller};
use agvlab::estimate::FullState;
use agvlab::sim::report::output;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario, Setup};
use agvlab::sim::{self, Blocks, Outcome};
use nalgebra::DVector;

use crate::common;

fn scenario() -> Scenario {
    common::scenario(
        "disturbance_profile_1",
        ControllerChoice::Flatness,
        EstimatorChoice::Dfkf,
        PlantChoice::Rapier,
    )
}

/// PI on `V_x` for the torque; the kinematic steer `l r_d / V_x` plus a proportional
/// yaw-rate correction for the steering. State `[V_x, V_y, r]`, input `[T, δ]`.
struct SpeedAndYaw {
    integral: f64,
    wheelbase_m: f64,
    /// Steps at which a disturbance estimate was offered.
    offered: Arc<AtomicUsize>,
}

impl Controller for SpeedAndYaw {
    fn name(&self) -> &str {
        "speed-and-yaw"
    }
    fn step(&mut self, c: &ControlContext<'_>) -> Command {
        if c.disturbance.is_some() {
            self.offered.fetch_add(1, Ordering::Relaxed);
        }
        let (vx, r) = (c.x_hat[0].max(1.0), c.x_hat[2]);
        let e_v = c.x_d[0] - vx;
        self.integral += e_v * c.dt_s;
        let torque = 2000.0 * e_v + 800.0 * self.integral;
        let steer = self.wheelbase_m * c.x_d[2] / vx + 0.15 * (c.x_d[2] - r);
        Command::new(DVector::from_column_slice(&[torque, steer]))
    }
}

fn ours(s: &Scenario, offered: &Arc<AtomicUsize>) -> SpeedAndYaw {
    SpeedAndYaw {
        integral: 0.0,
        wheelbase_m: s.vehicle.car_params().wheelbase_m(),
        offered: Arc::clone(offered),
    }
}

#[test]
fn a_user_controller_runs_the_velocity_loop_on_rapier() {
    let s = scenario();
    let setup = Setup::velocity(&s).expect("velocity setup");
    // Perfect feedback: no disturbance estimate offered, no f̂ columns.
    let offered = Arc::new(AtomicUsize::new(0));
    let blocks = Blocks {
        controller: Box::new(ours(&s, &offered)),
        estimator: Box::new(FullState::new(setup.x0_design())),
    };
    let r = sim::Run::new(&s).blocks(blocks).go().expect("runs");
    let e = &r.summary.expect_velocity().rmse;
    eprintln!(
        "truth feedback: RMSE V_x {:.4} m/s, V_y {:.4} m/s, r {:.4} rad/s",
        e.vx_mps, e.vy_mps, e.yaw_rate_radps
    );
    assert_eq!(r.summary.outcome().clone(), Outcome::Completed);
    assert_eq!(r.summary.expect_velocity().controller, "speed-and-yaw");
    assert_eq!(r.summary.expect_velocity().estimator, "truth");
    assert_eq!(offered.load(Ordering::Relaxed), 0);
    let f_hat = r.columns().column("f_a_est").expect("the f̂ column");
    assert!(f_hat.iter().all(|v| v.is_nan()));
    assert!(e.vx_mps < 0.12 && e.yaw_rate_radps < 0.025, "{e:?}");
    // With the shipped DFKF as its estimator: offered f̂ at every step, recorded.
    let offered = Arc::new(AtomicUsize::new(0));
    let mut blocks = Blocks::of(&s, &setup).expect("shipped blocks");
    blocks.controller = Box::new(ours(&s, &offered));
    let r = sim::Run::new(&s).blocks(blocks).go().expect("runs");
    let e = &r.summary.expect_velocity().rmse;
    eprintln!(
        "dfkf: RMSE V_x {:.4} m/s, V_y {:.4} m/s, r {:.4} rad/s",
        e.vx_mps, e.vy_mps, e.yaw_rate_radps
    );
    assert_eq!(r.summary.outcome().clone(), Outcome::Completed);
    assert_eq!(r.summary.expect_velocity().estimator, "dfkf");
    assert_eq!(offered.load(Ordering::Relaxed), r.rows.len());
    let f_hat = r.columns().column("f_a_est").expect("the f̂ column");
    assert!(f_hat.iter().all(|v| v.is_finite()));
    assert!(e.vx_mps < 0.12 && e.yaw_rate_radps < 0.025, "{e:?}");
    let d = r
        .summary
        .expect_velocity()
        .disturbance_rmse
        .expect("the truth is measured");
    assert!(d.f_a.is_finite() && d.f_b.is_finite());
}

#[test]
fn the_shipped_blocks_through_run_blocks_are_velocity_run() {
    let mut s = scenario();
    s.world.world.duration_s = 4.0;
    let setup = Setup::velocity(&s).expect("velocity setup");
    let blocks = Blocks::of(&s, &setup).expect("shipped blocks");
    let a = sim::Run::new(&s).blocks(blocks).go().expect("runs");
    let b = sim::run(&s).expect("runs");
    assert_eq!(output::series_csv(&a), output::series_csv(&b));
    assert_eq!(a.summary, b.summary);
}
