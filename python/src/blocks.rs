//! A user's Python objects as agvlab blocks: `PyController` and `PyEstimator` adapt
//! them to the `Controller` and `Estimator` traits.

use agvlab::control::{Command, ControlContext, Controller};
use agvlab::estimate::{Estimator, Measurement, Source};
use nalgebra::{DMatrix, DVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

/// The message of a Python exception with its traceback.
pub(crate) fn traceback(py: Python<'_>, e: &PyErr) -> String {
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

pub(crate) fn numbers(v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(a) = v.extract::<PyReadonlyArray1<'_, f64>>() {
        return Ok(a.as_array().iter().copied().collect());
    }
    v.extract::<Vec<f64>>()
}

/// A Python object with `step(t, x_hat, x_d, u_d) -> u` (or `(u, {name: value})`),
/// and optionally `reset()`, `set_applied_input(u)`, `diagnostic_names`, `name`.
pub(crate) struct PyController {
    obj: Py<PyAny>,
    name: String,
    diagnostic_names: Vec<String>,
    set_applied: bool,
    nu: usize,
    failure: Option<String>,
    last_u: DVector<f64>,
}

pub(crate) fn object_name(py: Python<'_>, obj: &Py<PyAny>) -> String {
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
    pub(crate) fn new(py: Python<'_>, obj: Py<PyAny>, nu: usize) -> PyResult<Self> {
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
pub(crate) struct PyEstimator {
    obj: Py<PyAny>,
    name: String,
    has_covariance: bool,
    x: DVector<f64>,
    p: Option<DMatrix<f64>>,
    failure: Option<String>,
    k: usize,
}

impl PyEstimator {
    pub(crate) fn new(py: Python<'_>, obj: Py<PyAny>, nx: usize) -> PyResult<Self> {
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
                    let shape: Vec<String> = a.shape().iter().map(usize::to_string).collect();
                    return Err(format!(
                        "`{}.covariance` returned a {} array, not {n}×{n}",
                        self.name,
                        shape.join("×")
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
                set(
                    "t_valid_s",
                    m.t_valid_s
                        .into_pyobject(py)
                        .map_err(|e| e.to_string())?
                        .into_any(),
                )
                .map_err(|e| e.to_string())?;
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
