//! The Rapier truth plant (work in progress: the car; truck–trailer and 4WS follow).
//!
//! A multibody (reduced coordinates, `MultibodyJointSet`) per vehicle, Z up, gravity −Z:
//!
//! ```text
//! chassis (free root, mass/CoG/inertia from the vehicle file minus the unsprung parts)
//!  └─ per corner: strut   prismatic along body Z — suspension spring and damper
//!      ├─ steered: knuckle revolute about Z — position motor (the steering actuator)
//!      │            └─ wheel revolute about the axle (body Y) — free spin
//!      └─ rear:     wheel revolute about the axle
//! ```
//!
//! Wheels have no colliders: each physics step a ray from the wheel centre along −Z
//! finds the ground (any fixed collider), the tire's vertical spring–damper gives the
//! normal load `F_z`, [`super::tire`] gives the longitudinal and lateral forces from the
//! contact-point slips, and all three are applied at the contact point on the wheel body
//! (so load transfer, the spin reaction `−R F_x` and roll/pitch are real). Drive torque
//! acts between wheel and its carrier. Rapier runs in f64 (`rapier3d-f64`): in f32 the
//! position rounding at every step drifts by millimetres per second a few hundred metres
//! from the origin.

use nalgebra::DVector;
use rapier3d::prelude::*;

use super::tire::{ContactState, TireForces, TireParams, tire_forces};
use super::{Plant, PlantFault};
use crate::model::GRAVITY_MPS2;
use crate::spec::vehicle::{VehicleKind, VehicleSpec};

/// Strut / knuckle masses, kg (part of the unsprung mass, with the file's wheel mass).
const STRUT_MASS_KG: f64 = 4.0;
const KNUCKLE_MASS_KG: f64 = 4.0;
/// Longitudinal slip stiffness as a multiple of the cornering stiffness (per rad).
const LONGITUDINAL_OVER_CORNERING: f64 = 1.5;
/// Steering actuator: stiffness (N·m/rad), damping (N·m·s/rad), torque limit (N·m).
const STEER_STIFFNESS: f64 = 20_000.0;
const STEER_DAMPING: f64 = 600.0;
const STEER_MAX_TORQUE: f64 = 5_000.0;

/// What one wheel receives in a step: wheel and carrier bodies, the tire force and its
/// point of application (world), the drive torque (world axis), the tire's state and
/// its normal load.
type WheelLoad = (
    RigidBodyHandle,
    RigidBodyHandle,
    Vector,
    Vector,
    Vector,
    Option<TireForces>,
    f64,
);

/// TGS substeps per physics step. The joints are reduced coordinates (exact by
/// construction) and there are no contacts, so one substep at 1 kHz suffices; it is
/// 3.6× faster than the default 4 and leaves the validation figures unchanged to the
/// digits quoted in the README.
const SOLVER_ITERATIONS: usize = 1;

/// One wheel's bodies and tire.
#[derive(Debug, Clone)]
struct Corner {
    /// The body the wheel spins on (strut or knuckle).
    carrier: RigidBodyHandle,
    wheel: RigidBodyHandle,
    steer_joint: Option<MultibodyJointHandle>,
    front: bool,
    driven: bool,
    tire: TireParams,
    radius_m: f64,
    /// Tire vertical stiffness (N/m) and damping (N·s/m).
    tire_kz: f64,
    tire_cz: f64,
    last: Option<TireForces>,
    normal_load_n: f64,
}

/// The Rapier plant of a car.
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
    chassis: RigidBodyHandle,
    /// Chassis CoM relative to the vehicle reference point (the whole vehicle's CoG at
    /// ride height), body frame, m.
    chassis_com_offset: Vector,
    corners: Vec<Corner>,
    truth: DVector<f64>,
    prev_truth: DVector<f64>,
    last_dt: f64,
    steer_cmd: (f64, f64),
    kind: VehicleKind,
    drag_kg_per_m: f64,
}

impl std::fmt::Debug for RapierPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierPlant")
            .field("truth", &self.truth)
            .finish_non_exhaustive()
    }
}

/// Rapier's scalar as `f64`.
#[allow(clippy::unnecessary_cast)]
fn d(v: Real) -> f64 {
    v as f64
}

/// An `f64` as Rapier's scalar (`f64` in the `rapier3d-f64` build this crate uses; the
/// conversion keeps the code correct for an `f32` build too).
#[allow(clippy::cast_possible_truncation, clippy::unnecessary_cast)]
fn f(v: f64) -> Real {
    v as Real
}

