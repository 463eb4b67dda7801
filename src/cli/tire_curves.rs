//! `agvlab tire-curves VEHICLE`: the tires of a vehicle as the truth plant mounts them,
//! linear and Magic Formula side by side (`tire_curves.csv`, `tire_curves.svg`), and for
//! a car the steady-state circular test on both (`understeer.csv`, `understeer.svg`).

use std::fmt::Write as _;

use super::*;
use crate::plant::handling;
use crate::plant::tire::curves::{self, CurvePoint, steady_force, tires_of};
use crate::plant::tire::{Road, TireModel};
use crate::telemetry::plots::{XyCurve, XyPanel, xy_figure};

/// The arguments of `agvlab tire-curves`.
#[derive(Debug, clap::Args)]
pub struct TireCurvesArgs {
    /// Vehicle: a file, or a name in vehicles/ (car_mf).
    pub vehicle: PathBuf,
    /// Output directory.
    #[arg(long, default_value = "out/tire-curves")]
    pub out: PathBuf,
}

fn write(out: &Path, name: &str, body: &str) -> Result<(), CliError> {
    output::write_atomic(out, name, body.as_bytes())?;
    Ok(())
}

pub(super) fn tire_curves(vehicle: &Path, out: &Path) -> Result<String, CliError> {
    let path =
        &files::resolve(files::params::FileKind::Vehicle, vehicle).map_err(ScenarioError::from)?;
    let spec = VehicleSpec::load(path).map_err(ScenarioError::from)?;
    std::fs::create_dir_all(out).map_err(|source| OutputError::Io {
        path: out.to_owned(),
        source,
    })?;
    let road = Road {
        stiffness_scale: 1.0,
        friction: spec.tires.friction_coefficient,
    };
    let mut text = format!(
        "Tires of {} ({}), as the Rapier plant mounts them (left-hand tires, μ = {})\n\n",
        spec.vehicle.name,
        path.display(),
        spec.tires.friction_coefficient
    );
    text.push_str(
        "| axle | static load (N) | model | cornering stiffness (N/rad) | peak abs(F_y)/F_z | at α (deg) | σ_κ, σ_α (m) |\n|---|---|---|---|---|---|---|\n",
    );
    for (axle, load, linear, mf) in tires_of(&spec) {
        let h = 1e-4;
        for (name, tire) in
            std::iter::once(("linear", &linear)).chain(mf.iter().map(|t| ("magic_formula", t)))
        {
            let slope = (steady_force(tire, &road, load, -h, 0.0).fy_n
                - steady_force(tire, &road, load, h, 0.0).fy_n)
                / (2.0 * h);
            let (peak, at, sigma) = match &tire.model {
                TireModel::MagicFormula(m) => {
                    let (p, a) = m.coefficients.lateral_peak(load, &road);
                    (
                        p / load,
                        a.to_degrees(),
                        m.coefficients.relaxation_lengths(load),
                    )
                }
                TireModel::Linear(p) => (
                    p.friction_coefficient * road.friction / spec.tires.friction_coefficient,
                    (p.friction_coefficient * load / p.cornering_stiffness_n_per_rad)
                        .atan()
                        .to_degrees(),
                    tire.relaxation_m,
                ),
            };
            let _ = writeln!(
                text,
                "| {axle} | {load:.0} | {name} | {slope:.0} | {peak:.3} | {at:.1} | {:.3}, {:.3} |",
                sigma.0, sigma.1
            );
        }
    }
    let points = curves::curves(&spec);
    write(out, "tire_curves.csv", &curves::csv(&points))?;
    let svg = xy_figure(
        &format!(
            "Tire curves of {} (pale: linear, strong: Magic Formula)",
            spec.vehicle.name
        ),
        &panels(&points),
        3,
    )
    .map_err(|e| OutputError::Io {
        path: out.join("tire_curves.svg"),
        source: std::io::Error::other(e),
    })?;
    write(out, "tire_curves.svg", &svg)?;
    let mut written = vec!["tire_curves.csv", "tire_curves.svg"];
    if spec.vehicle.kind == crate::files::vehicle::VehicleKind::Car {
        let mut linear = spec.clone();
        linear.tires.model = crate::files::vehicle::TireModelName::Linear;
        linear.tires.magic_formula = None;
        let mut runs = vec![(
            "linear",
            handling::circular_test(&linear, Fidelity::Multibody, 50.0, 0.15),
        )];
        if spec.tires.model == crate::files::vehicle::TireModelName::MagicFormula {
            runs.push((
                "magic_formula",
                handling::circular_test(&spec, Fidelity::Multibody, 50.0, 0.15),
            ));
        }
        let theory = spec.car_params().understeer_gradient();
        let _ = writeln!(
            text,
            "\nSteady-state circular test, R = 50 m, speed raised at 0.15 m/s² (linear theory: K = {theory:.3e} rad/(m/s²))\n\n| tires | understeer gradient (rad/(m/s²)) | largest a_y held (m/s²) | = g × |\n|---|---|---|---|"
        );
        let mut csv =
            String::from("tires,t_s,speed_mps,lateral_accel_mps2,steer_deg,off_circle_m\n");
        let mut curves = Vec::new();
        for (i, (name, u)) in runs.iter().enumerate() {
            let _ = writeln!(
                text,
                "| {name} | {:.3e} | {:.2} | {:.3} |",
                u.gradient,
                u.max_lateral_accel_mps2,
                u.max_lateral_accel_mps2 / crate::model::GRAVITY_MPS2
            );
            for s in &u.samples {
                let _ = writeln!(
                    csv,
                    "{name},{:.1},{:.3},{:.4},{:.4},{:.4}",
                    s.t_s,
                    s.speed_mps,
                    s.lateral_accel_mps2,
                    s.steer_rad.to_degrees(),
                    s.off_circle_m
                );
            }
            let colour = if i == 0 {
                (150, 185, 235)
            } else {
                (200, 40, 40)
            };
            curves.push((
                (*name).to_owned(),
                colour,
                u.samples
                    .iter()
                    .map(|s| (s.lateral_accel_mps2, s.steer_rad.to_degrees()))
                    .collect(),
            ));
        }
        let l = spec.chassis.lf_m + spec.chassis.lr_m;
        curves.push((
            "linear theory l/R + K a_y".to_owned(),
            (30, 30, 30),
            [0.0, 9.0]
                .iter()
                .map(|a| (*a, (l / 50.0 + theory * a).to_degrees()))
                .collect(),
        ));
        write(out, "understeer.csv", &csv)?;
        let svg = xy_figure(
            &format!(
                "Understeer characteristic of {} (steady-state circular test, R = 50 m)",
                spec.vehicle.name
            ),
            &[XyPanel {
                title: "steer angle against lateral acceleration".to_owned(),
                x_label: "lateral acceleration a_y = V r (m/s²)".to_owned(),
                y_label: "steer angle δ (deg)".to_owned(),
                curves,
            }],
            1,
        )
        .map_err(|e| OutputError::Io {
            path: out.join("understeer.svg"),
            source: std::io::Error::other(e),
        })?;
        write(out, "understeer.svg", &svg)?;
        written.extend(["understeer.csv", "understeer.svg"]);
    }
    let _ = writeln!(
        text,
        "\nwritten in {}: {}",
        out.display(),
        written.join(", ")
    );
    Ok(text)
}

