//! The poses sampled during a run (the chassis, the trailer, the wheels, the hitch) and
//! the force arrows at them (the tires', the disturbance's), sent as columns on the
//! `sim_time` timeline.

use rerun::TimeColumn;

use super::convert::f32s;
use super::scene::wheel_names;
use super::sink::{Out, TelemetryError, rr};
use crate::files::vehicle::VehicleKind;
use crate::plant::{BodyPose, PlantVisual};

/// Newtons to metres for the force arrows.
const FORCE_SCALE_M_PER_N: f64 = 1e-4;

/// Poses sampled during a run.
#[derive(Debug, Default)]
pub(super) struct Frames {
    times: Vec<f64>,
    chassis: Vec<Vec<BodyPose>>,
    wheels: Vec<Vec<BodyPose>>,
    forces: Vec<Vec<([f64; 3], [f64; 3])>>,
    hitch: Vec<[f64; 3]>,
    disturbance: Vec<([f64; 3], [f64; 3])>,
}

impl Frames {
    /// Keeps the plant's bodies and forces `v` at `t_s`.
    pub(super) fn push(&mut self, t_s: f64, v: PlantVisual) {
        self.times.push(t_s);
        self.chassis.push(v.chassis);
        self.wheels.push(v.wheels);
        self.forces.push(v.tire_forces);
        if let Some(h) = v.hitch {
            self.hitch.push(h);
        }
        if let Some(d) = v.disturbance {
            self.disturbance.push(d);
        }
    }

    /// The chassis' first sampled pose.
    pub(super) fn first_chassis(&self) -> Option<&BodyPose> {
        self.chassis.first().and_then(|c| c.first())
    }

    /// Sends the sampled poses, tire forces, disturbance arrows and hitch on `rec`; the
    /// wheels are those of a `kind` vehicle.
    #[allow(clippy::too_many_lines)]
    pub(super) fn send(&self, rec: &Out, kind: VehicleKind) -> Result<(), TelemetryError> {
        // Sampled poses as transform columns.
        let ftime = || TimeColumn::new_duration_secs("sim_time", self.times.iter().copied());
        let transforms = |path: String, poses: Vec<BodyPose>| -> Result<(), TelemetryError> {
            let t = rerun::Transform3D::update_fields()
                .with_many_translation(poses.iter().map(|p| f32s(p.translation)))
                .with_many_quaternion(
                    poses
                        .iter()
                        .map(|p| rerun::Quaternion::from_xyzw(f32s(p.rotation))),
                );
            rec.send_columns(path, [ftime()], t.columns_of_unit_batches().map_err(rr)?)
                .map_err(rr)
        };
        let bodies = ["chassis", "trailer"];
        for (b, name) in bodies.iter().enumerate() {
            let poses: Vec<BodyPose> = self
                .chassis
                .iter()
                .filter_map(|c| c.get(b).copied())
                .collect();
            if poses.len() == self.times.len() && !poses.is_empty() {
                transforms(format!("world/vehicle/{name}"), poses)?;
            }
        }
        for (w, name) in wheel_names(kind).iter().enumerate() {
            let poses: Vec<BodyPose> = self
                .wheels
                .iter()
                .filter_map(|c| c.get(w).copied())
                .collect();
            if poses.len() == self.times.len() && !poses.is_empty() {
                transforms(format!("world/vehicle/{name}"), poses)?;
            }
        }
        if self.forces.iter().any(|v| !v.is_empty()) {
            let lengths: Vec<usize> = self.forces.iter().map(Vec::len).collect();
            let origins = self.forces.iter().flatten().map(|(o, _)| f32s(*o));
            let vectors = self
                .forces
                .iter()
                .flatten()
                .map(|(_, v)| f32s(v.map(|x| x * FORCE_SCALE_M_PER_N)));
            let arrows = rerun::Arrows3D::update_fields()
                .with_vectors(vectors)
                .with_origins(origins);
            rec.send_columns(
                "world/forces/tires",
                [ftime()],
                arrows.columns(lengths).map_err(rr)?,
            )
            .map_err(rr)?;
        }
        if !self.disturbance.is_empty() && self.disturbance.len() == self.times.len() {
            let arrows = rerun::Arrows3D::update_fields()
                .with_vectors(
                    self.disturbance
                        .iter()
                        .map(|(_, v)| f32s(v.map(|x| x * FORCE_SCALE_M_PER_N))),
                )
                .with_origins(self.disturbance.iter().map(|(o, _)| f32s(*o)))
                .with_colors([rerun::Color::from_rgb(230, 120, 20)].repeat(self.disturbance.len()));
            rec.send_columns(
                "world/forces/disturbance",
                [ftime()],
                arrows.columns_of_unit_batches().map_err(rr)?,
            )
            .map_err(rr)?;
        }
        if !self.hitch.is_empty() && self.hitch.len() == self.times.len() {
            let points = rerun::Points3D::update_fields()
                .with_positions(self.hitch.iter().map(|p| f32s(*p)))
                .with_radii([0.12f32].repeat(self.hitch.len()));
            rec.send_columns(
                "world/vehicle/hitch",
                [ftime()],
                points.columns_of_unit_batches().map_err(rr)?,
            )
            .map_err(rr)?;
        }
        Ok(())
    }
}
