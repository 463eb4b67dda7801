//! Errors as Python exceptions: located file errors as `SpecFailure`, bugs as
//! `InternalError`, the CLI's errors by kind.

use agvlab::files::SpecError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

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
pub(crate) fn spec_failure(e: &SpecError) -> PyErr {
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

pub(crate) fn scenario_error(e: &agvlab::sim::setup::ScenarioError) -> PyErr {
    match e {
        agvlab::sim::setup::ScenarioError::Spec(s) => spec_failure(s),
        other => SpecFailure::new_err((
            other.to_string(),
            String::new(),
            String::new(),
            String::new(),
            None::<usize>,
        )),
    }
}

pub(crate) fn cli_error(e: &agvlab::cli::CliError) -> PyErr {
    match e {
        agvlab::cli::CliError::Scenario(s) => scenario_error(s),
        agvlab::cli::CliError::Sweep(s) => match s.as_ref() {
            agvlab::sweep::SweepError::Spec(spec) => spec_failure(spec),
            other => PyRuntimeError::new_err(other.to_string()),
        },
        other => PyRuntimeError::new_err(other.to_string()),
    }
}
