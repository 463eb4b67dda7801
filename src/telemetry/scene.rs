//! The static scene of a run: the axes, a road world's road, the ground (plane or
//! heightfield) and its patches, and the vehicle's shapes.

use rerun::RecordingStream;

use super::convert::{f32s, to_f64};
use super::sink::{Out, TelemetryError, rr};
use crate::files::vehicle::VehicleKind;
use crate::plant::rapier::ground::Roughness;
use crate::sim::setup::Scenario;

/// Names of the wheels in corner order.
pub(super) fn wheel_names(kind: VehicleKind) -> &'static [&'static str] {
    match kind {
        VehicleKind::TruckTrailer => &[
            "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr", "wheel_tl", "wheel_tr",
        ],
        VehicleKind::Car | VehicleKind::Ws4 => &["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"],
    }
}

/// The run's own bodies on `rec` (prefixed in a comparison): the chassis, the chase
/// camera's rig for a vehicle `length_m` long, the trailer, the wheels.
pub(super) fn log_vehicle(
    rec: &Out,
    scenario: &Scenario,
    length_m: f64,
) -> Result<(), TelemetryError> {
    // Body shapes (their poses come per frame).
    let v = &scenario.vehicle;
    let ch = &v.chassis;
    let len = ch.lf_m + ch.lr_m + 1.2;
    rec.log_static(
        "world/vehicle/chassis",
        &rerun::Boxes3D::from_half_sizes([f32s([0.5 * len, 0.5 * ch.track_m, 0.35])])
            .with_colors([rerun::Color::from_rgb(200, 60, 50)]),
    )
    .map_err(rr)?;
    // The chase camera's rig: invisible points around the chassis (it rides on the
    // chassis' transform). A tracking eye stands 1.5 bounding radii from what it
    // tracks, so the rig's radius, 2 L, puts the eye 3 L from the vehicle.
    let r = 2.0 * length_m;
    rec.log_static(
        "world/vehicle/chassis/camera_rig",
        &rerun::Points3D::new([
            f32s([r, 0.0, 0.0]),
            f32s([-r, 0.0, 0.0]),
            f32s([0.0, r, 0.0]),
            f32s([0.0, -r, 0.0]),
        ])
        .with_radii([0.001f32])
        .with_colors([rerun::Color::from_unmultiplied_rgba(0, 0, 0, 0)]),
    )
    .map_err(rr)?;
    if let Some(t) = &v.trailer {
        let l = t.hitch_to_axle_m + 1.0;
        rec.log_static(
            "world/vehicle/trailer",
            &rerun::Boxes3D::from_half_sizes([f32s([0.5 * l, 0.5 * ch.track_m, 0.35])])
                .with_colors([rerun::Color::from_rgb(60, 90, 200)]),
        )
        .map_err(rr)?;
    }
    let r = v.wheels.radius_m;
    // Cylinders are along their Z; the wheel's spin axis is its Y: turn by 90° about X.
    let s = std::f64::consts::FRAC_1_SQRT_2;
    for name in wheel_names(v.vehicle.kind) {
        rec.log_static(
            format!("world/vehicle/{name}"),
            &rerun::Cylinders3D::from_lengths_and_radii([0.22f32], [f32s([r])[0]])
                .with_quaternions([rerun::Quaternion::from_xyzw(f32s([s, 0.0, 0.0, s]))])
                .with_colors([rerun::Color::from_rgb(30, 30, 30)]),
        )
        .map_err(rr)?;
    }
    Ok(())
}

