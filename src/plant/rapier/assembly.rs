//! Building a vehicle's multibody from its file: one or two units (chassis with its
//! corners), joined by a hitch.
//!
//! Each corner is one body (strut, knuckle and wheel) on a suspension joint off its
//! unit's chassis: `LinZ`, a joint spring (stiffness `k`, rest position preloaded so the
//! static load leaves the corner at ride height) with a joint damper `c`, both
//! integrated implicitly by Rapier in generalized coordinates, and bump stops beyond
//! the travel. The wheel's spin is a state of the tire module
//! ([`super::super::tire::WheelSpin`]) and the steer angle one of the axle's servo
//! ([`super::actuation::SteeringServo`]): neither is a joint, as in vehicle-dynamics
//! codes. The tire forces act below the kingpin, so they exert no moment on the steering
//! and the servo is exact as a state; what the corner body would feel of the knuckle's
//! turning (its inertia about the kingpin, ~0.6 kg·m²) is left out. No joint motor or
//! limit constraints: each would cost a solve with the multibody's mass matrix every
//! step. A trailer chassis hangs off the truck chassis by a revolute about the vertical
//! (the hitch), with a jackknife stop.
//!
//! The multibody's mass matrix dominates the cost of a step and grows with its degrees
//! of freedom and links: the car has 10 DoF in 5 links (16 in 7 with spin and steer
//! joints), the 4WS vehicle 10 in 5 (18 in 9), the truck–trailer 13 in 8 (23 in 10).

use rapier3d::prelude::*;

use super::super::tire::{
    Coefficients, MagicFormulaTire, Road, SlipLag, Tire, TireForces, TireModel, TireParams,
    WheelSpin,
};
use crate::files::vehicle::Suspension;
use crate::model::GRAVITY_MPS2;

/// Strut and knuckle masses, kg (unsprung, with the file's wheel mass).
pub const STRUT_MASS_KG: f64 = 4.0;
/// Knuckle mass, kg.
pub const KNUCKLE_MASS_KG: f64 = 4.0;
/// Longitudinal slip stiffness as a multiple of the cornering stiffness.
pub const LONGITUDINAL_OVER_CORNERING: f64 = 1.5;
/// The corner body's own principal inertias (strut and knuckle), kg·m².
pub const CORNER_BODY_INERTIA_KGM2: f64 = 0.05 * (STRUT_MASS_KG + KNUCKLE_MASS_KG);
/// Steering servo stiffness per wheel, N·m/rad.
pub const STEER_STIFFNESS: f64 = 20_000.0;
/// Steering servo damping per wheel, N·m·s/rad.
pub const STEER_DAMPING: f64 = 600.0;
/// Bump-stop stiffness as a multiple of the suspension spring's.
pub const BUMP_STOP_RATIO: f64 = 10.0;
/// Index of LinZ in Rapier's spatial joint layout.
pub const LIN_Z: usize = 2;
/// Hitch angle limit (jackknife stop), rad.
pub const HITCH_LIMIT_RAD: f64 = 1.4;

/// Rapier's scalar from `f64`.
#[allow(clippy::cast_possible_truncation, clippy::unnecessary_cast)]
pub fn r(v: f64) -> Real {
    v as Real
}

/// Rapier's scalar as `f64`.
#[allow(clippy::unnecessary_cast)]
pub fn d(v: Real) -> f64 {
    v as f64
}

/// Which steering group a corner belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Steer {
    /// Not steered.
    Fixed,
    /// Front axle steer.
    Front,
    /// Rear axle steer (4WS).
    Rear,
}

/// Which axle a corner is on (indexes [`TireSetup::magic_formula`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axle {
    /// The (truck's) front axle.
    Front = 0,
    /// The (truck's) rear axle.
    Rear = 1,
    /// The trailer's axle.
    Trailer = 2,
}

