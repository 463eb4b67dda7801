//! `agvlab fmu VEHICLE [--world WORLD] --out FILE.fmu`: the truth plant as an FMI 2.0
//! co-simulation FMU (see [`crate::fmu`]).

use std::fmt::Write as _;

use super::*;
use crate::fmu::package::{self, PackError};
use crate::fmu::{Causality, Definition};

/// The FMI version of `--fmi`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FmiVersion {
    /// FMI 2.0 co-simulation.
    #[value(name = "2")]
    V2,
    /// FMI 3.0 co-simulation (not built yet: the command says so).
    #[value(name = "3")]
    V3,
}

/// The arguments of `agvlab fmu`.
#[derive(Debug, clap::Args)]
pub struct FmuArgs {
    /// Vehicle: a file, or a name in vehicles/ (car).
    pub vehicle: PathBuf,
    /// World whose terrain, road, friction, actuator dynamics, disturbances and events
    /// the plant runs in, and whose initial state and seed are the parameters' defaults
    /// (a file, or a name in worlds/). Without it: flat ground, at rest at the origin.
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// The world's sensors' readings as outputs too (GNSS, IMU, encoders… as the world
    /// configures them: latency, outages, outliers, noise seeded by `seed`).
    #[arg(long, requires = "world")]
    pub sensors: bool,
    /// FMI version of the unit.
    #[arg(long, value_enum, default_value = "2")]
    pub fmi: FmiVersion,
    /// The .fmu to write (a stem gets `.fmu`) [default: out/VEHICLE[-WORLD].fmu].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The agvlab-fmu shared library to pack [default: $AGVLAB_FMU_LIBRARY, else
    /// libagvlab_fmu.so beside this executable, as `cargo build --release -p
    /// agvlab-fmu` leaves it].
    #[arg(long)]
    pub library: Option<PathBuf>,
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map_or_else(|| "unit".to_owned(), |s| s.to_string_lossy().into_owned())
}

/// `agvlab fmu`.
pub(super) fn command(a: &FmuArgs) -> Result<String, CliError> {
    if a.fmi == FmiVersion::V3 {
        return Err(CliError::Input {
            what: "--fmi",
            value: "3".to_owned(),
            why: "agvlab writes FMI 2.0 co-simulation units (what Simulink, OpenModelica, Dymola, FMPy and libcosim all import); FMI 3.0 is not built",
        });
    }
    let vehicle_path = files::resolve(files::params::FileKind::Vehicle, &a.vehicle)
        .map_err(ScenarioError::from)?;
    let (vehicle, scenario) = match &a.world {
        Some(w) => {
            let s = Scenario::load(
                w,
                Some(&vehicle_path),
                ControllerChoice::Hinf,
                EstimatorChoice::HinfKf,
                PlantChoice::Rapier,
                None,
            )?;
            (s.vehicle.clone(), Some(s))
        }
        None => (
            VehicleSpec::load(&vehicle_path).map_err(ScenarioError::from)?,
            None,
        ),
    };
    let mut def = Definition::new(
        &vehicle,
        scenario.as_ref(),
        &vehicle_path.display().to_string(),
    )
    .map_err(|e| PackError::Definition(e.0))?;
    if a.sensors {
        def = def.with_sensors().map_err(|e| PackError::Definition(e.0))?;
    }
    let out = match &a.out {
        Some(p) if p.extension().is_none() => p.with_extension("fmu"),
        Some(p) => p.clone(),
        None => {
            let name = match &a.world {
                Some(w) => format!("{}-{}", stem(&vehicle_path), stem(w)),
                None => stem(&vehicle_path),
            };
            Path::new("out").join(format!("{name}.fmu"))
        }
    };
    let library = match &a.library {
        Some(p) => p.clone(),
        None => package::find_library().ok_or_else(|| PackError::NoLibrary {
            name: package::library_file_name().to_owned(),
        })?,
    };
    let map = def.map_source().map(Path::to_path_buf);
    let packed = package::write_fmu(&mut def, map.as_deref(), &library, &out)?;
    let vars = def.variables();
    let count = |c: Causality| vars.iter().filter(|v| v.causality == c).count();
    let inputs: Vec<&str> = vars
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .map(|v| v.name.as_str())
        .collect();
    let mut text = format!(
        "wrote {} (FMI 2.0 co-simulation, GUID {})\n  {} parameters, {} inputs ({}), {} outputs\n",
        packed.path.display(),
        packed.guid,
        count(Causality::Parameter),
        count(Causality::Input),
        inputs.join(", "),
        count(Causality::Output),
    );
    for (name, size) in &packed.entries {
        let _ = writeln!(text, "  {name} ({size} bytes)");
    }
    if let Some((stop, step)) = def.experiment() {
        let _ = writeln!(
            text,
            "  default experiment: 0 to {stop} s, communication step {step} s"
        );
    }
    Ok(text)
}
