//! [`EnvPool`]: N runs stepped together — a chunk on the calling thread, the others on
//! worker threads that wait for a round by spinning briefly, then parking; the GIL is
//! released while they step.
//!
//! The pool is written here rather than taken from rayon: measured on 2 cores with
//! the reduced plant (car path 3), rayon's `in_place_scope` over the same chunks gave
//! 0.72× the steps a second of this pool with 2 environments on 2 threads (median of
//! five paired runs, 16.2k against 22.6k) and 0.78× with 8 (17.8k against 22.9k):
//! between two rounds the Python side takes tens of microseconds, long enough for
//! rayon's workers to fall asleep, and waking them costs about 36 µs a round, where
//! these workers spin for 20 000 iterations before they park.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use agvlab::sim::env::Env;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::env::{Report, Shape, advance, new_env, spec_of};

/// A worker's inbox and outbox for one round.
#[derive(Default)]
struct Io {
    actions: Vec<f64>,
    seeds: Vec<Option<u64>>,
    out: Vec<Report>,
    error: Option<String>,
}

/// What the calling thread and one worker share.
struct Slot {
    io: Mutex<Io>,
    /// The round asked for (`u64::MAX`: stop).
    go: AtomicU64,
    /// The round done.
    done: AtomicU64,
}

struct Worker {
    slot: Arc<Slot>,
    handle: Option<JoinHandle<()>>,
    /// How many environments this worker owns.
    count: usize,
}

/// Spin iterations before a waiting thread parks.
const SPINS: u32 = 20_000;

fn work(slot: &Slot, mut envs: Vec<Env>, nu: usize) {
    let mut seen = 0;
    loop {
        let mut spins = 0;
        loop {
            let g = slot.go.load(Ordering::Acquire);
            if g == u64::MAX {
                return;
            }
            if g > seen {
                seen = g;
                break;
            }
            if spins < SPINS {
                spins += 1;
                std::hint::spin_loop();
            } else {
                std::thread::park_timeout(std::time::Duration::from_millis(1));
            }
        }
        if let Ok(mut io) = slot.io.lock() {
            let io = &mut *io;
            io.out.resize_with(envs.len(), Report::default);
            io.error = None;
            for (i, env) in envs.iter_mut().enumerate() {
                let a = io.actions.get(i * nu..(i + 1) * nu).unwrap_or(&[]);
                let seed = io.seeds.get(i).copied().flatten();
                if let Err(e) = advance(env, seed, a, &mut io.out[i]) {
                    io.error = Some(e);
                }
            }
        }
        slot.done.store(seen, Ordering::Release);
    }
}

/// N environments: the first chunk on the calling thread, the others on worker threads.
#[pyclass(module = "agvlab._agvlab", name = "EnvPool")]
pub struct EnvPool {
    /// Behind a mutex only to be `Sync` as a pyclass must (reached without locking).
    local: Mutex<Vec<Env>>,
    n_local: usize,
    local_out: Vec<Report>,
    workers: Vec<Worker>,
    round: u64,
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

impl EnvPool {
    fn num_envs(&self) -> usize {
        self.n_local + self.workers.iter().map(|w| w.count).sum::<usize>()
    }

    /// Calls `f` with every environment's last report, in order (the workers' read
    /// under their locks, not copied).
    fn for_each_report(&self, mut f: impl FnMut(usize, &Report)) {
        let mut i = 0;
        for r in &self.local_out {
            f(i, r);
            i += 1;
        }
        for w in &self.workers {
            if let Ok(io) = w.slot.io.lock() {
                for r in &io.out {
                    f(i, r);
                    i += 1;
                }
            }
        }
    }

    /// One round: resets where `seeds[i]` is given, steps the others with row `i` of
    /// `actions` (row-major, `shape` = N × inputs); the workers in parallel with the
    /// calling thread.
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
        self.round += 1;
        // Hand the workers their chunks, then step the local one.
        let mut start = self.n_local;
        for w in &self.workers {
            if let Ok(mut io) = w.slot.io.lock() {
                io.actions.clear();
                io.actions
                    .extend_from_slice(&actions[start * nu..(start + w.count) * nu]);
                io.seeds.clear();
                io.seeds.extend_from_slice(&seeds[start..start + w.count]);
            }
            w.slot.go.store(self.round, Ordering::Release);
            if let Some(h) = &w.handle {
                h.thread().unpark();
            }
            start += w.count;
        }
        let mut error = None;
        let local = self
            .local
            .get_mut()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        for (i, env) in local.iter_mut().enumerate() {
            if let Err(e) = advance(
                env,
                seeds[i],
                &actions[i * nu..(i + 1) * nu],
                &mut self.local_out[i],
            ) {
                error = Some(e);
            }
        }
        for w in &self.workers {
            let mut spins = 0;
            while w.slot.done.load(Ordering::Acquire) < self.round {
                if spins < SPINS {
                    spins += 1;
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
                if w.handle.as_ref().is_some_and(JoinHandle::is_finished) {
                    return Err(PyRuntimeError::new_err("an environment's thread has ended"));
                }
            }
            if let Ok(io) = w.slot.io.lock()
                && let Some(e) = &io.error
            {
                error = Some(e.clone());
            }
        }
        match error {
            Some(e) => Err(PyRuntimeError::new_err(e)),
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
        // Made here (a bad scenario is this call's error), then moved to their threads.
        let mut envs = (0..num_envs)
            .map(|_| new_env(&scenario.loaded, spec.clone()))
            .collect::<PyResult<Vec<Env>>>()?;
        let shape = Shape::of(&envs[0]);
        let rest = envs.split_off(sizes[0]);
        let local = envs;
        let mut workers = Vec::new();
        let mut rest = rest.into_iter();
        for (t, &count) in sizes.iter().enumerate().skip(1) {
            let slot = Arc::new(Slot {
                io: Mutex::new(Io::default()),
                go: AtomicU64::new(0),
                done: AtomicU64::new(0),
            });
            let chunk: Vec<Env> = rest.by_ref().take(count).collect();
            let (shared, nu) = (slot.clone(), shape.nu);
            let handle = std::thread::Builder::new()
                .name(format!("agvlab-env-{t}"))
                .spawn(move || work(&shared, chunk, nu))
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            workers.push(Worker {
                slot,
                handle: Some(handle),
                count,
            });
        }
        Ok(Self {
            local_out: vec![Report::default(); local.len()],
            n_local: local.len(),
            local: Mutex::new(local),
            workers,
            round: 0,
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
        1 + self.workers.len()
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
        self.for_each_report(|i, r| {
            obs.extend_from_slice(&r.obs);
            let reset = seeds.get(i).is_some_and(Option::is_some);
            rew.push(if reset { 0.0 } else { r.reward });
            term.push(r.terminated && !reset);
            trunc.push(r.truncated && !reset);
            t_s.push(r.t_s);
            if let (false, Some((kind, message, summary))) = (reset, &r.ended) {
                ended.push((i, kind.clone(), message.clone(), summary.clone()));
            }
        });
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

    /// Ends the threads.
    fn close(&mut self) {
        for mut w in self.workers.drain(..) {
            w.slot.go.store(u64::MAX, Ordering::Release);
            if let Some(h) = w.handle.take() {
                h.thread().unpark();
                let _ = h.join();
            }
        }
    }
}

impl Drop for EnvPool {
    fn drop(&mut self) {
        self.close();
    }
}