/// The vehicle's tires as the builder mounts them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TireSetup {
    /// The linear model's relaxation lengths `(σ_κ, σ_α)`, m.
    pub relaxation_m: (f64, f64),
    /// The Magic Formula per axle (front, rear, trailer), with whether its data describe
    /// a right-hand tire; `None`: the linear model.
    pub magic_formula: Option<[Option<(Coefficients, bool)>; 3]>,
    /// Scale each axle's `λ_Ky` so that `K_y` at the static load is the linear tire's.
    pub match_cornering_stiffness: bool,
}

/// Minimum speed of the slip definitions, m/s.
pub const TIRE_MIN_SPEED_MPS: f64 = 0.5;

/// One corner as designed: position in its unit's frame, steering, drive, tire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerDef {
    /// The axle it is on.
    pub axle: Axle,
    /// Longitudinal position, m (unit frame, forward +).
    pub x_m: f64,
    /// Lateral position, m (left +).
    pub y_m: f64,
    /// Steering group.
    pub steer: Steer,
    /// Steer limit, rad.
    pub max_steer_rad: f64,
    /// Whether the drive torque acts on this wheel.
    pub driven: bool,
    /// This tire's cornering stiffness, N/rad.
    pub cornering_stiffness_n_per_rad: f64,
    /// Static normal load, N.
    pub static_load_n: f64,
}

/// One unit (a chassis and its corners) as designed. The unit frame's origin is its
/// reference point at ground level, x forward, z up.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitDef {
    /// Total mass including the unsprung corners, kg.
    pub mass_kg: f64,
    /// Total yaw inertia about the unit's CoG, kg·m².
    pub iz_kgm2: f64,
    /// CoG in the unit frame (z: height above ground), m.
    pub cog: Vector,
    /// Body length and width for the roll and pitch inertias, m.
    pub size_m: (f64, f64),
    /// The corners.
    pub corners: Vec<CornerDef>,
}

/// Where a unit's chassis is and where its reference point sits on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    /// The chassis body.
    pub chassis: RigidBodyHandle,
    /// The chassis CoM in the unit frame, m (body frame origin = CoM).
    pub com: Vector,
    /// The chassis' own mass, kg, and principal inertias, kg·m².
    pub mass_kg: f64,
    /// Principal inertias (roll, pitch, yaw), kg·m².
    pub inertia: [f64; 3],
    /// Reduced plant: the unsprung corners' mass properties in the chassis body's
    /// frame, carried by the chassis body with its own (`None`: multibody, the corners
    /// are bodies of their own).
    pub unsprung: Option<MassProperties>,
}

impl Unit {
    /// The chassis body's mass properties: its own (mass `mass_kg`, principal
    /// inertias `inertia` at its origin) and, in the reduced plant, the corners'.
    #[must_use]
    pub fn body_mass_properties(&self) -> MassProperties {
        let [ix, iy, iz] = self.inertia;
        let own = MassProperties::new(
            Vector::ZERO,
            r(self.mass_kg),
            Vector::new(r(ix), r(iy), r(iz)),
        );
        self.unsprung.map_or(own, |u| own + u)
    }
}

impl Unit {
    /// World position of a unit-frame point `p` given the chassis body.
    pub fn point(&self, rb: &RigidBody, p: Vector) -> Vector {
        rb.translation() + *rb.rotation() * (p - self.com)
    }
}

/// How a corner's wheel hangs off its chassis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Strut {
    /// Multibody: the corner is a body of its own (strut, knuckle and wheel) on a
    /// prismatic joint of the chassis' multibody, its spring and damper the joint's.
    Joint(MultibodyJointHandle),
    /// Reduced: the corner's unsprung mass slides along the chassis' z through its
    /// anchor, a state the plant integrates ([`RayStrut`]).
    Ray(RayStrut),
}

