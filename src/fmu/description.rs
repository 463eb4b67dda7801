//! `modelDescription.xml` (FMI 2.0, co-simulation) of a [`Definition`].
//!
//! Every output is `initial = "calculated"` with no direct feedthrough (`dependencies
//! = ""` in `<Outputs>`): after `fmi2DoStep` the outputs are the plant's state, and an
//! input set at a communication point acts over the next step only, so masters see no
//! algebraic loop. Numbers are written with Rust's shortest round-trip digits: a
//! master that copies a start value sets exactly the unit's default.

use std::fmt::Write as _;

use super::MODEL_IDENTIFIER;
use super::{Causality, Definition, Type, Variable};

/// The units the variables use, with their SI base-unit exponents
/// (`kg, m, s, A, K, mol, cd, rad`).
const UNITS: [(&str, &str); 9] = [
    ("m", r#"m="1""#),
    ("m/s", r#"m="1" s="-1""#),
    ("m/s2", r#"m="1" s="-2""#),
    ("rad", r#"rad="1""#),
    ("rad/s", r#"rad="1" s="-1""#),
    ("N", r#"kg="1" m="1" s="-2""#),
    ("N.m", r#"kg="1" m="2" s="-2""#),
    ("Hz", r#"s="-1""#),
    ("s", r#"s="1""#),
];

/// The log categories `fmi2SetDebugLogging` takes; warnings and errors are always
/// reported, `logInfo` only with logging on.
pub const LOG_CATEGORIES: [(&str, &str); 5] = [
    ("logStatusWarning", "an input clamped to its range"),
    ("logStatusDiscard", "the plant ended in a step (rollover)"),
    (
        "logStatusError",
        "a call refused: bad value, wrong mode, step not a multiple of the physics step",
    ),
    ("logStatusFatal", "an internal error caught at the boundary"),
    ("logInfo", "instantiation, initialization, saved states"),
];

/// XML text with `&`, `<`, `>`, `"` escaped.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A start value or bound: shortest round-trip digits.
fn num(v: f64) -> String {
    format!("{v}")
}

fn variable(out: &mut String, vr: usize, v: &Variable) {
    let (causality, variability, initial) = match (v.causality, v.ty) {
        (Causality::Parameter, _) => ("parameter", "fixed", None),
        (Causality::Input, Type::Real) => ("input", "continuous", None),
        (Causality::Input, Type::Integer) => ("input", "discrete", None),
        (Causality::Output, Type::Real) => ("output", "continuous", Some("calculated")),
        (Causality::Output, Type::Integer) => ("output", "discrete", Some("calculated")),
    };
    let _ = write!(
        out,
        "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"{causality}\" variability=\"{variability}\"",
        esc(&v.name),
        esc(&v.description),
    );
    if let Some(initial) = initial {
        let _ = write!(out, " initial=\"{initial}\"");
    }
    out.push_str(">\n      <");
    out.push_str(v.ty.as_str());
    if v.ty == Type::Real && !v.unit.is_empty() {
        let _ = write!(out, " unit=\"{}\"", esc(v.unit));
    }
    if let Some((lo, hi)) = v.range {
        let _ = write!(out, " min=\"{}\" max=\"{}\"", num(lo), num(hi));
    }
    if let Some(start) = v.start {
        let _ = write!(out, " start=\"{}\"", num(start));
    }
    out.push_str("/>\n    </ScalarVariable>\n");
}

/// The model description of `def` with GUID `guid`.
#[must_use]
pub fn model_description(def: &Definition, guid: &str) -> String {
    let f = &def.file;
    let world = f.world.as_ref();
    let name = match world {
        Some(w) => format!(
            "agvlab {} in {}",
            f.vehicle.vehicle.kind.as_str(),
            w.world.name
        ),
        None => format!("agvlab {}", f.vehicle.vehicle.kind.as_str()),
    };
    let description = format!(
        "agvlab's Rapier truth plant of {} ({}){}: tires, steering servos, suspension{}",
        f.vehicle.vehicle.name,
        f.vehicle.vehicle.kind.as_str(),
        world.map_or(String::new(), |w| format!(", world {}", w.world.name)),
        if def.kind() == crate::files::vehicle::VehicleKind::TruckTrailer {
            ", trailer on its hitch"
        } else {
            ""
        }
    );
    let mut out = String::new();
    let _ = write!(
        out,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{}\" guid=\"{guid}\" description=\"{}\" author=\"agvlab\" version=\"{}\" generationTool=\"agvlab {}\" variableNamingConvention=\"flat\" numberOfEventIndicators=\"0\">\n",
        esc(&name),
        esc(&description),
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        out,
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" needsExecutionTool=\"false\" canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"false\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\"/>"
    );
    out.push_str("  <UnitDefinitions>\n");
    for (unit, base) in UNITS {
        let _ = writeln!(
            out,
            "    <Unit name=\"{}\"><BaseUnit {base}/></Unit>",
            esc(unit)
        );
    }
    out.push_str("  </UnitDefinitions>\n  <LogCategories>\n");
    for (cat, what) in LOG_CATEGORIES {
        let _ = writeln!(
            out,
            "    <Category name=\"{cat}\" description=\"{}\"/>",
            esc(what)
        );
    }
    out.push_str("  </LogCategories>\n");
    match def.experiment() {
        Some((stop, step)) => {
            let _ = writeln!(
                out,
                "  <DefaultExperiment startTime=\"0\" stopTime=\"{}\" stepSize=\"{}\"/>",
                num(stop),
                num(step)
            );
        }
        None => out.push_str("  <DefaultExperiment startTime=\"0\" stepSize=\"0.01\"/>\n"),
    }
    out.push_str("  <ModelVariables>\n");
    for (i, v) in def.variables().iter().enumerate() {
        variable(&mut out, i, v);
    }
    out.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    let outputs: Vec<usize> = def
        .variables()
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    for i in &outputs {
        let _ = writeln!(out, "      <Unknown index=\"{i}\" dependencies=\"\"/>");
    }
    out.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for i in &outputs {
        let _ = writeln!(out, "      <Unknown index=\"{i}\"/>");
    }
    out.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    out
}

/// The variables of the units of `defs` (`(label, definition)`, one per vehicle kind) as
/// one Markdown table: a variable several units have with the same meaning and range
/// is one row naming them; the tire rows stand for every corner (`<c>`: `fl`, `fr`,
/// `rl`, `rr`, and `tl`, `tr` on the trailer). The docs' variables table is generated
/// from it.
#[must_use]
pub fn variables_markdown(defs: &[(&str, &Definition)]) -> String {
    struct Row<'a> {
        name: String,
        causality: &'static str,
        unit: &'static str,
        range: String,
        description: String,
        vehicles: Vec<&'a str>,
    }
    let mut rows: Vec<Row> = Vec::new();
    for (label, def) in defs {
        for v in def.variables() {
            let (name, description) = match v.name.strip_prefix("tire_") {
                Some(rest) => {
                    let (corner, quantity) = rest.split_once('_').unwrap_or((rest, ""));
                    (
                        format!("tire_<c>_{quantity}"),
                        v.description
                            .replace(&format!(" of wheel {corner}"), " of each wheel"),
                    )
                }
                None => (v.name.clone(), v.description.clone()),
            };
            let causality = match (v.causality, v.ty) {
                (Causality::Parameter, Type::Integer) => "parameter (Integer)",
                (Causality::Parameter, Type::Real) => "parameter",
                (Causality::Input, _) => "input",
                (Causality::Output, Type::Integer) => "output (Integer)",
                (Causality::Output, Type::Real) => "output",
            };
            let range = v.range.map_or(String::new(), |(lo, hi)| {
                format!("[{}, {}]", num(lo), num(hi))
            });
            // One row per name and meaning (the truck's ψ is its trailer's heading).
            match rows
                .iter_mut()
                .find(|r| r.name == name && r.description == description && r.range == range)
            {
                Some(r) => {
                    if !r.vehicles.contains(label) {
                        r.vehicles.push(label);
                    }
                }
                None => rows.push(Row {
                    name,
                    causality,
                    unit: v.unit,
                    range,
                    description,
                    vehicles: vec![label],
                }),
            }
        }
    }
    let all = defs.len();
    let mut out = String::from(
        "| variable | causality | unit | range | vehicles | what |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let vehicles = if r.vehicles.len() == all {
            "all".to_owned()
        } else {
            r.vehicles.join(", ")
        };
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | {} | {vehicles} | {} |",
            r.name,
            r.causality,
            if r.unit.is_empty() { "1" } else { r.unit },
            r.range,
            r.description,
        );
    }
    out
}
