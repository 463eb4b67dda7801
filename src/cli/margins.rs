//! `agvlab margins`: where the steering loop's stability margin goes with speed. The
//! vehicle's tuning (the schedule's weights at each speed when scheduled) and its state
//! feedback `K = R⁻¹BᵀP` (the H∞ law's, or LQR's with `--rho inf`) at straight driving,
//! the loop broken at the (front) steering input with the other inputs' loops closed:
//! `L(s) = K_δ (sI − A + B_o K_o)⁻¹ B_δ G(s)`.
//!
//! - Steer angle as the input: `G = 1` (the design model alone) and `G = 1/(τ s + 1)`
//!   (the Rapier plant's steering servo, `τ` its damping over its stiffness); then the
//!   rate limit as a describing function `N(A, ω)` of the steer command's amplitude
//!   `A` ([`crate::math::describing::rate_limiter`]) in series with the servo.
//! - Actuator-aware design (`[model] steering = "servo"`): the loop is broken where the
//!   command `δ_c` leaves the controller for the servo (the controller's own integrator
//!   and its feedback stay closed), and the servo is in the model (both columns alike);
//!   the rate limit is a saturation of the rate input, `N(ωA)`
//!   ([`crate::math::describing::saturation`]), scaling the command's row.
//!
//! The limit-cycle amplitude is the smallest steer amplitude at which the describing
//! function leaves no phase margin: larger steering oscillations than that are predicted
//! to sustain themselves (or grow).

use nalgebra::{Complex, DMatrix, DVector};

use super::*;
use crate::math::describing::{RateLimiterTable, saturation};
use crate::math::margins::{Margins, margins as loop_margins};
use crate::plant::rapier::assembly::{STEER_DAMPING, STEER_STIFFNESS};

/// The arguments of `agvlab margins`.
#[derive(Debug, clap::Args)]
pub struct MarginsArgs {
    /// Vehicle: car or ws4 (a file, or a name in vehicles/).
    #[arg(default_value = "car")]
    pub vehicle: PathBuf,
    /// Speeds, m/s.
    #[arg(long, value_delimiter = ',', default_values_t = [5.0, 10.0, 15.0, 20.0, 25.0, 30.0])]
    pub speeds: Vec<f64>,
    /// Attenuation level ρ (inf: LQR; default: the vehicle file's).
    #[arg(long)]
    pub rho: Option<f64>,
    /// Steering servo time constant, s (default: the Rapier plant's damping over
    /// stiffness, 0.03 s).
    #[arg(long)]
    pub servo_s: Option<f64>,
    /// Steer command amplitude of the rate limit's describing-function column, deg.
    #[arg(long, default_value_t = 5.0)]
    pub amplitude_deg: f64,
    /// Tuning (default: the vehicle file's `[controller] tuning`).
    #[arg(long, value_enum)]
    pub tuning: Option<TuningName>,
}

/// The actuator nonlinearity in the loop, as a describing function of the steer
/// command's amplitude.
#[derive(Clone, Copy)]
enum Limit<'a> {
    /// None (linear loop).
    None,
    /// A rate limiter of this slope (rad/s) on the steer command.
    Rate(&'a RateLimiterTable, f64, f64),
    /// A saturation of the rate input at this rate (rad/s).
    RateInput(f64, f64),
}