/// The reduced plant's suspension of one corner: the unsprung mass `m_u` at travel `q`
/// (up +) along the chassis' z from its anchor, under the spring–damper
/// `−k (q − q_rest) − c q̇`, the bump stops beyond `±travel`, gravity, the tire's
/// normal load and the anchor's own acceleration (the chassis body carries `m_u` at
/// the anchor, so `−m_u q̈` along z is what the corner adds to it):
///
/// `m_u (q̈ + a_anchor·z) = F_tire·z − m_u g z_z − k (q − q_rest) − c q̇ − F_bump`,
///
/// integrated by semi-implicit Euler with the spring and damper implicit (as Rapier
/// integrates the multibody's joint spring), the tire and bump-stop forces explicit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayStrut {
    /// The wheel centre at zero travel, chassis body frame, m.
    pub anchor: Vector,
    /// Travel from the anchor along the chassis' z, m (up: compression).
    pub q_m: f64,
    /// Its rate, m/s.
    pub rate_mps: f64,
    /// Spring stiffness, N/m.
    pub stiffness_n_per_m: f64,
    /// The spring's rest travel (preload: at zero travel it carries the static load), m.
    pub rest_m: f64,
    /// The unsprung mass, kg.
    pub mass_kg: f64,
    /// The anchor's velocity along the chassis' z after the last step (NaN before the
    /// first), m/s.
    pub anchor_vz_mps: f64,
}

/// A built corner.
#[derive(Debug, Clone)]
pub struct Corner {
    /// Index of the unit it belongs to.
    pub unit: usize,
    /// The body that carries the wheel: multibody, the corner's own (its origin the
    /// wheel centre, its Y the axle); reduced, the chassis ([`Strut::Ray`] says where
    /// the wheel centre is on it).
    pub carrier: RigidBodyHandle,
    /// The wheel's spin.
    pub spin: WheelSpin,
    /// Steering group.
    pub steer: Steer,
    /// Drive torque acts here.
    pub driven: bool,
    /// The tire.
    pub tire: Tire,
    /// Its relaxation state.
    pub lag: SlipLag,
    /// The vehicle file's friction coefficient (a surface may override it).
    pub friction_coefficient: f64,
    /// Rolling radius, m.
    pub radius_m: f64,
    /// Tire vertical stiffness, N/m, and damping, N·s/m.
    pub tire_kz: f64,
    /// Tire vertical damping, N·s/m.
    pub tire_cz: f64,
    /// The corner's suspension.
    pub strut: Strut,
    /// Suspension travel each way, m, and the bump stops' stiffness, N/m.
    pub travel_m: f64,
    /// Bump-stop stiffness, N/m.
    pub bump_stop_n_per_m: f64,
    /// Suspension damping, N·s/m (a joint damper, set once the multibody is complete).
    pub damping_ns_per_m: f64,
    /// Normal load of the last step, N.
    pub normal_load_n: f64,
    /// On the vehicle's left side.
    pub left: bool,
    /// The last step's tire force: contact point and force (world), for telemetry.
    pub last_force: ([f64; 3], [f64; 3]),
    /// The last step's tire forces and slips in the wheel frame (zero off the ground).
    pub last_tire: TireForces,
}

/// Wheel and tire data shared by the corners of a vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelDef {
    /// Rolling radius, m.
    pub radius_m: f64,
    /// Spin inertia, kg·m².
    pub inertia_kgm2: f64,
    /// Friction coefficient on the vehicle file's surface.
    pub friction_coefficient: f64,
}

/// How the reduced plant's trailer hangs on the hitch. Measured (`tests/it/fidelity.rs`,
/// the benches): the impulse joint holds the hitch to 1e-7 m, lands the truck and
/// trailer as near the multibody's as the link does, and costs a third less per step,
/// so it is the default.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum HitchJoint {
    /// A revolute of a two-link multibody (reduced coordinates: exact).
    Multibody,
    /// An impulse joint (Rapier's iterative solver).
    #[default]
    Impulse,
}

/// The hitch as built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hitch {
    /// A link of the multibody.
    Multibody(MultibodyJointHandle),
    /// An impulse joint.
    Impulse(ImpulseJointHandle),
}

