//! The environments' native side: [`PyEnv`], one run stepped on the calling thread with
//! the GIL released, and what it shares with the pool of several ([`super::pool`]): a
//! run's report, one reset-or-step, the options, the shape. The engine (observation,
//! reward, actions, termination penalty) is [`agvlab::sim::env::Env`]; the Python layer
//! (`agvlab.gym`) gives them Gymnasium's interfaces.

use std::sync::Mutex;

use agvlab::sim::env::{ActionMode, Env, EnvSpec, EnvStep, RewardWeights};
use agvlab::sim::setup::Scenario;
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// How an ended run is reported: its outcome's kind, message and `summary.json`.
pub(crate) type Ended = (String, String, Option<String>);

/// One environment's report, owned (what crosses from a worker thread).
#[derive(Debug, Clone, Default)]
pub(crate) struct Report {
    pub(crate) obs: Vec<f64>,
    pub(crate) reward: f64,
    pub(crate) terminated: bool,
    pub(crate) truncated: bool,
    pub(crate) t_s: f64,
    pub(crate) ended: Option<Ended>,
}

pub(crate) fn ended_of(s: &EnvStep) -> Option<Ended> {
    s.outcome.as_ref().map(|o| {
        let message = match o {
            agvlab::sim::Outcome::ControllerFailed { message, .. }
            | agvlab::sim::Outcome::EstimatorFailed { message, .. }
            | agvlab::sim::Outcome::InternalError { message, .. } => message.clone(),
            _ => String::new(),
        };
        (
            o.kind().to_owned(),
            message,
            s.summary
                .as_ref()
                .and_then(|x| serde_json::to_string(x).ok()),
        )
    })
}

pub(crate) fn report_into(s: &EnvStep, r: &mut Report) {
    r.obs.clear();
    r.obs.extend_from_slice(&s.obs);
    r.reward = s.reward;
    r.terminated = s.terminated;
    r.truncated = s.truncated;
    r.t_s = s.t_s;
    r.ended = ended_of(s);
}

/// Resets (`seed`) or steps (`action`) one environment into `out`.
pub(crate) fn advance(
    env: &mut Env,
    seed: Option<u64>,
    action: &[f64],
    out: &mut Report,
) -> Result<(), String> {
    let s = match seed {
        Some(seed) => env.reset(seed).map_err(|e| e.to_string())?,
        None => env.step(action).map_err(|e| e.to_string())?,
    };
    report_into(s, out);
    Ok(())
}

/// The options every environment of a pool shares.
pub(crate) fn spec_of(
    preview: Vec<usize>,
    weights: (f64, f64, f64),
    action: &str,
    residual_scale: f64,
    termination_penalty: Option<f64>,
) -> PyResult<EnvSpec> {
    let action = ActionMode::parse(action).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown action_mode {action:?} (absolute, residual_feedforward, residual_controller)"
        ))
    })?;
    Ok(EnvSpec {
        preview,
        weights: RewardWeights {
            position: weights.0,
            heading: weights.1,
            effort: weights.2,
        },
        action,
        residual_scale,
        termination_penalty,
    })
}

/// The action as `f64`s: a float64 or float32 array, or any sequence of numbers.
fn action_of(action: &Bound<'_, PyAny>, buf: &mut Vec<f64>) -> PyResult<()> {
    buf.clear();
    // float32 first: the action space's dtype, what agents pass.
    if let Ok(a) = action.extract::<PyReadonlyArray1<'_, f32>>() {
        buf.extend(a.as_array().iter().map(|v| f64::from(*v)));
    } else if let Ok(a) = action.extract::<PyReadonlyArray1<'_, f64>>() {
        buf.extend(a.as_array().iter());
    } else {
        buf.extend(action.extract::<Vec<f64>>()?);
    }
    Ok(())
}