/// The steering loop `L(jω)` at speed `v` with servo time constant `servo_s` (0: none)
/// and the actuator `limit`. `None` when the Riccati equation has no stabilizing
/// solution.
fn steering_loop<'a>(
    model: &crate::model::any::AnyModel,
    tuning: &HinfTuning,
    v: f64,
    servo_s: f64,
    limit: Limit<'a>,
) -> Option<Box<dyn Fn(f64) -> Complex<f64> + 'a>> {
    let n = model.nx();
    let mut x = DVector::zeros(n);
    x[2] = v;
    let u = DVector::zeros(model.nu());
    let j = model.jacobians(&x, &u);
    let tuning = tuning.at_speed(v);
    let problem = tuning.care_problem(j.a.clone(), j.b.clone());
    let sol = crate::math::riccati::solve_care(&problem, &CareOptions::default(), None).ok()?;
    let mut k = j.b.transpose() * &sol.p;
    for (i, mut row) in k.row_iter_mut().enumerate() {
        row /= problem.r[(i, i)];
    }
    let one = Complex::new(1.0, 0.0);
    if let crate::model::any::AnyModel::Actuated(am) = model {
        // Broken where the command leaves the controller for the plant: between the
        // (front) command δ_c and the servo. Every input's loop closed, the servo row
        // fed by the injection w: δ̇ = (w − δ)/τ; back comes δ_c, whose row is the
        // saturated rate N·(−K x).
        let (ic, id) = (am.command_state(0), am.command_state(0) + 1);
        let mut a_o = &j.a - &j.b * &k;
        a_o[(id, ic)] = 0.0;
        let mut b_w = DVector::zeros(n);
        b_w[id] = 1.0 / am.servo_s;
        let a_c = a_o.map(|v| Complex::new(v, 0.0));
        let b_w = b_w.map(|v| Complex::new(v, 0.0));
        return Some(Box::new(move |w: f64| {
            let jw = Complex::new(0.0, w);
            let nl = match limit {
                Limit::RateInput(amplitude, rate) => saturation(w * amplitude, rate),
                _ => 1.0,
            };
            let mut a = a_c.clone();
            for c in 0..n {
                a[(ic, c)] *= nl;
            }
            let m = DMatrix::from_diagonal_element(n, n, jw) - a;
            m.lu()
                .solve(&b_w)
                .map_or(Complex::new(f64::NAN, 0.0), |y| -y[ic])
        }) as Box<dyn Fn(f64) -> Complex<f64> + 'a>);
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
    Some(Box::new(move |w: f64| {
        let jw = Complex::new(0.0, w);
        let m = DMatrix::from_diagonal_element(n, n, jw) - &a_c;
        let g = if servo_s > 0.0 {
            one / (jw * servo_s + 1.0)
        } else {
            one
        };
        let nl = match limit {
            Limit::Rate(table, amplitude, rate) => table.at(amplitude, w, rate),
            _ => one,
        };
        m.lu()
            .solve(&b_s)
            .map_or(Complex::new(f64::NAN, 0.0), |y| (&k_s * y)[(0, 0)] * g * nl)
    }))
}

/// The margins of the steering loop (see [`steering_loop`]).
fn loop_at(
    model: &crate::model::any::AnyModel,
    tuning: &HinfTuning,
    v: f64,
    servo_s: f64,
    limit: Limit<'_>,
) -> Option<Margins> {
    steering_loop(model, tuning, v, servo_s, limit).map(|l| loop_margins(l, 1e-2, 1e3, 4000))
}

/// The smallest steer-command amplitude in `[0.1°, 45°]` at which `limit_at(A)`
/// leaves the loop no phase margin (`None`: stable up to 45°), rad.
fn limit_cycle_amplitude(margin_at: impl Fn(f64) -> Option<Margins>) -> Option<f64> {
    let unstable = |a: f64| margin_at(a).is_none_or(|m| m.phase_margin_deg <= 0.0);
    let (lo, hi) = (0.1_f64.to_radians(), 45.0_f64.to_radians());
    let grid: Vec<f64> = (0..=40)
        .map(|i| lo * (hi / lo).powf(f64::from(i) / 40.0))
        .collect();
    let first = grid.iter().position(|a| unstable(*a))?;
    if first == 0 {
        return Some(lo);
    }
    let (mut a, mut b) = (grid[first - 1], grid[first]);
    for _ in 0..30 {
        let m = (a * b).sqrt();
        if unstable(m) {
            b = m;
        } else {
            a = m;
        }
    }
    Some(b)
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
    amplitude_deg: f64,
    tuning_name: Option<TuningName>,
) -> Result<String, CliError> {
    let path =
        &files::resolve(files::params::FileKind::Vehicle, vehicle).map_err(ScenarioError::from)?;
    let mut spec = VehicleSpec::load(path).map_err(ScenarioError::from)?;
    if let Some(t) = tuning_name {
        set_tuning(&mut spec, t)?;
    }
    if spec.vehicle.kind == crate::files::vehicle::VehicleKind::TruckTrailer {
        return Err(CliError::Input {
            what: "VEHICLE",
            value: path.display().to_string(),
            why: "margins are for the car and the 4WS vehicle (the truck's input is (v, ω))",
        });
    }
    let model = super::linearize::design_model(&spec);
    let actuated = matches!(model, crate::model::any::AnyModel::Actuated(_));
    let mut tuning = spec.tuning();
    if let Some(r) = rho {
        tuning.rho = r;
    }
    let tau = if actuated {
        0.0
    } else {
        servo_s.unwrap_or(STEER_DAMPING / STEER_STIFFNESS)
    };
    let rate = spec.steering.max_rate_degps.to_radians();
    let amp = amplitude_deg.to_radians();
    let table = RateLimiterTable::new();
    let limit = |a: f64| {
        if actuated {
            Limit::RateInput(a, rate)
        } else {
            Limit::Rate(&table, a, rate)
        }
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Steering-loop margins of {} ({}), {} {} tuning (ρ = {}), loop broken at the {} input\n\
         {} | {} | the {}°/s rate limit as a describing function of the steer command's \
         amplitude A: PM at A = {amplitude_deg}°, and the smallest A without phase margin \
         (a limit cycle)\n",
        spec.vehicle.name,
        path.display(),
        if tuning.rho.is_finite() {
            "H∞"
        } else {
            "LQR"
        },
        spec.controller.tuning.as_str(),
        if tuning.schedule.is_some() {
            "scheduled".to_owned()
        } else {
            tuning.rho.to_string()
        },
        if actuated {
            "steering command (δ_c → servo)"
        } else {
            model.input_names()[1]
        },
        if actuated {
            "design model with its servo states"
        } else {
            "design model alone"
        },
        if actuated {
            "the same (the servo is in the design model)".to_owned()
        } else {
            format!("with the steering servo 1/({tau} s + 1)")
        },
        spec.steering.max_rate_degps,
    );
    let _ = writeln!(
        out,
        "| V (m/s) | PM (°) | ω_c (rad/s) | GM (dB) | delay margin (s) | PM with servo (°) | ω_c (rad/s) | GM (dB) | delay margin (s) | PM at A (°) | limit cycle from A (°) |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for &v in speeds {
        let a = loop_at(&model, &tuning, v, 0.0, Limit::None);
        let b = loop_at(&model, &tuning, v, tau, Limit::None);
        let c = loop_at(&model, &tuning, v, tau, limit(amp));
        let cycle = limit_cycle_amplitude(|a| loop_at(&model, &tuning, v, tau, limit(a)));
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
        let _ = writeln!(
            out,
            "| {v} | {} | {} | {} | {} |",
            fmt(a),
            fmt(b),
            c.map_or("—".to_owned(), |m| cell(m.phase_margin_deg, 1)),
            match (b, cycle) {
                (None, _) => "—".to_owned(),
                (Some(_), None) => "none to 45".to_owned(),
                (Some(_), Some(a)) => cell(a.to_degrees(), 1),
            },
        );
    }
    Ok(out)
}
