//! The plant: the truth the controllers and estimators never see directly.
//!
//! [`Plant`] is the interface both truth plants implement: the design model integrated
//! with RK4 at the physics rate ([`ModelPlant`], `--plant model`, which reproduces the
//! chapter's own simulations) and the Rapier multibody plant ([`rapier::RapierPlant`],
//! the default). Beside them: [`tire`] (the tire models both use), [`actuated`] (the
//! plant steered by rates), [`validate`] and [`handling`] (the Rapier plant checked
//! against vehicle-dynamics theory, both on the plant a [`rig::Rig`] builds).

use nalgebra::{DVector, UnitQuaternion, Vector3};

use crate::math::integrate::rk4_step;
use crate::model::DynamicModel;
use crate::model::any::AnyModel;

pub mod actuated;
pub mod handling;
pub mod rapier;
pub mod rig;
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

/// The (first) chassis as the sensors mounted on it see it, world frame, Z up: what a
/// GNSS antenna, an IMU and the wheel encoders read.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyMotion {
    /// Position of the reference point (car, 4WS: the CoG; truck: the tractor's
    /// rear-axle centre), m.
    pub position: Vector3<f64>,
    /// Orientation, body → world (roll and pitch included).
    pub rotation: UnitQuaternion<f64>,
    /// Velocity of the reference point, m/s.
    pub velocity: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Acceleration of the reference point over the last physics step, m/s².
    pub acceleration: Vector3<f64>,
    /// Angular acceleration over the last physics step, rad/s².
    pub angular_acceleration: Vector3<f64>,
    /// Each wheel's spin angle, rad (continuous), in corner order (front left, front
    /// right, rear left, rear right), when the plant spins its wheels; `None`: the
    /// encoders see the rolling speed of the body's motion, without slip.
    pub wheel_angles_rad: Option<Vec<f64>>,
}

impl BodyMotion {
    /// The motion of a body on the ground plane: position `(x, y)`, heading `yaw`,
    /// body-frame velocity `(v_x, v_y)` and yaw rate `r`, and their rates of change
    /// (`dv_x, dv_y` the body-frame derivatives, `dr`): a planar plant's, without roll,
    /// pitch or wheel spin.
    #[must_use]
    #[allow(clippy::too_many_arguments, clippy::similar_names)]
    pub fn planar(
        x: f64,
        y: f64,
        yaw: f64,
        v_x: f64,
        v_y: f64,
        r: f64,
        dv_x: f64,
        dv_y: f64,
        dr: f64,
    ) -> Self {
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
        // Acceleration in the body frame: the derivative of the body-frame velocity
        // plus the rotation of the frame.
        let a_body = Vector3::new(dv_x - r * v_y, dv_y + r * v_x, 0.0);
        Self {
            position: Vector3::new(x, y, 0.0),
            rotation,
            velocity: rotation * Vector3::new(v_x, v_y, 0.0),
            angular_velocity: Vector3::new(0.0, 0.0, r),
            acceleration: rotation * a_body,
            angular_acceleration: Vector3::new(0.0, 0.0, dr),
            wheel_angles_rad: None,
        }
    }
}

/// Advances `plant` over `n` physics steps of `h` s with the input `u` held — a control
/// period of the loop, a communication step of the FMU — calling `after` with the plant
/// and the number of steps done after each step. `Err`: the fault of the step that
/// failed, and the number of steps done before it.
///
/// # Errors
/// The first step's [`PlantFault`].
pub fn advance(
    plant: &mut dyn Plant,
    u: &DVector<f64>,
    h: f64,
    n: u64,
    mut after: impl FnMut(&dyn Plant, u64),
) -> Result<(), (PlantFault, u64)> {
    for i in 0..n {
        plant.step(u, h).map_err(|fault| (fault, i))?;
        after(plant, i + 1);
    }
    Ok(())
}

/// A truth plant.
pub trait Plant: Send {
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
    /// The chassis as body-mounted sensors see it, when the plant has one (the Rapier
    /// plant); `None` (the default): the sensors take the planar motion of the truth
    /// state and its derivative.
    fn motion(&self) -> Option<BodyMotion> {
        None
    }

    /// The vehicle as one rigid body, from its momentum (a plant of several bodies;
    /// `None`, the default: the truth state is already that): `[V_x, V_y, r]`, the
    /// velocity of the whole vehicle's centre of mass in the frame of the first
    /// chassis' heading and its yaw angular momentum about that centre over its yaw
    /// inertia. Internal forces — suspension, the chassis' pitch and roll on it,
    /// wheel spin — cancel in the momentum, so its changes are the external forces
    /// alone (tires, disturbances, gravity): what a rigid-body model such as §8.5's
    /// accounts for or misses.
    fn rigid_velocity(&self) -> Option<[f64; 3]> {
        None
    }
}

/// The design model (full form, the vehicle file's true parameters) integrated by RK4.
#[derive(Debug, Clone)]
pub struct ModelPlant {
    model: AnyModel,
    x: DVector<f64>,
    /// White process noise: density per state, (state unit)²/s, and its stream.
    noise: Option<(Vec<f64>, rand_chacha::ChaCha8Rng)>,
}

impl ModelPlant {
    /// A plant with truth model `model` starting at `x0`.
    #[must_use]
    pub fn new(model: AnyModel, x0: DVector<f64>) -> Self {
        Self {
            model,
            x: x0,
            noise: None,
        }
    }

    /// The plant driven by white process noise of `density` per state, (state
    /// unit)²/s, seeded with `seed`: after each step of `Δt` the state gains
    /// `√(q Δt) w`, `w ~ N(0, 1)` per state (the filter's continuous model
    /// `ẋ = f(x, u) + w`, `E[w wᵀ] = Q δ(t − τ)`, discretized at the physics step).
    #[must_use]
    pub fn with_process_noise(mut self, density: Vec<f64>, seed: u64) -> Self {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        // A stream no sensor uses.
        rng.set_stream(u64::MAX);
        self.noise = Some((density, rng));
        self
    }
}

impl Plant for ModelPlant {
    fn truth(&self) -> &DVector<f64> {
        &self.x
    }

    fn step(&mut self, u: &DVector<f64>, dt_secs: f64) -> Result<(), PlantFault> {
        let mut next = rk4_step(&self.model, &self.x, u, dt_secs);
        if let Some((q, rng)) = self.noise.as_mut() {
            use rand::Rng;
            for (x, q) in next.iter_mut().zip(q.iter()) {
                let w: f64 = rng.sample(rand_distr::StandardNormal);
                *x += (q * dt_secs).sqrt() * w;
            }
        }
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
