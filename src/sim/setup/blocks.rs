//! The blocks of a run ([`Blocks`]: the controller and the estimator a user can
//! replace) and the truth plant, built from the scenario's choices: the factory the
//! loop's entry points use.

use super::choices::{ControllerChoice, EstimatorChoice, PlantChoice};
use super::design::Setup;
use super::observer;
use super::registry;
use super::scenario::{Scenario, ScenarioError};
use crate::control::Controller;
use crate::control::exec::{ExecController, Hello, Named};
use crate::control::flatness::{FlatnessController, FlatnessGains, SetpointController};
use crate::control::geometric::{GeometricController, LateralLaw, Platform};
use crate::control::hinf::HinfController;
use crate::estimate::dfkf::DfkfEstimator;
use crate::estimate::exec::ExecEstimator;
use crate::estimate::fusion::TimeOrdered;
use crate::estimate::hinf_kf::HinfKalmanFilter;
use crate::estimate::{Estimator, FullState};
use crate::model::DynamicModel;
use crate::model::any::AnyModel;
use crate::plant::rapier::{PlantWorld, RapierPlant};
use crate::plant::{ModelPlant, Plant};
use nalgebra::DVector;

/// The controller and estimator of a run: the blocks a user can replace. The plant,
/// the sensors, the actuators and the reference come from the scenario's files.
pub struct Blocks {
    /// Maps the estimate and the reference to a command.
    pub controller: Box<dyn Controller>,
    /// Maps the measurements and the applied input to the estimate.
    pub estimator: Box<dyn Estimator>,
}

impl Blocks {
    /// The blocks the scenario's choices name: H∞ (its literal law, LQR), pure pursuit,
    /// Stanley or flatness; the H∞ Kalman filter (EKF), the DFKF, or perfect state
    /// feedback; an external process or a registered controller.
    ///
    /// # Errors
    /// [`ScenarioError::Unavailable`] when the tuning does not fit the design model, or
    /// a block does not fit `setup` (flatness and the DFKF need the velocity loop's
    /// [`Setup::velocity`]).
    pub fn of(scenario: &Scenario, setup: &Setup) -> Result<Self, ScenarioError> {
        let controller = Self::controller_of(scenario, setup)?;
        let estimator = Self::estimator_of(scenario, setup)?;
        Ok(Self {
            controller,
            estimator,
        })
    }

    /// The controller the scenario's choices name (as [`Blocks::of`]).
    ///
    /// # Errors
    /// As [`Blocks::of`].
    pub fn controller_of(
        scenario: &Scenario,
        setup: &Setup,
    ) -> Result<Box<dyn Controller>, ScenarioError> {
        let limits = scenario.limits();
        let (_, u0) = setup.reference.at(0);
        let geometric = match scenario.run.controller {
            ControllerChoice::PurePursuit => Some(LateralLaw::pure_pursuit()),
            ControllerChoice::Stanley => Some(LateralLaw::stanley()),
            _ => None,
        };
        // A controller registered by name (`lib:NAME`) comes first.
        let library = match &scenario.run.controller_lib {
            Some(name) => {
                let factory = registry::lookup(name).ok_or_else(|| {
                    ScenarioError::Unavailable(format!(
                        "no controller is registered as {name:?} (registered: {})",
                        registry::names().join(", ")
                    ))
                })?;
                Some(factory(scenario, setup))
            }
            None => None,
        };
        let controller: Box<dyn Controller> = match (
            library,
            &scenario.run.controller_exec,
            geometric,
        ) {
            (Some(c), _, _) => c,
            (None, Some(command), _) => Box::new(ExecController::start(
                command,
                &hello(scenario, setup, "controller"),
                u0,
                std::time::Duration::from_secs_f64(scenario.run.exec_timeout_s.clamp(0.001, 1e6)),
            )),
            (None, None, Some(law)) => {
                let platform = Platform::of(&setup.design).ok_or_else(|| {
                    ScenarioError::Unavailable(
                        "geometric baselines need a path-tracking design model".to_owned(),
                    )
                })?;
                let c = GeometricController::new(
                    platform,
                    law,
                    Some(scenario.vehicle.base_input_limits()),
                );
                Box::new(match setup.design {
                    AnyModel::Actuated(m) => c.with_steer_rates(m),
                    _ => c,
                })
            }
            (None, None, None) if scenario.run.controller == ControllerChoice::Flatness => {
                let refs = setup.flat_reference.as_ref().ok_or_else(|| {
                        ScenarioError::Unavailable(
                            "flatness control runs in the velocity loop (a world with path = \"velocity\")"
                                .to_owned(),
                        )
                    })?;
                let AnyModel::Velocity3(model) = setup.design else {
                    return Err(ScenarioError::Unavailable(
                        "flatness control needs the 3-DOF velocity model".to_owned(),
                    ));
                };
                let f = &scenario.vehicle.flatness;
                Box::new(SetpointController::new(
                    FlatnessController::new(
                        model,
                        FlatnessGains::from_poles(f.poles[0], f.poles[1]),
                        Some(limits),
                    ),
                    refs.flat.clone(),
                    scenario.run.compensate,
                    f.unmatched_filter_s,
                    1.0 / scenario.world.rates.control_hz,
                ))
            }
            (None, None, None) => {
                let mut c = HinfController::new(setup.design, scenario.tuning(), Some(limits))
                    .map_err(|e| ScenarioError::Unavailable(format!("controller tuning: {e}")))?;
                c.reset(u0.clone());
                Box::new(c)
            }
        };
        Ok(controller)
    }