/// Builds units into a multibody (or, reduced, into rigid chassis).
pub struct Builder<'a> {
    /// The world's bodies.
    pub bodies: &'a mut RigidBodySet,
    /// The world's multibody joints.
    pub joints: &'a mut MultibodyJointSet,
    /// The world's impulse joints (a reduced plant's impulse hitch).
    pub impulse_joints: &'a mut ImpulseJointSet,
    /// Reduced: rigid chassis with ray struts (and this hitch); `None`: the multibody.
    pub reduced: Option<HitchJoint>,
    /// Suspension data.
    pub suspension: &'a Suspension,
    /// Wheel data.
    pub wheel: WheelDef,
    /// The tire models.
    pub tires: TireSetup,
    /// Corners built so far.
    pub corners: Vec<Corner>,
    /// The hitch joint, once a trailer is added.
    pub hitch: Option<Hitch>,
}

fn unsprung_mass(s: &Suspension) -> f64 {
    s.wheel_mass_kg + STRUT_MASS_KG + KNUCKLE_MASS_KG
}

impl Builder<'_> {
    /// Height of a corner's wheel centre above ground at ride height, m.
    fn wheel_height(&self, c: &CornerDef) -> f64 {
        self.wheel.radius_m - c.static_load_n / self.suspension.tire_vertical_stiffness_n_per_m
    }

    /// Adds unit `def` whose frame is `pose` (world). `parent`: the chassis to hang it
    /// from, with the hitch point in both unit frames (`parent unit`, `this unit`).
    pub fn add_unit(
        &mut self,
        index: usize,
        def: &UnitDef,
        pose: Pose,
        parent: Option<(Unit, Vector, Vector)>,
    ) -> Unit {
        let mu = unsprung_mass(self.suspension);
        let wheel_pos = |c: &CornerDef| Vector::new(r(c.x_m), r(c.y_m), r(self.wheel_height(c)));
        let m_chassis = def.mass_kg - mu * to_f64_len(def.corners.len());
        // Chassis CoM so that the whole unit's CoM is at `cog`.
        let first_moment = def
            .corners
            .iter()
            .fold(Vector::ZERO, |acc, c| acc + wheel_pos(c) * r(mu));
        let com = (def.cog * r(def.mass_kg) - first_moment) / r(m_chassis);
        // Yaw inertia: the file's is the whole unit's about its CoG.
        let planar = |p: Vector| {
            let q = p - def.cog;
            d(q.x * q.x + q.y * q.y)
        };
        let iz_unsprung: f64 = def.corners.iter().map(|c| mu * planar(wheel_pos(c))).sum();
        let iz_chassis =
            (def.iz_kgm2 - iz_unsprung - m_chassis * planar(com)).max(0.1 * def.iz_kgm2);
        let (len, wid) = def.size_m;
        let hgt = 2.0 * d(def.cog.z);
        let ix = m_chassis * (wid * wid + hgt * hgt) / 12.0;
        let iy = m_chassis * (len * len + hgt * hgt) / 12.0;
        // Reduced: the chassis body carries its corners' unsprung masses at their
        // anchors (with the inertia the multibody's corner bodies have).
        let unsprung = self.reduced.map(|_| {
            def.corners
                .iter()
                .fold(MassProperties::default(), |acc, c| {
                    acc + corner_mass_properties(mu, self.wheel.inertia_kgm2, wheel_pos(c) - com)
                })
        });
        let mut unit = Unit {
            chassis: RigidBodyHandle::invalid(),
            com,
            mass_kg: m_chassis,
            inertia: [ix, iy, iz_chassis],
            unsprung,
        };
        let chassis = self.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(pose * Pose::from_translation(com))
                .additional_mass_properties(unit.body_mass_properties())
                .can_sleep(false),
        );
        unit.chassis = chassis;
        if let Some((p, hitch_parent, hitch_self)) = parent {
            let hitch = GenericJointBuilder::new(
                JointAxesMask::LIN_X
                    | JointAxesMask::LIN_Y
                    | JointAxesMask::LIN_Z
                    | JointAxesMask::ANG_X
                    | JointAxesMask::ANG_Y,
            )
            .local_anchor1(hitch_parent - p.com)
            .local_anchor2(hitch_self - com)
            .limits(JointAxis::AngZ, [r(-HITCH_LIMIT_RAD), r(HITCH_LIMIT_RAD)]);
            self.hitch = match self.reduced {
                Some(HitchJoint::Impulse) => Some(Hitch::Impulse(
                    self.impulse_joints.insert(p.chassis, chassis, hitch, true),
                )),
                _ => self
                    .joints
                    .insert(p.chassis, chassis, hitch, true)
                    .map(Hitch::Multibody),
            };
        }
        for c in &def.corners {
            self.add_corner(index, unit, c, pose);
        }
        unit
    }

    fn add_corner(&mut self, index: usize, unit: Unit, c: &CornerDef, pose: Pose) {
        let s = self.suspension;
        let mu = unsprung_mass(s);
        let sprung = c.static_load_n / GRAVITY_MPS2 - mu;
        let omega = std::f64::consts::TAU * s.natural_frequency_hz;
        let k = sprung * omega * omega;
        let damp = 2.0 * s.damping_ratio * (sprung * k).sqrt();
        let centre = Vector::new(r(c.x_m), r(c.y_m), r(self.wheel_height(c)));
        let anchor = centre - unit.com;
        let body_pose = pose * Pose::from_translation(centre);
        // Preload: at coordinate 0 the spring carries the corner's sprung load.
        let rest = -(c.static_load_n - mu * GRAVITY_MPS2) / k;
        // The wheel's transverse inertia (half its spin inertia: a disc) rides on the
        // corner body; about the axle (the body's Y) the wheel turns on its bearing, and
        // that inertia is the tire module's spin state.
        let iw = self.wheel.inertia_kgm2;
        let (carrier, strut) = if self.reduced.is_some() {
            let strut = RayStrut {
                anchor,
                q_m: 0.0,
                rate_mps: 0.0,
                stiffness_n_per_m: k,
                rest_m: rest,
                mass_kg: mu,
                anchor_vz_mps: f64::NAN,
            };
            (unit.chassis, Strut::Ray(strut))
        } else {
            let body = self.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(body_pose)
                    .additional_mass_properties(corner_mass_properties(mu, iw, Vector::ZERO))
                    .can_sleep(false),
            );
            let joint = GenericJointBuilder::new(
                JointAxesMask::LIN_X
                    | JointAxesMask::LIN_Y
                    | JointAxesMask::ANG_X
                    | JointAxesMask::ANG_Y
                    | JointAxesMask::ANG_Z,
            )
            .local_anchor1(anchor);
            let Some(strut_joint) = self.joints.insert(unit.chassis, body, joint, true) else {
                return;
            };
            // Spring and damper in generalized coordinates (LinZ is the joint's one DoF).
            if let Some((mb, id)) = self.joints.get_mut(strut_joint)
                && let Some(l) = mb.link_mut(id)
            {
                l.joint.set_spring(LIN_Z, r(k), r(rest));
            }
            (body, Strut::Joint(strut_joint))
        };
        let tire = self.tire_for(c);
        self.corners.push(Corner {
            unit: index,
            carrier,
            spin: WheelSpin::rolling(0.0, iw, self.wheel.radius_m),
            steer: c.steer,
            driven: c.driven,
            tire,
            lag: SlipLag::default(),
            friction_coefficient: self.wheel.friction_coefficient,
            radius_m: self.wheel.radius_m,
            tire_kz: s.tire_vertical_stiffness_n_per_m,
            tire_cz: s.tire_vertical_damping_ns_per_m,
            strut,
            travel_m: s.travel_m,
            bump_stop_n_per_m: BUMP_STOP_RATIO * k,
            damping_ns_per_m: damp,
            normal_load_n: c.static_load_n,
            left: c.y_m > 0.0,
            last_force: ([0.0; 3], [0.0; 3]),
            last_tire: TireForces::default(),
        });
    }
}

