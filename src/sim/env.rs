//! The engine of the learning environments (`agvlab.gym`): one run stepped by an agent
//! one control period at a time ([`Stepper`]), with the observation, the reward and the
//! meaning of the action computed here, on the calling thread, so that the Python layer
//! only moves arrays.
//!
//! - **Observation**: `[x̂ − x_d (angles wrapped), x̂, x_d(k + j) − x_d(k) for each
//!   preview offset j]` — the estimated tracking error, the estimate (from the
//!   scenario's estimator, never the truth) and a preview of the reference.
//! - **Action** `a ∈ [−1, 1]ⁿ` ([`ActionMode`]): the inputs scaled to their box, or a
//!   correction `Δu = s · half-range · a` over the feed-forward `u_d` or over the
//!   scenario's own controller (residual learning on H∞ or LQR).
//! - **Reward**: `−dt (w_position (e_X² + e_Y²) + w_heading e_ψ² + w_effort ‖a‖²)` with `e`
//!   the truth's tracking error after the step; a run that ends early (diverged,
//!   rollover, stuck, non-finite, a failed block) at `t` is charged a termination
//!   penalty on its last step, by default `c_max (2T − t)` with `c_max T`
//!   ([`EnvSpec::worst_episode_cost`]) the most a complete episode of duration `T` can
//!   cost: an early end never scores better than any run that finishes, and a run that
//!   lasts longer is charged less (a learning signal).

use nalgebra::DVector;

pub use super::closed_loop::action::ActionMode;
use super::closed_loop::stepper::Stepper;
use super::report::outcome::{DIVERGED_M, Outcome};
use super::report::result::Summary;
use super::run::Run;
use super::setup::{Scenario, ScenarioError, Setup};
use crate::math::angle::state_difference;
use crate::model::DynamicModel;

/// The reward's weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardWeights {
    /// On the squared position error, 1/m².
    pub position: f64,
    /// On the squared heading error, 1/rad².
    pub heading: f64,
    /// On the squared action.
    pub effort: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            position: 1.0,
            heading: 1.0,
            effort: 0.01,
        }
    }
}

/// How an environment observes, acts and rewards.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    /// Reference preview offsets, control steps ahead.
    pub preview: Vec<usize>,
    /// The reward's weights.
    pub weights: RewardWeights,
    /// What the action means.
    pub action: ActionMode,
    /// Residual modes: the fraction `s` of each input's half range that `a = ±1`
    /// corrects.
    pub residual_scale: f64,
    /// Charged on the last step of a run that ends early; `None`: `c_max (2T − t)`
    /// at its end `t`, `c_max T` being [`EnvSpec::worst_episode_cost`].
    pub termination_penalty: Option<f64>,
}

impl Default for EnvSpec {
    fn default() -> Self {
        Self {
            preview: Vec::new(),
            weights: RewardWeights::default(),
            action: ActionMode::Absolute,
            residual_scale: 0.2,
            termination_penalty: None,
        }
    }
}

impl EnvSpec {
    /// The most a complete episode of `duration_s` can cost with `nu` inputs: while a run
    /// goes on its position error is at most [`DIVERGED_M`] (beyond, it is `diverged`),
    /// its heading error at most π and each action entry at most 1, so the cost rate is
    /// at most `w_position D² + w_heading π² + w_effort nu`.
    #[must_use]
    pub fn worst_episode_cost(&self, duration_s: f64, nu: usize) -> f64 {
        let w = self.weights;
        #[allow(clippy::cast_precision_loss)]
        let rate = w.position * DIVERGED_M * DIVERGED_M
            + w.heading * std::f64::consts::PI * std::f64::consts::PI
            + w.effort * nu as f64;
        rate * duration_s
    }
}

/// What one reset or step reports.
#[derive(Debug, Clone, Default)]
pub struct EnvStep {
    /// The observation.
    pub obs: Vec<f64>,
    /// The step's reward (0 after a reset).
    pub reward: f64,
    /// The run ended before its duration (a classified failure).
    pub terminated: bool,
    /// The run reached its duration.
    pub truncated: bool,
    /// Time after the step, s.
    pub t_s: f64,
    /// How the run ended, once it has.
    pub outcome: Option<Outcome>,
    /// The run's `summary.json`, once it has ended.
    pub summary: Option<Summary>,
}

