//! The characteristic curves of a vehicle's tires as the truth plant mounts them
//! (`agvlab tire-curves`): for each axle, the pure lateral force `F_y(α)` and the pure
//! longitudinal force `F_x(κ)` at 0.5, 1 and 1.5 times the static load, and combined
//! slip — `F_y` against `F_x` as `κ` sweeps at slip angles of 1, 2, 4 and 8° at the
//! static load — for the linear model of the file's stiffnesses and, when the file has
//! one, its Magic Formula tire, side by side (the figure is drawn by `agvlab tire-curves`). Evaluated through [`super::Tire::forces`]
//! (no relaxation: steady state) at 20 m/s on the file's road μ, on the left-hand tire.

use super::{ContactState, Road, SlipLag, Tire, TireForces};
use crate::files::vehicle::{TireModelName, VehicleSpec};
use crate::plant::rapier::{assembly::Axle, axle_tires};

/// The speed of the evaluation, m/s.
const SPEED_MPS: f64 = 20.0;
/// Load factors on the static load.
pub const LOAD_FACTORS: [f64; 3] = [0.5, 1.0, 1.5];
/// Slip angles of the combined-slip curves, degrees.
pub const COMBINED_ALPHAS_DEG: [f64; 4] = [1.0, 2.0, 4.0, 8.0];

/// One point of one curve.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvePoint {
    /// `lateral`, `longitudinal` or `combined`.
    pub curve: &'static str,
    /// `front`, `rear`, `trailer`.
    pub axle: &'static str,
    /// `linear` or `magic_formula`.
    pub model: &'static str,
    /// Normal load, N.
    pub load_n: f64,
    /// Slip angle, degrees.
    pub alpha_deg: f64,
    /// Slip ratio.
    pub slip_ratio: f64,
    /// Longitudinal force, N.
    pub fx_n: f64,
    /// Lateral force, N (ISO-W: negative for a positive slip angle).
    pub fy_n: f64,
}

fn axle_name(a: Axle) -> &'static str {
    match a {
        Axle::Front => "front",
        Axle::Rear => "rear",
        Axle::Trailer => "trailer",
    }
}

/// The steady-state force of `tire` at load `fz`, slip angle `alpha` (rad), slip `kappa`.
#[must_use]
pub fn steady_force(tire: &Tire, road: &Road, fz: f64, alpha: f64, kappa: f64) -> TireForces {
    let c = ContactState {
        v_long_mps: SPEED_MPS,
        v_lat_mps: SPEED_MPS * alpha.tan(),
        spin_speed_mps: SPEED_MPS * (1.0 + kappa),
        spin_compliance_m_per_n: 0.0,
        normal_load_n: fz,
    };
    tire.forces(road, &c, &mut SlipLag::default(), 0.0)
}

/// `n + 1` points from `a` to `b`.
fn grid(a: f64, b: f64, n: u32) -> impl Iterator<Item = f64> {
    (0..=n).map(move |i| a + (b - a) * f64::from(i) / f64::from(n))
}

/// The tires of `spec` per axle: `(axle, static load, linear, Magic Formula)`.
#[must_use]
pub fn tires_of(spec: &VehicleSpec) -> Vec<(&'static str, f64, Tire, Option<Tire>)> {
    let mut linear_spec = spec.clone();
    linear_spec.tires.model = TireModelName::Linear;
    linear_spec.tires.magic_formula = None;
    let linear = axle_tires(&linear_spec);
    let mf = (spec.tires.model == TireModelName::MagicFormula).then(|| axle_tires(spec));
    linear
        .into_iter()
        .enumerate()
        .map(|(i, (axle, load, tire))| {
            let m = mf.as_ref().and_then(|v| v.get(i)).map(|t| t.2.clone());
            (axle_name(axle), load, tire, m)
        })
        .collect()
}

/// Every curve of every axle of `spec` (see the module docs).
#[must_use]
pub fn curves(spec: &VehicleSpec) -> Vec<CurvePoint> {
    let road = Road {
        stiffness_scale: 1.0,
        friction: spec.tires.friction_coefficient,
    };
    let mut out = Vec::new();
    for (axle, load, linear, mf) in tires_of(spec) {
        let models: Vec<(&'static str, &Tire)> = std::iter::once(("linear", &linear))
            .chain(mf.as_ref().map(|t| ("magic_formula", t)))
            .collect();
        for (model, tire) in models {
            let mut push = |curve, fz, alpha_deg: f64, kappa| {
                let f = steady_force(tire, &road, fz, alpha_deg.to_radians(), kappa);
                out.push(CurvePoint {
                    curve,
                    axle,
                    model,
                    load_n: fz,
                    alpha_deg,
                    slip_ratio: kappa,
                    fx_n: f.fx_n,
                    fy_n: f.fy_n,
                });
            };
            for factor in LOAD_FACTORS {
                let fz = factor * load;
                for a in grid(-15.0, 15.0, 300) {
                    push("lateral", fz, a, 0.0);
                }
                for k in grid(-1.0, 1.0, 400) {
                    push("longitudinal", fz, 0.0, k);
                }
            }
            for a in COMBINED_ALPHAS_DEG {
                for k in grid(-0.5, 0.5, 400) {
                    push("combined", load, a, k);
                }
            }
        }
    }
    out
}

/// The curves as CSV (one row per point, a header first).
#[must_use]
pub fn csv(points: &[CurvePoint]) -> String {
    let mut s = String::from("curve,axle,model,load_n,alpha_deg,slip_ratio,fx_n,fy_n\n");
    for p in points {
        s.push_str(&format!(
            "{},{},{},{:.1},{:.3},{:.4},{:.3},{:.3}\n",
            p.curve, p.axle, p.model, p.load_n, p.alpha_deg, p.slip_ratio, p.fx_n, p.fy_n
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mf_car_matches_the_linear_stiffness_at_the_static_load() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("vehicles/car_mf.toml");
        let spec = VehicleSpec::load(&path).expect("car_mf");
        let road = Road {
            stiffness_scale: 1.0,
            friction: 1.0,
        };
        for (axle, load, linear, mf) in tires_of(&spec) {
            let mf = mf.expect("an MF tire");
            // Slope at the origin (central difference over ±0.01°): the MF's shifts
            // move its zero by a fraction of a degree, so compare slopes about α = 0.
            let h = 0.01_f64.to_radians();
            let slope = |t: &Tire| {
                (steady_force(t, &road, load, h, 0.0).fy_n
                    - steady_force(t, &road, load, -h, 0.0).fy_n)
                    / (2.0 * h)
            };
            let (sl, sm) = (slope(&linear), slope(&mf));
            assert!(((sm - sl) / sl).abs() < 0.02, "{axle}: {sm} vs {sl}");
            // Near the limit the MF tire saturates below the linear tire's μ F_z.
            let peak = steady_force(&mf, &road, load, 8f64.to_radians(), 0.0)
                .fy_n
                .abs();
            assert!(
                peak < 0.95 * load && peak > 0.7 * load,
                "{axle}: {peak} at {load}"
            );
        }
    }
}
