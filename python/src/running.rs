//! Running: `run` (one scenario, its series as columns), `linearize`, the CLI's
//! commands (`cli`), and the cost of a Python call (`bench_controller_calls`).

use std::path::{Path, PathBuf};

use crate::blocks::{PyController, PyEstimator, traceback};
use crate::errors::{InternalError, cli_error};
use crate::scenario::{PyScenario, plant_choice};
use agvlab::control::{ControlContext, Controller};
use agvlab::model::DynamicModel;
use agvlab::sim::setup::{Scenario, Setup};
use agvlab::sim::{self, Columns};
use agvlab::telemetry::Sink;
use nalgebra::{DMatrix, DVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// `(summary JSON, column names, rows × columns array, outcome kind)`.
type Ran = (String, Vec<String>, Vec<f64>, usize, String);

/// Runs `scenario` (already with its choices), with Python blocks if given, writing
/// the run directory `out` and the recording `rerun_save` if given.
pub(crate) fn run_inner(
    scenario: &Scenario,
    controller: Option<Py<PyAny>>,
    estimator: Option<Py<PyAny>>,
    out: Option<&Path>,
    rerun_save: Option<&Path>,
) -> Result<Ran, String> {
    let setup = Setup::of(scenario).map_err(|e| e.to_string())?;
    let (controller, estimator) = Python::attach(|py| -> PyResult<_> {
        let c = controller
            .map(|c| PyController::new(py, c, setup.design.nu()))
            .transpose()?;
        let e = estimator
            .map(|e| PyEstimator::new(py, e, setup.design.nx()))
            .transpose()?;
        Ok((c, e))
    })
    .map_err(|e| Python::attach(|py| traceback(py, &e)))?;
    let mut run = sim::Run::new(scenario);
    if let Some(c) = controller {
        run = run.controller(Box::new(c));
    }
    if let Some(e) = estimator {
        run = run.estimator(Box::new(e));
    }
    if let Some(dir) = out {
        run = run.out(dir);
    }
    if let Some(p) = rerun_save {
        run = run.rerun(sim::Rerun {
            sink: Sink::Save(p.to_owned()),
            poses_hz: 30.0,
            name: None,
        });
    }
    let r = run.go().map_err(|e| e.to_string())?;
    let Columns { names, data, rows } = r.columns();
    let json = serde_json::to_string_pretty(&r.summary).map_err(|e| e.to_string())?;
    Ok((
        json,
        names,
        data,
        rows,
        r.summary.outcome().kind().to_owned(),
    ))
}

/// `(summary JSON, column names, rows × columns, outcome kind)`.
pub(crate) type RunOut<'py> = (String, Vec<String>, Bound<'py, PyArray2<f64>>, String);

/// `(A, B)`.
pub(crate) type Ab<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Runs a scenario; returns `(summary_json, names, data (rows × columns), outcome)`.
#[pyfunction]
#[pyo3(signature = (scenario, controller="hinf", estimator="hinf-kf", controller_obj=None, estimator_obj=None, plant="rapier", seed=None, out=None, rerun_save=None, compensate=true, exec_timeout_s=10.0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    controller: &str,
    estimator: &str,
    controller_obj: Option<Py<PyAny>>,
    estimator_obj: Option<Py<PyAny>>,
    plant: &str,
    seed: Option<u64>,
    out: Option<PathBuf>,
    rerun_save: Option<PathBuf>,
    compensate: bool,
    exec_timeout_s: f64,
) -> PyResult<RunOut<'py>> {
    let plant = plant_choice(plant)?;
    let mut s = scenario.with_choices(controller, estimator, plant, seed)?;
    s.run.compensate = compensate;
    s.run.exec_timeout_s = exec_timeout_s;
    let ran = py.detach(|| {
        agvlab::sim::closed_loop::guard::catch(|| {
            run_inner(
                &s,
                controller_obj,
                estimator_obj,
                out.as_deref(),
                rerun_save.as_deref(),
            )
        })
    });
    let (json, names, data, rows, outcome) = match ran {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => return Err(PyValueError::new_err(e)),
        Err(caught) => {
            if let Some(dir) = &out {
                let _ = sim::report::output::write_internal_error(dir, &s, &caught);
            }
            return Err(InternalError::new_err(caught.report()));
        }
    };
    let cols = names.len().max(1);
    let array = Array2::from_shape_vec((rows, cols), data)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        .into_pyarray(py);
    Ok((json, names, array, outcome))
}

