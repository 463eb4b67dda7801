//! Bring your own controller and estimator: a gain-scheduled discrete LQR with integral
//! action on a linear single-track model, and a plain (linear, time-varying) Kalman
//! filter, written only against agvlab's public API and run on the Rapier car.
//!
//! ```sh
//! cargo run --release --example custom_controller -- [WORLD] [OUT_DIR]
//! ```
//!
//! `WORLD` defaults to `worlds/car_path_3.toml` (a car world), `OUT_DIR` to
//! `out/custom_controller/<world>`; the run directory is the one `agvlab run` writes
//! (`summary.json`, `series.csv`, …), so `agvlab plot OUT_DIR` draws it.
//!
//! - **Controller** (`lqr-integral`): lateral error `e_y` in the reference's frame,
//!   heading error, lateral-velocity and yaw-rate errors and `∫e_y` obey the linear
//!   single-track model at the current speed; a discrete LQR (the Riccati difference
//!   equation iterated to convergence) gives the steering correction on top of the
//!   reference's feed-forward, recomputed when the speed moves by 0.5 m/s. A PID loop on
//!   the along-track position error sets the torque on top of the feed-forward.
//! - **Estimator** (`linear-kf`): a Kalman filter on `[V_x, V_y, ψ, r]` with the same
//!   linear model, discretized exactly at each step, updated by the world's velocity,
//!   heading and yaw-rate sensors; `X, Y` are dead-reckoned (GNSS readings, where a
//!   world has them, pull them with a fixed gain).

use std::path::{Path, PathBuf};

use agvlab::control::{Command, ControlContext, Controller};
use agvlab::estimate::{Estimator, Measurement, Source};
use agvlab::math::angle::wrap_pi;
use agvlab::model::car::CarParams;
use agvlab::sensors::SensorKind;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use agvlab::sim::{Blocks, RunResult};
use nalgebra::{DMatrix, DVector};

/// The lateral single-track model at speed `v` (m/s): `A` on `[V_y, r]` and `B` on `δ`.
fn single_track(p: &CarParams, v: f64) -> ([[f64; 2]; 2], [f64; 2]) {
    let (m, iz, lf, lr, cf, cr) = (
        p.mass_kg,
        p.iz_kgm2,
        p.lf_m,
        p.lr_m,
        p.cf_n_per_rad,
        p.cr_n_per_rad,
    );
    let v = v.max(1.0);
    (
        [
            [-(cf + cr) / (m * v), (lr * cr - lf * cf) / (m * v) - v],
            [
                (lr * cr - lf * cf) / (iz * v),
                -(lf * lf * cf + lr * lr * cr) / (iz * v),
            ],
        ],
        [cf / m, lf * cf / iz],
    )
}

