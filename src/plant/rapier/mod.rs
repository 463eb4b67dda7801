//! The Rapier truth plant: car, 4WS vehicle and truck–trailer as Rapier multibodies.
//!
//! Z up, gravity −Z, f64 (`rapier3d-f64`: in f32 the position rounding at every step
//! drifts by millimetres per second a few hundred metres from the origin). One
//! multibody (reduced coordinates, `MultibodyJointSet`) per vehicle:
//!
//! ```text
//! chassis (free root; mass, CoG height, inertia from the vehicle file minus the corners)
//!  ├─ per corner (see [`assembly`]): one body carrying the wheel, suspension LinZ
//!  │   (joint spring–damper, bump stops); the wheel's spin is a state of the tire
//!  │   module ([`super::tire::WheelSpin`]), the steer angle one of the axle's servo
//!  │   ([`actuation::SteeringServo`]: spring–damper to the rate- and angle-limited
//!  │   target), neither a joint
//!  └─ trailer chassis (truck only): hitch revolute about the vertical, its own axle
//! ```
//!
//! Wheels have no colliders (so no Coulomb friction of Rapier's own): each physics step a
//! ray from each wheel centre finds the ground ([`ground`]: plane, heightfield, surface
//! patches), the tire's vertical spring–damper gives the normal load `F_z`,
//! [`super::tire`] the longitudinal and lateral forces from the contact-point slips, and
//! all three act at the contact point on the corner body, so load transfer and roll and
//! pitch are real; the drive torque and the tire's moment about the axle turn the wheel's
//! spin, and the corner body takes their reaction and the spinning wheel's gyroscopic
//! moment.
//! The inputs pass through the plant's own actuators first ([`actuation`]: delay, lag,
//! steering rate limit; for the truck the `(v, ω)` adapter).
//!
//! **Reduced fidelity** (`PlantWorld::fidelity`, `[plant] fidelity = "reduced"`): the
//! same plant without the struts' links. Each chassis is one rigid body carrying its
//! corners' unsprung masses, each corner's suspension an [`assembly::RayStrut`] whose
//! travel the plant integrates along the chassis' z (the wheel centre the ray starts
//! from), the trailer a second body on an impulse-joint hitch (or a two-link
//! multibody's revolute, [`assembly::HitchJoint`]). Everything else — ground, tires, spin, servos, actuators,
//! forces, readouts, failures — is the code above; docs/src/fidelity.md validates it
//! against the multibody.

//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | the plant: built from the vehicle and world files, and its step |
//! | `topology` | the vehicle file as units, corners, static loads and tires |
//! | [`assembly`] | the multibody of the units: chassis, struts, the hitch |
//! | `forces` | the force passes of a step: tires and drive, bump stops, drag, disturbances, events |
//! | `readout` | the design state, tire states and poses read off the bodies |
//! | [`actuation`] | the plant's actuators: delay, lag, rate limit, servos, the truck's adapter |
//! | [`ground`] | the ground the wheels' rays find: plane, heightfield, patches |

pub mod actuation;
pub mod assembly;
mod forces;
pub mod ground;
mod readout;
mod topology;

use nalgebra::DVector;
use rapier3d::prelude::*;

use super::tire::WheelSpin;
use super::{Plant, PlantFault, PlantVisual};
use crate::files::vehicle::{VehicleKind, VehicleSpec};
use crate::files::world::{ActuatorSpec, DisturbanceSpec, Fidelity, GroundSpec, PlantEvent};
use crate::math::angle::wrap_pi;
use crate::model::GRAVITY_MPS2;
use actuation::Actuators;
use assembly::{Builder, Corner, HitchJoint, Unit, WheelDef, d, r};
use ground::Ground;
use readout::Readout;
pub use topology::{axle_tires, tire_setup};
use topology::{ground_pose, units_of, yaw_pose};

/// TGS substeps per physics step. The joints are reduced coordinates (exact by
/// construction) and there are no contacts, so one substep at 1 kHz suffices; it is
/// 3.6× faster than the default 4 and leaves the validation figures unchanged to the
/// digits quoted in docs/src/truth-plant.md.
const SOLVER_ITERATIONS: usize = 1;
/// A chassis tilted further than this from upright has rolled over (cos 60°).
const ROLLOVER_UP_Z: f64 = 0.5;