impl Builder<'_> {
    fn tire_for(&self, c: &CornerDef) -> Tire {
        mount_tire(&self.tires, self.wheel.friction_coefficient, c)
    }
}

/// The tire of corner `c`: linear with the axle's stiffness, or the axle's Magic
/// Formula (its `λ_Ky` matched to that stiffness at the static load if asked; a mirror
/// image on the side its data do not describe).
#[must_use]
pub fn mount_tire(tires: &TireSetup, friction_coefficient: f64, c: &CornerDef) -> Tire {
    let ca = c.cornering_stiffness_n_per_rad;
    let linear = TireParams {
        cornering_stiffness_n_per_rad: ca,
        longitudinal_stiffness_n: LONGITUDINAL_OVER_CORNERING * ca,
        friction_coefficient,
        min_speed_mps: TIRE_MIN_SPEED_MPS,
    };
    let Some((mut coefficients, right_handed)) = tires
        .magic_formula
        .as_ref()
        .and_then(|axles| axles[c.axle as usize])
    else {
        return Tire {
            model: TireModel::Linear(linear),
            relaxation_m: tires.relaxation_m,
        };
    };
    if tires.match_cornering_stiffness {
        let ky = coefficients
            .cornering_stiffness(c.static_load_n, &Road::NOMINAL)
            .abs();
        if ky > 0.0 && ca > 0.0 {
            coefficients.lambda_ky *= ca / ky;
        }
    }
    let left = c.y_m > 0.0;
    Tire {
        model: TireModel::MagicFormula(Box::new(MagicFormulaTire {
            coefficients,
            mirrored: left == right_handed,
            min_speed_mps: TIRE_MIN_SPEED_MPS,
        })),
        relaxation_m: (0.0, 0.0),
    }
}