impl RapierPlant {
    /// Builds a car or 4WS vehicle (rear axle steered too) from its vehicle file at design
    /// state `x0 = [X, Y, V_x, V_y, ψ, r]` (V_y and r are started at zero), on flat
    /// ground, physics step `dt_secs`.
    #[must_use]
    #[allow(clippy::too_many_lines)]
    pub fn new(spec: &VehicleSpec, x0: &DVector<f64>, dt_secs: f64) -> Self {
        let ch = &spec.chassis;
        let radius = spec.wheels.radius_m;
        let track = ch.track_m;
        let sus = &spec.suspension;
        let unsprung = sus.wheel_mass_kg + STRUT_MASS_KG + KNUCKLE_MASS_KG;
        let m_total = ch.mass_kg;
        let m_chassis = m_total - 4.0 * unsprung;
        // Corner positions relative to the vehicle CoG (ride height): x, y, and the
        // wheel-centre height relative to the CoG.
        let static_load = |front: bool| {
            let share = if front { ch.lr_m } else { ch.lf_m } / (ch.lf_m + ch.lr_m);
            0.5 * m_total * GRAVITY_MPS2 * share
        };
        let tire_sink = |front: bool| static_load(front) / sus.tire_vertical_stiffness_n_per_m;
        let corners_cs: [(f64, f64, bool); 4] = [
            (ch.lf_m, 0.5 * track, true),
            (ch.lf_m, -0.5 * track, true),
            (-ch.lr_m, 0.5 * track, false),
            (-ch.lr_m, -0.5 * track, false),
        ];
        // Chassis CoM so that the whole vehicle's CoM is at the origin: x from the
        // unsprung first moment; height from the file's CoG height.
        let sum_x: f64 = corners_cs.iter().map(|c| c.0).sum::<f64>() * unsprung;
        let wheel_z = |front: bool| radius - tire_sink(front) - ch.cog_height_m; // wheel centre rel. CoG
        let sum_z: f64 = corners_cs.iter().map(|c| wheel_z(c.2)).sum::<f64>() * unsprung;
        let com_off = Vector::new(f(-sum_x / m_chassis), 0.0, f(-sum_z / m_chassis));
        // Yaw inertia: the file's I_z is the whole vehicle's.
        let iz_unsprung: f64 = corners_cs
            .iter()
            .map(|c| unsprung * (c.0 * c.0 + c.1 * c.1))
            .sum();
        let iz_chassis = (ch.iz_kgm2 - iz_unsprung).max(0.1 * ch.iz_kgm2);
        let length = ch.lf_m + ch.lr_m + 1.2;
        let height = 2.0 * ch.cog_height_m;
        let ix = m_chassis * (track * track + height * height) / 12.0;
        let iy = m_chassis * (length * length + height * height) / 12.0;

        let (psi, x, y, vx) = (x0[4], x0[0], x0[1], x0[2]);
        let yaw = Rotation::from_rotation_z(f(psi));
        let cog_world = Vector::new(f(x), f(y), f(ch.cog_height_m));
        let chassis_pos = cog_world + yaw * com_off;

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let chassis = bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(Pose::from_parts(chassis_pos, yaw))
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    f(m_chassis),
                    Vector::new(f(ix), f(iy), f(iz_chassis)),
                ))
                .can_sleep(false),
        );
        // Ground: a large fixed box whose top face is z = 0.
        colliders.insert(
            ColliderBuilder::cuboid(10_000.0, 10_000.0, 1.0)
                .translation(Vector::new(0.0, 0.0, -1.0)),
        );

        // Per-tire cornering stiffness: the car's file gives it per axle; the 4WS file per
        // unit load (axle stiffness = c · static axle load, as in the design model).
        let ws4 = spec.vehicle.kind == VehicleKind::Ws4;
        let (cf_tire, cr_tire) = if ws4 {
            let p = spec.ws4_params();
            (
                p.front_axle_stiffness_n_per_rad() / 2.0,
                p.rear_axle_stiffness_n_per_rad() / 2.0,
            )
        } else {
            (
                spec.tires
                    .front_cornering_stiffness_n_per_rad
                    .unwrap_or(0.0)
                    / 2.0,
                spec.tires.rear_cornering_stiffness_n_per_rad.unwrap_or(0.0) / 2.0,
            )
        };
        let mu = spec.tires.friction_coefficient;
        let driven_front = spec.drive.layout != "rwd";
        let driven_rear = spec.drive.layout != "fwd";
        let iw = spec.wheels.inertia_kgm2;
        let mut corners = Vec::new();
        for &(cx, cy, front) in &corners_cs {
            let load = static_load(front);
            let sprung_corner = load / GRAVITY_MPS2 - unsprung;
            let omega = 2.0 * std::f64::consts::PI * sus.natural_frequency_hz;
            let k = sprung_corner * omega * omega;
            let c = 2.0 * sus.damping_ratio * (sprung_corner * k).sqrt();
            // Anchor on the chassis: the wheel centre at ride height, in the chassis frame.
            let anchor = Vector::new(f(cx), f(cy), f(wheel_z(front))) - com_off;
            let wheel_world = chassis_pos + yaw * anchor;
            let small =
                |m: f64| MassProperties::new(Vector::ZERO, f(m), Vector::splat(f(0.05 * m)));
            let strut = bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(Pose::from_parts(wheel_world, yaw))
                    .additional_mass_properties(small(STRUT_MASS_KG))
                    .can_sleep(false),
            );
            // Preload so that the static load leaves the strut at its ride position.
            let spring = PrismaticJointBuilder::new(Vector::Z)
                .local_anchor1(anchor)
                .local_anchor2(Vector::ZERO)
                .limits([f(-sus.travel_m), f(sus.travel_m)])
                .motor_model(MotorModel::ForceBased)
                .motor_position(f(-(load - unsprung * GRAVITY_MPS2) / k), f(k), f(c));
            multibody_joints.insert(chassis, strut, spring, true);
            let (carrier, steer_joint) = if front || ws4 {
                let knuckle = bodies.insert(
                    RigidBodyBuilder::dynamic()
                        .pose(Pose::from_parts(wheel_world, yaw))
                        .additional_mass_properties(small(KNUCKLE_MASS_KG))
                        .can_sleep(false),
                );
                let max_steer = if front {
                    spec.steering.max_steer_deg
                } else {
                    spec.steering.max_rear_steer_deg.unwrap_or(0.0)
                }
                .to_radians();
                let steer = RevoluteJointBuilder::new(Vector::Z)
                    .limits([f(-max_steer), f(max_steer)])
                    .motor_model(MotorModel::ForceBased)
                    .motor_position(0.0, f(STEER_STIFFNESS), f(STEER_DAMPING))
                    .motor_max_force(f(STEER_MAX_TORQUE));
                let h = multibody_joints.insert(strut, knuckle, steer, true);
                (knuckle, h)
            } else {
                (strut, None)
            };
            let wheel = bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(Pose::from_parts(wheel_world, yaw))
                    .additional_mass_properties(MassProperties::new(
                        Vector::ZERO,
                        f(sus.wheel_mass_kg),
                        Vector::new(f(0.5 * iw), f(iw), f(0.5 * iw)),
                    ))
                    .allow_fast_rotation(true)
                    .can_sleep(false),
            );
            multibody_joints.insert(carrier, wheel, RevoluteJointBuilder::new(Vector::Y), true);
            let c_alpha = if front { cf_tire } else { cr_tire };
            corners.push(Corner {
                carrier,
                wheel,
                steer_joint,
                front,
                driven: if front { driven_front } else { driven_rear },
                tire: TireParams {
                    cornering_stiffness_n_per_rad: c_alpha,
                    longitudinal_stiffness_n: LONGITUDINAL_OVER_CORNERING * c_alpha,
                    friction_coefficient: mu,
                    min_speed_mps: 0.5,
                },
                radius_m: radius,
                tire_kz: sus.tire_vertical_stiffness_n_per_m,
                tire_cz: sus.tire_vertical_damping_ns_per_m,
                last: None,
                normal_load_n: load,
            });
        }
        // Exact dynamics: no default joint damping; start rolling at the initial speed.
        if let Some(link) = multibody_joints.rigid_body_link(chassis).copied()
            && let Some(mb) = multibody_joints.get_multibody_mut(link.multibody)
        {
            mb.damping_mut().fill(0.0);
            let spin_ids: Vec<usize> = (0..mb.num_links())
                .filter_map(|i| mb.link(i))
                .filter(|l| corners.iter().any(|c| c.wheel == l.rigid_body_handle()))
                .map(|l| l.assembly_id())
                .collect();
            let v_world = yaw * Vector::new(f(vx), 0.0, 0.0);
            let mut gv = mb.generalized_velocity_mut();
            gv[0] = v_world.x;
            gv[1] = v_world.y;
            gv[2] = v_world.z;
            for id in spin_ids {
                gv[id] = f(vx / radius);
            }
        }
        let params = IntegrationParameters {
            dt: f(dt_secs),
            num_solver_iterations: SOLVER_ITERATIONS,
            ..IntegrationParameters::default()
        };
        let mut plant = Self {
            gravity: Vector::new(0.0, 0.0, f(-GRAVITY_MPS2)),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints,
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            chassis,
            chassis_com_offset: com_off,
            corners,
            truth: x0.clone(),
            prev_truth: x0.clone(),
            last_dt: dt_secs,
            steer_cmd: (0.0, 0.0),
            kind: spec.vehicle.kind,
            drag_kg_per_m: spec.aero.as_ref().map_or(0.0, |a| a.drag_kg_per_m),
        };
        // Let the broad phase see the ground before the first ray casts.
        let saved = plant.params.dt;
        plant.params.dt = 0.0;
        plant.raw_step();
        plant.params.dt = saved;
        // Rigid-body velocities follow the multibody's only after a step: the initial
        // truth is the requested state (its X, Y, ψ are where the chassis was placed).
        let mut truth = plant.read_truth();
        truth[2] = vx;
        truth[3] = 0.0;
        truth[5] = 0.0;
        plant.truth = truth.clone();
        plant.prev_truth = truth;
        plant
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

    /// The design-coordinate truth `[X, Y, V_x, V_y, ψ, r]` of the vehicle reference point.
    fn read_truth(&self) -> DVector<f64> {
        let Some(rb) = self.bodies.get(self.chassis) else {
            return DVector::from_element(6, f64::NAN);
        };
        let rot = *rb.rotation();
        let com = rb.translation();
        let origin = com - rot * self.chassis_com_offset;
        let v = rb.velocity_at_point(origin);
        let w = rb.angvel();
        let fwd = rot * Vector::X;
        let psi = d(fwd.y).atan2(d(fwd.x));
        let (s, c) = psi.sin_cos();
        let (vxw, vyw) = (d(v.x), d(v.y));
        DVector::from_column_slice(&[
            d(origin.x),
            d(origin.y),
            c * vxw + s * vyw,
            -s * vxw + c * vyw,
            psi,
            d(w.z),
        ])
    }

    /// Tire forces of the last step (front-left, front-right, rear-left, rear-right).
    #[must_use]
    pub fn tire_forces(&self) -> Vec<Option<TireForces>> {
        self.corners.iter().map(|c| c.last).collect()
    }

    /// Normal loads of the last step, N.
    #[must_use]
    pub fn normal_loads(&self) -> Vec<f64> {
        self.corners.iter().map(|c| c.normal_load_n).collect()
    }

    /// Height of the vehicle reference point (CoG at ride height) above ground, m.
    #[must_use]
    pub fn cog_height(&self) -> f64 {
        self.bodies.get(self.chassis).map_or(f64::NAN, |rb| {
            let origin = rb.translation() - *rb.rotation() * self.chassis_com_offset;
            d(origin.z)
        })
    }

    /// Tire forces and drive torques; `torque_nm(front)` is the wheel torque of each
    /// driven wheel on that axle.
    fn apply_tires_and_drive(&mut self, torque_nm: impl Fn(bool) -> f64) {
        let qp = self.broad_phase.as_query_pipeline(
            self.narrow_phase.query_dispatcher(),
            &self.bodies,
            &self.colliders,
            QueryFilter::only_fixed(),
        );
        let mut forces: Vec<WheelLoad> = Vec::new();
        for c in &self.corners {
            let (Some(wheel), Some(carrier)) =
                (self.bodies.get(c.wheel), self.bodies.get(c.carrier))
            else {
                continue;
            };
            let center = wheel.translation();
            let axle = *carrier.rotation() * Vector::Y;
            let torque = axle * f(if c.driven { torque_nm(c.front) } else { 0.0 });
            let ray = Ray::new(center, Vector::new(0.0, 0.0, -1.0));
            let hit = qp.cast_ray_and_get_normal(&ray, f(2.0 * c.radius_m), true);
            let Some((_, hit)) = hit else {
                forces.push((c.wheel, c.carrier, Vector::ZERO, center, torque, None, 0.0));
                continue;
            };
            let dist = d(hit.time_of_impact);
            let pen = c.radius_m - dist;
            let n = hit.normal;
            // Forces act at the effective rolling radius R below the centre (along the
            // ground normal), the R of the design models' F_x = T/R: at the loaded radius
            // (the ray's hit, ~1.7 cm less) a drive torque would push 5 % harder.
            let contact = center - n * f(c.radius_m);
            let v_center = wheel.linvel();
            let vn = d(v_center.dot(n));
            let fz = (c.tire_kz * pen - c.tire_cz * vn).max(0.0);
            if pen <= 0.0 || fz <= 0.0 {
                forces.push((c.wheel, c.carrier, Vector::ZERO, center, torque, None, 0.0));
                continue;
            }
            // Wheel heading on the ground plane (from the carrier: it steers, not spins).
            let heading = *carrier.rotation() * Vector::X;
            let fwd = (heading - n * heading.dot(n)).normalize_or_zero();
            let lat = n.cross(fwd);
            let spin = d((wheel.angvel() - carrier.angvel()).dot(axle));
            let state = ContactState {
                v_long_mps: d(v_center.dot(fwd)),
                v_lat_mps: d(v_center.dot(lat)),
                spin_speed_mps: spin * c.radius_m,
                normal_load_n: fz,
            };
            let tf = tire_forces(&c.tire, &state);
            let force = fwd * f(tf.fx_n) + lat * f(tf.fy_n) + n * f(fz);
            forces.push((c.wheel, c.carrier, force, contact, torque, Some(tf), fz));
        }
        for (i, (wheel, carrier, force, point, torque, tf, fz)) in forces.into_iter().enumerate() {
            if let Some(rb) = self.bodies.get_mut(wheel) {
                rb.reset_forces(false);
                rb.reset_torques(false);
                rb.add_force_at_point(force, point, false);
                rb.add_torque(torque, false);
            }
            if let Some(rb) = self.bodies.get_mut(carrier) {
                rb.reset_torques(false);
                rb.add_torque(-torque, false);
            }
            self.corners[i].last = tf;
            self.corners[i].normal_load_n = fz;
        }
    }

    fn set_steering(&mut self, front_rad: f64, rear_rad: f64) {
        if (front_rad - self.steer_cmd.0).abs() < 1e-12
            && (rear_rad - self.steer_cmd.1).abs() < 1e-12
        {
            return;
        }
        self.steer_cmd = (front_rad, rear_rad);
        for c in &self.corners {
            let target = if c.front { front_rad } else { rear_rad };
            if let Some(h) = c.steer_joint
                && let Some((mb, link)) = self.multibody_joints.get_mut(h)
                && let Some(l) = mb.link_mut(link)
            {
                l.joint.data.set_motor_position(
                    JointAxis::AngX,
                    f(target),
                    f(STEER_STIFFNESS),
                    f(STEER_DAMPING),
                );
            }
        }
    }

    /// Aerodynamic drag `−c_a V|V|` along the chassis' heading, at its CoM.
    fn apply_drag(&mut self) {
        if self.drag_kg_per_m == 0.0 {
            if let Some(rb) = self.bodies.get_mut(self.chassis) {
                rb.reset_forces(false);
            }
            return;
        }
        if let Some(rb) = self.bodies.get_mut(self.chassis) {
            let fwd = *rb.rotation() * Vector::X;
            let v = d(rb.linvel().dot(fwd));
            rb.reset_forces(false);
            rb.add_force(fwd * f(-self.drag_kg_per_m * v * v.abs()), false);
        }
    }
}

