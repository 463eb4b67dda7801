//! Flat-output references for the flatness controller (§8.5) from velocity setpoints.
//!
//! The world gives piecewise-constant setpoints `V_x` and `r` (`path = "velocity"`);
//! each becomes a steady-state flat output — `y₁ = V_x`, and `y₂ = L_f m V_y − I_z r`
//! with the steady-state lateral velocity `V_y = L_r r − L_f m V_x² r / (l C_r)` (from
//! `ẏ₂ = 0`) — and passes through three first-order stages of time constant `τ`,
//! discretized exactly, which give `y`, `ẏ` and `ÿ` continuous (the controller needs
//! `ẏ₁ᵈ`, `ẏ₂ᵈ`, `ÿ₂ᵈ`). The state reference `[V_x, V_y, r]` is the flat map's inverse
//! at each sample.

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::ReferenceSpec;
use crate::math::discretize::expm;
use crate::model::velocity3::{FlatOutputs, FlatnessError, Velocity3Model};

/// The flat-output reference at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatReference {
    /// `y₁ᵈ`.
    pub y1: f64,
    /// `ẏ₁ᵈ`.
    pub y1_dot: f64,
    /// `y₂ᵈ`.
    pub y2: f64,
    /// `ẏ₂ᵈ`.
    pub y2_dot: f64,
    /// `ÿ₂ᵈ`.
    pub y2_ddot: f64,
}

/// The sampled flat reference and the matching state reference.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatSetpoints {
    /// Control period, s.
    pub dt_s: f64,
    /// Flat reference per control step.
    pub flat: Vec<FlatReference>,
    /// State reference `[V_x, V_y, r]` per control step.
    pub states: Vec<[f64; 3]>,
}

/// Steady-state flat output `y₂` for `(V_x, r)` on `model`.
#[must_use]
pub fn steady_y2(model: &Velocity3Model, vx: f64, r: f64) -> f64 {
    let p = &model.params;
    let l = p.wheelbase_m();
    let vy = p.lr_m * r - p.lf_m * p.mass_kg * vx * vx * r / (l * p.cr_n_per_rad);
    p.lf_m * p.mass_kg * vy - p.iz_kgm2 * r
}

/// A third-order filter (three equal first-order stages), exactly discretized.
struct Filter3 {
    ad: Matrix3<f64>,
    bd: Vector3<f64>,
    x: Vector3<f64>,
    tau: f64,
}

impl Filter3 {
    fn new(tau: f64, dt: f64, start: f64) -> Self {
        let k = 1.0 / tau;
        let mut m = DMatrix::zeros(4, 4);
        // ẋ₁ = k(u − x₁), ẋ₂ = k(x₁ − x₂), ẋ₃ = k(x₂ − x₃); augmented with the input.
        m[(0, 0)] = -k;
        m[(1, 0)] = k;
        m[(1, 1)] = -k;
        m[(2, 1)] = k;
        m[(2, 2)] = -k;
        m[(0, 3)] = k;
        let e = expm(&(m * dt));
        Self {
            ad: Matrix3::from_fn(|i, j| e[(i, j)]),
            bd: Vector3::new(e[(0, 3)], e[(1, 3)], e[(2, 3)]),
            x: Vector3::repeat(start),
            tau,
        }
    }

    /// `(y, ẏ, ÿ)` now.
    fn output(&self) -> (f64, f64, f64) {
        let k = 1.0 / self.tau;
        let x = &self.x;
        (
            x[2],
            k * (x[1] - x[2]),
            k * k * ((x[0] - x[1]) - (x[1] - x[2])),
        )
    }

    fn step(&mut self, u: f64) {
        self.x = self.ad * self.x + self.bd * u;
    }
}

