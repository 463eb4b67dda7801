//! The vehicle's frames (REP 105) and the messages made of a design state: the
//! `base_link` pose, the odometry with its covariance, the transforms.

use nalgebra::{DMatrix, DVector};

use crate::files::vehicle::{VehicleKind, VehicleSpec};
use crate::ros2::msg::{
    Header, Odometry, Point, Pose, PoseWithCovariance, Quaternion, Transform, TransformStamped,
    Twist, TwistWithCovariance, Vector3,
};

/// The vehicle's frames (REP 105): `base_link` is the car's and 4WS vehicle's CoG, the
/// truck's tractor rear-axle centre; the truck's `trailer` frame sits on its axle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frames {
    pub(super) kind: VehicleKind,
    pub(super) hitch_to_axle_m: f64,
    pub(super) wheelbase_m: f64,
}

impl Frames {
    /// The frames of `vehicle`.
    #[must_use]
    pub fn of(vehicle: &VehicleSpec) -> Self {
        let kind = vehicle.vehicle.kind;
        let (hitch_to_axle_m, wheelbase_m) = match kind {
            VehicleKind::TruckTrailer => {
                let p = vehicle.truck_params();
                (p.hitch_to_axle_m, p.truck_wheelbase_m)
            }
            VehicleKind::Car | VehicleKind::Ws4 => {
                (0.0, vehicle.chassis.lf_m + vehicle.chassis.lr_m)
            }
        };
        Self {
            kind,
            hitch_to_axle_m,
            wheelbase_m,
        }
    }

    /// `(x, y, yaw)` of `base_link` at design state `x`.
    #[must_use]
    pub fn base_link(&self, x: &DVector<f64>) -> (f64, f64, f64) {
        match self.kind {
            VehicleKind::TruckTrailer => (
                x[0] + self.hitch_to_axle_m * x[3].cos(),
                x[1] + self.hitch_to_axle_m * x[3].sin(),
                x[2],
            ),
            VehicleKind::Car | VehicleKind::Ws4 => (x[0], x[1], x[4]),
        }
    }

    /// The indices of `(x, y, yaw)` and of `(v_x, v_y, r)` in the design state (the
    /// truck's has no velocities).
    pub(super) fn indices(&self) -> ([usize; 3], Option<[usize; 3]>) {
        let velocities = match self.kind {
            VehicleKind::TruckTrailer => None,
            VehicleKind::Car | VehicleKind::Ws4 => Some([2, 3, 5]),
        };
        (self.kind.pose_states(), velocities)
    }
}

/// A 6×6 covariance with `(x, y, yaw)` (or `(v_x, v_y, r)`) of `p` at `idx` and the rest
/// unknown (`1e6`).
pub(super) fn covariance6(p: Option<&DMatrix<f64>>, idx: Option<[usize; 3]>) -> [f64; 36] {
    let mut c = [0.0; 36];
    let slots = [0, 1, 5];
    for i in [2, 3, 4] {
        c[i * 6 + i] = 1e6;
    }
    if let (Some(p), Some(idx)) = (p, idx) {
        for (a, &ia) in slots.iter().zip(&idx) {
            for (b, &ib) in slots.iter().zip(&idx) {
                c[a * 6 + b] = p[(ia, ib)];
            }
        }
    }
    c
}

/// The odometry message of design state `x` at `t` (twist: the state's velocities, or
/// the truck's applied `(v, ω)`).
pub(super) fn odometry(
    frames: &Frames,
    t: f64,
    x: &DVector<f64>,
    p: Option<&DMatrix<f64>>,
    applied: &DVector<f64>,
) -> Odometry {
    let (bx, by, yaw) = frames.base_link(x);
    let (pose_idx, twist_idx) = frames.indices();
    let twist = match twist_idx {
        Some([vx, vy, r]) => Twist {
            linear: Vector3 {
                x: x[vx],
                y: x[vy],
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: x[r],
            },
        },
        None => Twist {
            linear: Vector3 {
                x: applied.get(0).copied().unwrap_or(0.0),
                y: 0.0,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: applied.get(1).copied().unwrap_or(0.0),
            },
        },
    };
    Odometry {
        header: Header::at(t, "odom"),
        child_frame_id: "base_link".to_owned(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point {
                    x: bx,
                    y: by,
                    z: 0.0,
                },
                orientation: Quaternion::yaw(yaw),
            },
            covariance: covariance6(p, Some(pose_idx)),
        },
        twist: TwistWithCovariance {
            twist,
            covariance: covariance6(p, twist_idx),
        },
    }
}

pub(super) fn stamped(
    t: f64,
    parent: &str,
    child: &str,
    x: f64,
    y: f64,
    yaw: f64,
) -> TransformStamped {
    TransformStamped {
        header: Header::at(t, parent),
        child_frame_id: child.to_owned(),
        transform: Transform {
            translation: Vector3 { x, y, z: 0.0 },
            rotation: Quaternion::yaw(yaw),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base_link_is_the_cog_or_the_tractor_rear_axle() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let truck = VehicleSpec::load(&root.join("vehicles/truck_trailer.toml")).expect("truck");
        let f = Frames::of(&truck);
        let l = truck.truck_params().hitch_to_axle_m;
        // Trailer axle at the origin heading +Y, tractor heading +X.
        let x = DVector::from_column_slice(&[0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let (bx, by, yaw) = f.base_link(&x);
        assert!(bx.abs() < 1e-12 && (by - l).abs() < 1e-12 && yaw == 0.0);
        let car = VehicleSpec::load(&root.join("vehicles/car.toml")).expect("car");
        let x = DVector::from_column_slice(&[1.0, 2.0, 15.0, 0.1, 0.3, 0.02]);
        assert_eq!(Frames::of(&car).base_link(&x), (1.0, 2.0, 0.3));
    }

    #[test]
    fn the_odometry_covariance_takes_the_estimate_s() {
        let p = DMatrix::from_fn(6, 6, |i, j| if i == j { (i + 1) as f64 } else { 0.0 });
        let c = covariance6(Some(&p), Some([0, 1, 4]));
        assert_eq!((c[0], c[7], c[35]), (1.0, 2.0, 5.0));
        assert_eq!((c[14], c[21], c[28]), (1e6, 1e6, 1e6));
        let unknown = covariance6(None, None);
        assert_eq!(unknown[0], 0.0);
    }
}
