//! Contract: the flat outputs of the 3-DOF velocity model (§8.5; docs/src/design.md).
//! - the inverse map `(y₁, y₂, ẏ₂) ↦ (V_x, V_y, r)` round-trips to 1e-10;
//! - `ẏ₂` does not depend on `u` (full and affine forms);
//! - `Δ, Φ` reproduce `ẏ₁, ÿ₂` obtained by differentiating simulated trajectories;
//! - `det Δ` equals its closed form, and the chapter's (8.211) does not.

use crate::common;

use agvlab::math::integrate::rk4_step;
use agvlab::model::car::CarParams;
use agvlab::model::velocity3::{FlatnessError, Velocity3Model};
use agvlab::model::{DynamicModel, ModelForm};
use nalgebra::DVector;

const XB: &[(f64, f64)] = &[(2.0, 40.0), (-3.0, 3.0), (-1.0, 1.0)];

#[test]
fn inverse_map_round_trips() {
    let model = Velocity3Model::new(CarParams::mid_size_car(), ModelForm::Affine);
    let mut rng = common::rng(11);
    let mut worst = 0.0_f64;
    for _ in 0..1000 {
        let x = common::uniform_point(&mut rng, XB);
        let y = model.flat_outputs(&x).expect("above min speed");
        let back = model.state_from_flat(&y).expect("non-singular");
        let err = (&back - &x).amax() / x.amax();
        worst = worst.max(err);
        assert!(err <= 1e-10, "round trip error {err:e} at {x}");
    }
    eprintln!("flat inverse map: worst relative round-trip error {worst:.2e}");
}

#[test]
fn y2_dot_does_not_depend_on_the_input() {
    let p = CarParams::mid_size_car();
    let mut rng = common::rng(12);
    for form in [ModelForm::Full, ModelForm::Affine] {
        let model = Velocity3Model::new(p, form);
        for _ in 0..500 {
            let x = common::uniform_point(&mut rng, XB);
            let closed = model.flat_outputs(&x).expect("speed").y2_dot;
            for _ in 0..4 {
                let u = common::uniform_point(&mut rng, &[(-3000.0, 3000.0), (-0.5, 0.5)]);
                let xd = model.f(&x, &u);
                // ẏ₂ = L_f m V̇_y − I_z ṙ from the model's own derivatives.
                let chain = p.lf_m * p.mass_kg * xd[1] - p.iz_kgm2 * xd[2];
                let scale = (p.lf_m * p.mass_kg * xd[1])
                    .abs()
                    .max((p.iz_kgm2 * xd[2]).abs())
                    .max(1.0);
                assert!(
                    (chain - closed).abs() <= 1e-10 * scale,
                    "{form:?}: {chain} vs {closed} at {x}, u {u}"
                );
            }
        }
    }
}

/// Simulates the affine model under smooth inputs and compares `[ẏ₁, ÿ₂]` from finite
/// differences of the simulated flat outputs with `Δ u + Φ`.
#[test]
fn delta_phi_reproduce_differentiated_trajectories() {
    let model = Velocity3Model::new(CarParams::mid_size_car(), ModelForm::Affine);
    let dt = 1e-4;
    let u_of = |t: f64| {
        DVector::from_column_slice(&[
            400.0 * (0.7 * t).sin() + 150.0,
            0.03 * (1.3 * t).sin() + 0.01 * (3.1 * t).cos(),
        ])
    };
    let mut x = DVector::from_column_slice(&[12.0, 0.1, 0.05]);
    let mut ts = Vec::new();
    let mut ys = Vec::new();
    let steps = 40_000; // 4 s
    for k in 0..=steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * dt;
        let y = model.flat_outputs(&x).expect("speed");
        ts.push(t);
        ys.push((y.y1, y.y2, x.clone()));
        // RK4 with the input evaluated at the step start (smooth u, tiny dt).
        x = rk4_step(&model, &x, &u_of(t + 0.5 * dt), dt);
    }
    let mut worst1 = 0.0_f64;
    let mut worst2 = 0.0_f64;
    for k in (200..steps - 200).step_by(997) {
        let h = 20; // differentiate over ±2 ms
        #[allow(clippy::cast_precision_loss)]
        let hh = h as f64 * dt;
        let y1_dot = (ys[k + h].0 - ys[k - h].0) / (2.0 * hh);
        let y2_ddot = (ys[k + h].1 - 2.0 * ys[k].1 + ys[k - h].1) / (hh * hh);
        let xk = &ys[k].2;
        let (delta, phi) = model.delta_phi(xk).expect("speed");
        let u = u_of(ts[k]);
        let pred = delta * nalgebra::Vector2::new(u[0], u[1]) + phi;
        let e1 = (pred[0] - y1_dot).abs() / pred[0].abs().max(0.1);
        let e2 = (pred[1] - y2_ddot).abs() / pred[1].abs().max(100.0);
        worst1 = worst1.max(e1);
        worst2 = worst2.max(e2);
        assert!(
            e1 < 1e-4 && e2 < 1e-3,
            "t = {}: ẏ₁ {y1_dot} vs {} ; ÿ₂ {y2_ddot} vs {}",
            ts[k],
            pred[0],
            pred[1]
        );
    }
    eprintln!(
        "Δu+Φ vs differentiated trajectory: worst relative error ẏ₁ {worst1:.2e}, ÿ₂ {worst2:.2e}"
    );
}

