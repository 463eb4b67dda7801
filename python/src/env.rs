//! The environments' engine: N runs stepped from outside ([`agvlab::sim::Stepper`]),
//! each on its own Rust thread, stepped together with the GIL released. The Python
//! layer (`agvlab.gym`) gives them Gymnasium's interfaces.

use std::sync::Mutex;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;

use agvlab::math::angle::state_difference;
use agvlab::model::DynamicModel;
use agvlab::sim::Stepper;
use agvlab::sim::scenario::{Scenario, Setup};
use agvlab::spec::vehicle::VehicleKind;
use nalgebra::DVector;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// The reward's weights: `r = −dt (w_position (e_X² + e_Y²) + w_heading e_ψ² +
/// w_effort ‖a‖²)` with `e` the truth's tracking error after the step and `a` the
/// action in [−1, 1].
#[derive(Debug, Clone, Copy)]
struct Weights {
    position: f64,
    heading: f64,
    effort: f64,
}

/// What one environment reports after a reset or a step.
#[derive(Debug, Clone, Default)]
struct Report {
    obs: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    t_s: f64,
    outcome: String,
    message: String,
    summary: Option<String>,
}

enum Job {
    Reset(u64),
    Step(Vec<f64>),
}

/// One environment's thread: it owns its run.
struct Worker {
    jobs: Sender<Job>,
    reports: Mutex<Receiver<Result<Report, String>>>,
    handle: Option<JoinHandle<()>>,
}

/// The fixed shape of every environment of a pool.
#[derive(Debug, Clone)]
struct Layout {
    nx: usize,
    nu: usize,
    angles: Vec<usize>,
    pose: [usize; 3],
    preview: Vec<usize>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    dt: f64,
    weights: Weights,
}

impl Layout {
    fn obs_len(&self) -> usize {
        self.nx * (2 + self.preview.len())
    }

    /// `[x̂ − x_d (angles wrapped), x̂, x_d(k + j) − x_d(k) for each preview offset j]`.
    fn observe(&self, s: &Stepper) -> (Vec<f64>, f64) {
        let Some(st) = s.state() else {
            return (vec![0.0; self.obs_len()], 0.0);
        };
        let mut obs = Vec::with_capacity(self.obs_len());
        obs.extend(state_difference(st.x_hat, st.x_d, &self.angles).iter());
        obs.extend(st.x_hat.iter());
        for j in &self.preview {
            let (ahead, _) = st.reference.at(st.k + j);
            obs.extend((ahead - st.x_d).iter());
        }
        let e = st.error;
        let cost = self.weights.position * (e[self.pose[0]].powi(2) + e[self.pose[1]].powi(2))
            + self.weights.heading * e[self.pose[2]].powi(2);
        (obs, cost)
    }

    fn input(&self, a: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            self.nu,
            a.iter().enumerate().map(|(i, v)| {
                let (lo, hi) = (self.lower[i], self.upper[i]);
                0.5 * (lo + hi) + 0.5 * (hi - lo) * v.clamp(-1.0, 1.0)
            }),
        )
    }
}

fn work(
    scenario: Scenario,
    layout: Layout,
    jobs: Receiver<Job>,
    reports: Sender<Result<Report, String>>,
) {
    let mut run: Option<Stepper> = None;
    for job in jobs {
        let report = match job {
            Job::Reset(seed) => {
                let mut s = scenario.clone();
                s.run.seed = seed;
                Stepper::new(&s).map_err(|e| e.to_string()).map(|stepper| {
                    let (obs, _) = layout.observe(&stepper);
                    let t_s = stepper.state().map_or(0.0, |st| st.t_s);
                    run = Some(stepper);
                    Report {
                        obs,
                        t_s,
                        ..Report::default()
                    }
                })
            }
            Job::Step(a) => match run.as_mut() {
                None => Err("step before reset".to_owned()),
                Some(stepper) => {
                    let ended = stepper.step(&layout.input(&a)).cloned();
                    let (obs, cost) = layout.observe(stepper);
                    let effort: f64 = a.iter().map(|v| v * v).sum();
                    let mut r = Report {
                        obs,
                        reward: -layout.dt * (cost + layout.weights.effort * effort),
                        t_s: stepper.state().map_or(f64::NAN, |st| st.t_s),
                        ..Report::default()
                    };
                    if let Some(o) = ended {
                        r.outcome = o.kind().to_owned();
                        r.truncated = matches!(o, agvlab::sim::Outcome::Completed);
                        r.terminated = !r.truncated;
                        r.message = match &o {
                            agvlab::sim::Outcome::ControllerFailed { message, .. }
                            | agvlab::sim::Outcome::EstimatorFailed { message, .. }
                            | agvlab::sim::Outcome::InternalError { message, .. } => {
                                message.clone()
                            }
                            _ => String::new(),
                        };
                        if let Some(done) = run.take() {
                            let result = done.finish();
                            r.t_s = result.summary.sim_s();
                            r.summary = serde_json::to_string(&result.summary).ok();
                        }
                    }
                    Ok(r)
                }
            },
        };
        if reports.send(report).is_err() {
            return;
        }
    }
}