/// What the world file adds to the plant: terrain, actuator dynamics and the seed of
/// the terrain's random profile.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlantWorld {
    /// The ground.
    pub ground: GroundSpec,
    /// Actuator lag and delay.
    pub actuators: ActuatorSpec,
    /// Seed of the terrain profile and the disturbance noise.
    pub seed: u64,
    /// Unmodelled forces and torques on the (first) chassis.
    pub disturbances: Vec<DisturbanceSpec>,
    /// Changes of the plant mid-run (payload, tire stiffness).
    pub events: Vec<PlantEvent>,
    /// A road world's surface (its triangles with their friction).
    pub road: Option<std::sync::Arc<crate::road::SurfaceMesh>>,
    /// Multibody or reduced.
    pub fidelity: Fidelity,
    /// The reduced plant's hitch joint (the multibody's is always a link).
    pub hitch_joint: HitchJoint,
}

/// The Rapier plant of one vehicle.
pub struct RapierPlant {
    gravity: Vector,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    ground: Ground,
    units: Vec<Unit>,
    corners: Vec<Corner>,
    readout: Readout,
    kind: VehicleKind,
    fidelity: Fidelity,
    /// The plant's own actuators, between the command and the wheels.
    actuators: Actuators,
    /// The hitch point in the truck's and in the trailer's unit frame (truck).
    hitch_local: Option<(Vector, Vector)>,
    disturbances: Vec<DisturbanceSpec>,
    seed: u64,
    /// Simulated time, s.
    t_s: f64,
    /// The disturbance applied in the last step, body frame `[F_x, F_y, M_z]`.
    last_disturbance: [f64; 3],
    /// Events not yet applied, in time order.
    pending_events: Vec<PlantEvent>,
    /// Factor on every tire's slip stiffness (events).
    stiffness_scale: f64,
    drag_kg_per_m: f64,
    truth: DVector<f64>,
    prev_truth: DVector<f64>,
    last_dt: f64,
    /// The reference point's velocity and the first chassis' angular velocity (world)
    /// after the last physics step and the one before: the sensors' accelerations.
    rates_now: [[f64; 3]; 2],
    rates_before: [[f64; 3]; 2],
}

/// A copy of the plant's whole state: bodies, joints, contacts, the tires' and
/// servos' states, pending events, the clock. The pipeline holds only per-step
/// workspace (rapier's own note), so the copy takes a fresh one; a copy stepped with
/// the same inputs gives the same bits as the original (`tests/it/fmu.rs` checks it):
/// what the FMU's `fmi2GetFMUstate`/`fmi2SetFMUstate` rest on.
impl Clone for RapierPlant {
    fn clone(&self) -> Self {
        Self {
            gravity: self.gravity,
            params: self.params,
            pipeline: PhysicsPipeline::new(),
            islands: self.islands.clone(),
            broad_phase: self.broad_phase.clone(),
            narrow_phase: self.narrow_phase.clone(),
            bodies: self.bodies.clone(),
            colliders: self.colliders.clone(),
            impulse_joints: self.impulse_joints.clone(),
            multibody_joints: self.multibody_joints.clone(),
            soft_bodies: self.soft_bodies.clone(),
            ccd: self.ccd.clone(),
            ground: self.ground.clone(),
            units: self.units.clone(),
            corners: self.corners.clone(),
            readout: self.readout,
            kind: self.kind,
            fidelity: self.fidelity,
            actuators: self.actuators.clone(),
            hitch_local: self.hitch_local,
            disturbances: self.disturbances.clone(),
            seed: self.seed,
            t_s: self.t_s,
            last_disturbance: self.last_disturbance,
            pending_events: self.pending_events.clone(),
            stiffness_scale: self.stiffness_scale,
            drag_kg_per_m: self.drag_kg_per_m,
            truth: self.truth.clone(),
            prev_truth: self.prev_truth.clone(),
            last_dt: self.last_dt,
            rates_now: self.rates_now,
            rates_before: self.rates_before,
        }
    }
}

impl std::fmt::Debug for RapierPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierPlant")
            .field("kind", &self.kind)
            .field("truth", &self.truth)
            .finish_non_exhaustive()
    }
}

