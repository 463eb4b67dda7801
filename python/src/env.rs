//! The environments' native side: [`PyEnv`], one run stepped on the calling thread, and
//! [`EnvPool`], N runs stepped together — a chunk on the calling thread, the others on
//! the pool's rayon threads (a well-kept work-stealing pool whose workers spin briefly,
//! then sleep, between rounds). Both release the GIL while they step. The engine
//! (observation, reward, actions, termination penalty) is
//! [`agvlab::sim::env::Env`]; the Python layer (`agvlab.gym`) gives them Gymnasium's
//! interfaces.

use std::sync::Mutex;

use agvlab::sim::env::{ActionMode, Env, EnvSpec, EnvStep, RewardWeights};
use agvlab::sim::setup::Scenario;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// How an ended run is reported: its outcome's kind, message and `summary.json`.
type Ended = (String, String, Option<String>);

/// One environment's report, owned (what crosses from a worker thread).
#[derive(Debug, Clone, Default)]
struct Report {
    obs: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    t_s: f64,
    ended: Option<Ended>,
}

fn ended_of(s: &EnvStep) -> Option<Ended> {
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

fn report_into(s: &EnvStep, r: &mut Report) {
    r.obs.clear();
    r.obs.extend_from_slice(&s.obs);
    r.reward = s.reward;
    r.terminated = s.terminated;
    r.truncated = s.truncated;
    r.t_s = s.t_s;
    r.ended = ended_of(s);
}

/// Resets (`seed`) or steps (`action`) one environment into `out`.
fn advance(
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
fn spec_of(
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

fn new_env(scenario: &Scenario, spec: EnvSpec) -> PyResult<Env> {
    Env::new(scenario, spec).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The Python view of an ended run: `None`, or `(outcome, message, summary_json)`.
type EndedPy = Option<(String, String, Option<String>)>;

/// What every environment of a scenario and spec shares: the action's and the
/// observation's lengths, the input box and the worst complete episode's cost.
#[derive(Debug, Clone)]
struct Shape {
    nu: usize,
    obs_len: usize,
    limits: (Vec<f64>, Vec<f64>),
    worst: f64,
}

impl Shape {
    fn of(env: &Env) -> Self {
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

/// N environments stepped together: the first chunk on the calling thread, the others
/// as tasks of the pool's own rayon thread pool (its workers spin briefly, then sleep,
/// between rounds). Each environment is sequential and seeded, so the results do not
/// depend on the threads.
#[pyclass(module = "agvlab._agvlab", name = "EnvPool")]
pub struct EnvPool {
    /// Behind a mutex only to be `Sync` as a pyclass must (reached without locking).
    envs: Mutex<Vec<Env>>,
    /// Each environment's last report.
    out: Vec<Report>,
    /// Each environment's error of the last round.
    errors: Vec<Option<String>>,
    /// The chunks' sizes, the calling thread's first.
    chunks: Vec<usize>,
    /// The worker threads (`None`: one thread, the calling one).
    pool: Option<rayon::ThreadPool>,
    shape: Shape,
}

/// The vector step's arrays and the runs that ended.
pub(crate) type VectorStep<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<f64>>,
    Vec<(usize, String, String, Option<String>)>,
);

/// Advances a chunk of environments: `actions` and `seeds` are the chunk's rows.
fn advance_chunk(
    envs: &mut [Env],
    actions: &[f64],
    seeds: &[Option<u64>],
    out: &mut [Report],
    errors: &mut [Option<String>],
    nu: usize,
) {
    for (i, env) in envs.iter_mut().enumerate() {
        errors[i] = advance(env, seeds[i], &actions[i * nu..(i + 1) * nu], &mut out[i]).err();
    }
}

impl EnvPool {
    fn num_envs(&self) -> usize {
        self.out.len()
    }

    /// One round: resets where `seeds[i]` is given, steps the others with row `i` of
    /// `actions` (row-major, `shape` = N × inputs); the chunks in parallel, the first on
    /// the calling thread.
    fn advance_all(
        &mut self,
        actions: &[f64],
        shape: &[usize],
        seeds: &[Option<u64>],
    ) -> PyResult<()> {
        let n = self.num_envs();
        let nu = self.shape.nu;
        if shape != [n, nu] || seeds.len() != n {
            let given: Vec<String> = shape.iter().map(usize::to_string).collect();
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, {nu}) and seeds {n} entries, got shape ({}) and {} seeds",
                given.join(", "),
                seeds.len()
            )));
        }
        if let Some(k) = actions.iter().position(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "action[{}, {}] = {} is not finite",
                k / nu,
                k % nu,
                actions[k]
            )));
        }
        let envs = self
            .envs
            .get_mut()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        // The chunks, each with its rows of the actions, seeds, reports and errors.
        let mut parts = Vec::with_capacity(self.chunks.len());
        let (mut e, mut o, mut r) = (&mut envs[..], &mut self.out[..], &mut self.errors[..]);
        let mut start = 0;
        for &count in &self.chunks {
            let (e0, e1) = std::mem::take(&mut e).split_at_mut(count);
            let (o0, o1) = std::mem::take(&mut o).split_at_mut(count);
            let (r0, r1) = std::mem::take(&mut r).split_at_mut(count);
            let rows = (
                &actions[start * nu..(start + count) * nu],
                &seeds[start..start + count],
            );
            parts.push((e0, rows, o0, r0));
            (e, o, r) = (e1, o1, r1);
            start += count;
        }
        let mut parts = parts.into_iter();
        let first = parts.next();
        let run = |(envs, (a, s), out, errors): (_, (&[f64], &[Option<u64>]), _, _)| {
            advance_chunk(envs, a, s, out, errors, nu);
        };
        match &self.pool {
            Some(pool) => pool.in_place_scope(|scope| {
                for part in parts {
                    scope.spawn(move |_| run(part));
                }
                if let Some(part) = first {
                    run(part);
                }
            }),
            None => first.into_iter().chain(parts).for_each(run),
        }
        match self.errors.iter().flatten().next() {
            Some(e) => Err(PyRuntimeError::new_err(e.clone())),
            None => Ok(()),
        }
    }
}

