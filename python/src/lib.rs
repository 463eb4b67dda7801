//! `agvlab._agvlab`: the Rust side of the Python package. The Python layer
//! (`python/agvlab/`) gives the documented API; these functions do the work with the
//! GIL released, and call back into Python only for a user's own blocks.

mod env;

use std::path::{Path, PathBuf};

use agvlab::control::{Command, ControlContext, Controller};
use agvlab::estimate::{Estimator, Measurement, Source};
use agvlab::model::DynamicModel;
use agvlab::sim::scenario::{ControllerChoice, Overrides, PlantChoice, Scenario, Setup};
use agvlab::sim::{self, Blocks, NoObserver, Observer, output, velocity};
use agvlab::spec::SpecError;
use agvlab::spec::overrides::Override;
use agvlab::telemetry::{self, RerunRecorder, Sink};
use nalgebra::{DMatrix, DVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

pyo3::create_exception!(
    _agvlab,
    SpecFailure,
    PyValueError,
    "A bad world, vehicle or sweep file or override: args (message, file, key, value, line)."
);
pyo3::create_exception!(
    _agvlab,
    InternalError,
    PyRuntimeError,
    "A bug in agvlab (a panic inside the run), never a property of the input."
);

/// A located file error as `SpecFailure(message, file, key, value, line)`.
fn spec_failure(e: &SpecError) -> PyErr {
    let message = e.to_string();
    match e {
        SpecError::Invalid {
            file,
            line,
            key,
            value,
            ..
        } => SpecFailure::new_err((
            message,
            file.display().to_string(),
            key.clone(),
            value.clone(),
            *line,
        )),
        SpecError::Io { file, .. } => SpecFailure::new_err((
            message,
            file.display().to_string(),
            String::new(),
            String::new(),
            None::<usize>,
        )),
        SpecError::NotFound { given, .. } => SpecFailure::new_err((
            message,
            given.display().to_string(),
            String::new(),
            String::new(),
            None::<usize>,
        )),
    }
}

fn scenario_error(e: &agvlab::sim::scenario::ScenarioError) -> PyErr {
    match e {
        agvlab::sim::scenario::ScenarioError::Spec(s) => spec_failure(s),
        other => SpecFailure::new_err((
            other.to_string(),
            String::new(),
            String::new(),
            String::new(),
            None::<usize>,
        )),
    }
}

fn cli_error(e: &agvlab::cli::CliError) -> PyErr {
    match e {
        agvlab::cli::CliError::Scenario(s) => scenario_error(s),
        agvlab::cli::CliError::Sweep(s) => match s.as_ref() {
            agvlab::sweep::SweepError::Spec(spec) => spec_failure(spec),
            other => PyRuntimeError::new_err(other.to_string()),
        },
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// A scenario as loaded: the files, the overrides, the choices (validated at load).
#[pyclass(module = "agvlab._agvlab", name = "Scenario", frozen)]
#[derive(Clone)]
struct PyScenario {
    world: PathBuf,
    vehicle: Option<PathBuf>,
    overrides: Overrides,
    loaded: Scenario,
}

fn overrides_of(list: Vec<(String, String)>) -> Vec<Override> {
    list.into_iter()
        .map(|(key, value)| Override { key, value })
        .collect()
}

impl PyScenario {
    /// The scenario with the run's choices, loaded again from the files like the CLI.
    fn with_choices(
        &self,
        controller: &str,
        estimator: &str,
        plant: PlantChoice,
        seed: Option<u64>,
    ) -> PyResult<Scenario> {
        let c = agvlab::cli::parse_controller(controller).map_err(PyValueError::new_err)?;
        let e = agvlab::cli::parse_estimator(estimator).map_err(PyValueError::new_err)?;
        let mut s = Scenario::load_with(
            &self.world,
            self.vehicle.as_deref(),
            c.choice,
            e.choice,
            plant,
            seed,
            &self.overrides,
        )
        .map_err(|e| scenario_error(&e))?;
        s.run.controller_exec = c.exec;
        s.run.estimator_exec = e.exec;
        Ok(s)
    }
}

#[pymethods]
impl PyScenario {
    /// The world's name.
    #[getter]
    fn world_name(&self) -> String {
        self.loaded.world.world.name.clone()
    }
    /// The vehicle's name.
    #[getter]
    fn vehicle_name(&self) -> String {
        self.loaded.vehicle.vehicle.name.clone()
    }
    /// `car`, `ws4` or `truck_trailer`.
    #[getter]
    fn vehicle_kind(&self) -> &'static str {
        self.loaded.vehicle.vehicle.kind.as_str()
    }
    /// The world file.
    #[getter]
    fn world_file(&self) -> String {
        self.loaded.world_file.clone()
    }
    /// The vehicle file.
    #[getter]
    fn vehicle_file(&self) -> String {
        self.loaded.vehicle_file.clone()
    }
    /// Simulated duration, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.loaded.world.world.duration_s
    }
    /// Control rate, Hz.
    #[getter]
    fn control_hz(&self) -> f64 {
        self.loaded.world.rates.control_hz
    }
    /// The seed of the world file.
    #[getter]
    fn seed(&self) -> u64 {
        self.loaded.run.seed
    }
    /// Whether the world gives velocity setpoints (§8.5; flatness runs there).
    #[getter]
    fn velocity_setpoints(&self) -> bool {
        self.loaded.world.reference.path == agvlab::spec::world::PathKind::Velocity
    }
    /// Design state names (the path loop's design model).
    #[getter]
    fn state_names(&self) -> Vec<String> {
        let setup = Setup::new(&self.loaded);
        setup
            .design
            .state_names()
            .iter()
            .map(|s| (*s).to_owned())
            .collect()
    }
    /// Input names.
    #[getter]
    fn input_names(&self) -> Vec<String> {
        let setup = Setup::new(&self.loaded);
        setup
            .design
            .input_names()
            .iter()
            .map(|s| (*s).to_owned())
            .collect()
    }
    /// This scenario with the run's choices (validated like `agvlab run`'s options).
    #[pyo3(signature = (controller="hinf", estimator="hinf-kf", plant="rapier", seed=None))]
    fn with_run(
        &self,
        controller: &str,
        estimator: &str,
        plant: &str,
        seed: Option<u64>,
    ) -> PyResult<Self> {
        let loaded = self.with_choices(controller, estimator, plant_choice(plant)?, seed)?;
        Ok(Self {
            loaded,
            ..self.clone()
        })
    }

    /// The scenario as `scenario.resolved.toml` writes it.
    fn resolved_toml(&self) -> PyResult<String> {
        toml::to_string(&self.loaded).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
}

fn plant_choice(plant: &str) -> PyResult<PlantChoice> {
    match plant {
        "rapier" => Ok(PlantChoice::Rapier),
        "model" => Ok(PlantChoice::Model),
        other => Err(PyValueError::new_err(format!(
            "unknown plant {other:?} (rapier, model)"
        ))),
    }
}

/// Loads and validates a world (and vehicle) with overrides.
#[pyfunction]
#[pyo3(signature = (world, vehicle=None, world_overrides=Vec::new(), vehicle_overrides=Vec::new()))]
fn load(
    py: Python<'_>,
    world: PathBuf,
    vehicle: Option<PathBuf>,
    world_overrides: Vec<(String, String)>,
    vehicle_overrides: Vec<(String, String)>,
) -> PyResult<PyScenario> {
    let overrides = Overrides {
        world: overrides_of(world_overrides),
        vehicle: overrides_of(vehicle_overrides),
    };
    let loaded = py
        .detach(|| {
            Scenario::load_with(
                &world,
                vehicle.as_deref(),
                ControllerChoice::Hinf,
                agvlab::sim::scenario::EstimatorChoice::HinfKf,
                PlantChoice::Rapier,
                None,
                &overrides,
            )
        })
        .map_err(|e| scenario_error(&e))?;
    Ok(PyScenario {
        world,
        vehicle,
        overrides,
        loaded,
    })
}

/// The message of a Python exception with its traceback.
fn traceback(py: Python<'_>, e: &PyErr) -> String {
    let tb = e
        .traceback(py)
        .and_then(|t| t.format().ok())
        .unwrap_or_default();
    let kind = e
        .get_type(py)
        .name()
        .map_or_else(|_| "Exception".to_owned(), |n| n.to_string());
    format!("{tb}{kind}: {}", e.value(py))
}

fn numbers(v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(a) = v.extract::<PyReadonlyArray1<'_, f64>>() {
        return Ok(a.as_array().iter().copied().collect());
    }
    v.extract::<Vec<f64>>()
}

/// A Python object with `step(t, x_hat, x_d, u_d) -> u` (or `(u, {name: value})`),
/// and optionally `reset()`, `set_applied_input(u)`, `diagnostic_names`, `name`.
struct PyController {
    obj: Py<PyAny>,
    name: String,
    diagnostic_names: Vec<String>,
    set_applied: bool,
    nu: usize,
    failure: Option<String>,
    last_u: DVector<f64>,
}

fn object_name(py: Python<'_>, obj: &Py<PyAny>) -> String {
    let b = obj.bind(py);
    b.getattr("name")
        .ok()
        .and_then(|n| n.extract::<String>().ok())
        .or_else(|| {
            b.get_type()
                .name()
                .ok()
                .and_then(|n| n.extract::<String>().ok())
        })
        .unwrap_or_else(|| "python".to_owned())
}

impl PyController {
    fn new(py: Python<'_>, obj: Py<PyAny>, nu: usize) -> PyResult<Self> {
        let b = obj.bind(py);
        if !b.hasattr("step")? {
            return Err(PyValueError::new_err(
                "a controller object needs a step(t, x_hat, x_d, u_d) method",
            ));
        }
        if b.hasattr("reset")? {
            b.call_method0("reset")?;
        }
        let diagnostic_names = match b.getattr("diagnostic_names") {
            Ok(n) if !n.is_none() => n.extract::<Vec<String>>().map_err(|_| {
                PyValueError::new_err("controller.diagnostic_names must be a list of strings")
            })?,
            _ => Vec::new(),
        };
        Ok(Self {
            name: object_name(py, &obj),
            set_applied: b.hasattr("set_applied_input")?,
            obj,
            diagnostic_names,
            nu,
            failure: None,
            last_u: DVector::zeros(nu),
        })
    }

    fn call(&self, py: Python<'_>, c: &ControlContext<'_>) -> Result<(Vec<f64>, Vec<f64>), String> {
        let arr = |v: &DVector<f64>| PyArray1::from_slice(py, v.as_slice());
        let out = self
            .obj
            .bind(py)
            .call_method1("step", (c.t_s, arr(c.x_hat), arr(c.x_d), arr(c.u_d)))
            .map_err(|e| format!("raised\n{}", traceback(py, &e)))?;
        let (u, diag) = match out.cast::<PyTuple>() {
            Ok(t) if t.len() == 2 && t.get_item(1).is_ok_and(|d| d.is_instance_of::<PyDict>()) => {
                let u = t.get_item(0).map_err(|e| e.to_string())?;
                let d = t.get_item(1).map_err(|e| e.to_string())?;
                (u, Some(d))
            }
            _ => (out, None),
        };
        let u = numbers(&u).map_err(|_| {
            format!(
                "returned {}, not {} numbers",
                u.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string()),
                self.nu
            )
        })?;
        if u.len() != self.nu {
            return Err(format!("returned {} inputs, not {}", u.len(), self.nu));
        }
        if let Some(i) = u.iter().position(|v| !v.is_finite()) {
            return Err(format!("returned a non-finite input u[{i}] = {}", u[i]));
        }
        let mut values = vec![f64::NAN; self.diagnostic_names.len()];
        if let Some(d) = diag {
            let d = d.cast::<PyDict>().map_err(|e| e.to_string())?;
            for (i, n) in self.diagnostic_names.iter().enumerate() {
                if let Ok(Some(v)) = d.get_item(n) {
                    values[i] = v.extract::<f64>().unwrap_or(f64::NAN);
                }
            }
        }
        Ok((u, values))
    }
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }
    fn step(&mut self, c: &ControlContext<'_>) -> Command {
        if self.failure.is_none() {
            let started = std::time::Instant::now();
            match Python::attach(|py| self.call(py, c)) {
                Ok((u, diagnostics)) => {
                    return Command {
                        solve_time_s: Some(started.elapsed().as_secs_f64()),
                        ..Command::new(DVector::from_vec(u)).with_diagnostics(diagnostics)
                    };
                }
                Err(e) => {
                    self.failure = Some(format!(
                        "`{}.step` at step {} (t = {} s) {e}",
                        self.name, c.k, c.t_s
                    ));
                }
            }
        }
        Command {
            failure: self.failure.clone(),
            ..Command::new(self.last_u.clone())
                .with_diagnostics(vec![f64::NAN; self.diagnostic_names.len()])
        }
    }
    fn set_applied_input(&mut self, u: &DVector<f64>) {
        self.last_u.clone_from(u);
        if self.set_applied && self.failure.is_none() {
            let name = self.name.clone();
            if let Err(e) = Python::attach(|py| {
                self.obj
                    .bind(py)
                    .call_method1(
                        "set_applied_input",
                        (PyArray1::from_slice(py, u.as_slice()),),
                    )
                    .map(|_| ())
                    .map_err(|e| traceback(py, &e))
            }) {
                self.failure = Some(format!("`{name}.set_applied_input` raised\n{e}"));
            }
        }
    }
    fn diagnostic_names(&self) -> Vec<String> {
        self.diagnostic_names.clone()
    }
}

