//! The vehicle file as the plant's topology: its units (car and 4WS one chassis, the
//! truck two, truck and trailer on the hitch) with their corners, static loads and
//! tires, and where the design state is read on them ([`Readout`]).

use rapier3d::prelude::*;

use super::assembly::{self, Axle, CornerDef, Steer, TireSetup, UnitDef, r};
use super::readout::Readout;
use crate::files::vehicle::{TireModelName, VehicleKind, VehicleSpec};
use crate::model::GRAVITY_MPS2;

/// The vehicle file as units: for car and 4WS one, for the truck two (truck, trailer),
/// with the hitch point in each unit's frame; and the state readout.
pub(super) fn units_of(spec: &VehicleSpec) -> (Vec<UnitDef>, Option<(Vector, Vector)>, Readout) {
    let ch = &spec.chassis;
    let l = ch.lf_m + ch.lr_m;
    let g = GRAVITY_MPS2;
    let ws4 = spec.vehicle.kind == VehicleKind::Ws4;
    let truck = spec.vehicle.kind == VehicleKind::TruckTrailer;
    let front_rear_tire = if ws4 {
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
    // The trailer's tongue load rests on the hitch, behind the truck's rear axle.
    let (tongue_n, hitch_offset) = match (&spec.trailer, truck) {
        (Some(t), true) => (
            t.mass_kg * g * t.cog_to_axle_m / t.hitch_to_axle_m,
            spec.hitch.as_ref().map_or(0.0, |h| h.offset_m),
        ),
        _ => (0.0, 0.0),
    };
    let front_load = ch.mass_kg * g * ch.lr_m / l - tongue_n * hitch_offset / l;
    let rear_load = ch.mass_kg * g * ch.lf_m / l + tongue_n * (l + hitch_offset) / l;
    let driven_front = spec.drive.layout != "rwd";
    let driven_rear = spec.drive.layout != "fwd";
    let max_front = spec.steering.max_steer_deg.to_radians();
    let max_rear = spec.steering.max_rear_steer_deg.unwrap_or(0.0).to_radians();
    let half = 0.5 * ch.track_m;
    let corner = |front: bool, left: bool| CornerDef {
        axle: if front { Axle::Front } else { Axle::Rear },
        x_m: if front { ch.lf_m } else { -ch.lr_m },
        y_m: if left { half } else { -half },
        steer: match (front, ws4) {
            (true, _) => Steer::Front,
            (false, true) => Steer::Rear,
            (false, false) => Steer::Fixed,
        },
        max_steer_rad: if front { max_front } else { max_rear },
        driven: if front { driven_front } else { driven_rear },
        cornering_stiffness_n_per_rad: if front {
            front_rear_tire.0
        } else {
            front_rear_tire.1
        },
        static_load_n: 0.5 * if front { front_load } else { rear_load },
    };
    let mut units = vec![UnitDef {
        mass_kg: ch.mass_kg,
        iz_kgm2: ch.iz_kgm2,
        cog: Vector::new(0.0, 0.0, r(ch.cog_height_m)),
        size_m: (l + 1.2, ch.track_m),
        corners: vec![
            corner(true, true),
            corner(true, false),
            corner(false, true),
            corner(false, false),
        ],
    }];
    let radius = spec.wheels.radius_m;
    match (&spec.trailer, truck) {
        (Some(t), true) => {
            let li = t.hitch_to_axle_m;
            let axle_load = t.mass_kg * g - tongue_n;
            let ca = t
                .cornering_stiffness_n_per_rad
                .or(spec.tires.rear_cornering_stiffness_n_per_rad)
                .unwrap_or(0.0);
            let tcorner = |left: bool| CornerDef {
                axle: Axle::Trailer,
                x_m: -li,
                y_m: if left { half } else { -half },
                steer: Steer::Fixed,
                max_steer_rad: 0.0,
                driven: false,
                cornering_stiffness_n_per_rad: ca / 2.0,
                static_load_n: 0.5 * axle_load,
            };
            let len = li + 1.0;
            units.push(UnitDef {
                mass_kg: t.mass_kg,
                iz_kgm2: t.mass_kg * (len * len + ch.track_m * ch.track_m) / 12.0,
                cog: Vector::new(
                    r(-(li - t.cog_to_axle_m)),
                    0.0,
                    r(t.cog_height_m.unwrap_or(ch.cog_height_m)),
                ),
                size_m: (len, ch.track_m),
                corners: vec![tcorner(true), tcorner(false)],
            });
            let hitch_truck = Vector::new(r(-ch.lr_m - hitch_offset), 0.0, r(radius));
            let hitch_trailer = Vector::new(0.0, 0.0, r(radius));
            (
                units,
                Some((hitch_truck, hitch_trailer)),
                Readout::Truck {
                    rear_axle: Vector::new(r(-ch.lr_m), 0.0, r(radius)),
                    trailer_axle: Vector::new(r(-li), 0.0, r(radius)),
                },
            )
        }
        _ => (
            units,
            None,
            Readout::Planar {
                cog: Vector::new(0.0, 0.0, r(ch.cog_height_m)),
            },
        ),
    }
}

/// One axle's tire as the plant mounts it on the left-hand corner: the axle, that
/// corner's static load (N), and its tire.
#[must_use]
pub fn axle_tires(spec: &VehicleSpec) -> Vec<(Axle, f64, crate::plant::tire::Tire)> {
    let (units, _, _) = units_of(spec);
    let setup = tire_setup(spec);
    let mut out: Vec<(Axle, f64, crate::plant::tire::Tire)> = Vec::new();
    for c in units.iter().flat_map(|u| &u.corners) {
        if c.y_m > 0.0 && !out.iter().any(|(a, _, _)| *a == c.axle) {
            let tire = assembly::mount_tire(&setup, spec.tires.friction_coefficient, c);
            out.push((c.axle, c.static_load_n, tire));
        }
    }
    out
}

/// The tire models of the vehicle file, per axle.
#[must_use]
pub fn tire_setup(spec: &VehicleSpec) -> TireSetup {
    let t = &spec.tires;
    let relaxation_m = (
        t.longitudinal_relaxation_length_m.unwrap_or(0.0),
        t.lateral_relaxation_length_m.unwrap_or(0.0),
    );
    let magic_formula = match (&t.magic_formula, t.model) {
        (Some(mf), TireModelName::MagicFormula) => {
            let axle = |name: &str| {
                mf.axle(name)
                    .map(|a| (a.coefficient_set(), a.right_handed()))
            };
            Some([axle("front"), axle("rear"), axle("trailer")])
        }
        _ => None,
    };
    TireSetup {
        relaxation_m,
        match_cornering_stiffness: t
            .magic_formula
            .as_ref()
            .is_some_and(|m| m.match_cornering_stiffness),
        magic_formula,
    }
}

pub(super) fn yaw_pose(x: f64, y: f64, yaw: f64) -> Pose {
    Pose::from_parts(
        Vector::new(r(x), r(y), 0.0),
        Rotation::from_rotation_z(r(yaw)),
    )
}

/// The pose at `(x, y, z)` with heading `yaw` on ground of normal `n`: z along `n`, x the
/// heading's direction projected onto the ground plane.
pub(super) fn ground_pose(x: f64, y: f64, z: f64, yaw: f64, n: Vector) -> Pose {
    let f = Vector::new(r(yaw.cos()), r(yaw.sin()), 0.0);
    let ex = (f - n * f.dot(n)).normalize();
    let ey = n.cross(ex);
    Pose::from_parts(
        Vector::new(r(x), r(y), r(z)),
        Rotation::from_mat3(&Matrix::from_cols(ex, ey, n)),
    )
}