impl RapierPlant {
    /// The vehicle of `spec` on flat ground with ideal actuators, at design state `x0`
    /// (see [`Self::with_world`]; a truck starts at rest).
    #[must_use]
    pub fn new(spec: &VehicleSpec, x0: &DVector<f64>, dt_secs: f64) -> Self {
        Self::with_world(spec, &PlantWorld::default(), x0, 0.0, dt_secs)
    }

    /// The vehicle of `spec` in `world` at design state `x0`, physics step `dt_secs`.
    ///
    /// Car and 4WS: `x0 = [X, Y, V_x, V_y, ψ, r]` (V_y and r start at zero).
    /// Truck: `x0 = [x_t, y_t, θ, x_i, y_i, ψ]` (the trailer is placed on the hitch at
    /// heading ψ; `x_i, y_i` follow) rolling forward at `truck_speed_mps`.
    #[must_use]
    #[allow(clippy::too_many_lines)]
    pub fn with_world(
        spec: &VehicleSpec,
        world: &PlantWorld,
        x0: &DVector<f64>,
        truck_speed_mps: f64,
        dt_secs: f64,
    ) -> Self {
        let kind = spec.vehicle.kind;
        let (defs, hitch, readout) = units_of(spec);
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let ground = Ground::build(
            &world.ground,
            world.seed,
            world.road.as_deref(),
            &mut colliders,
        );
        let suspension = spec.suspension.clone();
        let mut builder = Builder {
            bodies: &mut bodies,
            joints: &mut multibody_joints,
            impulse_joints: &mut impulse_joints,
            reduced: (world.fidelity == Fidelity::Reduced).then_some(world.hitch_joint),
            suspension: &suspension,
            wheel: WheelDef {
                radius_m: spec.wheels.radius_m,
                inertia_kgm2: spec.wheels.inertia_kgm2,
                friction_coefficient: spec.tires.friction_coefficient,
            },
            tires: tire_setup(spec),
            corners: Vec::new(),
            hitch: None,
        };
        let (heading, speed, hitch_angle) = match readout {
            Readout::Planar { .. } => (x0[4], x0[2], 0.0),
            Readout::Truck { .. } => (x0[2], truck_speed_mps, wrap_pi(x0[5] - x0[2])),
        };
        let mut units = Vec::new();
        if let Some(first) = defs.first() {
            let (ox, oy) = match readout {
                Readout::Planar { .. } => (x0[0], x0[1]),
                // The truck's unit origin is its CoG, lr ahead of the rear axle.
                Readout::Truck { .. } => {
                    let lr = spec.chassis.lr_m;
                    (x0[0] + lr * heading.cos(), x0[1] + lr * heading.sin())
                }
            };
            // On a road: on its surface, tilted with its grade and bank (elsewhere at
            // z = 0, level, as the terrain has always started).
            let origin = match world
                .road
                .as_ref()
                .and_then(|_| ground.height_at(&colliders, ox, oy))
            {
                Some((z, n)) if n.z > 0.5 => ground_pose(ox, oy, z, heading, n),
                _ => yaw_pose(ox, oy, heading),
            };
            let truck = builder.add_unit(0, first, origin, None);
            units.push(truck);
            if let (Some(def), Some((h_truck, h_trailer))) = (defs.get(1), hitch) {
                // Built in line with the truck; the hitch angle is applied below.
                let at = origin * Pose::from_translation(h_truck - h_trailer);
                units.push(builder.add_unit(1, def, at, Some((truck, h_truck, h_trailer))));
            }
        }
        let hitch_joint = builder.hitch;
        let mut corners = std::mem::take(&mut builder.corners);
        for c in &mut corners {
            c.spin = WheelSpin::rolling(speed, c.spin.inertia_kgm2, c.radius_m);
        }
        // Exact dynamics (no default joint damping), the struts' dampers, the initial
        // hitch angle and velocities.
        assembly::start(
            &mut multibody_joints,
            &mut bodies,
            &units,
            &corners,
            hitch_joint,
            assembly::Start {
                heading_rad: heading,
                speed_mps: speed,
                hitch_angle_rad: hitch_angle,
                hitch_to_axle_m: spec.trailer.as_ref().map(|t| t.hitch_to_axle_m),
                on_road: world.road.is_some(),
                trailer_hitch: hitch.map(|h| h.1),
            },
        );
        let params = IntegrationParameters {
            dt: r(dt_secs),
            num_solver_iterations: SOLVER_ITERATIONS,
            ..IntegrationParameters::default()
        };
        let mut plant = Self {
            gravity: Vector::new(0.0, 0.0, r(-GRAVITY_MPS2)),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints,
            multibody_joints,
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            ground,
            units,
            corners,
            readout,
            kind,
            fidelity: world.fidelity,
            actuators: Actuators::of(spec, &world.actuators, dt_secs),
            hitch_local: hitch,
            disturbances: world.disturbances.clone(),
            seed: world.seed,
            t_s: 0.0,
            last_disturbance: [0.0; 3],
            pending_events: {
                let mut e = world.events.clone();
                e.sort_by(|a, b| b.t_s.total_cmp(&a.t_s));
                e
            },
            stiffness_scale: 1.0,
            drag_kg_per_m: spec.aero.as_ref().map_or(0.0, |a| a.drag_kg_per_m),
            truth: x0.clone(),
            prev_truth: x0.clone(),
            last_dt: dt_secs,
            rates_now: [[0.0; 3]; 2],
            rates_before: [[0.0; 3]; 2],
        };
        // A zero-length step makes the rigid bodies follow the multibody.
        let saved = plant.params.dt;
        plant.params.dt = 0.0;
        plant.raw_step();
        plant.params.dt = saved;
        // Rigid-body velocities follow the multibody's only after a step: the initial
        // truth is the requested state (its positions are where the bodies were placed).
        let mut truth = plant.read_truth();
        plant.unwrap_headings(x0, &mut truth);
        if matches!(plant.readout, Readout::Planar { .. }) {
            truth[2] = speed;
            truth[3] = 0.0;
            truth[5] = 0.0;
        }
        plant.truth = truth.clone();
        plant.prev_truth = truth;
        // Likewise the rates the sensors read: the requested motion, straight ahead.
        let (sh, ch) = heading.sin_cos();
        plant.rates_now = [[speed * ch, speed * sh, 0.0], [0.0; 3]];
        plant.rates_before = plant.rates_now;
        plant
    }

