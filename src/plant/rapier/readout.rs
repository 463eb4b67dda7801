//! What the plant reads off its bodies: the design state (car and 4WS: the CoG's
//! `[X, Y, V_x, V_y, ψ, r]`; truck: the rear-axle and trailer-axle points), the
//! headings made continuous, the tire states and loads, the poses for the viewer, and
//! whether a chassis rolled over.

use nalgebra::DVector;
use rapier3d::prelude::*;

use super::assembly::{Unit, d, r};
use super::{ROLLOVER_UP_Z, RapierPlant};
use crate::plant::BodyPose;

/// Where the design states are read on the bodies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Readout {
    /// Car and 4WS: `[X, Y, V_x, V_y, ψ, r]` of the CoG (unit-frame point).
    Planar { cog: Vector },
    /// Truck–trailer: `[x_t, y_t, θ, x_i, y_i, ψ]`, truck rear-axle centre and trailer
    /// axle centre (unit-frame points of units 0 and 1).
    Truck {
        rear_axle: Vector,
        trailer_axle: Vector,
    },
}

impl RapierPlant {
    pub(super) fn unit_body(&self, i: usize) -> Option<(&Unit, &RigidBody)> {
        let u = self.units.get(i)?;
        Some((u, self.bodies.get(u.chassis)?))
    }

