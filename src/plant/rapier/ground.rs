//! The terrain of the Rapier plant: a plane, an optional heightfield with a seeded bump
//! profile, and surface patches (wet or icy areas) with their own friction and stiffness.
//!
//! The ground is a set of fixed colliders in the world's `ColliderSet`; the tires find
//! it with ray casts against exactly those colliders (no broad-phase query is needed for
//! a handful of static shapes, and no other collider is ever hit).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::parry::utils::Array2;
use rapier3d::prelude::*;

use super::assembly::{d, r};
use crate::files::world::{GroundSpec, SurfacePatch};

/// Number of sinusoids in the bump profile.
const COMPONENTS: usize = 12;
/// Half-side of the base plane, m.
const PLANE_HALF_SIDE_M: f64 = 10_000.0;

/// The rough-terrain height profile `h(x, y)` (world frame, m), 0 outside its square.
#[derive(Debug, Clone, PartialEq)]
pub struct Roughness {
    amplitude_m: f64,
    center: (f64, f64),
    half_side_m: f64,
    /// (kx, ky, phase, weight) per component.
    waves: Vec<(f64, f64, f64, f64)>,
}

impl Roughness {
    /// The profile of `spec` with random waves from `seed` (None when the ground is flat).
    #[must_use]
    pub fn new(spec: &GroundSpec, seed: u64) -> Option<Self> {
        if !(spec.roughness_amplitude_m > 0.0) {
            return None;
        }
        // A stream of its own, so terrain does not shift the sensor noise streams.
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7e44_a1d5_9b03_c2e1);
        let waves = (0..COMPONENTS)
            .map(|_| {
                // Wavelengths log-uniform in [λ, 4λ], directions and phases uniform.
                let lambda = spec.roughness_wavelength_m * 4f64.powf(rng.random::<f64>());
                let dir = std::f64::consts::TAU * rng.random::<f64>();
                let k = std::f64::consts::TAU / lambda;
                let phase = std::f64::consts::TAU * rng.random::<f64>();
                (k * dir.cos(), k * dir.sin(), phase, lambda)
            })
            .collect::<Vec<_>>();
        let total: f64 = waves.iter().map(|w| w.3).sum();
        let waves = waves
            .into_iter()
            .map(|(kx, ky, p, l)| (kx, ky, p, l / total))
            .collect();
        Some(Self {
            amplitude_m: spec.roughness_amplitude_m,
            center: (spec.center_x_m, spec.center_y_m),
            half_side_m: 0.5 * spec.size_m,
            waves,
        })
    }

    /// Height above the base plane at `(x, y)`, m: in `[0, amplitude]`, tapering to 0
    /// over the outer 10 % of the square.
    #[must_use]
    pub fn height(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x - self.center.0, y - self.center.1);
        let edge = self.half_side_m - dx.abs().max(dy.abs());
        if edge <= 0.0 {
            return 0.0;
        }
        let ramp = (edge / (0.1 * self.half_side_m)).min(1.0);
        let taper = ramp * ramp * (3.0 - 2.0 * ramp);
        // Longer waves weigh more (a road-like spectrum); Σ weights = 1 so |s| ≤ 1.
        let s: f64 = self
            .waves
            .iter()
            .map(|&(kx, ky, p, w)| w * (kx * x + ky * y + p).sin())
            .sum();
        self.amplitude_m * taper * 0.5 * (1.0 + s)
    }
}

/// The ground of a world.
#[derive(Debug, Clone)]
pub struct Ground {
    colliders: Vec<ColliderHandle>,
    patches: Vec<SurfacePatch>,
    /// The road surface's collider and each of its triangles' friction.
    road: Option<(ColliderHandle, Vec<Option<f64>>)>,
}

/// A ground hit under a wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the ray, m.
    pub distance_m: f64,
    /// Surface normal (world).
    pub normal: Vector,
    /// The road's friction there (a road world's surface with a friction; `None`
    /// elsewhere).
    pub road_friction: Option<f64>,
}

/// The base plane lies this far below the lowest road point (when that is below 0), m.
const PLANE_BELOW_ROAD_M: f64 = 1.0;

/// The surface under a contact point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// Friction coefficient there (`None`: the vehicle file's).
    pub friction_coefficient: Option<f64>,
    /// Factor on the tires' slip stiffnesses there.
    pub stiffness_scale: f64,
}