/// A Python object with `correct(measurements)`, `predict(u, dt)` and `estimate()`,
/// optionally `reset(x0)`, `covariance()`, `name`.
struct PyEstimator {
    obj: Py<PyAny>,
    name: String,
    has_covariance: bool,
    x: DVector<f64>,
    p: Option<DMatrix<f64>>,
    failure: Option<String>,
    k: usize,
}

impl PyEstimator {
    fn new(py: Python<'_>, obj: Py<PyAny>, nx: usize) -> PyResult<Self> {
        let b = obj.bind(py);
        for m in ["correct", "predict", "estimate"] {
            if !b.hasattr(m)? {
                return Err(PyValueError::new_err(format!(
                    "an estimator object needs correct(measurements), predict(u, dt) and estimate(): no {m}"
                )));
            }
        }
        Ok(Self {
            name: object_name(py, &obj),
            has_covariance: b.hasattr("covariance")?,
            obj,
            x: DVector::zeros(nx),
            p: None,
            failure: None,
            k: 0,
        })
    }

    fn read(&mut self, py: Python<'_>) -> Result<(), String> {
        let b = self.obj.bind(py);
        let x = b
            .call_method0("estimate")
            .map_err(|e| format!("`{}.estimate` raised\n{}", self.name, traceback(py, &e)))?;
        let x =
            numbers(&x).map_err(|_| format!("`{}.estimate` did not return numbers", self.name))?;
        if x.len() != self.x.len() {
            return Err(format!(
                "`{}.estimate` returned {} states, not {}",
                self.name,
                x.len(),
                self.x.len()
            ));
        }
        self.x = DVector::from_vec(x);
        if self.has_covariance {
            let p = b
                .call_method0("covariance")
                .map_err(|e| format!("`{}.covariance` raised\n{}", self.name, traceback(py, &e)))?;
            self.p = if p.is_none() {
                None
            } else {
                let n = self.x.len();
                let a = p.extract::<PyReadonlyArray2<'_, f64>>().map_err(|_| {
                    format!(
                        "`{}.covariance` returned no float64 {n}×{n} array",
                        self.name
                    )
                })?;
                let a = a.as_array();
                if a.shape() != [n, n] {
                    return Err(format!(
                        "`{}.covariance` has shape {:?}, not ({n}, {n})",
                        self.name,
                        a.shape()
                    ));
                }
                Some(DMatrix::from_fn(n, n, |i, j| a[[i, j]]))
            };
        }
        Ok(())
    }

    fn fail(&mut self, e: String) {
        if self.failure.is_none() {
            self.failure = Some(format!("at step {}: {e}", self.k));
        }
    }
}