    /// Indices of the headings in the plant's state (car, 4WS: ψ; truck: θ, ψ).
    pub(super) fn heading_indices(&self) -> &'static [usize] {
        match self.readout {
            Readout::Planar { .. } => &[4],
            Readout::Truck { .. } => &[2, 5],
        }
    }

    /// Makes the headings of `next` (read as `atan2`, in `(−π, π]`) continuous with
    /// those of `prev`: the plant's headings count whole turns, like the design model's.
    pub(super) fn unwrap_headings(&self, prev: &DVector<f64>, next: &mut DVector<f64>) {
        for &i in self.heading_indices() {
            if prev[i].is_finite() {
                next[i] = crate::math::angle::unwrap_near(prev[i], next[i]);
            }
        }
    }

    /// The design-coordinate truth, headings in `(−π, π]` ([`Self::unwrap_headings`]
    /// makes them continuous).
    pub(super) fn read_truth(&self) -> DVector<f64> {
        let heading = |rb: &RigidBody| {
            let fwd = *rb.rotation() * Vector::X;
            d(fwd.y).atan2(d(fwd.x))
        };
        match self.readout {
            Readout::Planar { cog } => {
                let Some((u, rb)) = self.unit_body(0) else {
                    return DVector::from_element(6, f64::NAN);
                };
                let p = u.point(rb, cog);
                let v = rb.velocity_at_point(p);
                let psi = heading(rb);
                let (s, c) = psi.sin_cos();
                let (vxw, vyw) = (d(v.x), d(v.y));
                DVector::from_column_slice(&[
                    d(p.x),
                    d(p.y),
                    c * vxw + s * vyw,
                    -s * vxw + c * vyw,
                    psi,
                    d(rb.angvel().z),
                ])
            }
            Readout::Truck {
                rear_axle,
                trailer_axle,
            } => {
                let (Some((ut, rt)), Some((ui, ri))) = (self.unit_body(0), self.unit_body(1))
                else {
                    return DVector::from_element(6, f64::NAN);
                };
                let pt = ut.point(rt, rear_axle);
                let pi = ui.point(ri, trailer_axle);
                DVector::from_column_slice(&[
                    d(pt.x),
                    d(pt.y),
                    heading(rt),
                    d(pi.x),
                    d(pi.y),
                    heading(ri),
                ])
            }
        }
    }

    /// The truck's rear-axle speed along its heading (car, 4WS: `V_x`), m/s.
    pub(super) fn forward_speed(&self) -> f64 {
        match self.readout {
            Readout::Planar { .. } => self.truth[2],
            Readout::Truck { rear_axle, .. } => self.unit_body(0).map_or(0.0, |(u, rb)| {
                let v = rb.velocity_at_point(u.point(rb, rear_axle));
                d(v.dot(*rb.rotation() * Vector::X))
            }),
        }
    }

    /// The last step's tire forces and slips per corner, in the wheel frame (same
    /// order as [`Self::normal_loads`]).
    #[must_use]
    pub fn tire_states(&self) -> Vec<crate::plant::tire::TireForces> {
        self.corners.iter().map(|c| c.last_tire).collect()
    }

    /// Each corner's short name, in corner order: an axle's left then right wheel,
    /// `fl`, `fr`, `rl`, `rr` on the first unit (a further axle `r3l`, …), `tl`, `tr`
    /// on the trailer.
    #[must_use]
    pub fn corner_names(&self) -> Vec<String> {
        let mut seen = vec![0_usize; self.units.len().max(1)];
        self.corners
            .iter()
            .map(|c| {
                let k = seen.get(c.unit).copied().unwrap_or(0);
                if let Some(n) = seen.get_mut(c.unit) {
                    *n += 1;
                }
                let axle = match (c.unit, k / 2) {
                    (0, 0) => "f".to_owned(),
                    (0, 1) => "r".to_owned(),
                    (0, a) => format!("r{}", a + 1),
                    (_, 0) => "t".to_owned(),
                    (_, a) => format!("t{}", a + 1),
                };
                format!("{axle}{}", if c.left { "l" } else { "r" })
            })
            .collect()
    }

    /// Whether each wheel of the (first) unit on one side is off the ground: `[left,
    /// right]` (two-wheel lift, the onset of tip-up).
    #[must_use]
    pub fn side_lifted(&self) -> [bool; 2] {
        let side = |left: bool| {
            let mut wheels = self
                .corners
                .iter()
                .filter(|c| c.unit == 0 && c.left == left);
            wheels.clone().next().is_some() && wheels.all(|c| c.normal_load_n <= 0.0)
        };
        [side(true), side(false)]
    }

    /// Normal loads of the last step, N (same order).
    #[must_use]
    pub fn normal_loads(&self) -> Vec<f64> {
        self.corners.iter().map(|c| c.normal_load_n).collect()
    }

    /// World poses of the chassis bodies (truck first), then of every wheel (its
    /// corner body turned by the steer and the spin angle).
    #[must_use]
    pub fn body_poses(&self) -> (Vec<BodyPose>, Vec<BodyPose>) {
        let pose = |t: Vector, rotation: Rotation, steer: f64, spin: f64| {
            let q =
                rotation * Rotation::from_rotation_z(r(steer)) * Rotation::from_rotation_y(r(spin));
            BodyPose {
                translation: [d(t.x), d(t.y), d(t.z)],
                rotation: [d(q.x), d(q.y), d(q.z), d(q.w)],
            }
        };
        (
            self.units
                .iter()
                .filter_map(|u| self.bodies.get(u.chassis))
                .map(|rb| pose(rb.translation(), *rb.rotation(), 0.0, 0.0))
                .collect(),
            self.corners
                .iter()
                .filter_map(|c| {
                    let f = self.wheel_frame(c)?;
                    Some(pose(
                        f.center,
                        f.rotation,
                        self.steer_of(c).0,
                        c.spin.angle_rad,
                    ))
                })
                .collect(),
        )
    }

    /// Whether a chassis has tilted past 60°.
    pub(super) fn rolled_over(&self) -> bool {
        self.units.iter().any(|u| {
            self.bodies
                .get(u.chassis)
                .is_some_and(|rb| d((*rb.rotation() * Vector::Z).z) < ROLLOVER_UP_Z)
        })
    }

    /// The reference point (car, 4WS: the CoG; truck: the tractor's rear-axle centre)
    /// in the unit frame of the first chassis.
    fn reference_point(&self) -> Vector {
        match self.readout {
            Readout::Planar { cog } => cog,
            Readout::Truck { rear_axle, .. } => rear_axle,
        }
    }

    /// The reference point's velocity and the first chassis' angular velocity, world
    /// frame.
    pub(super) fn reference_rates(&self) -> [[f64; 3]; 2] {
        self.unit_body(0).map_or([[f64::NAN; 3]; 2], |(u, rb)| {
            let v = rb.velocity_at_point(u.point(rb, self.reference_point()));
            let w = rb.angvel();
            [[d(v.x), d(v.y), d(v.z)], [d(w.x), d(w.y), d(w.z)]]
        })
    }

    /// The vehicle as one rigid body from the momentum of all its bodies (see
    /// [`crate::plant::Plant::rigid_velocity`]).
    pub(super) fn momentum_velocity(&self) -> Option<[f64; 3]> {
        let (_, chassis) = self.unit_body(0)?;
        let moving = || {
            self.bodies
                .iter()
                .map(|(_, b)| b)
                .filter(|b| b.is_dynamic())
        };
        let (mut m, mut first, mut p) = (0.0, [0.0; 2], [0.0; 2]);
        for b in moving() {
            let (mb, c, v) = (d(b.mass()), b.center_of_mass(), b.linvel());
            m += mb;
            first[0] += mb * d(c.x);
            first[1] += mb * d(c.y);
            p[0] += mb * d(v.x);
            p[1] += mb * d(v.y);
        }
        if m <= 0.0 {
            return None;
        }
        let g = [first[0] / m, first[1] / m];
        let v = [p[0] / m, p[1] / m];
        // Yaw angular momentum and inertia about the centre of mass's vertical.
        let (mut h, mut iz) = (0.0, 0.0);
        for b in moving() {
            let (mb, c, vb, w) = (d(b.mass()), b.center_of_mass(), b.linvel(), b.angvel());
            let inertia = b.mass_properties().effective_angular_inertia();
            let own = inertia * w;
            let (rx, ry) = (d(c.x) - g[0], d(c.y) - g[1]);
            h += d(own.z) + mb * (rx * (d(vb.y) - v[1]) - ry * (d(vb.x) - v[0]));
            let izz = inertia * rapier3d::math::Vector::new(0.0, 0.0, 1.0);
            iz += d(izz.z) + mb * (rx * rx + ry * ry);
        }
        let q = chassis.rotation();
        let heading = (2.0 * d(q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * d(q.y * q.y + q.z * q.z));
        let (sh, ch) = heading.sin_cos();
        Some([
            v[0] * ch + v[1] * sh,
            -v[0] * sh + v[1] * ch,
            if iz > 0.0 { h / iz } else { f64::NAN },
        ])
    }

    /// The first chassis as the sensors on it see it; the accelerations are the
    /// changes of the rates over the last physics step.
    pub(super) fn body_motion(&self) -> Option<crate::plant::BodyMotion> {
        use nalgebra::{Quaternion, UnitQuaternion, Vector3};
        let (u, rb) = self.unit_body(0)?;
        let p = u.point(rb, self.reference_point());
        let q = *rb.rotation();
        let rotation =
            UnitQuaternion::from_quaternion(Quaternion::new(d(q.w), d(q.x), d(q.y), d(q.z)));
        let v3 = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let dt = self.last_dt.max(f64::MIN_POSITIVE);
        let [v, w] = self.rates_now;
        let [v0, w0] = self.rates_before;
        let wheels = self
            .corners
            .iter()
            .filter(|c| c.unit == 0)
            .map(|c| c.spin.travelled_rad)
            .collect();
        Some(crate::plant::BodyMotion {
            position: Vector3::new(d(p.x), d(p.y), d(p.z)),
            rotation,
            velocity: v3(v),
            angular_velocity: v3(w),
            acceleration: (v3(v) - v3(v0)) / dt,
            angular_acceleration: (v3(w) - v3(w0)) / dt,
            wheel_angles_rad: Some(wheels),
        })
    }
}