/// One corner's unsprung mass `mu` with its inertia (the strut and knuckle's own, the
/// wheel's transverse half of its spin inertia: a disc; about the axle the wheel turns
/// on its bearing, and that inertia is the tire module's spin state), centred at `at`.
fn corner_mass_properties(mu: f64, wheel_inertia_kgm2: f64, at: Vector) -> MassProperties {
    let small = CORNER_BODY_INERTIA_KGM2;
    let iw = wheel_inertia_kgm2;
    MassProperties::new(
        at,
        r(mu),
        Vector::new(r(small + 0.5 * iw), r(small), r(small + 0.5 * iw)),
    )
}

/// `n` as `f64`.
#[allow(clippy::cast_precision_loss)]
fn to_f64_len(n: usize) -> f64 {
    n as f64
}

/// One steered wheel's inertia about its kingpin (the vertical through the wheel
/// centre): the corner body's own and half the wheel's spin inertia (a disc), kg·m².
#[must_use]
pub fn kingpin_inertia(wheel_inertia_kgm2: f64) -> f64 {
    CORNER_BODY_INERTIA_KGM2 + 0.5 * wheel_inertia_kgm2
}

/// How a vehicle starts: heading and forward speed of the first unit, and the hitch
/// angle with the trailer's hitch-to-axle length (truck).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Heading of the first unit, rad.
    pub heading_rad: f64,
    /// Forward speed, m/s.
    pub speed_mps: f64,
    /// Hitch angle ψ − θ, rad (0 without a trailer).
    pub hitch_angle_rad: f64,
    /// The trailer's hitch-to-axle length, m (`None` without a trailer).
    pub hitch_to_axle_m: Option<f64>,
    /// Placed on a road's surface (velocity along the chassis, not the level heading).
    pub on_road: bool,
    /// The hitch point in the trailer's unit frame (truck).
    pub trailer_hitch: Option<Vector>,
}

