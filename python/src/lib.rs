//! `agvlab._agvlab`: the Rust side of the Python package. The Python layer
//! (`python/agvlab/`) gives the documented API; these functions do the work with the
//! GIL released, and call back into Python only for a user's own blocks.
//!
//! | file | what |
//! |---|---|
//! | `scenario.rs` | `Scenario` and `load`: files, overrides by dotted name, choices |
//! | `running.rs` | `run`, `linearize`, the CLI's commands, the cost of a Python call |
//! | `blocks.rs` | a user's Python objects as a `Controller` or an `Estimator` |
//! | `env.rs` | `Env` (one run stepped on the calling thread) and `EnvPool` (N runs across threads): the Gymnasium environments |
//! | `errors.rs` | errors as Python exceptions (`SpecFailure`, `InternalError`) |

mod blocks;
mod env;
mod errors;
mod pool;
mod running;
mod scenario;

use pyo3::prelude::*;

use errors::{InternalError, SpecFailure};
use running::{bench_controller_calls, cli, linearize, run};
use scenario::{PyScenario, load};

#[pymodule]
fn _agvlab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<env::PyEnv>()?;
    m.add_class::<pool::EnvPool>()?;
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