/// `A = ∂f/∂x`, `B = ∂f/∂u` of the scenario's design model at `(x, u)` (default: the
/// reference's first sample).
#[pyfunction]
#[pyo3(signature = (scenario, x=None, u=None))]
pub(crate) fn linearize<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    x: Option<PyReadonlyArray1<'py, f64>>,
    u: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Ab<'py>> {
    let setup = Setup::new(&scenario.loaded);
    let (x0, u0) = setup.reference.at(0);
    let vec = |a: Option<PyReadonlyArray1<'py, f64>>, d: &DVector<f64>, what: &str| {
        a.map_or_else(
            || Ok(d.clone()),
            |a| {
                let v: Vec<f64> = a.as_array().iter().copied().collect();
                if v.len() == d.len() {
                    Ok(DVector::from_vec(v))
                } else {
                    Err(PyValueError::new_err(format!(
                        "{what} has {} entries, the design model {}",
                        v.len(),
                        d.len()
                    )))
                }
            },
        )
    };
    let (x, u) = (vec(x, x0, "x")?, vec(u, u0, "u")?);
    let (a, b) = setup.design.ab(&x, &u);
    let m = |m: &DMatrix<f64>| {
        Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
    };
    Ok((m(&a), m(&b)))
}

/// Runs `agvlab ARGS…` (the CLI's sweep, reproduce, …) and returns what it prints.
#[pyfunction]
pub(crate) fn cli(py: Python<'_>, args: Vec<String>) -> PyResult<String> {
    use clap::Parser as _;
    let cli = agvlab::cli::Cli::try_parse_from(std::iter::once("agvlab".to_owned()).chain(args))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.detach(|| agvlab::sim::closed_loop::guard::catch(|| agvlab::cli::run(&cli)))
        .map_err(|c| InternalError::new_err(c.report()))?
        .map_err(|e| cli_error(&e))
}

/// Seconds per call of `controller.step` from Rust (the GIL taken for each call, as in
/// the loop), over `n` calls with a car-sized state.
#[pyfunction]
pub(crate) fn bench_controller_calls(
    py: Python<'_>,
    controller: Py<PyAny>,
    n: usize,
) -> PyResult<f64> {
    let mut c = PyController::new(py, controller, 2)?;
    let x = DVector::from_column_slice(&[1.0, 0.1, 10.0, 0.0, 0.01, 0.0]);
    let u = DVector::from_column_slice(&[100.0, 0.0]);
    let reference = agvlab::reference::Reference {
        x: vec![x.clone()],
        u: vec![u.clone()],
        dt_s: 0.01,
    };
    let elapsed = py.detach(|| {
        let started = std::time::Instant::now();
        for k in 0..n {
            #[allow(clippy::cast_precision_loss)]
            let cmd = c.step(&ControlContext {
                t_s: k as f64 * 0.01,
                k,
                dt_s: 0.01,
                x_hat: &x,
                covariance: None,
                x_d: &x,
                u_d: &u,
                reference: &reference,
                disturbance: None,
            });
            if cmd.failure.is_some() {
                return Err(cmd.failure.unwrap_or_default());
            }
        }
        Ok(started.elapsed().as_secs_f64())
    });
    #[allow(clippy::cast_precision_loss)]
    elapsed
        .map(|s| s / n.max(1) as f64)
        .map_err(PyRuntimeError::new_err)
}