/// N environments on N threads.
#[pyclass(module = "agvlab._agvlab", name = "EnvPool")]
pub struct EnvPool {
    workers: Vec<Worker>,
    layout: Layout,
}

impl EnvPool {
    fn exchange(&self, jobs: Vec<Job>) -> Result<Vec<Report>, String> {
        for (w, j) in self.workers.iter().zip(jobs) {
            w.jobs
                .send(j)
                .map_err(|_| "an environment's thread has ended".to_owned())?;
        }
        self.workers
            .iter()
            .map(|w| {
                let rx = w
                    .reports
                    .lock()
                    .map_err(|_| "a poisoned environment".to_owned())?;
                rx.recv()
                    .map_err(|_| "an environment's thread has ended".to_owned())?
            })
            .collect()
    }
}

pub(crate) type Round<'py> = (
    Bound<'py, PyArray2<f64>>,
    Vec<f64>,
    Vec<bool>,
    Vec<bool>,
    Vec<(f64, String, String, Option<String>)>,
);

fn pack<'py>(py: Python<'py>, n: usize, len: usize, reports: Vec<Report>) -> PyResult<Round<'py>> {
    let mut obs = Vec::with_capacity(n * len);
    let (mut rew, mut term, mut trunc, mut info) = (vec![], vec![], vec![], vec![]);
    for r in reports {
        obs.extend(r.obs);
        rew.push(r.reward);
        term.push(r.terminated);
        trunc.push(r.truncated);
        info.push((r.t_s, r.outcome, r.message, r.summary));
    }
    let obs = Array2::from_shape_vec((n, len), obs)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        .into_pyarray(py);
    Ok((obs, rew, term, trunc, info))
}

#[pymethods]
impl EnvPool {
    /// `num_envs` runs of `scenario` (its estimator and plant), the reference preview
    /// `preview` control steps ahead, the reward's weights.
    #[new]
    #[pyo3(signature = (scenario, num_envs, preview, w_position, w_heading, w_effort))]
    fn new(
        scenario: &crate::scenario::PyScenario,
        num_envs: usize,
        preview: Vec<usize>,
        w_position: f64,
        w_heading: f64,
        w_effort: f64,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        let s = scenario.loaded.clone();
        let setup = Setup::new(&s);
        let limits = s.limits();
        let layout = Layout {
            nx: setup.design.nx(),
            nu: setup.design.nu(),
            angles: setup.design.angle_states().to_vec(),
            pose: match s.vehicle.vehicle.kind {
                VehicleKind::Car | VehicleKind::Ws4 => [0, 1, 4],
                VehicleKind::TruckTrailer => [0, 1, 2],
            },
            preview,
            lower: limits.lower.iter().copied().collect(),
            upper: limits.upper.iter().copied().collect(),
            dt: 1.0 / s.world.rates.control_hz,
            weights: Weights {
                position: w_position,
                heading: w_heading,
                effort: w_effort,
            },
        };
        let workers = (0..num_envs)
            .map(|i| {
                let (jobs, job_rx) = channel();
                let (report_tx, reports) = channel();
                let (s, l) = (s.clone(), layout.clone());
                let handle = std::thread::Builder::new()
                    .name(format!("agvlab-env-{i}"))
                    .spawn(move || work(s, l, job_rx, report_tx))
                    .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
                Ok(Worker {
                    jobs,
                    reports: Mutex::new(reports),
                    handle: Some(handle),
                })
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok(Self { workers, layout })
    }

    /// Observation length.
    #[getter]
    fn obs_len(&self) -> usize {
        self.layout.obs_len()
    }

    /// `(lower, upper)` input limits in the design model's input order.
    #[getter]
    fn limits(&self) -> (Vec<f64>, Vec<f64>) {
        (self.layout.lower.clone(), self.layout.upper.clone())
    }

    /// Resets the environments where `seeds[i]` is given (the run's seed), steps the
    /// others with `actions[i]` (`actions`: N × inputs in [−1, 1]); all in parallel
    /// with the GIL released. Returns `(obs, rewards, terminated, truncated, infos)`.
    fn round<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        seeds: Vec<Option<u64>>,
    ) -> PyResult<Round<'py>> {
        let n = self.workers.len();
        let a = actions.as_array();
        if a.shape() != [n, self.layout.nu] || seeds.len() != n {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, {}) and seeds {n} entries, got {:?} and {}",
                self.layout.nu,
                a.shape(),
                seeds.len()
            )));
        }
        let jobs: Vec<Job> = seeds
            .iter()
            .enumerate()
            .map(|(i, seed)| match seed {
                Some(s) => Job::Reset(*s),
                None => Job::Step(a.row(i).iter().copied().collect()),
            })
            .collect();
        let reports = py
            .detach(|| self.exchange(jobs))
            .map_err(PyRuntimeError::new_err)?;
        pack(py, n, self.layout.obs_len(), reports)
    }

    /// Ends the threads.
    fn close(&mut self) {
        for mut w in self.workers.drain(..) {
            drop(w.jobs);
            if let Some(h) = w.handle.take() {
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