#[test]
fn det_delta_matches_closed_form_and_not_the_chapter() {
    let p = CarParams::mid_size_car();
    let model = Velocity3Model::new(p, ModelForm::Affine);
    let mut rng = common::rng(13);
    let mut chapter_worst = 0.0_f64;
    for _ in 0..1000 {
        let x = common::uniform_point(&mut rng, XB);
        let (delta, _) = model.delta_phi(&x).expect("speed");
        let closed = model.delta_determinant(x[0]);
        assert!(
            (delta.determinant() - closed).abs() <= 1e-9 * closed.abs(),
            "{} vs {closed}",
            delta.determinant()
        );
        // (8.211) with I_r = 0: (−C_f R)(L_f² y₁² m² − C_r l L_r L_f m + C_r I_z L_r)/(I_z R² y₁ m²)
        let (m, iz, lf, lr, cr, cf, r) = (
            p.mass_kg,
            p.iz_kgm2,
            p.lf_m,
            p.lr_m,
            p.cr_n_per_rad,
            p.cf_n_per_rad,
            p.wheel_radius_m,
        );
        let l = lf + lr;
        let y1 = x[0];
        let chapter = (-cf * r) * (lf * lf * y1 * y1 * m * m - cr * l * lr * lf * m + cr * iz * lr)
            / (iz * r * r * y1 * m * m);
        chapter_worst = chapter_worst.max((chapter - closed).abs() / closed.abs());
    }
    eprintln!("chapter (8.211) vs derived det Δ: worst relative disagreement {chapter_worst:.2}");
    assert!(
        chapter_worst > 0.1,
        "the printed determinant should disagree"
    );
}

#[test]
fn low_speed_and_singular_points_are_errors_not_panics() {
    let mut p = CarParams::mid_size_car();
    let model = Velocity3Model::new(p, ModelForm::Affine);
    let x = DVector::from_column_slice(&[0.2, 0.0, 0.0]);
    assert!(matches!(
        model.delta_phi(&x),
        Err(FlatnessError::SpeedTooLow { .. })
    ));
    // A dynamic index below one makes Δ singular at a real speed.
    p.iz_kgm2 = 0.8 * p.mass_kg * p.lf_m * p.lr_m;
    let model = Velocity3Model::new(p, ModelForm::Affine);
    let l = p.wheelbase_m();
    let vx_sing = (p.cr_n_per_rad * l * (p.mass_kg * p.lf_m * p.lr_m - p.iz_kgm2)).sqrt()
        / (p.lf_m * p.mass_kg);
    assert!(
        model.delta_determinant(vx_sing).abs()
            < 1e-9 * model.delta_determinant(2.0 * vx_sing).abs()
    );
    let y = model
        .flat_outputs(&DVector::from_column_slice(&[vx_sing, 0.2, 0.1]))
        .expect("speed");
    assert!(matches!(
        model.state_from_flat(&y),
        Err(FlatnessError::Singular { .. })
    ));
}

/// The steering acts on `ÿ₂` only, so a lateral force `F` and yaw torque `M` on the body
/// (entering `ẏ₂` as `d = L_f F − M`) cannot be cancelled: the steady state with the
/// yaw rate held has another `V_y`. Solving the disturbed model's steady state for
/// `(V_y, δ)` at the setpoint's `r` (independently, by Newton on the model's own
/// derivatives) gives the `y₂` shift `unmatched_y2_shift` predicts.
#[test]
fn unmatched_shift_holds_the_yaw_rate_at_the_disturbed_steady_state() {
    let p = CarParams::mid_size_car();
    let model = Velocity3Model::new(p, ModelForm::Affine);
    for (vx, r, force, torque) in [
        (10.0, 0.0, 700.0, 1200.0),
        (12.0, 0.15, -500.0, 300.0),
        (20.0, 0.05, 0.0, -800.0),
    ] {
        // Lateral steady state [V̇_y, ṙ] = 0 for (V_y, δ), with the disturbance added.
        let residual = |vy: f64, delta: f64| {
            let x = DVector::from_column_slice(&[vx, vy, r]);
            let u = DVector::from_column_slice(&[0.0, delta]);
            let xd = model.f(&x, &u);
            [xd[1] + force / p.mass_kg, xd[2] + torque / p.iz_kgm2]
        };
        let solve = |with: bool| {
            let (mut vy, mut delta) = (0.0, 0.0);
            for _ in 0..20 {
                let f = |a: f64, b: f64| {
                    let [e1, e2] = residual(a, b);
                    if with {
                        [e1, e2]
                    } else {
                        [e1 - force / p.mass_kg, e2 - torque / p.iz_kgm2]
                    }
                };
                let f0 = f(vy, delta);
                let h = 1e-7;
                let (fa, fb) = (f(vy + h, delta), f(vy, delta + h));
                let j = nalgebra::Matrix2::new(
                    (fa[0] - f0[0]) / h,
                    (fb[0] - f0[0]) / h,
                    (fa[1] - f0[1]) / h,
                    (fb[1] - f0[1]) / h,
                );
                let step = j
                    .lu()
                    .solve(&nalgebra::Vector2::new(-f0[0], -f0[1]))
                    .expect("regular");
                vy += step[0];
                delta += step[1];
            }
            vy
        };
        let (vy_free, vy_disturbed) = (solve(false), solve(true));
        let shift_solved = p.lf_m * p.mass_kg * (vy_disturbed - vy_free);
        let d = p.lf_m * force - torque;
        let predicted = model.unmatched_y2_shift(d, vx);
        assert!(
            (shift_solved - predicted).abs() <= 1e-5 * predicted.abs().max(1.0),
            "V_x {vx}, r {r}, F {force}, M {torque}: solved {shift_solved}, predicted {predicted}"
        );
    }
}
