//! What the plant checks run on ([`Rig`]): the physics step and the Rapier plant's
//! fidelity, and the plant they build (`agvlab validate-plant`, the handling tests).

use nalgebra::DVector;

use super::rapier::{PlantWorld, RapierPlant};
use crate::files::vehicle::VehicleSpec;
use crate::files::world::Fidelity;

/// Physics step of the validation runs (`agvlab validate-plant`), s.
pub const DT: f64 = 0.001;

/// What the checks run on: the physics step and the Rapier plant's fidelity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rig {
    /// Physics step, s.
    pub dt: f64,
    /// Multibody or reduced.
    pub fidelity: Fidelity,
}

impl Rig {
    /// The multibody plant at [`DT`] (`agvlab validate-plant`'s default).
    pub const DEFAULT: Self = Self {
        dt: DT,
        fidelity: Fidelity::Multibody,
    };

    /// The plant of the rig on flat ground, at `x0`.
    pub(super) fn plant(&self, spec: &VehicleSpec, x0: &DVector<f64>) -> RapierPlant {
        self.plant_in(spec, PlantWorld::default(), x0, 0.0)
    }

    /// The plant of the rig in `world` at `x0` (a truck rolling at `v`).
    pub(super) fn plant_in(
        &self,
        spec: &VehicleSpec,
        world: PlantWorld,
        x0: &DVector<f64>,
        v: f64,
    ) -> RapierPlant {
        let world = PlantWorld {
            fidelity: self.fidelity,
            ..world
        };
        RapierPlant::with_world(spec, &world, x0, v, self.dt)
    }
}
