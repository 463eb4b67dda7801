//! The force passes of one physics step, in the order [`RapierPlant`]'s `step` runs
//! them: user forces cleared; tires (ray-cast contact, normal load, slips, forces at
//! the contact point) with the drive torques and the wheels' spin; bump stops; drag;
//! the world's disturbances; and, before them, the plant events that are due.

use rapier3d::prelude::*;

use super::RapierPlant;
use super::assembly::{self, Corner, RayStrut, Steer, Strut, d, r};
use crate::files::world::DisturbanceChannel;
use crate::model::GRAVITY_MPS2;
use crate::plant::tire::{ContactState, Road};

impl RapierPlant {
    /// Resets the user forces of every body of the vehicle.
    pub(super) fn clear_forces(&mut self) {
        let handles = self
            .units
            .iter()
            .map(|u| u.chassis)
            .chain(self.corners.iter().map(|c| c.carrier));
        for h in handles {
            if let Some(rb) = self.bodies.get_mut(h) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
    }

    /// The steer angle and rate of a corner's axle, rad and rad/s.
    pub(super) fn steer_of(&self, c: &Corner) -> (f64, f64) {
        match c.steer {
            Steer::Fixed => (0.0, 0.0),
            Steer::Front => (
                self.actuators.servo_front.angle(),
                self.actuators.servo_front.rate(),
            ),
            Steer::Rear => (
                self.actuators.servo_rear.angle(),
                self.actuators.servo_rear.rate(),
            ),
        }
    }

    /// Where corner `c`'s wheel centre is and how its carrier moves: the corner body's
    /// (multibody), or the chassis' with the strut's travel along its z (reduced).
    pub(super) fn wheel_frame(&self, c: &Corner) -> Option<WheelFrame> {
        let rb = self.bodies.get(c.carrier)?;
        let rotation = *rb.rotation();
        Some(match c.strut {
            Strut::Joint(_) => WheelFrame {
                center: rb.translation(),
                rotation,
                linvel: rb.linvel(),
                angvel: rb.angvel(),
            },
            Strut::Ray(s) => {
                let z = rotation * Vector::Z;
                let center = rb.translation() + rotation * s.anchor + z * r(s.q_m);
                WheelFrame {
                    center,
                    rotation,
                    linvel: rb.velocity_at_point(center) + z * r(s.rate_mps),
                    angvel: rb.angvel(),
                }
            }
        })
    }

    /// Tire forces, drive torques and the wheels' spin; `torque_nm(corner)` is each
    /// driven wheel's torque. Returns the gyroscopic moments about the front and the
    /// rear kingpins, N·m (for the servos).
    pub(super) fn apply_tires_and_drive(
        &mut self,
        torque_nm: impl Fn(&Corner) -> f64,
    ) -> (f64, f64) {
        let dt = d(self.params.dt);
        let mut kingpin = (0.0, 0.0);
        for i in 0..self.corners.len() {
            let c = &self.corners[i];
            let Some(frame) = self.wheel_frame(c) else {
                continue;
            };
            let (steer, steer_rate) = self.steer_of(c);
            let center = frame.center;
            let up = frame.rotation * Vector::Z;
            let knuckle = frame.rotation * Rotation::from_rotation_z(r(steer));
            let axle = knuckle * Vector::Y;
            // The knuckle turns with the carrier and about the kingpin.
            let body_rate = frame.angvel + up * r(steer_rate);
            let carrier_rate = d(body_rate.dot(axle));
            let drive = if c.driven { torque_nm(c) } else { 0.0 };
            let mut applied = (Vector::ZERO, center, 0.0);
            // Off the ground the carcass relaxes: the lag restarts from zero slip.
            let mut new_lag = crate::plant::tire::SlipLag::default();
            let mut tire_state = crate::plant::tire::TireForces::default();
            if let Some(hit) = self
                .ground
                .cast_down(&self.colliders, center, 2.0 * c.radius_m)
            {
                let (dist, n) = (hit.distance_m, hit.normal);
                let pen = c.radius_m - dist;
                // Forces act at the rolling radius R below the centre along the normal,
                // the R of the design models' F_x = T/R.
                let contact = center - n * r(c.radius_m);
                let v_center = frame.linvel;
                let fz = (c.tire_kz * pen - c.tire_cz * d(v_center.dot(n))).max(0.0);
                if pen > 0.0 && fz > 0.0 {
                    // Wheel heading on the ground plane (the knuckle's, which steers).
                    let heading = knuckle * Vector::X;
                    let fwd = (heading - n * heading.dot(n)).normalize_or_zero();
                    let lat = n.cross(fwd);
                    let surface = self.ground.surface(d(contact.x), d(contact.y));
                    let road = Road {
                        stiffness_scale: surface.stiffness_scale * self.stiffness_scale,
                        friction: surface
                            .friction_coefficient
                            .or(hit.road_friction)
                            .unwrap_or(c.friction_coefficient),
                    };
                    // Spin speed at the end of the step under the drive torque alone;
                    // the tire force's share is solved implicitly.
                    let (spin_speed, compliance) = c.spin.predicted(carrier_rate, drive, dt);
                    let state = ContactState {
                        v_long_mps: d(v_center.dot(fwd)),
                        v_lat_mps: d(v_center.dot(lat)),
                        spin_speed_mps: spin_speed,
                        normal_load_n: fz,
                        spin_compliance_m_per_n: compliance,
                    };
                    let mut lag = c.lag;
                    let tf = c.tire.forces(&road, &state, &mut lag, dt);
                    new_lag = lag;
                    tire_state = tf;
                    let force = fwd * r(tf.fx_n) + lat * r(tf.fy_n) + n * r(fz);
                    applied = (force, contact, fz);
                }
            }
            let (force, point, fz) = applied;
            // The force's moment about the axle turns the wheel, not its carrier: the
            // carrier takes the reaction of the wheel's spin acceleration (drive plus
            // that moment) and the gyroscopic moment of the spinning wheel, whose part
            // about a steered wheel's kingpin acts on the steering instead.
            let axial = d((point - center).cross(force).dot(axle));
            let spin_torque = drive + axial;
            let h = axle * r(c.spin.momentum());
            let mut gyro = -body_rate.cross(h);
            let servo_moment = match c.steer {
                Steer::Fixed => None,
                Steer::Front => Some(&mut kingpin.0),
                Steer::Rear => Some(&mut kingpin.1),
            };
            if let Some(m) = servo_moment {
                let about_kingpin = d(gyro.dot(up));
                *m += about_kingpin;
                gyro -= up * r(about_kingpin);
            }
            let torque = axle * r(-spin_torque) + gyro;
            let carrier_h = c.carrier;
            let strut = match c.strut {
                Strut::Ray(s) => Some(self.advance_ray_strut(c, s, force, dt)),
                Strut::Joint(_) => None,
            };
            if let Some(rb) = self.bodies.get_mut(carrier_h) {
                rb.add_force_at_point(force, point, false);
                rb.add_torque(torque, false);
                if let Some((_, inertial, anchor)) = strut {
                    rb.add_force_at_point(inertial, anchor, false);
                }
            }
            let c = &mut self.corners[i];
            if let Some((s, _, _)) = strut {
                c.strut = Strut::Ray(s);
            }
            c.spin.advance(spin_torque, carrier_rate, dt);
            c.lag = new_lag;
            c.last_tire = tire_state;
            c.normal_load_n = fz;
            c.last_force = (
                [d(point.x), d(point.y), d(point.z)],
                [d(force.x), d(force.y), d(force.z)],
            );
        }
        kingpin
    }

    /// One step of a reduced plant's strut ([`RayStrut`]) under the tire force
    /// `tire` (world) that acts on its corner this step: the strut advanced, and the
    /// force it adds to the chassis (`−m_u q̈` along z) with its point (the anchor).
    fn advance_ray_strut(
        &self,
        c: &Corner,
        mut s: RayStrut,
        tire: Vector,
        dt: f64,
    ) -> (RayStrut, Vector, Vector) {
        let Some(rb) = self.bodies.get(c.carrier) else {
            return (s, Vector::ZERO, Vector::ZERO);
        };
        let z = *rb.rotation() * Vector::Z;
        let anchor = rb.translation() + *rb.rotation() * s.anchor;
        let anchor_vz = d(rb.velocity_at_point(anchor).dot(z));
        // The anchor's acceleration along z over the last step (one step late).
        let accel = if s.anchor_vz_mps.is_finite() && dt > 0.0 {
            (anchor_vz - s.anchor_vz_mps) / dt
        } else {
            0.0
        };
        s.anchor_vz_mps = anchor_vz;
        let (m, k, damping) = (s.mass_kg, s.stiffness_n_per_m, c.damping_ns_per_m);
        let over = s.q_m - s.q_m.clamp(-c.travel_m, c.travel_m);
        let explicit = d(tire.dot(z)) - m * GRAVITY_MPS2 * d(z.z) - m * accel
            + k * (s.rest_m - s.q_m)
            - c.bump_stop_n_per_m * over;
        let rate = (m * s.rate_mps + dt * explicit) / (m + dt * damping + dt * dt * k);
        let qdd = if dt > 0.0 {
            (rate - s.rate_mps) / dt
        } else {
            0.0
        };
        s.rate_mps = rate;
        s.q_m += dt * rate;
        (s, z * r(-m * qdd), anchor)
    }

    /// Bump stops: beyond the travel, a stiff spring between chassis and strut body
    /// (the multibody's; a reduced plant's strut has its own in [`RayStrut`]).
    pub(super) fn apply_bump_stops(&mut self) {
        for c in &self.corners {
            let Strut::Joint(joint) = c.strut else {
                continue;
            };
            let Some((mb, id)) = self.multibody_joints.get(joint) else {
                continue;
            };
            let Some(q) = mb.link(id).map(|l| d(l.joint.coords()[assembly::LIN_Z])) else {
                continue;
            };
            let over = q - q.clamp(-c.travel_m, c.travel_m);
            if over == 0.0 {
                continue;
            }
            let Some(chassis) = self.units.get(c.unit).map(|u| u.chassis) else {
                continue;
            };
            let (Some(axis), Some(at)) = (
                self.bodies.get(chassis).map(|b| *b.rotation() * Vector::Z),
                self.bodies.get(c.carrier).map(|b| b.translation()),
            ) else {
                continue;
            };
            let force = axis * r(-c.bump_stop_n_per_m * over);
            if let Some(rb) = self.bodies.get_mut(c.carrier) {
                rb.add_force(force, false);
            }
            if let Some(rb) = self.bodies.get_mut(chassis) {
                rb.add_force_at_point(-force, at, false);
            }
        }
    }

    /// Applies the events that are due (payload on the first chassis, tire stiffness).
    pub(super) fn apply_events(&mut self) {
        while self
            .pending_events
            .last()
            .is_some_and(|e| e.t_s <= self.t_s + 1e-12)
        {
            let Some(e) = self.pending_events.pop() else {
                break;
            };
            if let Some(k) = e.cornering_scale {
                self.stiffness_scale = k;
            }
            if let Some(payload) = e.payload_kg
                && let Some(u) = self.units.first_mut()
            {
                let m = u.mass_kg + payload;
                let s = m / u.mass_kg;
                let [ix, iy, iz] = u.inertia.map(|i| i * s);
                u.mass_kg = m;
                u.inertia = [ix, iy, iz];
                let props = u.body_mass_properties();
                if let Some(rb) = self.bodies.get_mut(u.chassis) {
                    rb.set_additional_mass_properties(props, false);
                }
            }
        }
    }

    /// The world's disturbances at the current time, on the first chassis' CoM (forces
    /// in its body frame, the torque about the vertical).
    pub(super) fn apply_disturbances(&mut self) {
        if self.disturbances.is_empty() {
            return;
        }
        let mut d = [0.0; 3];
        for (i, spec) in self.disturbances.iter().enumerate() {
            let v = spec.value(self.t_s, self.seed, i);
            match spec.channel {
                DisturbanceChannel::Fx => d[0] += v,
                DisturbanceChannel::Fy => d[1] += v,
                DisturbanceChannel::Mz => d[2] += v,
            }
        }
        self.last_disturbance = d;
        if let Some(h) = self.units.first().map(|u| u.chassis)
            && let Some(rb) = self.bodies.get_mut(h)
        {
            let f = *rb.rotation() * Vector::new(r(d[0]), r(d[1]), 0.0);
            rb.add_force(f, false);
            rb.add_torque(Vector::new(0.0, 0.0, r(d[2])), false);
        }
    }

    /// Aerodynamic drag `−c_a V|V|` along the first chassis' heading, at its CoM.
    pub(super) fn apply_drag(&mut self) {
        if self.drag_kg_per_m == 0.0 {
            return;
        }
        let drag = self.drag_kg_per_m;
        if let Some(h) = self.units.first().map(|u| u.chassis)
            && let Some(rb) = self.bodies.get_mut(h)
        {
            let fwd = *rb.rotation() * Vector::X;
            let v = d(rb.linvel().dot(fwd));
            rb.add_force(fwd * r(-drag * v * v.abs()), false);
        }
    }
}

/// A corner's wheel centre and its carrier's rotation and velocities (world).
#[derive(Debug, Clone, Copy)]
pub(super) struct WheelFrame {
    /// The wheel centre.
    pub center: Vector,
    /// The carrier's rotation (the axle is its Y turned by the steer).
    pub rotation: Rotation,
    /// The wheel centre's velocity.
    pub linvel: Vector,
    /// The carrier's angular velocity.
    pub angvel: Vector,
}