impl Estimator for PyEstimator {
    fn name(&self) -> &str {
        &self.name
    }
    fn start(&mut self, x0: &DVector<f64>) {
        self.x.clone_from(x0);
        let r = Python::attach(|py| {
            let b = self.obj.bind(py);
            if b.hasattr("reset").unwrap_or(false) {
                b.call_method1("reset", (PyArray1::from_slice(py, x0.as_slice()),))
                    .map_err(|e| format!("`{}.reset` raised\n{}", self.name, traceback(py, &e)))?;
            }
            self.read(py)
        });
        if let Err(e) = r {
            self.fail(e);
        }
    }
    fn correct(&mut self, measurements: &[Measurement<'_>]) {
        if self.failure.is_some() {
            return;
        }
        let r = Python::attach(|py| {
            let list = PyList::empty(py);
            for m in measurements {
                let d = PyDict::new(py);
                let kind = match m.source {
                    Source::Sensor(k) => k.as_str(),
                    Source::FullState => "full_state",
                };
                let n = m.covariance.nrows();
                let cov = Array2::from_shape_fn((n, n), |(i, j)| m.covariance[(i, j)]);
                let set = |k: &str, v: Bound<'_, PyAny>| d.set_item(k, v);
                set(
                    "name",
                    m.name
                        .into_pyobject(py)
                        .map_err(|e| e.to_string())?
                        .into_any(),
                )
                .map_err(|e| e.to_string())?;
                set(
                    "kind",
                    kind.into_pyobject(py)
                        .map_err(|e| e.to_string())?
                        .into_any(),
                )
                .map_err(|e| e.to_string())?;
                set("y", PyArray1::from_slice(py, m.y.as_slice()).into_any())
                    .map_err(|e| e.to_string())?;
                set("covariance", cov.into_pyarray(py).into_any()).map_err(|e| e.to_string())?;
                list.append(d).map_err(|e| e.to_string())?;
            }
            self.obj
                .bind(py)
                .call_method1("correct", (list,))
                .map_err(|e| format!("`{}.correct` raised\n{}", self.name, traceback(py, &e)))?;
            self.read(py)
        });
        if let Err(e) = r {
            self.fail(e);
        }
    }
    fn predict(&mut self, u: &DVector<f64>, dt_s: f64) {
        self.k += 1;
        if self.failure.is_some() {
            return;
        }
        let r = Python::attach(|py| {
            self.obj
                .bind(py)
                .call_method1("predict", (PyArray1::from_slice(py, u.as_slice()), dt_s))
                .map(|_| ())
                .map_err(|e| format!("`{}.predict` raised\n{}", self.name, traceback(py, &e)))
        });
        if let Err(e) = r {
            self.fail(e);
        }
    }
    fn estimate(&self) -> &DVector<f64> {
        &self.x
    }
    fn covariance(&self) -> Option<&DMatrix<f64>> {
        self.p.as_ref()
    }
    fn failure(&self) -> Option<String> {
        self.failure.clone()
    }
}

/// `(summary JSON, column names, rows × columns array, outcome kind)`.
type Ran = (String, Vec<String>, Vec<f64>, usize, String);

/// Parses our own `series.csv` text back into columns (shortest round-trip digits:
/// the numbers are the file's, bit for bit).
fn columns(csv: &str) -> (Vec<String>, Vec<f64>, usize) {
    let mut lines = csv.lines();
    let names: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_owned)
        .collect();
    let mut data = Vec::new();
    let mut rows = 0;
    for l in lines {
        data.extend(l.split(',').map(|v| v.parse::<f64>().unwrap_or(f64::NAN)));
        rows += 1;
    }
    (names, data, rows)
}