/// Why a step was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// `step` before `reset`, or after the run ended.
    #[error("step() before reset(), or after the episode ended")]
    NotRunning,
    /// The action has the wrong length or a non-finite entry.
    #[error("{0}")]
    BadAction(String),
}

/// One environment: a scenario, its layout, and the run in progress.
pub struct Env {
    scenario: Scenario,
    spec: EnvSpec,
    nx: usize,
    nu: usize,
    angles: Vec<usize>,
    pose: [usize; 3],
    lower: Vec<f64>,
    upper: Vec<f64>,
    dt: f64,
    /// The most a complete episode can cost, `c_max T`.
    worst: f64,
    duration_s: f64,
    run: Option<Stepper>,
    last: EnvStep,
    u: DVector<f64>,
}

impl std::fmt::Debug for Env {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Env")
            .field("world", &self.scenario.world.world.name)
            .field("spec", &self.spec)
            .finish_non_exhaustive()
    }
}

impl Env {
    /// An environment on `scenario` (its plant, fidelity, sensors, estimator and, for
    /// [`ActionMode::ResidualController`], its controller).
    ///
    /// # Errors
    /// [`ScenarioError::Unavailable`] for a velocity world (the environments track
    /// paths) or a bad residual scale or penalty.
    pub fn new(scenario: &Scenario, spec: EnvSpec) -> Result<Self, ScenarioError> {
        if scenario.world.reference.path == crate::reference::PathKind::Velocity {
            return Err(ScenarioError::Unavailable(format!(
                "{}: the environments track paths; this world gives velocity setpoints",
                scenario.world.world.name
            )));
        }
        if !(spec.residual_scale.is_finite() && spec.residual_scale > 0.0) {
            return Err(ScenarioError::Unavailable(format!(
                "residual_scale = {} must be a positive number",
                spec.residual_scale
            )));
        }
        if let Some(p) = spec.termination_penalty
            && !(p.is_finite() && p >= 0.0)
        {
            return Err(ScenarioError::Unavailable(format!(
                "termination_penalty = {p} must be a number ≥ 0"
            )));
        }
        let setup = Setup::new(scenario);
        let limits = scenario.limits();
        let nu = setup.design.nu();
        let duration_s = scenario.world.world.duration_s;
        let worst = spec.worst_episode_cost(duration_s, nu);
        Ok(Self {
            nx: setup.design.nx(),
            nu,
            angles: setup.design.angle_states().to_vec(),
            pose: scenario.vehicle.vehicle.kind.pose_states(),
            lower: limits.lower.iter().copied().collect(),
            upper: limits.upper.iter().copied().collect(),
            dt: 1.0 / scenario.world.rates.control_hz,
            worst,
            duration_s,
            scenario: scenario.clone(),
            spec,
            run: None,
            last: EnvStep::default(),
            u: DVector::zeros(nu),
        })
    }

    /// The observation's length.
    #[must_use]
    pub fn obs_len(&self) -> usize {
        self.nx * (2 + self.spec.preview.len())
    }

    /// The number of inputs (the action's length).
    #[must_use]
    pub fn nu(&self) -> usize {
        self.nu
    }

    /// The inputs' box, `(lower, upper)`, design input order.
    #[must_use]
    pub fn input_limits(&self) -> (&[f64], &[f64]) {
        (&self.lower, &self.upper)
    }

    /// The penalty charged on the last step of a run that ends early at `t_s`: the
    /// spec's constant, or `c_max (2T − t)` (never below `c_max T`, the most a complete
    /// episode can cost).
    #[must_use]
    pub fn termination_penalty(&self, t_s: f64) -> f64 {
        self.spec.termination_penalty.unwrap_or_else(|| {
            let rate = self.worst / self.duration_s.max(f64::MIN_POSITIVE);
            self.worst + rate * (self.duration_s - t_s.clamp(0.0, self.duration_s))
        })
    }