impl Plant for RapierPlant {
    fn truth(&self) -> &DVector<f64> {
        &self.truth
    }

    fn step(&mut self, u: &DVector<f64>, dt_secs: f64) -> Result<(), PlantFault> {
        self.params.dt = f(dt_secs);
        match self.kind {
            // Car: u = [T, δ]; T split over the driven wheels.
            VehicleKind::Car | VehicleKind::TruckTrailer => {
                #[allow(clippy::cast_precision_loss)]
                let per_wheel =
                    u[0] / self.corners.iter().filter(|c| c.driven).count().max(1) as f64;
                self.set_steering(u[1], 0.0);
                self.apply_tires_and_drive(|_| per_wheel);
            }
            // 4WS: u = [F_l, δ_f, δ_r]; F_l is the traction force of each axle.
            VehicleKind::Ws4 => {
                let radius = self.corners.first().map_or(0.0, |c| c.radius_m);
                self.set_steering(u[1], u[2]);
                self.apply_tires_and_drive(|_| 0.5 * u[0] * radius);
            }
        }
        self.apply_drag();
        self.raw_step();
        let next = self.read_truth();
        if !next.iter().all(|v| v.is_finite()) {
            return Err(PlantFault::NonFinite);
        }
        self.prev_truth = std::mem::replace(&mut self.truth, next);
        self.last_dt = dt_secs;
        Ok(())
    }

    fn derivative(&self, _u: &DVector<f64>) -> DVector<f64> {
        // The plant's own rate of change over the last physics step (heading wrapped).
        let mut d = &self.truth - &self.prev_truth;
        d[4] = crate::math::angle::wrap_pi(d[4]);
        d / self.last_dt
    }

    fn name(&self) -> &'static str {
        "rapier"
    }
}