    /// How far apart the hitch point on the truck and the one on the trailer are, m
    /// (truck; `None` without a trailer): zero for the multibody's hitch, the
    /// constraint error of an impulse hitch.
    #[must_use]
    pub fn hitch_gap_m(&self) -> Option<f64> {
        let (on_truck, on_trailer) = self.hitch_local?;
        let ((ut, rt), (ui, ri)) = (self.unit_body(0)?, self.unit_body(1)?);
        Some(d(
            (ut.point(rt, on_truck) - ui.point(ri, on_trailer)).length()
        ))
    }

    fn raw_step(&mut self) {
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }
}

impl Plant for RapierPlant {
    fn truth(&self) -> &DVector<f64> {
        &self.truth
    }

    fn step(&mut self, u: &DVector<f64>, dt_secs: f64) -> Result<(), PlantFault> {
        self.params.dt = r(dt_secs);
        self.apply_events();
        // Controller command → actuator command [drive, front steer, (rear steer)].
        let (cmd, n) = match self.kind {
            VehicleKind::Car => ([u[0], u[1], 0.0], 2),
            VehicleKind::Ws4 => ([u[0], u[1], u[2]], 3),
            VehicleKind::TruckTrailer => {
                let v_meas = self.forward_speed();
                let (torque, steer) = match &mut self.actuators.adapter {
                    Some(a) => a.command(u[0], u[1], v_meas, dt_secs),
                    None => (0.0, 0.0),
                };
                ([torque, steer, 0.0], 2)
            }
        };
        let mut act = [0.0; 3];
        act[..n].copy_from_slice(self.actuators.dynamics.apply(&cmd[..n], dt_secs));
        let front = self.actuators.steer_front.track(act[1], dt_secs);
        let rear = self.actuators.steer_rear.track(act[2], dt_secs);
        self.clear_forces();
        let radius = self.corners.first().map_or(0.0, |c| c.radius_m);
        let kingpin = match self.kind {
            // Car and truck: the total drive torque split over the driven wheels.
            VehicleKind::Car | VehicleKind::TruckTrailer => {
                #[allow(clippy::cast_precision_loss)]
                let per_wheel =
                    act[0] / self.corners.iter().filter(|c| c.driven).count().max(1) as f64;
                self.apply_tires_and_drive(|_| per_wheel)
            }
            // 4WS: act[0] = F_l is the traction force of each axle.
            VehicleKind::Ws4 => self.apply_tires_and_drive(|_| 0.5 * act[0] * radius),
        };
        // The servos move over the step with the tire forces of its start, as the
        // multibody does.
        self.actuators.servo_front.step(front, kingpin.0, dt_secs);
        self.actuators.servo_rear.step(rear, kingpin.1, dt_secs);
        self.apply_bump_stops();
        self.apply_drag();
        self.apply_disturbances();
        self.raw_step();
        self.t_s += dt_secs;
        let mut next = self.read_truth();
        if !next.iter().all(|v| v.is_finite()) {
            return Err(PlantFault::NonFinite);
        }
        self.unwrap_headings(&self.truth, &mut next);
        self.prev_truth = std::mem::replace(&mut self.truth, next);
        self.last_dt = dt_secs;
        let rates = self.reference_rates();
        self.rates_before = std::mem::replace(&mut self.rates_now, rates);
        if self.rolled_over() {
            return Err(PlantFault::Rollover);
        }
        Ok(())
    }

