//! The loop one control period at a time, with the input given from outside: a
//! reinforcement-learning agent, a Gymnasium environment, a controller that lives in
//! another program's event loop. It is the same loop and the same step as every run's
//! (`period::Loop::step`), with the given input on the step's action port
//! ([`ActionMode`](super::action::ActionMode)): at each instant the sensors and the scenario's estimator run, the
//! controller block gives its command (the feed-forward, or the scenario's controller
//! under residual learning) and the action replaces or corrects it, the actuators
//! limit it, the recorders tap the step, the plant advances one control period, the
//! estimator predicts; the failure checks classify the run. A stepper is made by the
//! front door, [`crate::sim::Run::stepper`].

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::period::Loop;
use crate::control::{Command, ControlContext, Controller, InputLimits};
use crate::model::DynamicModel;
use crate::reference::Reference;
use crate::sim::report::observer::NoObserver;
use crate::sim::report::outcome::Outcome;
use crate::sim::report::result::{RunResult, finish};
use crate::sim::setup::Scenario;

/// The controller block of a stepped run: the reference's feed-forward `u_d` (named
/// `external`), or under [`ActionMode::ResidualController`](super::action::ActionMode::ResidualController) the scenario's controller
/// (named `residual:NAME`); the action is the loop's, on its port.
pub(crate) struct Driven {
    base: Option<Box<dyn Controller>>,
    name: String,
}

impl Driven {
    /// The block over `base` (`None`: the feed-forward).
    pub(crate) fn new(base: Option<Box<dyn Controller>>) -> Self {
        let name = match &base {
            Some(b) => format!("residual:{}", b.name()),
            None => "external".to_owned(),
        };
        Self { base, name }
    }
}

impl std::fmt::Debug for Driven {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Driven")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl Controller for Driven {
    fn name(&self) -> &str {
        &self.name
    }
    fn step(&mut self, c: &ControlContext<'_>) -> Command {
        match &mut self.base {
            Some(base) => base.step(c),
            None => Command::new(c.u_d.clone()),
        }
    }
    fn set_applied_input(&mut self, u: &DVector<f64>) {
        if let Some(b) = &mut self.base {
            b.set_applied_input(u);
        }
    }
    fn diagnostic_names(&self) -> Vec<String> {
        self.base
            .as_ref()
            .map_or_else(Vec::new, |b| b.diagnostic_names())
    }
    fn lyapunov_matrix(&self) -> Option<&DMatrix<f64>> {
        self.base.as_ref().and_then(|b| b.lyapunov_matrix())
    }
    fn riccati_stats(&self) -> Option<crate::control::hinf::RiccatiStats> {
        self.base.as_ref().and_then(|b| b.riccati_stats())
    }
    fn finish(&mut self, outcome: &str) {
        if let Some(b) = &mut self.base {
            b.finish(outcome);
        }
    }
}

/// What the outside sees at one control instant.
#[derive(Debug, Clone, Copy)]
pub struct StepState<'a> {
    /// Time, s.
    pub t_s: f64,
    /// Control step.
    pub k: usize,
    /// The estimate `x̂` (design coordinates).
    pub x_hat: &'a DVector<f64>,
    /// Its covariance, when the estimator has one.
    pub covariance: Option<&'a DMatrix<f64>>,
    /// The true design state (for a reward or a diagnosis; a controller should not
    /// read it).
    pub truth: &'a DVector<f64>,
    /// The tracking error `x − x_d` of the truth (angles wrapped).
    pub error: &'a DVector<f64>,
    /// The reference state `x_d(t_k)`.
    pub x_d: &'a DVector<f64>,
    /// The feed-forward `u_d(t_k)`.
    pub u_d: &'a DVector<f64>,
    /// The whole sampled reference (for a preview).
    pub reference: &'a Reference,
    /// The input applied over the last period (after the actuators' limits).
    pub applied: &'a DVector<f64>,
}
/// A run stepped from outside, one control period per [`Stepper::step`]; made by
/// [`crate::sim::Run::stepper`].
pub struct Stepper {
    scenario: Scenario,
    l: Loop,
    wall: Instant,
}

impl Stepper {
    /// The stepper of the loop `l` (its controller a [`Driven`] block), sensed at its
    /// first instant.
    pub(crate) fn start(scenario: &Scenario, mut l: Loop) -> Self {
        l.start();
        Self {
            l,
            scenario: scenario.clone(),
            wall: Instant::now(),
        }
    }

    /// The current instant (`None` once the run has ended).
    #[must_use]
    pub fn state(&self) -> Option<StepState<'_>> {
        let l = &self.l;
        let s = l.sensed.as_ref()?;
        let (x_d, u_d) = l.setup.reference.at(l.k);
        Some(StepState {
            t_s: l.t,
            k: l.k,
            x_hat: &s.x_hat,
            covariance: l.blocks.estimator.covariance(),
            truth: &s.truth,
            error: &s.e,
            x_d,
            u_d,
            reference: &l.setup.reference,
            applied: l.actuators.applied(),
        })
    }

    /// Applies `u` (design input order; the actuators rate-limit and saturate it) over
    /// one control period; in a residual stepper ([`ActionMode`](super::action::ActionMode)) `u` is the
    /// correction added to the feed-forward or to the built-in controller's command.
    /// Returns the outcome once the run has ended: `completed` when
    /// the world's duration is reached, or the classified failure (diverged, rollover,
    /// stuck, non-finite; a non-finite `u` is `non_finite_state`). Stepping an ended
    /// run does nothing.
    pub fn step(&mut self, u: &DVector<f64>) -> Option<&Outcome> {
        let l = &mut self.l;
        let nu = l.setup.design.nu();
        if l.outcome.is_none() && l.sensed.is_some() && u.len() != nu {
            l.sensed = None;
            l.outcome = Some(Outcome::ControllerFailed {
                t_s: l.t,
                message: format!("the input has {} entries, the vehicle {nu}", u.len()),
            });
        }
        l.step(Some(u), &mut NoObserver)
    }

    /// The outcome, once the run has ended.
    #[must_use]
    pub fn outcome(&self) -> Option<&Outcome> {
        self.l.outcome.as_ref()
    }

    /// The vehicle's input limits (the actuators' box).
    #[must_use]
    pub fn input_limits(&self) -> InputLimits {
        self.scenario.limits()
    }

    /// The number of control steps of the world's duration (`steps + 1` instants).
    #[must_use]
    pub fn steps(&self) -> usize {
        self.scenario.world.control_steps()
    }

    /// The run so far as [`crate::sim::run`] reports it: summary, series, timing.
    #[must_use]
    pub fn finish(self) -> RunResult {
        let trace = self.l.finish(Ok(()), self.wall);
        finish(&self.scenario, trace)
    }
}
