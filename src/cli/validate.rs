//! `agvlab validate-plant`: the Rapier plant's checks against vehicle-dynamics theory.

use super::*;

/// The arguments of `agvlab validate-plant`.
#[derive(Debug, clap::Args)]
pub struct ValidatePlantArgs {
    /// Vehicle: a file, or a name in vehicles/ (car, truck_trailer, ws4).
    pub vehicle: PathBuf,
    /// The Rapier plant's fidelity.
    #[arg(long, value_enum, default_value_t = Fidelity::Multibody)]
    pub fidelity: Fidelity,
}

pub(super) fn validate_plant(vehicle: &Path, fidelity: Fidelity) -> Result<String, CliError> {
    let vehicle =
        &files::resolve(files::params::FileKind::Vehicle, vehicle).map_err(ScenarioError::from)?;
    let spec = VehicleSpec::load(vehicle).map_err(ScenarioError::from)?;
    use crate::plant::validate::{self, Rig};
    let rig = Rig {
        fidelity,
        ..Rig::DEFAULT
    };
    let checks = match spec.vehicle.kind {
        crate::files::vehicle::VehicleKind::Car => validate::validate_car_at(&spec, rig),
        crate::files::vehicle::VehicleKind::Ws4 => validate::validate_ws4_at(&spec, rig),
        crate::files::vehicle::VehicleKind::TruckTrailer => validate::validate_truck_at(&spec, rig),
    };
    let table = crate::plant::validate::table(&checks);
    if checks.iter().all(|c| c.pass) {
        Ok(format!(
            "{}Rapier plant of {} ({})\n\n{table}\nall {} checks pass\n",
            match fidelity {
                Fidelity::Multibody => "",
                Fidelity::Reduced => "Reduced ",
            },
            spec.vehicle.name,
            vehicle.display(),
            checks.len()
        ))
    } else {
        Err(CliError::Validation { table })
    }
}
