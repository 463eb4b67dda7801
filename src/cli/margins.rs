//! `agvlab margins`: where the steering loop's stability margin goes with speed. The
//! shipped tuning's state feedback `K = R⁻¹BᵀP` (the H∞ law's, or LQR's with
//! `--rho inf`) at straight driving, the loop broken at the (front) steering input with
//! the other inputs' loops closed: `L(s) = K_δ (sI − A + B_o K_o)⁻¹ B_δ G(s)`, with
//! `G = 1` (the design model alone) and `G = 1/(τ s + 1)` (the Rapier plant's steering
//! servo, `τ` = its damping over its stiffness). The rate limit is not in `G` (a
//! describing function depends on the amplitude; see the README).

use nalgebra::{Complex, DMatrix, DVector};

use super::*;
use crate::math::margins::{Margins, margins as loop_margins};
use crate::plant::rapier::assembly::{STEER_DAMPING, STEER_STIFFNESS};

/// The margins of the steering loop at speed `v` with servo time constant `servo_s`
/// (0: none). `None` when the Riccati equation has no stabilizing solution.
fn steering_loop(
    model: &crate::model::any::AnyModel,
    tuning: &HinfTuning,
    v: f64,
    servo_s: f64,
) -> Option<Margins> {
    let n = model.nx();
    let mut x = DVector::zeros(n);
    x[2] = v;
    let u = DVector::zeros(model.nu());
    let j = model.jacobians(&x, &u);
    let problem = tuning.care_problem(j.a.clone(), j.b.clone());
    let sol = crate::math::riccati::solve_care(&problem, &CareOptions::default(), None).ok()?;
    let mut k = j.b.transpose() * &sol.p;
    for (i, mut row) in k.row_iter_mut().enumerate() {
        row /= problem.r[(i, i)];
    }
    // The steering input (car: δ; 4WS: δ_f); the others' loops closed.
    let s = 1;
    let mut a_closed = j.a.clone();
    for i in (0..model.nu()).filter(|i| *i != s) {
        a_closed -= j.b.column(i) * k.row(i);
    }
    let a_c = a_closed.map(|v| Complex::new(v, 0.0));
    let b_s = j.b.column(s).map(|v| Complex::new(v, 0.0));
    let k_s = k.row(s).map(|v| Complex::new(v, 0.0));
    let l = |w: f64| {
        let jw = Complex::new(0.0, w);
        let m = DMatrix::from_diagonal_element(n, n, jw) - &a_c;
        let g = if servo_s > 0.0 {
            Complex::new(1.0, 0.0) / (jw * servo_s + 1.0)
        } else {
            Complex::new(1.0, 0.0)
        };
        m.lu()
            .solve(&b_s)
            .map_or(Complex::new(f64::NAN, 0.0), |y| (&k_s * y)[(0, 0)] * g)
    };
    Some(loop_margins(l, 1e-2, 1e3, 4000))
}

fn cell(v: f64, digits: usize) -> String {
    if v.is_infinite() {
        "∞".to_owned()
    } else if v.is_nan() {
        "—".to_owned()
    } else {
        format!("{v:.digits$}")
    }
}

pub(super) fn margins(
    vehicle: &Path,
    speeds: &[f64],
    rho: Option<f64>,
    servo_s: Option<f64>,
) -> Result<String, CliError> {
    let path =
        &spec::resolve(spec::params::FileKind::Vehicle, vehicle).map_err(ScenarioError::from)?;
    let spec = VehicleSpec::load(path).map_err(ScenarioError::from)?;
    if spec.vehicle.kind == crate::spec::vehicle::VehicleKind::TruckTrailer {
        return Err(CliError::Input {
            what: "VEHICLE",
            value: path.display().to_string(),
            why: "margins are for the car and the 4WS vehicle (the truck's input is (v, ω))",
        });
    }
    let model = super::linearize::design_model(&spec);
    let mut tuning = spec.tuning();
    if let Some(r) = rho {
        tuning.rho = r;
    }
    let tau = servo_s.unwrap_or(STEER_DAMPING / STEER_STIFFNESS);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Steering-loop margins of {} ({}), {} tuning (ρ = {}), loop broken at the {} input\n\
         design model alone | with the steering servo 1/({tau} s + 1)\n",
        spec.vehicle.name,
        path.display(),
        if tuning.rho.is_finite() {
            "H∞"
        } else {
            "LQR"
        },
        tuning.rho,
        model.input_names()[1]
    );
    let _ = writeln!(
        out,
        "| V (m/s) | PM (°) | ω_c (rad/s) | GM (dB) | delay margin (s) | PM with servo (°) | ω_c (rad/s) | GM (dB) | delay margin (s) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for &v in speeds {
        let a = steering_loop(&model, &tuning, v, 0.0);
        let b = steering_loop(&model, &tuning, v, tau);
        let fmt = |m: Option<Margins>| {
            m.map_or_else(
                || "no stabilizing solution | | | ".to_owned(),
                |m| {
                    format!(
                        "{} | {} | {} | {}",
                        cell(m.phase_margin_deg, 1),
                        cell(m.gain_crossover_radps, 2),
                        cell(m.gain_margin_db, 1),
                        cell(m.delay_margin_s, 3)
                    )
                },
            )
        };
        let _ = writeln!(out, "| {v} | {} | {} |", fmt(a), fmt(b));
    }
    Ok(out)
}