pub(crate) fn new_env(scenario: &Scenario, spec: EnvSpec) -> PyResult<Env> {
    Env::new(scenario, spec).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The Python view of an ended run: `None`, or `(outcome, message, summary_json)`.
type EndedPy = Option<(String, String, Option<String>)>;

/// What every environment of a scenario and spec shares: the action's and the
/// observation's lengths, the input box and the worst complete episode's cost.
#[derive(Debug, Clone)]
pub(crate) struct Shape {
    pub(crate) nu: usize,
    pub(crate) obs_len: usize,
    pub(crate) limits: (Vec<f64>, Vec<f64>),
    pub(crate) worst: f64,
}

impl Shape {
    pub(crate) fn of(env: &Env) -> Self {
        let (lo, hi) = env.input_limits();
        Self {
            nu: env.nu(),
            obs_len: env.obs_len(),
            limits: (lo.to_vec(), hi.to_vec()),
            worst: env.worst_episode_cost(),
        }
    }
}

/// One environment, stepped on the calling thread with the GIL released (any thread
/// may call it, one call at a time).
#[pyclass(module = "agvlab._agvlab", name = "Env")]
pub struct PyEnv {
    /// Behind a mutex only to be `Sync` as a pyclass must; the methods take `&mut self`
    /// and reach it without locking.
    env: Mutex<Env>,
    action: Vec<f64>,
    shape: Shape,
}

impl PyEnv {
    fn env(&mut self) -> &mut Env {
        self.env
            .get_mut()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

fn step_error(e: agvlab::sim::env::EnvError) -> PyErr {
    match e {
        agvlab::sim::env::EnvError::NotRunning => PyRuntimeError::new_err(e.to_string()),
        agvlab::sim::env::EnvError::BadAction(m) => PyValueError::new_err(m),
    }
}

#[pymethods]
impl PyEnv {
    /// An environment on `scenario` (see `agvlab.gym`).
    #[new]
    #[pyo3(signature = (scenario, preview, w_position, w_heading, w_effort, action_mode, residual_scale, termination_penalty))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &crate::scenario::PyScenario,
        preview: Vec<usize>,
        w_position: f64,
        w_heading: f64,
        w_effort: f64,
        action_mode: &str,
        residual_scale: f64,
        termination_penalty: Option<f64>,
    ) -> PyResult<Self> {
        let spec = spec_of(
            preview,
            (w_position, w_heading, w_effort),
            action_mode,
            residual_scale,
            termination_penalty,
        )?;
        let env = new_env(&scenario.loaded, spec)?;
        Ok(Self {
            shape: Shape::of(&env),
            env: Mutex::new(env),
            action: Vec::new(),
        })
    }

    /// Observation length.
    #[getter]
    fn obs_len(&self) -> usize {
        self.shape.obs_len
    }

    /// `(lower, upper)` input limits in the design model's input order.
    #[getter]
    fn limits(&self) -> (Vec<f64>, Vec<f64>) {
        self.shape.limits.clone()
    }

    /// The penalty charged on the last step of a run that ends early at `t_s`.
    fn termination_penalty(&mut self, t_s: f64) -> f64 {
        self.env().termination_penalty(t_s)
    }

    /// The most a complete episode can cost (`c_max T`).
    #[getter]
    fn worst_episode_cost(&self) -> f64 {
        self.shape.worst
    }

    /// Starts a run with `seed`: `(obs, t_s)`.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let env = self.env();
        let (obs, t_s) = py
            .detach(|| env.reset(seed).map(|s| (s.obs.clone(), s.t_s)))
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((PyArray1::from_vec(py, obs), t_s))
    }

    /// One control period: `(obs, reward, terminated, truncated, t_s, ended)` with
    /// `ended` `None` or `(outcome, message, summary_json)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool, f64, EndedPy)> {
        action_of(action, &mut self.action)?;
        let Self { env, action, .. } = self;
        let env = env
            .get_mut()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (obs, reward, terminated, truncated, t_s, ended) = py
            .detach(|| {
                env.step(action).map(|s| {
                    (
                        s.obs.clone(),
                        s.reward,
                        s.terminated,
                        s.truncated,
                        s.t_s,
                        ended_of(s),
                    )
                })
            })
            .map_err(step_error)?;
        Ok((
            PyArray1::from_vec(py, obs),
            reward,
            terminated,
            truncated,
            t_s,
            ended,
        ))
    }

    /// The raw Rust stepper's cost, the baseline of the Python layer's: from a reset
    /// with `seed`, the rows of `actions` (steps × inputs) in turn, with no Python
    /// between them (a run that ends is reset with `seed + k`), timed in Rust; returns
    /// seconds per step.
    fn bench_raw(&mut self, seed: u64, actions: PyReadonlyArray2<'_, f64>) -> PyResult<f64> {
        let a = actions.as_array();
        let rows: Vec<Vec<f64>> = a.rows().into_iter().map(|r| r.to_vec()).collect();
        let env = self.env();
        let t0 = std::time::Instant::now();
        env.reset(seed)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        for (k, row) in rows.iter().enumerate() {
            let ended = {
                let s = env
                    .step(row)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
                s.terminated || s.truncated
            };
            if ended {
                env.reset(seed.wrapping_add(k as u64))
                    .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            }
        }
        #[allow(clippy::cast_precision_loss)]
        Ok(t0.elapsed().as_secs_f64() / rows.len().max(1) as f64)
    }
}