/// Runs `scenario` (already with its choices), with Python blocks if given, writing
/// the run directory `out` and the recording `rerun_save` if given.
fn run_inner(
    scenario: &Scenario,
    controller: Option<Py<PyAny>>,
    estimator: Option<Py<PyAny>>,
    out: Option<&Path>,
    rerun_save: Option<&Path>,
) -> Result<Ran, String> {
    let setup_velocity = scenario.run.controller == ControllerChoice::Flatness;
    let name = out.and_then(|d| d.file_name()).map_or_else(
        || scenario.world.world.name.clone(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mut recorder = match rerun_save {
        Some(p) => {
            let rec =
                telemetry::open(&Sink::Save(p.to_owned()), &name).map_err(|e| e.to_string())?;
            Some(RerunRecorder::new(rec, scenario, 30.0).map_err(|e| e.to_string())?)
        }
        None => None,
    };
    let observer: &mut dyn Observer = match recorder.as_mut() {
        Some(r) => r,
        None => &mut NoObserver,
    };
    let setup = if setup_velocity {
        Setup::velocity(scenario).map_err(|e| e.to_string())?
    } else {
        Setup::new(scenario)
    };
    let mut blocks = Blocks::of(scenario, &setup).map_err(|e| e.to_string())?;
    Python::attach(|py| -> PyResult<()> {
        if let Some(c) = controller {
            blocks.controller = Box::new(PyController::new(py, c, setup.design.nu())?);
        }
        if let Some(e) = estimator {
            blocks.estimator = Box::new(PyEstimator::new(py, e, setup.design.nx())?);
        }
        Ok(())
    })
    .map_err(|e| Python::attach(|py| traceback(py, &e)))?;
    if setup_velocity {
        let r = velocity::run_blocks(scenario, blocks, observer).map_err(|e| e.to_string())?;
        if let Some(dir) = out {
            velocity::write(dir, scenario, &r).map_err(|e| e.to_string())?;
        }
        if let Some(rec) = recorder {
            rec.finish_velocity(&r).map_err(|e| e.to_string())?;
        }
        let (names, data, rows) = columns(&velocity::series_csv(&r));
        let json = serde_json::to_string_pretty(&r.summary).map_err(|e| e.to_string())?;
        Ok((json, names, data, rows, r.summary.outcome.kind().to_owned()))
    } else {
        let r = sim::run_blocks(scenario, blocks, observer);
        if let Some(dir) = out {
            output::write_run(dir, scenario, &r).map_err(|e| e.to_string())?;
        }
        if let Some(rec) = recorder {
            rec.finish(&r).map_err(|e| e.to_string())?;
        }
        let (names, data, rows) = columns(&output::series_csv(&r));
        let json = serde_json::to_string_pretty(&r.summary).map_err(|e| e.to_string())?;
        Ok((json, names, data, rows, r.summary.outcome.kind().to_owned()))
    }
}

/// `(summary JSON, column names, rows × columns, outcome kind)`.
type RunOut<'py> = (String, Vec<String>, Bound<'py, PyArray2<f64>>, String);

/// `(A, B)`.
type Ab<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Runs a scenario; returns `(summary_json, names, data (rows × columns), outcome)`.
#[pyfunction]
#[pyo3(signature = (scenario, controller="hinf", estimator="hinf-kf", controller_obj=None, estimator_obj=None, plant="rapier", seed=None, out=None, rerun_save=None, compensate=true, exec_timeout_s=10.0))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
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
        agvlab::sim::guard::catch(|| {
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
                let _ = output::write_internal_error(dir, &s, &caught);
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
fn linearize<'py>(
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
fn cli(py: Python<'_>, args: Vec<String>) -> PyResult<String> {
    use clap::Parser as _;
    let cli = agvlab::cli::Cli::try_parse_from(std::iter::once("agvlab".to_owned()).chain(args))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.detach(|| agvlab::sim::guard::catch(|| agvlab::cli::run(&cli)))
        .map_err(|c| InternalError::new_err(c.report()))?
        .map_err(|e| cli_error(&e))
}

/// Seconds per call of `controller.step` from Rust (the GIL taken for each call, as in
/// the loop), over `n` calls with a car-sized state.
#[pyfunction]
fn bench_controller_calls(py: Python<'_>, controller: Py<PyAny>, n: usize) -> PyResult<f64> {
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

#[pymodule]
fn _agvlab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<env::EnvPool>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add_function(wrap_pyfunction!(bench_controller_calls, m)?)?;
    m.add("SpecFailure", m.py().get_type::<SpecFailure>())?;
    m.add("InternalError", m.py().get_type::<InternalError>())?;
    // The checkout this module was built from: its worlds/ and vehicles/ resolve names
    // when the working directory has none.
    m.add("SOURCE_ROOT", concat!(env!("CARGO_MANIFEST_DIR"), "/.."))?;
    Ok(())
}
