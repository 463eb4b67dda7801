//! `agvlab reproduce`: the chapter's Tables 8.1–8.4 (and the truck) beside the chapter's values.

use super::*;

/// The arguments of `agvlab reproduce`.
#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// Which table.
    #[arg(value_enum, default_value_t = TableChoice::All)]
    pub table: TableChoice,
    /// Truth plant.
    #[arg(long, value_enum, default_value_t = PlantChoice::Rapier)]
    pub plant: PlantChoice,
    /// The Rapier plant's fidelity (the chapter's Tables are quoted on the multibody).
    #[arg(long, value_enum, default_value_t = Fidelity::Multibody)]
    pub fidelity: Fidelity,
    /// Physics rate, Hz (default: the worlds' 1000; a multiple of their control rate).
    #[arg(long)]
    pub physics_hz: Option<f64>,
    /// Directory holding the shipped worlds.
    #[arg(long, default_value = "worlds")]
    pub worlds: PathBuf,
    /// Output root.
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    /// Also write each case's static figures.
    #[arg(long)]
    pub plots: bool,
    /// rerun sinks (one recording per case).
    #[command(flatten)]
    pub rerun: RerunArgs,
}
/// The chapter's tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TableChoice {
    /// Table 8.1: car, paths 1–5.
    #[value(name = "8.1")]
    T81,
    /// Table 8.2: car path 5 under an I_z error Δa = 0…60 %.
    #[value(name = "8.2")]
    T82,
    /// Table 8.3: 4WS, paths 1–6.
    #[value(name = "8.3")]
    T83,
    /// Table 8.4: 4WS path 3 under an I_z error Δa = 0…60 %.
    #[value(name = "8.4")]
    T84,
    /// Truck–trailer setpoints 1–3 (§8.3; the chapter prints figures, no table):
    /// trailer-axle position and truck heading.
    Truck,
    /// All of them.
    All,
}

/// The chapter's printed values (×10⁻³ m, m, rad) for each table row.
const TABLE_8_1: [(&str, [f64; 3]); 5] = [
    ("1", [4.5, 4.5, 0.1]),
    ("2", [15.1, 5.7, 17.3]),
    ("3", [13.3, 13.7, 18.6]),
    ("4", [15.3, 9.3, 17.0]),
    ("5", [8.7, 15.5, 17.8]),
];
const TABLE_8_2: [(&str, [f64; 3]); 7] = [
    ("0", [8.7, 15.5, 17.8]),
    ("10", [9.0, 16.2, 16.3]),
    ("20", [9.5, 17.2, 14.8]),
    ("30", [10.1, 18.3, 13.4]),
    ("40", [10.8, 19.3, 12.0]),
    ("50", [11.6, 20.3, 10.7]),
    ("60", [12.7, 20.9, 9.5]),
];
const TABLE_8_3: [(&str, [f64; 3]); 6] = [
    ("1", [3.3, 3.3, 0.1]),
    ("2", [6.0, 13.0, 0.7]),
    ("3", [8.2, 6.0, 1.1]),
    ("4", [13.3, 11.6, 2.4]),
    ("5", [5.0, 4.2, 1.0]),
    ("6", [12.2, 12.6, 1.2]),
];
const TABLE_8_4: [(&str, [f64; 3]); 7] = [
    ("0", [8.2, 6.0, 1.1]),
    ("10", [8.2, 6.2, 0.6]),
    ("20", [8.2, 6.3, 0.8]),
    ("30", [8.0, 6.4, 1.3]),
    ("40", [7.9, 6.5, 1.8]),
    ("50", [7.9, 6.6, 2.3]),
    ("60", [7.8, 6.6, 2.8]),
];

/// One reproduced table: rows of (label, ours ×10⁻³, chapter ×10⁻³).
#[derive(Debug, Clone, PartialEq)]
pub struct ReproducedTable {
    /// Table number, e.g. "8.2".
    pub name: &'static str,
    /// Row label column name ("path" or "Δa (%)").
    pub label: &'static str,
    /// Rows: label, our RMSE (X, Y, heading) and the chapter's, both ×10⁻³.
    pub rows: Vec<(String, [f64; 3], [f64; 3])>,
}

/// Runs the cases of `table` and returns the tables (each case's outputs under `out`).
///
/// # Errors
/// [`CliError`] for bad files or outputs; an incomplete case is an error too.
pub fn reproduce_tables(
    table: TableChoice,
    plant: PlantChoice,
    worlds: &Path,
    out: &Path,
) -> Result<Vec<ReproducedTable>, CliError> {
    let truth = Truth {
        plant,
        fidelity: Fidelity::Multibody,
        physics_hz: None,
    };
    reproduce_tables_with(table, truth, worlds, out, &RerunArgs::default(), false)
}

/// The truth plant the tables run on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// Rapier or the design model.
    pub plant: PlantChoice,
    /// The Rapier plant's fidelity.
    pub fidelity: Fidelity,
    /// The physics rate, Hz (`None`: the worlds').
    pub physics_hz: Option<f64>,
}

