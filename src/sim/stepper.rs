//! The loop one control period at a time, with the input given from outside: a
//! reinforcement-learning agent, a Gymnasium environment, a controller that lives in
//! another program's event loop. It is the same loop ([`super::run_loop`]'s steps):
//! at each instant the sensors and the scenario's estimator run, the given input goes
//! through the actuators, the plant advances one control period, the estimator
//! predicts; the failure checks classify the run.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::scenario::{Scenario, ScenarioError, Setup};
use super::{Blocks, Loop, Outcome, RunResult, Sensed, finish_path};
use crate::control::{Command, ControlContext, Controller, InputLimits};
use crate::reference::Reference;

/// The controller's place in a [`Stepper`]: the input comes from outside
/// (`summary.json` names it `external`). Never asked for a command.
#[derive(Debug, Clone, Copy, Default)]
pub struct External;

impl Controller for External {
    fn name(&self) -> &str {
        "external"
    }
    fn step(&mut self, c: &ControlContext<'_>) -> Command {
        Command::new(c.u_d.clone())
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
    k: usize,
    steps: usize,
    sensed: Option<Sensed>,
    outcome: Option<Outcome>,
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
            controller: Box::new(External),
            estimator: Blocks::estimator_of(scenario, &setup)?,
        };
        let mut s = Self {
            l: Loop::new(scenario, setup, blocks, None),
            scenario: scenario.clone(),
            k: 0,
            steps: scenario.world.control_steps(),
            sensed: None,
            outcome: None,
            wall: Instant::now(),
        };
        s.sense();
        Ok(s)
    }

    fn sense(&mut self) {
        #[allow(clippy::cast_precision_loss)]
        let t = self.k as f64 * self.l.dt;
        self.l.t = t;
        match self.l.sense(self.k) {
            Ok(s) => self.sensed = Some(s),
            Err(o) => self.outcome = Some(o),
        }
    }

    /// The current instant (`None` once the run has ended).
    #[must_use]
    pub fn state(&self) -> Option<StepState<'_>> {
        let s = self.sensed.as_ref()?;
        let (x_d, u_d) = self.l.setup.reference.at(self.k);
        Some(StepState {
            t_s: self.l.t,
            k: self.k,
            x_hat: &s.x_hat,
            covariance: self.l.blocks.estimator.covariance(),
            truth: &s.truth,
            error: &s.e,
            x_d,
            u_d,
            reference: &self.l.setup.reference,
            applied: self.l.actuators.applied(),
        })
    }

    /// Applies `u` (design input order; the actuators rate-limit and saturate it) over
    /// one control period. Returns the outcome once the run has ended: `completed` when
    /// the world's duration is reached, or the classified failure (diverged, rollover,
    /// stuck, non-finite; a non-finite `u` is `non_finite_state`). Stepping an ended
    /// run does nothing.
    pub fn step(&mut self, u: &DVector<f64>) -> Option<&Outcome> {
        if self.outcome.is_some() {
            return self.outcome.as_ref();
        }
        let Some(sensed) = self.sensed.take() else {
            return self.outcome.as_ref();
        };
        if u.len() != crate::model::DynamicModel::nu(&self.l.setup.design) {
            self.outcome = Some(Outcome::ControllerFailed {
                t_s: self.l.t,
                message: format!(
                    "the input has {} entries, the vehicle {}",
                    u.len(),
                    crate::model::DynamicModel::nu(&self.l.setup.design)
                ),
            });
            return self.outcome.as_ref();
        }
        if let Some(o) = self.l.control(self.k, sensed, Some(u)) {
            self.outcome = Some(o);
        } else if self.k == self.steps {
            self.outcome = Some(Outcome::Completed);
        } else if let Some(o) = self.l.advance(self.k) {
            self.outcome = Some(o);
        } else {
            self.k += 1;
            self.sense();
        }
        self.outcome.as_ref()
    }

    /// The outcome, once the run has ended.
    #[must_use]
    pub fn outcome(&self) -> Option<&Outcome> {
        self.outcome.as_ref()
    }

    /// The vehicle's input limits (the actuators' box).
    #[must_use]
    pub fn input_limits(&self) -> InputLimits {
        self.scenario.limits()
    }

    /// The number of control steps of the world's duration (`steps + 1` instants).
    #[must_use]
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The run so far as [`super::run`] reports it: summary, series, timing.
    #[must_use]
    pub fn finish(self) -> RunResult {
        let outcome = self.outcome.clone().unwrap_or(Outcome::Completed);
        let trace = self.l.finish(Ok(()), outcome, self.wall);
        finish_path(&self.scenario, trace)
    }
}