#[pymethods]
impl EnvPool {
    /// `num_envs` runs of `scenario` on `threads` threads (the calling one included;
    /// default: the machine's cores, at most `num_envs`).
    #[new]
    #[pyo3(signature = (scenario, num_envs, preview, w_position, w_heading, w_effort, action_mode, residual_scale, termination_penalty, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &crate::scenario::PyScenario,
        num_envs: usize,
        preview: Vec<usize>,
        w_position: f64,
        w_heading: f64,
        w_effort: f64,
        action_mode: &str,
        residual_scale: f64,
        termination_penalty: Option<f64>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        let spec = spec_of(
            preview,
            (w_position, w_heading, w_effort),
            action_mode,
            residual_scale,
            termination_penalty,
        )?;
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let threads = threads.unwrap_or(cores).clamp(1, num_envs);
        // Chunks as even as they go; the calling thread takes the first.
        let sizes: Vec<usize> = (0..threads)
            .map(|t| num_envs / threads + usize::from(t < num_envs % threads))
            .collect();
        // Made here (a bad scenario is this call's error).
        let envs = (0..num_envs)
            .map(|_| new_env(&scenario.loaded, spec.clone()))
            .collect::<PyResult<Vec<Env>>>()?;
        let shape = Shape::of(&envs[0]);
        let pool = if threads > 1 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads - 1)
                .thread_name(|t| format!("agvlab-env-{}", t + 1))
                .build()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            Some(pool)
        } else {
            None
        };
        Ok(Self {
            out: vec![Report::default(); num_envs],
            errors: vec![None; num_envs],
            envs: Mutex::new(envs),
            chunks: sizes,
            pool,
            shape,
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

    /// The most a complete episode can cost (`c_max T`; a run that ends early is
    /// charged at least this).
    #[getter]
    fn worst_episode_cost(&self) -> f64 {
        self.shape.worst
    }

    /// The threads stepping the pool (the calling one included).
    #[getter]
    fn threads(&self) -> usize {
        self.chunks.len()
    }

    /// One step of every environment, the workers' chunks in parallel with the calling
    /// thread's: `actions` (N × inputs in [−1, 1], float64 or float32), `reset_seeds`
    /// the seeds of the environments to reset instead (`None`: none; `reset` gives
    /// every one). Returns arrays `(obs, rewards, terminated, truncated, t_s)` and the
    /// list of `(i, outcome, message, summary_json)` of the runs that ended; a reset
    /// environment reports reward 0, not ended.
    #[pyo3(signature = (actions, reset_seeds=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        reset_seeds: Option<Vec<Option<u64>>>,
    ) -> PyResult<VectorStep<'py>> {
        let n = self.num_envs();
        // float32 first: the action space's dtype, what agents pass.
        let (flat, shape) = if let Ok(a) = actions.extract::<PyReadonlyArray2<'py, f32>>() {
            let a = a.as_array();
            (
                a.iter().map(|v| f64::from(*v)).collect::<Vec<f64>>(),
                a.shape().to_vec(),
            )
        } else if let Ok(a) = actions.extract::<PyReadonlyArray2<'py, f64>>() {
            let a = a.as_array();
            (a.iter().copied().collect(), a.shape().to_vec())
        } else {
            let rows: Vec<Vec<f64>> = actions.extract()?;
            let cols = rows.first().map_or(0, Vec::len);
            (rows.concat(), vec![rows.len(), cols])
        };
        let seeds = reset_seeds.unwrap_or_else(|| vec![None; n]);
        py.detach(|| self.advance_all(&flat, &shape, &seeds))?;
        let obs_len = self.shape.obs_len;
        let mut obs = Vec::with_capacity(n * obs_len);
        let (mut rew, mut term, mut trunc, mut t_s) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        let mut ended = Vec::new();
        for (i, r) in self.out.iter().enumerate() {
            obs.extend_from_slice(&r.obs);
            let reset = seeds.get(i).is_some_and(Option::is_some);
            rew.push(if reset { 0.0 } else { r.reward });
            term.push(r.terminated && !reset);
            trunc.push(r.truncated && !reset);
            t_s.push(r.t_s);
            if let (false, Some((kind, message, summary))) = (reset, &r.ended) {
                ended.push((i, kind.clone(), message.clone(), summary.clone()));
            }
        }
        let obs = Array2::from_shape_vec((n, obs_len), obs)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
            .into_pyarray(py);
        Ok((
            obs,
            PyArray1::from_vec(py, rew),
            PyArray1::from_vec(py, term),
            PyArray1::from_vec(py, trunc),
            PyArray1::from_vec(py, t_s),
            ended,
        ))
    }

    /// Ends the threads (the pool's workers leave once their tasks are done).
    fn close(&mut self) {
        self.pool = None;
    }
}