/// Colour of load factor `i` for `model` (MF strong, linear pale).
fn colour(model: &str, i: usize) -> (u8, u8, u8) {
    let strong = [(40, 110, 220), (200, 40, 40), (30, 150, 70), (150, 60, 180)];
    let pale = [
        (150, 185, 235),
        (235, 160, 160),
        (150, 210, 165),
        (205, 165, 225),
    ];
    let c = if model == "linear" { pale } else { strong };
    c[i % c.len()]
}

/// The figure's panels: per axle, `F_y(α)`, `F_x(κ)` and combined slip.
#[must_use]
fn panels(points: &[CurvePoint]) -> Vec<XyPanel> {
    let mut axles: Vec<&str> = Vec::new();
    for p in points {
        if !axles.contains(&p.axle) {
            axles.push(p.axle);
        }
    }
    let mut out = Vec::new();
    for axle in axles {
        let of = |curve: &'static str| {
            points
                .iter()
                .filter(move |p| p.axle == axle && p.curve == curve)
        };
        let group = |curve: &'static str,
                     key: &dyn Fn(&CurvePoint) -> f64,
                     label: &dyn Fn(f64) -> String,
                     xy: &dyn Fn(&CurvePoint) -> (f64, f64)| {
            let mut curves: Vec<XyCurve> = Vec::new();
            for model in ["linear", "magic_formula"] {
                let mut keys: Vec<f64> = Vec::new();
                for p in of(curve).filter(|p| p.model == model) {
                    let k = key(p);
                    if !keys.iter().any(|x| (x - k).abs() < 1e-9) {
                        keys.push(k);
                    }
                }
                for (i, k) in keys.iter().enumerate() {
                    let pts = of(curve)
                        .filter(|p| p.model == model && (key(p) - k).abs() < 1e-9)
                        .map(xy)
                        .collect();
                    let name = if model == "linear" { "linear" } else { "MF" };
                    curves.push((format!("{name} {}", label(*k)), colour(model, i), pts));
                }
            }
            curves
        };
        let load = |p: &CurvePoint| p.load_n;
        let kn = |v: f64| format!("{:.1} kN", v / 1000.0);
        out.push(XyPanel {
            title: format!("{axle}: lateral force, pure slip"),
            x_label: "slip angle α (deg)".to_owned(),
            y_label: "F_y (N)".to_owned(),
            curves: group("lateral", &load, &kn, &|p| (p.alpha_deg, p.fy_n)),
        });
        out.push(XyPanel {
            title: format!("{axle}: longitudinal force, pure slip"),
            x_label: "slip ratio κ".to_owned(),
            y_label: "F_x (N)".to_owned(),
            curves: group("longitudinal", &load, &kn, &|p| (p.slip_ratio, p.fx_n)),
        });
        out.push(XyPanel {
            title: format!("{axle}: combined slip at the static load, κ from −0.5 to 0.5"),
            x_label: "F_x (N)".to_owned(),
            y_label: "F_y (N)".to_owned(),
            curves: group(
                "combined",
                &|p| p.alpha_deg,
                &|a| format!("α = {a:.0}°"),
                &|p| (p.fx_n, p.fy_n),
            ),
        });
    }
    out
}