    /// The most a complete episode can cost, `c_max T` ([`EnvSpec::worst_episode_cost`]).
    #[must_use]
    pub fn worst_episode_cost(&self) -> f64 {
        self.worst
    }

    /// The scenario.
    #[must_use]
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Starts a run with seed `seed` (its sensor noise, terrain, disturbances).
    ///
    /// # Errors
    /// When the scenario's blocks cannot be built.
    pub fn reset(&mut self, seed: u64) -> Result<&EnvStep, ScenarioError> {
        let mut s = self.scenario.clone();
        s.run.seed = seed;
        let stepper = Run::new(&s).stepper(self.spec.action)?;
        self.last.reward = 0.0;
        self.last.terminated = false;
        self.last.truncated = false;
        self.last.outcome = None;
        self.last.summary = None;
        self.run = Some(stepper);
        self.observe();
        Ok(&self.last)
    }

    /// One control period under action `a` (length [`Self::nu`], entries clamped to
    /// [−1, 1]).
    ///
    /// # Errors
    /// [`EnvError::NotRunning`] outside a run, [`EnvError::BadAction`] for a wrong
    /// length or a non-finite entry.
    pub fn step(&mut self, a: &[f64]) -> Result<&EnvStep, EnvError> {
        if a.len() != self.nu {
            return Err(EnvError::BadAction(format!(
                "action has shape ({},), not ({},)",
                a.len(),
                self.nu
            )));
        }
        if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            // Python's spelling (nan, inf, -inf): the message reaches Python users.
            let v = if v.is_nan() {
                "nan".to_owned()
            } else {
                format!("{}inf", if *v < 0.0 { "-" } else { "" })
            };
            return Err(EnvError::BadAction(format!(
                "action[{i}] = {v} is not finite"
            )));
        }
        let residual = self.spec.action != ActionMode::Absolute;
        let mut effort = 0.0;
        for (i, &v) in a.iter().enumerate() {
            let v = v.clamp(-1.0, 1.0);
            effort += v * v;
            let (lo, hi) = (self.lower[i], self.upper[i]);
            let half = 0.5 * (hi - lo);
            self.u[i] = if residual {
                self.spec.residual_scale * half * v
            } else {
                0.5 * (lo + hi) + half * v
            };
        }
        let stepper = self.run.as_mut().ok_or(EnvError::NotRunning)?;
        let ended = stepper.step(&self.u).cloned();
        let cost = self.observe();
        let mut reward = -self.dt * (cost + self.spec.weights.effort * effort);
        if let Some(o) = ended {
            let completed = matches!(o, Outcome::Completed);
            self.last.truncated = completed;
            self.last.terminated = !completed;
            if let Some(done) = self.run.take() {
                let result = done.finish();
                self.last.t_s = result.summary.sim_s();
                self.last.summary = Some(result.summary);
            }
            if !completed {
                reward -= self.termination_penalty(self.last.t_s);
            }
            self.last.outcome = Some(o);
        }
        self.last.reward = reward;
        Ok(&self.last)
    }

    /// Fills the observation and the time from the run's current instant and returns
    /// the cost rate of its truth error (zeros, NaN and 0 once the run has ended).
    fn observe(&mut self) -> f64 {
        let obs = &mut self.last.obs;
        obs.clear();
        let Some(st) = self.run.as_ref().and_then(Stepper::state) else {
            obs.resize(self.nx * (2 + self.spec.preview.len()), 0.0);
            self.last.t_s = f64::NAN;
            return 0.0;
        };
        self.last.t_s = st.t_s;
        obs.extend(state_difference(st.x_hat, st.x_d, &self.angles).iter());
        obs.extend(st.x_hat.iter());
        for j in &self.spec.preview {
            let (ahead, _) = st.reference.at(st.k + j);
            obs.extend((ahead - st.x_d).iter());
        }
        let e = st.error;
        let w = self.spec.weights;
        w.position * (e[self.pose[0]].powi(2) + e[self.pose[1]].powi(2))
            + w.heading * e[self.pose[2]].powi(2)
    }
}
