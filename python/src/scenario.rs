//! `Scenario` (a loaded, validated scenario) and `load`: files and overrides by dotted
//! name.

use std::path::PathBuf;

use crate::errors::scenario_error;
use agvlab::files::overrides::Override;
use agvlab::model::DynamicModel;
use agvlab::sim::setup::{ControllerChoice, Overrides, PlantChoice, Scenario, Setup};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// A scenario as loaded: the files, the overrides, the choices (validated at load).
#[pyclass(module = "agvlab._agvlab", name = "Scenario", frozen)]
#[derive(Clone)]
pub(crate) struct PyScenario {
    world: PathBuf,
    vehicle: Option<PathBuf>,
    overrides: Overrides,
    pub(crate) loaded: Scenario,
}

pub(crate) fn overrides_of(list: Vec<(String, String)>) -> Vec<Override> {
    list.into_iter()
        .map(|(key, value)| Override { key, value })
        .collect()
}

impl PyScenario {
    /// The scenario with the run's choices, loaded again from the files like the CLI.
    pub(crate) fn with_choices(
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

/// `(t_s, x_d, u_d)` of [`PyScenario::reference`].
type ReferenceArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
);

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
        self.loaded.world.reference.path == agvlab::reference::PathKind::Velocity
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
    /// `fidelity`: the Rapier plant's (`multibody`, `reduced`; default the world's).
    #[pyo3(signature = (controller="hinf", estimator="hinf-kf", plant="rapier", seed=None, fidelity=None))]
    fn with_run(
        &self,
        controller: &str,
        estimator: &str,
        plant: &str,
        seed: Option<u64>,
        fidelity: Option<&str>,
    ) -> PyResult<Self> {
        let plant = plant_choice(plant)?;
        let mut loaded = self.with_choices(controller, estimator, plant, seed)?;
        if let Some(f) = fidelity {
            let f = match f {
                "multibody" => agvlab::files::world::Fidelity::Multibody,
                "reduced" => agvlab::files::world::Fidelity::Reduced,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "unknown fidelity {other:?} (multibody, reduced)"
                    )));
                }
            };
            if plant != PlantChoice::Rapier && f == agvlab::files::world::Fidelity::Reduced {
                return Err(PyValueError::new_err(
                    "fidelity = \"reduced\" is the Rapier plant's; plant = \"model\" has none",
                ));
            }
            loaded.world.plant.fidelity = f;
        }
        Ok(Self {
            loaded,
            ..self.clone()
        })
    }

    /// The reference at the control instants, as the loop samples it: `(t_s, x_d,
    /// u_d)`, `x_d` (steps + 1) × nx (the `ref_*` columns of `series.csv`) and `u_d`
    /// the feed-forward, (steps + 1) × nu (design coordinates of the path loop).
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<ReferenceArrays<'py>> {
        let setup = Setup::new(&self.loaded);
        let r = &setup.reference;
        let n = self.loaded.world.control_steps() + 1;
        let (nx, nu) = (setup.design.nx(), setup.design.nu());
        #[allow(clippy::cast_precision_loss)]
        let t: Vec<f64> = (0..n).map(|k| k as f64 * r.dt_s).collect();
        let mut x = Vec::with_capacity(n * nx);
        let mut u = Vec::with_capacity(n * nu);
        for k in 0..n {
            let (xd, ud) = r.at(k);
            x.extend(xd.iter());
            u.extend(ud.iter());
        }
        let shape = |rows: usize, cols: usize, v: Vec<f64>| {
            Array2::from_shape_vec((rows, cols), v)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))
        };
        Ok((
            PyArray1::from_vec(py, t),
            shape(n, nx, x)?.into_pyarray(py),
            shape(n, nu, u)?.into_pyarray(py),
        ))
    }

    /// The scenario as `scenario.resolved.toml` writes it.
    fn resolved_toml(&self) -> PyResult<String> {
        toml::to_string(&self.loaded).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
}

pub(crate) fn plant_choice(plant: &str) -> PyResult<PlantChoice> {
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
pub(crate) fn load(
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
                agvlab::sim::setup::EstimatorChoice::HinfKf,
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
