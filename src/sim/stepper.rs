//! The loop one control period at a time, with the input given from outside: a
//! reinforcement-learning agent, a Gymnasium environment, a controller that lives in
//! another program's event loop. It is the same loop and the same step as every run's
//! (`closed_loop::Loop::step`), with the given input in the controller's place ([`External`]):
//! at each instant the sensors and the scenario's estimator run, the given input goes
//! through the actuators, the recorders tap the step, the plant advances one control
//! period, the estimator predicts; the failure checks classify the run.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::blocks::Blocks;
use super::closed_loop::Loop;
use super::observer::NoObserver;
use super::outcome::Outcome;
use super::result::{RunResult, finish};
use super::scenario::{Scenario, ScenarioError, Setup};
use crate::control::{Command, ControlContext, Controller, InputLimits};
use crate::model::DynamicModel;
use crate::reference::Reference;

/// The controller's place in a [`Stepper`]: the input given from outside for one step
/// (`summary.json` names the controller `external`); without one, the feed-forward.
#[derive(Debug, Clone, Default)]
pub struct External {
    input: Option<DVector<f64>>,
}

impl External {
    /// The controller that commands `u` at its next step.
    #[must_use]
    pub fn holding(u: DVector<f64>) -> Self {
        Self { input: Some(u) }
    }
}

impl Controller for External {
    fn name(&self) -> &str {
        "external"
    }
    fn step(&mut self, c: &ControlContext<'_>) -> Command {
        Command::new(self.input.take().unwrap_or_else(|| c.u_d.clone()))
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

/// A run stepped from outside ([`Stepper::step`] once per control period).
pub struct Stepper {
    scenario: Scenario,
    l: Loop,
    wall: Instant,
}

impl Stepper {
    /// The scenario's plant, sensors, actuators, reference and estimator, at its first
    /// control instant.
    ///
    /// # Errors
    /// [`ScenarioError::Unavailable`] when the estimator does not fit the path loop.
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        let setup = Setup::new(scenario);
        let blocks = Blocks {
            controller: Box::new(External::default()),
            estimator: Blocks::estimator_of(scenario, &setup)?,
        };
        let mut l = Loop::new(scenario, setup, blocks, None);
        l.start();
        Ok(Self {
            l,
            scenario: scenario.clone(),
            wall: Instant::now(),
        })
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
    /// one control period. Returns the outcome once the run has ended: `completed` when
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
        l.blocks.controller = Box::new(External::holding(u.clone()));
        l.step(&mut NoObserver)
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

    /// The run so far as [`super::run`] reports it: summary, series, timing.
    #[must_use]
    pub fn finish(self) -> RunResult {
        let trace = self.l.finish(Ok(()), self.wall);
        finish(&self.scenario, trace)
    }
}