/// Exact zero-order-hold discretization of `ẋ = A x + B u` over `dt`.
fn discretize(a: &DMatrix<f64>, b: &DMatrix<f64>, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut big = DMatrix::zeros(n + m, n + m);
    big.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    big.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    let e = big.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

/// A discrete LQR gain by iterating the Riccati difference equation to convergence.
fn dlqr(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    let mut p = q.clone();
    let mut k = DMatrix::zeros(b.ncols(), a.nrows());
    for _ in 0..5000 {
        let s = r + b.transpose() * &p * b;
        let Some(s_inv) = s.try_inverse() else { break };
        k = &s_inv * b.transpose() * &p * a;
        let next = q + a.transpose() * &p * a - a.transpose() * &p * b * &k;
        let change = (&next - &p).norm() / next.norm().max(1e-12);
        p = next;
        if change < 1e-12 {
            break;
        }
    }
    k
}

/// Gain-scheduled discrete LQR with integral action on the lateral error; PID on the
/// along-track error.
pub struct LqrIntegral {
    params: CarParams,
    dt: f64,
    gain: DMatrix<f64>,
    gain_speed: f64,
    int_lateral: f64,
    int_along: f64,
}

impl LqrIntegral {
    /// For a car with (design) parameters `params` at control period `dt`.
    #[must_use]
    pub fn new(params: CarParams, dt: f64) -> Self {
        Self {
            params,
            dt,
            gain: DMatrix::zeros(1, 5),
            gain_speed: f64::NAN,
            int_lateral: 0.0,
            int_along: 0.0,
        }
    }

    fn schedule(&mut self, v: f64) {
        if (v - self.gain_speed).abs() < 0.5 {
            return;
        }
        let (al, bl) = single_track(&self.params, v);
        // z = [e_y, e_ψ, ṽ_y, r̃, ∫e_y]
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(5, 5, &[
            0.0, v,   1.0,      0.0,      0.0,
            0.0, 0.0, 0.0,      1.0,      0.0,
            0.0, 0.0, al[0][0], al[0][1], 0.0,
            0.0, 0.0, al[1][0], al[1][1], 0.0,
            1.0, 0.0, 0.0,      0.0,      0.0,
        ]);
        let b = DMatrix::from_column_slice(5, 1, &[0.0, 0.0, bl[0], bl[1], 0.0]);
        let (ad, bd) = discretize(&a, &b, self.dt);
        // Bryson's rule: 5 cm, 1°, 0.5 m/s, 0.2 rad/s, 0.2 m·s; 2° of steering.
        let q = DMatrix::from_diagonal(&DVector::from_column_slice(&[
            1.0 / 0.05f64.powi(2),
            1.0 / 1f64.to_radians().powi(2),
            1.0 / 0.5f64.powi(2),
            1.0 / 0.2f64.powi(2),
            1.0 / 0.2f64.powi(2),
        ]));
        let r = DMatrix::from_element(1, 1, 1.0 / 2f64.to_radians().powi(2));
        self.gain = dlqr(&ad, &bd, &q, &r);
        self.gain_speed = v;
    }
}

impl Controller for LqrIntegral {
    fn name(&self) -> &str {
        "lqr-integral"
    }

    fn step(&mut self, c: &ControlContext<'_>) -> Command {
        let (x, xd) = (c.x_hat, c.x_d);
        let v = x[2].max(1.0);
        self.schedule(v);
        // The lateral error in the reference's frame.
        let (s, co) = xd[4].sin_cos();
        let e_y = -s * (x[0] - xd[0]) + co * (x[1] - xd[1]);
        self.int_lateral = (self.int_lateral + e_y * self.dt).clamp(-1.0, 1.0);
        let z = DVector::from_column_slice(&[
            e_y,
            wrap_pi(x[4] - xd[4]),
            x[3] - xd[3],
            x[5] - xd[5],
            self.int_lateral,
        ]);
        let steer = c.u_d[1] - (&self.gain * &z)[0];
        // Along the path: PID on the along-track position error (the integral takes
        // the cornering drag the feed-forward does not know), as an acceleration, times
        // m R_w for the torque.
        let e_x = co * (x[0] - xd[0]) + s * (x[1] - xd[1]);
        self.int_along = (self.int_along + e_x * self.dt).clamp(-10.0, 10.0);
        let accel = 1.5 * (xd[2] - x[2]) - 0.5 * e_x - 0.1 * self.int_along;
        let torque = c.u_d[0] + self.params.mass_kg * self.params.wheel_radius_m * accel;
        Command::new(DVector::from_column_slice(&[torque, steer]))
            .with_diagnostics(vec![e_y, self.gain[(0, 0)]])
    }

    fn diagnostic_names(&self) -> Vec<String> {
        vec!["lateral_error_m".into(), "gain_lateral".into()]
    }
}

/// A Kalman filter on `[V_x, V_y, ψ, r]` (linear single-track model at the current
/// speed), with `X, Y` dead-reckoned.
pub struct LinearKf {
    params: CarParams,
    /// `[X, Y, V_x, V_y, ψ, r]`
    x: DVector<f64>,
    /// Covariance of `[V_x, V_y, ψ, r]`.
    p: DMatrix<f64>,
}

impl LinearKf {
    /// For a car with (design) parameters `params`.
    #[must_use]
    pub fn new(params: CarParams) -> Self {
        Self {
            params,
            x: DVector::zeros(6),
            p: DMatrix::from_diagonal(&DVector::from_column_slice(&[0.01, 0.01, 1e-4, 1e-4])),
        }
    }

    fn update(&mut self, rows: &[usize], y: &[f64], angle: bool, r: &DMatrix<f64>) {
        // States of the filter are the design states 2..6.
        let mut h = DMatrix::zeros(rows.len(), 4);
        let mut nu = DVector::zeros(rows.len());
        for (i, &s) in rows.iter().enumerate() {
            h[(i, s - 2)] = 1.0;
            let d = y[i] - self.x[s];
            nu[i] = if angle { wrap_pi(d) } else { d };
        }
        let s = &h * &self.p * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else { return };
        let k = &self.p * h.transpose() * s_inv;
        let dx = &k * nu;
        for i in 0..4 {
            self.x[i + 2] += dx[i];
        }
        self.p = (DMatrix::identity(4, 4) - &k * &h) * &self.p;
    }
}

impl Estimator for LinearKf {
    fn name(&self) -> &str {
        "linear-kf"
    }

    fn start(&mut self, x0: &DVector<f64>) {
        self.x.clone_from(x0);
    }

    fn correct(&mut self, measurements: &[Measurement<'_>]) {
        for m in measurements {
            let y = m.y.as_slice();
            match m.source {
                Source::Sensor(SensorKind::Velocity) => {
                    self.update(&[2, 3], y, false, m.covariance)
                }
                Source::Sensor(SensorKind::Heading) => self.update(&[4], y, true, m.covariance),
                Source::Sensor(SensorKind::YawRate) => self.update(&[5], y, false, m.covariance),
                Source::Sensor(SensorKind::Gnss) => {
                    self.x[0] += 0.1 * (y[0] - self.x[0]);
                    self.x[1] += 0.1 * (y[1] - self.x[1]);
                }
                _ => {}
            }
        }
    }

    fn predict(&mut self, u: &DVector<f64>, dt: f64) {
        let p = &self.params;
        // Dead reckoning of the position with the posterior velocities and heading.
        let (s, c) = self.x[4].sin_cos();
        self.x[0] += (self.x[2] * c - self.x[3] * s) * dt;
        self.x[1] += (self.x[2] * s + self.x[3] * c) * dt;
        let (al, bl) = single_track(p, self.x[2]);
        // s = [V_x, V_y, ψ, r], inputs [T, δ].
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(4, 4, &[
            0.0, 0.0,      0.0, 0.0,
            0.0, al[0][0], 0.0, al[0][1],
            0.0, 0.0,      0.0, 1.0,
            0.0, al[1][0], 0.0, al[1][1],
        ]);
        #[rustfmt::skip]
        let b = DMatrix::from_row_slice(4, 2, &[
            1.0 / (p.mass_kg * p.wheel_radius_m), 0.0,
            0.0,                                   bl[0],
            0.0,                                   0.0,
            0.0,                                   bl[1],
        ]);
        let (ad, bd) = discretize(&a, &b, dt);
        let s_now = DVector::from_column_slice(&[self.x[2], self.x[3], self.x[4], self.x[5]]);
        let s_next = &ad * s_now + &bd * u;
        for i in 0..4 {
            self.x[i + 2] = s_next[i];
        }
        let q = DMatrix::from_diagonal(&DVector::from_column_slice(&[0.05, 0.05, 1e-4, 1e-3])) * dt;
        self.p = &ad * &self.p * ad.transpose() + q;
    }

    fn estimate(&self) -> &DVector<f64> {
        &self.x
    }
}

/// Runs the two blocks on `world` (a car world) on the Rapier plant and writes the run
/// directory into `out`.
///
/// # Errors
/// The world cannot be loaded, is not a car world, or the outputs cannot be written.
pub fn run_on(world: &Path, out: &Path) -> Result<RunResult, Box<dyn std::error::Error>> {
    // The choices only name what scenario.resolved.toml records; the blocks below are
    // what runs (summary.json names them).
    let scenario = Scenario::load(
        world,
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
        None,
    )?;
    if scenario.vehicle.vehicle.kind != agvlab::files::vehicle::VehicleKind::Car {
        return Err(format!("{}: not a car world", world.display()).into());
    }
    // What the controller and estimator know: the file's parameters times the world's
    // mismatch, as for the shipped blocks.
    let params = scenario.design_car_params();
    let dt = 1.0 / scenario.world.rates.control_hz;
    let blocks = Blocks {
        controller: Box::new(LqrIntegral::new(params, dt)),
        estimator: Box::new(LinearKf::new(params)),
    };
    // The front door: the scenario's plant, sensors and reference, these blocks, the
    // run directory of `agvlab run`.
    Ok(agvlab::sim::Run::new(&scenario)
        .blocks(blocks)
        .out(out)
        .go()?)
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let world = PathBuf::from(
        args.first()
            .map_or("worlds/car_path_3.toml", String::as_str),
    );
    let out = args.get(1).map_or_else(
        || Path::new("out/custom_controller").join(world.file_stem().unwrap_or_default()),
        PathBuf::from,
    );
    let r = run_on(&world, &out)?;
    let s = r.summary.path().ok_or("LQR runs the path loop")?;
    println!(
        "{} / {} + {} on plant {}: {:?}\nRMSE  X {:.4} m  Y {:.4} m  heading {:.5} rad; outputs in {}",
        s.world,
        s.controller,
        s.estimator,
        s.plant,
        s.outcome.kind(),
        s.rmse.x_m,
        s.rmse.y_m,
        s.rmse.heading_rad,
        out.display()
    );
    Ok(())
}