/// [`reproduce_tables`] on the plant `truth`, with rerun sinks (one recording per
/// case) and figures.
///
/// # Errors
/// As [`reproduce_tables`], [`CliError::Telemetry`], and [`CliError::Input`] for a
/// physics rate that is not a multiple of a world's control rate.
pub fn reproduce_tables_with(
    table: TableChoice,
    truth: Truth,
    worlds: &Path,
    out: &Path,
    rerun: &RerunArgs,
    plots: bool,
) -> Result<Vec<ReproducedTable>, CliError> {
    let mut tables = Vec::new();
    let want = |t: TableChoice| table == t || table == TableChoice::All;
    let case = |world: &str, iz_scale: f64, dir: PathBuf| -> Result<[f64; 3], CliError> {
        let mut s = Scenario::load(
            &worlds.join(format!("{world}.toml")),
            None,
            ControllerChoice::Hinf,
            EstimatorChoice::HinfKf,
            truth.plant,
            None,
        )?;
        set_fidelity(&mut s, Some(truth.fidelity))?;
        if let Some(hz) = truth.physics_hz {
            let ratio = hz / s.world.rates.control_hz;
            if !(hz.is_finite() && (1.0..=100_000.0).contains(&hz) && ratio.fract() == 0.0) {
                return Err(CliError::Input {
                    what: "--physics-hz",
                    value: hz.to_string(),
                    why: "must be a multiple of the worlds' control rate, at most 100 kHz",
                });
            }
            s.world.rates.physics_hz = hz;
        }
        s.world.mismatch.iz_scale = iz_scale;
        let case = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let result = execute(&s, &dir, rerun, Some(&case), plots)?;
        let summary = path_summary(&result, "reproduce")?;
        if summary.outcome != Outcome::Completed {
            return Err(incomplete(&s, &summary.outcome, &dir));
        }
        let r = &summary.rmse;
        Ok([r.x_m * 1e3, r.y_m * 1e3, r.heading_rad * 1e3])
    };
    let paths = |name: &'static str,
                 prefix: &str,
                 chapter: &[(&str, [f64; 3])]|
     -> Result<ReproducedTable, CliError> {
        let mut rows = Vec::new();
        for (label, ch) in chapter {
            let world = format!("{prefix}_{label}");
            rows.push((
                (*label).to_owned(),
                case(&world, 1.0, out.join(format!("table_{name}")).join(&world))?,
                *ch,
            ));
        }
        Ok(ReproducedTable {
            name,
            label: "path",
            rows,
        })
    };
    let sweep = |name: &'static str,
                 world: &str,
                 chapter: &[(&str, [f64; 3])]|
     -> Result<ReproducedTable, CliError> {
        let mut rows = Vec::new();
        for (label, ch) in chapter {
            let da: f64 = label.parse().unwrap_or(0.0);
            let dir = out
                .join(format!("table_{name}"))
                .join(format!("{world}_da{label}"));
            rows.push((
                (*label).to_owned(),
                case(world, 1.0 + da / 100.0, dir)?,
                *ch,
            ));
        }
        Ok(ReproducedTable {
            name,
            label: "Δa (%)",
            rows,
        })
    };
    if want(TableChoice::T81) {
        tables.push(paths("8.1", "car_path", &TABLE_8_1)?);
    }
    if want(TableChoice::T82) {
        tables.push(sweep("8.2", "car_path_5", &TABLE_8_2)?);
    }
    if want(TableChoice::T83) {
        tables.push(paths("8.3", "ws4_path", &TABLE_8_3)?);
    }
    if want(TableChoice::T84) {
        tables.push(sweep("8.4", "ws4_path_3", &TABLE_8_4)?);
    }
    if want(TableChoice::Truck) {
        let none = [f64::NAN; 3];
        let mut t = paths(
            "truck",
            "truck_setpoint",
            &[("1", none), ("2", none), ("3", none)],
        )?;
        t.label = "setpoint";
        tables.push(t);
    }
    Ok(tables)
}

pub(super) fn reproduce(
    table: TableChoice,
    truth: Truth,
    worlds: &Path,
    out: &Path,
    rerun: &RerunArgs,
    plots: bool,
) -> Result<String, CliError> {
    if let Some(dir) = &rerun.rerun_save {
        std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
            path: dir.clone(),
            source,
        })?;
    }
    let tables = reproduce_tables_with(table, truth, worlds, out, rerun, plots)?;
    let plant_name = match (truth.plant, truth.fidelity) {
        (PlantChoice::Rapier, Fidelity::Reduced) => "rapier-reduced",
        (p, _) => p.as_str(),
    };
    let rate = truth
        .physics_hz
        .map_or_else(String::new, |hz| format!(" at {hz} Hz"));
    let mut s = String::new();
    for t in &tables {
        let title = if t.name == "truck" {
            "Truck-trailer setpoints (trailer-axle X, Y and truck heading; the chapter has no table)".to_owned()
        } else {
            format!("Table {}", t.name)
        };
        let _ = writeln!(
            s,
            "{title} (RMSE, x10^-3; ours on plant '{plant_name}'{rate} / chapter)\n"
        );
        let _ = writeln!(
            s,
            "| {} | X (m) ours | X chapter | Y (m) ours | Y chapter | heading (rad) ours | heading chapter |",
            t.label
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for (label, ours, ch) in &t.rows {
            let chapter = |v: f64| {
                if v.is_finite() {
                    format!("{v:.1}")
                } else {
                    "—".to_owned()
                }
            };
            let _ = writeln!(
                s,
                "| {label} | {:.1} | {} | {:.1} | {} | {:.2} | {} |",
                ours[0],
                chapter(ch[0]),
                ours[1],
                chapter(ch[1]),
                ours[2],
                chapter(ch[2])
            );
        }
        s.push('\n');
    }
    let _ = writeln!(s, "run directories under {}", out.display());
    Ok(s)
}