    /// The estimator the scenario's choice names (as [`Blocks::of`] builds it).
    ///
    /// # Errors
    /// [`ScenarioError::Unavailable`] when it does not fit `setup` (the DFKF outside
    /// the velocity loop).
    pub fn estimator_of(
        scenario: &Scenario,
        setup: &Setup,
    ) -> Result<Box<dyn Estimator>, ScenarioError> {
        let estimator: Box<dyn Estimator> =
            match (&scenario.run.estimator_exec, scenario.run.estimator) {
                (Some(command), _) => Box::new(ExecEstimator::start(
                    command,
                    &hello(scenario, setup, "estimator"),
                    &setup.x0_design(),
                    1.0 / scenario.world.rates.control_hz,
                    std::time::Duration::from_secs_f64(
                        scenario.run.exec_timeout_s.clamp(0.001, 1e6),
                    ),
                )),
                (None, EstimatorChoice::Truth) => Box::new(FullState::new(setup.x0_design())),
                (None, EstimatorChoice::Dfkf) => {
                    let AnyModel::Velocity3(model) = setup.design else {
                        return Err(ScenarioError::Unavailable(
                            "the dfkf observer runs in the velocity loop (--controller flatness)"
                                .to_owned(),
                        ));
                    };
                    let observer =
                        DfkfEstimator::new(model, observer::observer_config(scenario, &model));
                    Box::new(match observer::imu_mount(scenario) {
                        Some(mount) => observer.with_imu(mount),
                        None => observer,
                    })
                }
                (None, EstimatorChoice::HinfKf | EstimatorChoice::Ekf) => {
                    Box::new(TimeOrdered::new(
                        HinfKalmanFilter::new(
                            setup.design,
                            setup.x0_design(),
                            scenario.filter_config(),
                        )
                        .with_label(scenario.run.estimator.as_str()),
                        scenario.fusion_config(),
                    ))
                }
            };
        Ok(estimator)
    }
}

/// The first message to an external block: what it controls or estimates.
fn hello(scenario: &Scenario, setup: &Setup, role: &'static str) -> Hello {
    let design = &setup.design;
    let limits = scenario.limits();
    let w = &scenario.world;
    Hello {
        kind: "hello",
        protocol: crate::control::exec::PROTOCOL,
        role,
        vehicle_kind: scenario.vehicle.vehicle.kind.as_str().to_owned(),
        vehicle: serde_json::to_value(&scenario.vehicle).unwrap_or_default(),
        world: w.world.name.clone(),
        states: design.state_names().iter().map(|n| Named::of(n)).collect(),
        angle_states: design.angle_states().to_vec(),
        inputs: design.input_names().iter().map(|n| Named::of(n)).collect(),
        sensors: w.sensor_names(),
        control_hz: w.rates.control_hz,
        physics_hz: w.rates.physics_hz,
        input_limits: [
            limits.lower.iter().copied().collect(),
            limits.upper.iter().copied().collect(),
        ],
        seed: scenario.run.seed,
    }
}

/// The truth plant the scenario names, at physics step `h`.
pub(crate) fn build_plant(
    scenario: &Scenario,
    x0_truth: &DVector<f64>,
    truth_model: AnyModel,
    v0: f64,
    h: f64,
) -> Box<dyn Plant> {
    let w = &scenario.world;
    match scenario.run.plant {
        PlantChoice::Model => {
            let plant = ModelPlant::new(truth_model, x0_truth.clone());
            let scale = w.plant.process_noise_scale;
            Box::new(if scale > 0.0 {
                let q = &scenario.vehicle.estimator.process_noise_density;
                plant.with_process_noise(q.iter().map(|q| scale * q).collect(), scenario.run.seed)
            } else {
                plant
            })
        }
        PlantChoice::Rapier => Box::new(RapierPlant::with_world(
            &scenario.vehicle,
            &plant_world(scenario),
            x0_truth,
            v0,
            h,
        )),
    }
}

/// What the scenario's world adds to the Rapier plant: the ground, the actuators'
/// dynamics, the seed, the disturbances and events, a road world's surface.
#[must_use]
pub fn plant_world(scenario: &Scenario) -> PlantWorld {
    let w = &scenario.world;
    PlantWorld {
        ground: w.ground.clone(),
        actuators: w.actuators.clone(),
        seed: scenario.run.seed,
        disturbances: w.disturbances.clone(),
        events: w.events.clone(),
        road: scenario
            .road
            .as_ref()
            .zip(w.road.as_ref())
            .map(|(t, spec)| std::sync::Arc::new(t.surface_mesh(spec.shoulder_m))),
        fidelity: w.plant.fidelity,
        hitch_joint: crate::plant::rapier::assembly::HitchJoint::default(),
    }
}
