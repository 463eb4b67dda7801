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

/// What the input given to [`Stepper::step`] means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Drive {
    /// The input itself.
    #[default]
    Absolute,
    /// A correction added to the reference's feed-forward `u_d(t_k)`.
    OverFeedForward,
    /// A correction added to the command of the scenario's own controller (H∞, LQR, …),
    /// which runs in the loop as in any run: residual learning on a built-in law.
    OverController,
}

/// The controller's place in a [`Stepper`]: the input given from outside for one step
/// (`summary.json` names the controller `external`, or `residual:NAME` over a built-in
/// controller); without one, the feed-forward (absolute) or no correction (residual).
pub struct External {
    input: std::sync::Arc<std::sync::Mutex<Option<DVector<f64>>>>,
    drive: Drive,
    base: Option<Box<dyn Controller>>,
    name: String,
}

impl External {
    /// The controller that commands `u` at its next step.
    #[must_use]
    pub fn holding(u: DVector<f64>) -> Self {
        let e = Self::new(Drive::Absolute, None);
        if let Ok(mut slot) = e.input.lock() {
            *slot = Some(u);
        }
        e
    }

    fn new(drive: Drive, base: Option<Box<dyn Controller>>) -> Self {
        let name = match &base {
            Some(b) => format!("residual:{}", b.name()),
            None => "external".to_owned(),
        };
        Self {
            input: std::sync::Arc::default(),
            drive,
            base,
            name,
        }
    }
}

impl std::fmt::Debug for External {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("External")
            .field("drive", &self.drive)
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl Controller for External {
    fn name(&self) -> &str {
        &self.name
    }
    fn step(&mut self, c: &ControlContext<'_>) -> Command {
        let given = self.input.lock().ok().and_then(|mut slot| slot.take());
        let mut command = match &mut self.base {
            Some(base) => base.step(c),
            None => Command::new(c.u_d.clone()),
        };
        match (self.drive, given) {
            (Drive::Absolute, Some(u)) => command.u = u,
            (Drive::OverFeedForward | Drive::OverController, Some(du)) => {
                if du.len() == command.u.len() {
                    command.u += du;
                } else {
                    command.u = du;
                }
            }
            (_, None) => {}
        }
        command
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

/// A run stepped from outside ([`Stepper::step`] once per control period).
pub struct Stepper {
    scenario: Scenario,
    l: Loop,
    wall: Instant,
    /// The input the agent slot reads at its next step.
    input: std::sync::Arc<std::sync::Mutex<Option<DVector<f64>>>>,
}

impl Stepper {
    /// The scenario's plant, sensors, actuators, reference and estimator, at its first
    /// control instant.
    ///
    /// # Errors
    /// [`ScenarioError::Unavailable`] when the estimator does not fit the path loop.
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        Self::driving(scenario, Drive::Absolute)
    }

    /// [`Stepper::new`] with the input meaning `drive`: the input itself, or a
    /// correction over the feed-forward or over the scenario's own controller (its
    /// `run.controller`, built as for any run).
    ///
    /// # Errors
    /// As [`Stepper::new`], and when the scenario's controller cannot be built.
    pub fn driving(scenario: &Scenario, drive: Drive) -> Result<Self, ScenarioError> {
        let setup = Setup::new(scenario);
        let base = match drive {
            Drive::OverController => Some(Blocks::of(scenario, &setup)?.controller),
            Drive::Absolute | Drive::OverFeedForward => None,
        };
        let agent = External::new(drive, base);
        let input = agent.input.clone();
        let blocks = Blocks {
            controller: Box::new(agent),
            estimator: Blocks::estimator_of(scenario, &setup)?,
        };
        let mut l = Loop::new(scenario, setup, blocks, None);
        l.start();
        Ok(Self {
            l,
            scenario: scenario.clone(),
            wall: Instant::now(),
            input,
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
    /// one control period; in a residual stepper ([`Stepper::driving`]) `u` is the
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
        if let Ok(mut slot) = self.input.lock() {
            *slot = Some(u.clone());
        }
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
