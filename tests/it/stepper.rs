//! Contract: `sim::Stepper` is the loop stepped from outside. Driven by the
//! shipped H∞ controller from the outside, on the Rapier car, it reproduces `sim::run`
//! bit for bit (truth, estimate and applied input at every step); a failure ends it
//! with the classified outcome; stepping past the end does nothing.

use crate::common::SummaryOf as _;
use agvlab::control::hinf::HinfController;
use agvlab::control::{ControlContext, Controller};
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Setup};
use agvlab::sim::{ActionMode, Outcome, Run};
use nalgebra::DVector;

use crate::common;

#[test]
fn stepping_hinf_from_outside_is_sim_run() {
    let mut s = common::scenario(
        "car_path_3",
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
    );
    s.world.world.duration_s = 5.0;
    let reference = agvlab::sim::run(&s).expect("runs");
    let setup = Setup::new(&s);
    let mut ctl = HinfController::new(setup.design, s.tuning(), Some(s.limits())).expect("tuning");
    ctl.reset(setup.reference.at(0).1.clone());
    let mut stepper = Run::new(&s).stepper(ActionMode::Absolute).expect("stepper");
    let mut k = 0;
    let outcome = loop {
        let st = stepper.state().expect("running");
        let cmd = Controller::step(
            &mut ctl,
            &ControlContext {
                t_s: st.t_s,
                k: st.k,
                dt_s: 0.01,
                x_hat: st.x_hat,
                covariance: st.covariance,
                x_d: st.x_d,
                u_d: st.u_d,
                reference: st.reference,
                disturbance: None,
            },
        );
        let ended = stepper.step(&cmd.u).cloned();
        k += 1;
        if let Some(o) = ended {
            break o;
        }
        let applied = stepper.state().expect("running").applied.clone();
        Controller::set_applied_input(&mut ctl, &applied);
    };
    assert_eq!(outcome, Outcome::Completed);
    assert_eq!(k, reference.rows.len());
    let ours = stepper.finish();
    assert_eq!(ours.summary.expect_path().controller, "external");
    assert_eq!(ours.rows.len(), reference.rows.len());
    for (a, b) in ours.rows.iter().zip(&reference.rows) {
        assert_eq!(a.truth, b.truth, "t = {}", a.t_s);
        assert_eq!(a.estimate, b.estimate, "t = {}", a.t_s);
        assert_eq!(a.input, b.input, "t = {}", a.t_s);
    }
    assert_eq!(
        ours.summary.expect_path().rmse,
        reference.summary.expect_path().rmse
    );
}

#[test]
fn a_runaway_input_is_classified_and_the_end_is_final() {
    let s = common::scenario(
        "car_path_3",
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Model,
    );
    let mut stepper = Run::new(&s).stepper(ActionMode::Absolute).expect("stepper");
    let limits = stepper.input_limits();
    // Full steering to the left: the vehicle leaves the lane change's path.
    let u = DVector::from_column_slice(&[0.0, limits.upper[1]]);
    let mut steps = 0;
    let outcome = loop {
        steps += 1;
        if let Some(o) = stepper.step(&u) {
            break o.clone();
        }
        assert!(steps < 5000, "never ended");
    };
    assert!(
        matches!(outcome, Outcome::Diverged { .. } | Outcome::Stuck { .. }),
        "{outcome:?}"
    );
    assert!(stepper.state().is_none());
    assert_eq!(stepper.step(&u), Some(&outcome));
    let r = stepper.finish();
    assert_eq!(r.summary.outcome().clone(), outcome);
    // A wrong-sized input is refused as the caller's failure.
    let mut stepper = Run::new(&s).stepper(ActionMode::Absolute).expect("stepper");
    let o = stepper.step(&DVector::zeros(3)).cloned();
    assert!(matches!(o, Some(Outcome::ControllerFailed { .. })), "{o:?}");
}

#[test]
fn a_zero_correction_over_the_scenarios_controller_is_sim_run() {
    for controller in [ControllerChoice::Hinf, ControllerChoice::Lqr] {
        let mut s = common::scenario(
            "car_path_3",
            controller,
            EstimatorChoice::HinfKf,
            PlantChoice::Rapier,
        );
        s.world.world.duration_s = 4.0;
        s.world.plant.fidelity = agvlab::files::world::Fidelity::Reduced;
        let reference = agvlab::sim::run(&s).expect("runs");
        let mut stepper = Run::new(&s)
            .stepper(ActionMode::ResidualController)
            .expect("stepper");
        let zero = DVector::zeros(2);
        while stepper.step(&zero).is_none() {}
        let ours = stepper.finish();
        assert_eq!(
            ours.summary.expect_path().controller,
            format!("residual:{}", controller.as_str())
        );
        assert_eq!(ours.rows.len(), reference.rows.len());
        for (a, b) in ours.rows.iter().zip(&reference.rows) {
            assert_eq!(a.truth, b.truth, "{controller:?} t = {}", a.t_s);
            assert_eq!(a.input, b.input, "{controller:?} t = {}", a.t_s);
            assert_eq!(a.diagnostics, b.diagnostics, "{controller:?} t = {}", a.t_s);
        }
        // The Riccati statistics come through the residual slot.
        assert_eq!(
            ours.summary.expect_path().riccati,
            reference.summary.expect_path().riccati
        );
    }
}

#[test]
fn the_environment_charges_an_early_end_more_than_any_finished_episode_costs() {
    use agvlab::sim::env::{Env, EnvSpec};
    let mut s = common::scenario(
        "car_path_3",
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
    );
    s.world.plant.fidelity = agvlab::files::world::Fidelity::Reduced;
    let spec = EnvSpec {
        preview: vec![50],
        ..EnvSpec::default()
    };
    let mut env = Env::new(&s, spec.clone()).expect("env");
    // The bound: (w_p 25² + w_h π² + w_e n_u) per second of the 20 s.
    let bound = (625.0 + std::f64::consts::PI.powi(2) + 0.01 * 2.0) * 20.0;
    assert!((env.worst_episode_cost() - bound).abs() < 1e-9);
    // Charged c_max (2T − t): twice the bound at the start, the bound at the end.
    assert!((env.termination_penalty(0.0) - 2.0 * bound).abs() < 1e-9);
    assert!((env.termination_penalty(20.0) - bound).abs() < 1e-9);
    let episode = |env: &mut Env, a: [f64; 2]| {
        env.reset(3).expect("reset");
        let mut total = 0.0;
        loop {
            let st = env.step(&a).expect("steps");
            total += st.reward;
            if st.terminated || st.truncated {
                return (total, st.terminated, st.outcome.clone());
            }
        }
    };
    // Full left steer from the start: diverged or stuck, early.
    let (early, terminated, outcome) = episode(&mut env, [0.0, 1.0]);
    assert!(terminated, "{outcome:?}");
    assert!(early <= -bound, "{early}");
    // A finished episode: H∞ with no correction.
    let mut residual = Env::new(
        &s,
        EnvSpec {
            action: ActionMode::ResidualController,
            ..spec
        },
    )
    .expect("env");
    let (finished, terminated, outcome) = episode(&mut residual, [0.0, 0.0]);
    assert!(!terminated && outcome == Some(Outcome::Completed));
    assert!(
        finished > -bound && finished > early,
        "{finished} vs {early}"
    );
    // Bad actions are refused with what is wrong.
    let err = residual.step(&[0.0]).expect_err("length");
    assert!(err.to_string().contains("shape (1,), not (2,)"), "{err}");
}