/// The references of `spec` (a `velocity` path) for `steps + 1` control samples.
///
/// # Errors
/// [`FlatnessError`] if a reference state cannot be recovered (a setpoint where the
/// flat map is singular).
pub fn build(
    spec: &ReferenceSpec,
    model: &Velocity3Model,
    dt_s: f64,
    steps: usize,
) -> Result<FlatSetpoints, FlatnessError> {
    let times = spec.setpoint_times_s.clone().unwrap_or_else(|| vec![0.0]);
    let vx = spec
        .setpoint_vx_mps
        .clone()
        .unwrap_or_else(|| vec![spec.speed_mps]);
    let r = spec.setpoint_r_radps.clone().unwrap_or_else(|| vec![0.0]);
    let at = |t: f64| {
        let i = times.iter().rposition(|ti| *ti <= t).unwrap_or(0);
        let (v, w) = (
            vx.get(i).copied().unwrap_or(spec.speed_mps),
            r.get(i).copied().unwrap_or(0.0),
        );
        (v, steady_y2(model, v, w))
    };
    let (v0, y20) = at(0.0);
    let tau = spec.setpoint_filter_s;
    let mut f1 = Filter3::new(tau, dt_s, v0);
    let mut f2 = Filter3::new(tau, dt_s, y20);
    let mut flat = Vec::with_capacity(steps + 1);
    let mut states = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * dt_s;
        let (y1, y1_dot, _) = f1.output();
        let (y2, y2_dot, y2_ddot) = f2.output();
        let x = model.state_from_flat(&FlatOutputs { y1, y2, y2_dot })?;
        flat.push(FlatReference {
            y1,
            y1_dot,
            y2,
            y2_dot,
            y2_ddot,
        });
        states.push([x[0], x[1], x[2]]);
        let (v, y2s) = at(t);
        f1.step(v);
        f2.step(y2s);
    }
    Ok(FlatSetpoints { dt_s, flat, states })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelForm;
    use crate::model::car::CarParams;
    use nalgebra::DVector;

    #[test]
    fn steady_y2_makes_the_flat_derivative_vanish() {
        let m = Velocity3Model::new(CarParams::mid_size_car(), ModelForm::Affine);
        let (vx, r) = (12.0, 0.2);
        let y2 = steady_y2(&m, vx, r);
        let p = &m.params;
        // Recover V_y from y₂ and check ẏ₂ = 0 there.
        let vy = (y2 + p.iz_kgm2 * r) / (p.lf_m * p.mass_kg);
        let y = m
            .flat_outputs(&DVector::from_column_slice(&[vx, vy, r]))
            .expect("flat");
        assert!(y.y2_dot.abs() < 1e-9 * p.iz_kgm2, "{}", y.y2_dot);
    }

    #[test]
    fn the_filter_is_smooth_and_settles_on_the_setpoint() {
        let m = Velocity3Model::new(CarParams::mid_size_car(), ModelForm::Affine);
        let spec: ReferenceSpec = toml::from_str(
            "path = \"velocity\"\nspeed_mps = 10.0\nsetpoint_times_s = [0.0, 2.0]\n\
             setpoint_vx_mps = [10.0, 14.0]\nsetpoint_r_radps = [0.0, 0.1]\n",
        )
        .expect("spec");
        let s = build(&spec, &m, 0.01, 1000).expect("build");
        let last = s.flat.last().expect("samples");
        assert!((last.y1 - 14.0).abs() < 1e-6);
        assert!((last.y2 - steady_y2(&m, 14.0, 0.1)).abs() < 1e-6 * last.y2.abs());
        // ẏ₁ is the derivative of y₁ (finite differences of the samples).
        for w in s.flat.windows(2).take(600) {
            let fd = (w[1].y1 - w[0].y1) / 0.01;
            let mid = 0.5 * (w[0].y1_dot + w[1].y1_dot);
            assert!((fd - mid).abs() < 0.02, "{fd} vs {mid}");
        }
        let st = s.states.last().expect("states");
        assert!((st[0] - 14.0).abs() < 1e-6 && (st[2] - 0.1).abs() < 1e-6);
    }
}
