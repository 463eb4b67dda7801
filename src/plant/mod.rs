//! The plant: the truth the controllers and estimators never see directly.
//!
//! [`Plant`] is the interface both truth plants implement: the design model integrated
//! with RK4 at the physics rate ([`ModelPlant`], `--plant model`, which reproduces the
//! chapter's own simulations) and the Rapier multibody plant ([`rapier::RapierPlant`],
//! the default). Beside them: [`tire`] (the tire models both use), [`actuated`] (the
//! plant steered by rates), [`validate`] and [`handling`] (the Rapier plant checked
//! against vehicle-dynamics theory).

use nalgebra::DVector;

use crate::math::integrate::rk4_step;
use crate::model::DynamicModel;
use crate::model::any::AnyModel;

pub mod actuated;
pub mod handling;
pub mod rapier;
pub mod tire;
pub mod validate;

/// Why a plant stopped.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlantFault {
    /// A state became NaN or infinite.
    #[error("non-finite plant state")]
    NonFinite,
    /// A chassis tilted past 60° from upright.
    #[error("rollover")]
    Rollover,
}

/// Pose of one plant body in the world frame, for telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyPose {
    /// Position, m.
    pub translation: [f64; 3],
    /// Orientation quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

impl BodyPose {
    /// A pose on the ground plane: position `(x, y, z)` and heading `yaw` (rad).
    #[must_use]
    pub fn planar(x: f64, y: f64, z: f64, yaw: f64) -> Self {
        let (s, c) = (0.5 * yaw).sin_cos();
        Self {
            translation: [x, y, z],
            rotation: [0.0, 0.0, s, c],
        }
    }
}

/// What a plant shows of itself: its bodies' poses and its tire forces (telemetry only;
/// nothing in the loop reads it).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlantVisual {
    /// Chassis bodies (the truck first, then the trailer), at their CoM.
    pub chassis: Vec<BodyPose>,
    /// Wheel bodies (spinning and steering), in corner order.
    pub wheels: Vec<BodyPose>,
    /// Tire forces: contact point and force vector (world), N.
    pub tire_forces: Vec<([f64; 3], [f64; 3])>,
    /// The hitch point (truck), world, m.
    pub hitch: Option<[f64; 3]>,
    /// The applied disturbance force: point and vector (world), N.
    pub disturbance: Option<([f64; 3], [f64; 3])>,
}

/// A truth plant.
pub trait Plant {
    /// The truth state in the plant's own coordinates.
    fn truth(&self) -> &DVector<f64>;
    /// Advances by `dt_secs` with the applied input held.
    ///
    /// # Errors
    /// [`PlantFault`] when the state stops being finite (the state is left as it was).
    fn step(&mut self, u: &DVector<f64>, dt_secs: f64) -> Result<(), PlantFault>;
    /// `ẋ` of the truth at the current state and `u` (for the model–plant gap metric).
    fn derivative(&self, u: &DVector<f64>) -> DVector<f64>;
    /// A short name for outputs (`"model"`, `"rapier"`).
    fn name(&self) -> &str;
    /// Poses and forces for telemetry.
    fn visual(&self) -> PlantVisual;
    /// The road-wheel steer angles and rates of the plant's steering servos, rad and
    /// rad/s, per steering axle `[front, rear]`, when it models them (the Rapier
    /// plant); `None` (the default) when a steer input acts at once.
    fn steer_servos(&self) -> Option<([f64; 2], [f64; 2])> {
        None
    }
    /// Names of the plant's own per-step readings beyond the truth (`series.csv`
    /// columns after the controller's and estimator's; the Rapier plant: the chassis
    /// attitude and the wheels off the ground).
    fn diagnostic_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Values of [`Self::diagnostic_names`] now.
    fn diagnostics(&self) -> Vec<f64> {
        Vec::new()
    }
}

/// The design model (full form, the vehicle file's true parameters) integrated by RK4.
#[derive(Debug, Clone)]
pub struct ModelPlant {
    model: AnyModel,
    x: DVector<f64>,
}

impl ModelPlant {
    /// A plant with truth model `model` starting at `x0`.
    #[must_use]
    pub fn new(model: AnyModel, x0: DVector<f64>) -> Self {
        Self { model, x: x0 }
    }
}

impl Plant for ModelPlant {
    fn truth(&self) -> &DVector<f64> {
        &self.x
    }

    fn step(&mut self, u: &DVector<f64>, dt_secs: f64) -> Result<(), PlantFault> {
        let next = rk4_step(&self.model, &self.x, u, dt_secs);
        if next.iter().all(|v| v.is_finite()) {
            self.x = next;
            Ok(())
        } else {
            Err(PlantFault::NonFinite)
        }
    }

    fn derivative(&self, u: &DVector<f64>) -> DVector<f64> {
        self.model.f(&self.x, u)
    }

    fn name(&self) -> &str {
        "model"
    }

    fn visual(&self) -> PlantVisual {
        // The design model has a point and a heading per body: one box each, on the
        // ground plane (truck: at the rear axle and the trailer axle).
        let x = &self.x;
        let hitch = matches!(self.model, AnyModel::TruckTrailer(_)).then(|| [x[0], x[1], 0.5]);
        let chassis = match &self.model {
            AnyModel::TruckTrailer(_) => vec![
                BodyPose::planar(x[0], x[1], 0.5, x[2]),
                BodyPose::planar(x[3], x[4], 0.5, x[5]),
            ],
            AnyModel::TrailerAxle(_) => vec![BodyPose::planar(x[0], x[1], 0.5, x[2])],
            AnyModel::Car(_) | AnyModel::Ws4(_) => vec![BodyPose::planar(x[0], x[1], 0.5, x[4])],
            AnyModel::Velocity3(_) | AnyModel::Actuated(_) => Vec::new(),
        };
        PlantVisual {
            chassis,
            hitch,
            ..PlantVisual::default()
        }
    }
}