    fn derivative(&self, _u: &DVector<f64>) -> DVector<f64> {
        // The plant's own rate of change over the last physics step (headings are
        // continuous, so the difference needs no wrapping).
        (&self.truth - &self.prev_truth) / self.last_dt
    }

    fn name(&self) -> &str {
        match self.fidelity {
            Fidelity::Multibody => "rapier",
            Fidelity::Reduced => "rapier-reduced",
        }
    }

    /// `roll_rad`, `pitch_rad`: the (tractor's) chassis attitude, Z-Y-X Euler angles
    /// (roll positive with the right side down, as in a left turn; pitch positive nose
    /// down); `wheels_lifted`: tires without ground contact load.
    fn diagnostic_names(&self) -> Vec<String> {
        ["roll_rad", "pitch_rad", "wheels_lifted"]
            .map(str::to_owned)
            .to_vec()
    }

    fn diagnostics(&self) -> Vec<f64> {
        let (roll, pitch) = self.unit_body(0).map_or((f64::NAN, f64::NAN), |(_, rb)| {
            let q = *rb.rotation();
            let (ex, ey, ez) = (q * Vector::X, q * Vector::Y, q * Vector::Z);
            (d(ey.z).atan2(d(ez.z)), d(ex.z).clamp(-1.0, 1.0).asin())
        });
        #[allow(clippy::cast_precision_loss)]
        let lifted = self
            .corners
            .iter()
            .filter(|c| c.normal_load_n <= 0.0)
            .count() as f64;
        vec![roll, pitch, lifted]
    }

    fn motion(&self) -> Option<super::BodyMotion> {
        self.body_motion()
    }

    fn rigid_velocity(&self) -> Option<[f64; 3]> {
        self.momentum_velocity()
    }

    fn steer_servos(&self) -> Option<([f64; 2], [f64; 2])> {
        Some((
            [
                self.actuators.servo_front.angle(),
                self.actuators.servo_rear.angle(),
            ],
            [
                self.actuators.servo_front.rate(),
                self.actuators.servo_rear.rate(),
            ],
        ))
    }

    fn visual(&self) -> PlantVisual {
        let (chassis, wheels) = self.body_poses();
        let hitch = self.hitch_local.and_then(|(_, h)| {
            self.unit_body(1).map(|(u, rb)| {
                let p = u.point(rb, h);
                [d(p.x), d(p.y), d(p.z)]
            })
        });
        let disturbance = (!self.disturbances.is_empty())
            .then(|| self.unit_body(0))
            .flatten()
            .map(|(_, rb)| {
                let dist = self.last_disturbance;
                let f = *rb.rotation() * Vector::new(r(dist[0]), r(dist[1]), 0.0);
                let o = rb.translation();
                ([d(o.x), d(o.y), d(o.z)], [d(f.x), d(f.y), d(f.z)])
            });
        PlantVisual {
            chassis,
            wheels,
            tire_forces: self.corners.iter().map(|c| c.last_force).collect(),
            hitch,
            disturbance,
        }
    }
}