/// Readies the built vehicle to run: no default joint damping (exact dynamics), each
/// strut's damper on its `LinZ` DoF, the hitch angle applied (when there is a hitch),
/// and the initial velocities (the hitch rate from the kinematic model (8.70) with the
/// truck not yet turning). A reduced plant's car is a lone body, its truck a two-link
/// multibody or two bodies on an impulse joint.
pub fn start(
    joints: &mut MultibodyJointSet,
    bodies: &mut RigidBodySet,
    units: &[Unit],
    corners: &[Corner],
    hitch: Option<Hitch>,
    start: Start,
) {
    let Some(root) = units.first() else {
        return;
    };
    // Along the chassis on the ground (a road's grade); level ground: the heading.
    let v_world = if start.on_road {
        *bodies[root.chassis].rotation() * Vector::new(r(start.speed_mps), 0.0, 0.0)
    } else {
        Rotation::from_rotation_z(r(start.heading_rad)) * Vector::new(r(start.speed_mps), 0.0, 0.0)
    };
    // ψ̇ − θ̇ of (8.70) with θ̇ = 0.
    let hitch_rate = start.hitch_to_axle_m.map_or(0.0, |li| {
        -(start.speed_mps / li) * start.hitch_angle_rad.sin()
    });
    if let Some(link) = joints.rigid_body_link(root.chassis).copied()
        && let Some(mb) = joints.get_multibody_mut(link.multibody)
    {
        mb.damping_mut().fill(0.0);
        // Suspension dampers (LinZ, the strut joint's one DoF).
        for c in corners {
            if !matches!(c.strut, Strut::Joint(_)) {
                continue;
            }
            let strut = mb
                .links()
                .find(|l| l.rigid_body_handle() == c.carrier)
                .map(|l| l.assembly_id());
            if let Some(dof) = strut {
                mb.damping_mut()[dof] = r(c.damping_ns_per_m);
            }
        }
        let hitch_dof = matches!(hitch, Some(Hitch::Multibody(_)))
            .then(|| units.get(1))
            .flatten()
            .and_then(|u| {
                mb.links()
                    .find(|l| l.rigid_body_handle() == u.chassis)
                    .map(|l| l.assembly_id())
            });
        if let Some(dof) = hitch_dof {
            let mut disp = vec![0.0; mb.ndofs()];
            disp[dof] = r(start.hitch_angle_rad);
            mb.apply_displacements(&disp);
            mb.forward_kinematics(bodies, true);
            mb.update_rigid_bodies(bodies, true);
        }
        let mut gv = mb.generalized_velocity_mut();
        gv[0] = v_world.x;
        gv[1] = v_world.y;
        gv[2] = v_world.z;
        if let Some(dof) = hitch_dof {
            gv[dof] = r(hitch_rate);
        }
    } else {
        // Lone rigid chassis (reduced): the chassis moves as one body along the
        // heading; a trailer on an impulse hitch turns about the hitch point.
        bodies[root.chassis].set_linvel(v_world, true);
        if let (Some(Hitch::Impulse(_)), Some(trailer), Some(at)) =
            (hitch, units.get(1), start.trailer_hitch)
        {
            let hitch_world = trailer.point(&bodies[trailer.chassis], at);
            let turn = Rotation::from_axis_angle(Vector::Z, r(start.hitch_angle_rad));
            let rb = &mut bodies[trailer.chassis];
            let pose = *rb.position();
            let rotated = Pose::from_parts(
                hitch_world + turn * (pose.translation - hitch_world),
                turn * pose.rotation,
            );
            rb.set_position(rotated, true);
            let w = Vector::new(0.0, 0.0, r(hitch_rate));
            let com = rb.center_of_mass();
            rb.set_linvel(v_world + w.cross(com - hitch_world), true);
            rb.set_angvel(w, true);
        }
    }
}