/// A road world's road on `rec`: its surface (darker where the map or the world gives a
/// friction below 0.8), the lane markings, the route's centre line.
fn log_road(
    rec: &RecordingStream,
    mesh: &crate::road::SurfaceMesh,
    track: &crate::road::RoadTrack,
) -> Result<(), TelemetryError> {
    // Each triangle gets its own vertices so its colour is its own friction's.
    let mut vertices = Vec::with_capacity(3 * mesh.triangles.len());
    let mut colors = Vec::with_capacity(3 * mesh.triangles.len());
    for (t, f) in mesh.triangles.iter().zip(&mesh.friction) {
        let c = match f {
            Some(mu) if *mu < 0.8 => rerun::Color::from_rgb(60, 70, 95),
            _ => rerun::Color::from_rgb(85, 85, 90),
        };
        for &i in t {
            let v = mesh.vertices[i as usize];
            vertices.push(f32s([v[0], v[1], v[2]]));
            colors.push(c);
        }
    }
    #[allow(clippy::cast_possible_truncation)]
    let triangles: Vec<[u32; 3]> = (0..mesh.triangles.len() as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    rec.log_static(
        "world/road/surface",
        &rerun::Mesh3D::new(vertices)
            .with_triangle_indices(triangles)
            .with_vertex_colors(colors),
    )
    .map_err(rr)?;
    let strips: Vec<Vec<[f32; 3]>> = mesh
        .markings
        .iter()
        .map(|l| l.iter().map(|v| f32s(*v)).collect())
        .collect();
    rec.log_static(
        "world/road/markings",
        &rerun::LineStrips3D::new(strips)
            .with_colors([rerun::Color::from_rgb(235, 235, 235)])
            .with_radii([0.06f32]),
    )
    .map_err(rr)?;
    // The route's centre line, every metre, 3 cm above the surface.
    let length = track.route.length();
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (length.ceil() as usize).max(1);
    let line: Vec<[f32; 3]> = (0..=n)
        .map(|i| {
            let a = length * to_f64(i) / to_f64(n);
            let p = track.route.pose(a);
            let (z, _, _) = track.surface_at(a);
            f32s([p.x, p.y, z + 0.03])
        })
        .collect();
    rec.log_static(
        "world/road/route",
        &rerun::LineStrips3D::new([line])
            .with_colors([rerun::Color::from_rgb(240, 200, 40)])
            .with_radii([0.05f32]),
    )
    .map_err(rr)?;
    Ok(())
}

/// The scene every run of the world shares on `rec` (not prefixed): the axes, the
/// road, the ground, its patches.
pub(super) fn log_scene(rec: &RecordingStream, scenario: &Scenario) -> Result<(), TelemetryError> {
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
        .map_err(rr)?;
    let g = &scenario.world.ground;
    let road_mesh = scenario
        .road
        .as_ref()
        .zip(scenario.world.road.as_ref())
        .map(|(t, spec)| t.surface_mesh(spec.shoulder_m));
    if let (Some(mesh), Some(track)) = (&road_mesh, &scenario.road) {
        log_road(rec, mesh, track)?;
    }
    match Roughness::new(g, scenario.run.seed) {
        Some(rough) => {
            // The heightfield as a mesh (at most 201 × 201 vertices).
            let n = 201usize;
            let step = g.size_m / to_f64(n - 1);
            let mut vertices = Vec::with_capacity(n * n);
            for i in 0..n {
                for j in 0..n {
                    let x = g.center_x_m - 0.5 * g.size_m + to_f64(j) * step;
                    let y = g.center_y_m - 0.5 * g.size_m + to_f64(i) * step;
                    vertices.push(f32s([x, y, rough.height(x, y)]));
                }
            }
            let mut triangles = Vec::with_capacity(2 * (n - 1) * (n - 1));
            #[allow(clippy::cast_possible_truncation)]
            for i in 0..n - 1 {
                for j in 0..n - 1 {
                    let a = (i * n + j) as u32;
                    let b = a + 1;
                    let c = a + n as u32;
                    let d = c + 1;
                    triangles.push([a, b, d]);
                    triangles.push([a, d, c]);
                }
            }
            rec.log_static(
                "world/ground",
                &rerun::Mesh3D::new(vertices)
                    .with_triangle_indices(triangles)
                    .with_albedo_factor(rerun::datatypes::Rgba32::from_rgb(120, 130, 110)),
            )
            .map_err(rr)?;
        }
        None => {
            // Under a road that dips below 0, the plane is where the plant has it.
            let lowest = road_mesh
                .as_ref()
                .map_or(0.0, |m| m.vertices.iter().map(|v| v[2]).fold(0.0, f64::min));
            let top = if lowest < 0.0 { lowest - 1.0 } else { 0.0 };
            rec.log_static(
                "world/ground",
                &rerun::Boxes3D::from_centers_and_half_sizes(
                    [f32s([g.center_x_m, g.center_y_m, top - 0.01])],
                    [[500.0, 500.0, 0.01]],
                )
                .with_colors([rerun::Color::from_rgb(120, 130, 110)]),
            )
            .map_err(rr)?;
        }
    }
    for (i, p) in g.patches.iter().enumerate() {
        rec.log_static(
            format!("world/ground/patch_{i}"),
            &rerun::Boxes3D::from_centers_and_half_sizes(
                [f32s([
                    0.5 * (p.x_min_m + p.x_max_m),
                    0.5 * (p.y_min_m + p.y_max_m),
                    0.005,
                ])],
                [f32s([
                    0.5 * (p.x_max_m - p.x_min_m),
                    0.5 * (p.y_max_m - p.y_min_m),
                    0.005,
                ])],
            )
            .with_colors([rerun::Color::from_unmultiplied_rgba(90, 150, 230, 120)])
            .with_labels([format!("μ = {}", p.friction_coefficient)]),
        )
        .map_err(rr)?;
    }
    Ok(())
}