impl Ground {
    /// Inserts the ground of `spec` into `colliders`, with a road world's surface
    /// (`road`): a triangle mesh; the base plane at 0, or 1 m below the road's lowest
    /// point when that is lower, so a ray over the road always meets the road first.
    #[must_use]
    pub fn build(
        spec: &GroundSpec,
        seed: u64,
        road: Option<&crate::road::SurfaceMesh>,
        colliders: &mut ColliderSet,
    ) -> Self {
        let lowest = road
            .map(|mesh| {
                mesh.vertices
                    .iter()
                    .map(|v| v[2])
                    .fold(f64::INFINITY, f64::min)
            })
            .unwrap_or(0.0);
        let plane_top = if lowest < 0.0 {
            lowest - PLANE_BELOW_ROAD_M
        } else {
            0.0
        };
        let mut handles = vec![
            colliders.insert(
                ColliderBuilder::cuboid(r(PLANE_HALF_SIDE_M), r(PLANE_HALF_SIDE_M), 1.0)
                    .translation(Vector::new(0.0, 0.0, r(plane_top - 1.0))),
            ),
        ];
        let mut road_collider = None;
        if let Some(mesh) = road
            && !mesh.triangles.is_empty()
        {
            let vertices: Vec<Vector> = mesh
                .vertices
                .iter()
                .map(|v| Vector::new(r(v[0]), r(v[1]), r(v[2])))
                .collect();
            if let Ok(builder) = ColliderBuilder::trimesh(vertices, mesh.triangles.clone()) {
                let h = colliders.insert(builder);
                handles.push(h);
                road_collider = Some((h, mesh.friction.clone()));
            }
        }
        if let Some(rough) = Roughness::new(spec, seed) {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let n = (spec.size_m / spec.cell_m).ceil() as usize + 1;
            #[allow(clippy::cast_precision_loss)]
            let at = |i: usize| -0.5 + i as f64 / (n - 1) as f64;
            let (cx, cy) = (spec.center_x_m, spec.center_y_m);
            // parry's heightfield is Y-up over its local (x, z); rotated +90° about X its
            // local z becomes world −y and its heights world z.
            let heights = Array2::from_fn(n, n, |i, j| {
                let x = cx + at(j) * spec.size_m;
                let y = cy - at(i) * spec.size_m;
                r(rough.height(x, y))
            });
            handles.push(
                colliders.insert(
                    ColliderBuilder::heightfield(
                        heights,
                        Vector::new(r(spec.size_m), 1.0, r(spec.size_m)),
                    )
                    .translation(Vector::new(r(cx), r(cy), 0.0))
                    .rotation(Vector::new(
                        r(std::f64::consts::FRAC_PI_2),
                        0.0,
                        0.0,
                    )),
                ),
            );
        }
        Self {
            colliders: handles,
            patches: spec.patches.clone(),
            road: road_collider,
        }
    }

    /// The nearest ground hit of a ray from `origin` straight down within `max_m`.
    #[must_use]
    pub fn cast_down(&self, colliders: &ColliderSet, origin: Vector, max_m: f64) -> Option<Hit> {
        let ray = Ray::new(origin, Vector::new(0.0, 0.0, -1.0));
        self.colliders
            .iter()
            .filter_map(|&h| colliders.get(h).map(|c| (h, c)))
            .filter_map(|(h, c)| {
                c.shape()
                    .cast_ray_and_get_normal(c.position(), &ray, r(max_m), true)
                    .map(|hit| (h, hit))
            })
            .min_by(|a, b| a.1.time_of_impact.total_cmp(&b.1.time_of_impact))
            .map(|(h, hit)| {
                let road_friction = self.road.as_ref().and_then(|(road, friction)| {
                    if *road != h {
                        return None;
                    }
                    match hit.feature {
                        FeatureId::Face(i) => {
                            // A trimesh's back faces are numbered after its front ones.
                            let n = friction.len().max(1);
                            let i = usize::try_from(i).unwrap_or(0);
                            friction.get(i % n).copied().flatten()
                        }
                        _ => None,
                    }
                });
                Hit {
                    distance_m: d(hit.time_of_impact),
                    normal: hit.normal,
                    road_friction,
                }
            })
    }

    /// The ground's height under `(x, y)` and its normal there (a ray from 10 km up).
    #[must_use]
    pub fn height_at(&self, colliders: &ColliderSet, x: f64, y: f64) -> Option<(f64, Vector)> {
        let top = 10_000.0;
        self.cast_down(colliders, Vector::new(r(x), r(y), r(top)), 2.0 * top)
            .map(|h| (top - h.distance_m, h.normal))
    }

    /// The surface at `(x, y)`: the last patch that contains it, else the default.
    #[must_use]
    pub fn surface(&self, x: f64, y: f64) -> Surface {
        self.patches.iter().rev().find(|p| p.contains(x, y)).map_or(
            Surface {
                friction_coefficient: None,
                stiffness_scale: 1.0,
            },
            |p| Surface {
                friction_coefficient: Some(p.friction_coefficient),
                stiffness_scale: p.cornering_scale,
            },
        )
    }
}
