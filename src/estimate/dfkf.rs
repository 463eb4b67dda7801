//! The derivative-free Kalman filter of chapter §8.5.4, used as a disturbance observer
//! on the flat (Brunovsky) form of the 3-DOF velocity model.
//!
//! With flat outputs `y₁ = V_x`, `y₂ = L_f m V_y − I_z r` and the flatness controller's
//! virtual inputs `v = [v₁, v₂]`, the plant is `ẏ₁ = v₁ + f_a`, `ÿ₂ = v₂ + f_b`, where
//! `f_a, f_b` lump every force the nominal model misses. Modelling each as a double
//! integrator of white noise gives the 7-state linear model (the book's design page,
//! "Derivative-free Kalman filter as disturbance observer")
//!
//! ```text
//! z = [y₁, y₂, ẏ₂, f_a, ḟ_a, f_b, ḟ_b]
//! ż₁ = v₁ + z₄,  ż₂ = z₃,  ż₃ = v₂ + z₆,  ż₄ = z₅,  ż₆ = z₇,  ż₅ = w_a,  ż₇ = w_b
//! ```
//!
//! measured `[z₁, z₂]` (from the `V_x, V_y, r` sensors). The system matrix is nilpotent
//! (`A⁴ = 0`), so `e^{AT} = I + AT + A²T²/2 + A³T³/6` and the input matrix
//! `∫₀ᵀ e^{As} ds B` are exact finite sums; the process noise is discretized exactly by
//! Van Loan's block exponential. A standard linear Kalman filter runs on it: no
//! Jacobians (hence "derivative-free").

use nalgebra::{DMatrix, DVector, Vector2};

use crate::math::discretize::discretize_with_noise;
use crate::model::velocity3::Velocity3Model;
use crate::sensors::kind::SensorKind;

/// State dimension.
pub const NZ: usize = 7;

/// Noise settings of the observer.
#[derive(Debug, Clone, PartialEq)]
pub struct DfkfConfig {
    /// White-noise density on `f̈_a` and `f̈_b` (how fast the disturbances may vary),
    /// (units/s²)²·s.
    pub disturbance_jerk_density: [f64; 2],
    /// Small white-noise density on the flat states `z₁, z₂, z₃` (model error).
    pub output_density: f64,
    /// Measurement noise variances of `z₁ = V_x` and `z₂ = L_f m V_y − I_z r`.
    pub measurement_variance: [f64; 2],
    /// Initial variance of every state.
    pub initial_variance: f64,
}

/// The exact discretization of the flat-form model over a step.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatDiscretization {
    /// `e^{AT}`.
    pub phi: DMatrix<f64>,
    /// `∫₀ᵀ e^{As} ds B`.
    pub gamma: DMatrix<f64>,
    /// Process-noise covariance over the step.
    pub q: DMatrix<f64>,
}

/// The continuous-time `A` (7×7) and `B` (7×2).
#[must_use]
pub fn flat_model() -> (DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::zeros(NZ, NZ);
    a[(0, 3)] = 1.0;
    a[(1, 2)] = 1.0;
    a[(2, 5)] = 1.0;
    a[(3, 4)] = 1.0;
    a[(5, 6)] = 1.0;
    let mut b = DMatrix::zeros(NZ, 2);
    b[(0, 0)] = 1.0;
    b[(2, 1)] = 1.0;
    (a, b)
}

/// The exact discretization over `dt_secs` with `config`'s noise densities.
#[must_use]
pub fn discretize(config: &DfkfConfig, dt_secs: f64) -> FlatDiscretization {
    let (a, b) = flat_model();
    let t = dt_secs;
    let a2 = &a * &a;
    let a3 = &a2 * &a;
    let eye = DMatrix::<f64>::identity(NZ, NZ);
    let phi = &eye + &a * t + &a2 * (t * t / 2.0) + &a3 * (t * t * t / 6.0);
    let integral =
        &eye * t + &a * (t * t / 2.0) + &a2 * (t * t * t / 6.0) + &a3 * (t.powi(4) / 24.0);
    let gamma = integral * b;
    let mut qc = DMatrix::zeros(NZ, NZ);
    for i in 0..3 {
        qc[(i, i)] = config.output_density;
    }
    qc[(4, 4)] = config.disturbance_jerk_density[0];
    qc[(6, 6)] = config.disturbance_jerk_density[1];
    let (_, q) = discretize_with_noise(&a, &qc, t);
    FlatDiscretization { phi, gamma, q }
}

/// The disturbance observer.
#[derive(Debug, Clone, PartialEq)]
pub struct DisturbanceObserver {
    z: DVector<f64>,
    p: DMatrix<f64>,
    config: DfkfConfig,
    /// The discretization of the last step length (recomputed when it changes).
    cache: Option<(f64, FlatDiscretization)>,
}

impl DisturbanceObserver {
    /// An observer starting at flat outputs `y = [y₁, y₂, ẏ₂]` with zero disturbance.
    #[must_use]
    pub fn new(y: [f64; 3], config: DfkfConfig) -> Self {
        let mut z = DVector::zeros(NZ);
        z[0] = y[0];
        z[1] = y[1];
        z[2] = y[2];
        let p = DMatrix::identity(NZ, NZ) * config.initial_variance;
        Self {
            z,
            p,
            config,
            cache: None,
        }
    }

    /// The state `[y₁, y₂, ẏ₂, f_a, ḟ_a, f_b, ḟ_b]`.
    #[must_use]
    pub fn state(&self) -> &DVector<f64> {
        &self.z
    }

    /// The disturbance estimates `[f̂_a, f̂_b]`.
    #[must_use]
    pub fn disturbance(&self) -> [f64; 2] {
        [self.z[3], self.z[5]]
    }

    /// The covariance.
    #[must_use]
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Time update over `dt_secs` with the virtual input `v` that the applied control
    /// produces on the nominal model (`Δ u + Φ`; the plant's flat dynamics receive it
    /// plus the disturbance).
    pub fn predict(&mut self, v: [f64; 2], dt_secs: f64) {
        let stale = self
            .cache
            .as_ref()
            .is_none_or(|(dt, _)| (dt - dt_secs).abs() > 1e-15);
        if stale {
            self.cache = Some((dt_secs, discretize(&self.config, dt_secs)));
        }
        let Some((_, d)) = &self.cache else { return };
        let vin = DVector::from_column_slice(&v);
        self.z = &d.phi * &self.z + &d.gamma * vin;
        self.p = &d.phi * &self.p * d.phi.transpose() + &d.q;
        self.p = (&self.p + self.p.transpose()) * 0.5;
    }

    /// Measurement update of `f_a` alone with a reading `y` of variance `var` (an
    /// accelerometer's, through the flat model: see [`DfkfEstimator::with_imu`]);
    /// `false` (no change) when either is not finite or `var` is not positive.
    pub fn correct_fa(&mut self, y: f64, var: f64) -> bool {
        const FA: usize = 3;
        if !(y.is_finite() && var.is_finite() && var > 0.0) {
            return false;
        }
        let s = self.p[(FA, FA)] + var;
        let k = self.p.column(FA) / s;
        let innov = y - self.z[FA];
        self.z += &k * innov;
        let mut h = DMatrix::zeros(1, NZ);
        h[(0, FA)] = 1.0;
        let ikh = DMatrix::identity(NZ, NZ) - &k * &h;
        self.p = &ikh * &self.p * ikh.transpose() + &k * k.transpose() * var;
        true
    }

    /// Measurement update with `[y₁, y₂]`; `false` (no change) when the innovation
    /// covariance is singular or the measurement is not finite.
    pub fn correct(&mut self, y: [f64; 2]) -> bool {
        if !y.iter().all(|v| v.is_finite()) {
            return false;
        }
        // H = [I₂ 0]: S = P₁₁ + R, K = P[:, 0..2] S⁻¹.
        let r = self.config.measurement_variance;
        let s = nalgebra::Matrix2::new(
            self.p[(0, 0)] + r[0],
            self.p[(0, 1)],
            self.p[(1, 0)],
            self.p[(1, 1)] + r[1],
        );
        let Some(s_inv) = s.try_inverse() else {
            return false;
        };
        let ph = self.p.columns(0, 2).into_owned();
        let s_inv = DMatrix::from_row_slice(2, 2, s_inv.as_slice()).transpose();
        let k = &ph * &s_inv;
        let innov = DVector::from_column_slice(&[y[0] - self.z[0], y[1] - self.z[1]]);
        self.z += &k * innov;
        // Joseph form keeps P symmetric positive semi-definite.
        let mut h = DMatrix::zeros(2, NZ);
        h[(0, 0)] = 1.0;
        h[(1, 1)] = 1.0;
        let ikh = DMatrix::identity(NZ, NZ) - &k * &h;
        let rm = DMatrix::from_diagonal(&DVector::from_column_slice(&r));
        self.p = &ikh * &self.p * ikh.transpose() + &k * rm * k.transpose();
        true
    }
}

/// The disturbance observer as a loop block ([`super::Estimator`]) on the velocity
/// loop's sensors. Its estimate `x̂ = [V_x, V_y, r]` is the last reading of the
/// `velocity` (`V_x, V_y`) and `yaw_rate` (`r`) sensors, each held until the next;
/// with any fresh reading the observer corrects with
/// `z = [V_x, L_f m V_y − I_z r]`. It predicts with the virtual input `Δ u + Φ` that
/// the applied input produces on the nominal model at `x̂` (zero where the flat map
/// is undefined, below the model's minimum speed). Diagnostics: `f_a_est`,
/// `f_b_est`; [`super::Estimator::disturbance`]: the flat states `[y₁, y₂, ẏ₂]` and
/// `[f̂_a, f̂_b]`.
#[derive(Debug, Clone, PartialEq)]
pub struct DfkfEstimator {
    model: Velocity3Model,
    config: DfkfConfig,
    observer: DisturbanceObserver,
    measured: DVector<f64>,
    disturbance: [f64; 2],
    /// The IMU's mounting, when its longitudinal specific force corrects `f_a`.
    imu: Option<ImuMount>,
    /// The virtual input `v₁` of the last prediction.
    last_v1: f64,
}

/// Where the IMU sits and how its reading tilts: its lever arm's forward component and
/// the gain `1 + g G_θ` of the chassis' pitch on the longitudinal specific force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuMount {
    /// Forward lever arm from the CoG, m.
    pub lever_x_m: f64,
    /// `1 + g G_θ` ([`crate::sensors::Tilt`]).
    pub pitch_gain: f64,
    /// Variance of its longitudinal specific force, (m/s²)² (the observer's own
    /// setting, as its other measurement variances are).
    pub accel_variance: f64,
}

impl DfkfEstimator {
    /// An observer on the nominal `model` with noise settings `config` (started by
    /// [`super::Estimator::start`]).
    #[must_use]
    pub fn new(model: Velocity3Model, config: DfkfConfig) -> Self {
        let observer = DisturbanceObserver::new([0.0; 3], config.clone());
        Self {
            model,
            config,
            observer,
            measured: DVector::zeros(3),
            disturbance: [0.0; 2],
            imu: None,
            last_v1: 0.0,
        }
    }

    /// The observer also corrects `f_a` with an IMU's longitudinal specific force: over
    /// the period before a reading `V̇_x = v₁ + f_a` and the IMU reads
    /// `f_x = (1 + g G_θ)(V̇_x − r V_y − r² l_x)` (on its axis `l_y = 0`), so
    /// `f_x / (1 + g G_θ) + r V_y + r² l_x − v₁` measures `f_a` itself, with the
    /// accelerometer's variance over `(1 + g G_θ)²` — no derivative of a noisy
    /// velocity.
    #[must_use]
    pub fn with_imu(mut self, mount: ImuMount) -> Self {
        self.imu = Some(mount);
        self
    }

    /// The observer.
    #[must_use]
    pub fn observer(&self) -> &DisturbanceObserver {
        &self.observer
    }

    fn flat_of(&self, x: &DVector<f64>) -> [f64; 3] {
        self.model
            .flat_outputs(x)
            .map_or([x[0], f64::NAN, f64::NAN], |y| [y.y1, y.y2, y.y2_dot])
    }
}

impl super::Estimator for DfkfEstimator {
    fn name(&self) -> &str {
        "dfkf"
    }

    fn start(&mut self, x0: &DVector<f64>) {
        self.measured.copy_from(&x0.rows(0, 3));
        self.observer = DisturbanceObserver::new(self.flat_of(&self.measured), self.config.clone());
        self.disturbance = self.observer.disturbance();
    }

    fn correct(&mut self, measurements: &[super::Measurement<'_>]) {
        let mut fresh = false;
        let mut fx = None;
        for m in measurements {
            match m.source {
                super::Source::Sensor(SensorKind::Imu) if m.y.len() >= 2 => fx = Some(m.y[1]),
                super::Source::Sensor(SensorKind::Velocity) if m.y.len() >= 2 => {
                    self.measured[0] = m.y[0];
                    self.measured[1] = m.y[1];
                    fresh = true;
                }
                super::Source::Sensor(SensorKind::YawRate) if !m.y.is_empty() => {
                    self.measured[2] = m.y[0];
                    fresh = true;
                }
                _ => {}
            }
        }
        if fresh {
            let p = &self.model.params;
            let lfm = p.lf_m * p.mass_kg;
            let x = &self.measured;
            self.observer.correct([x[0], lfm * x[1] - p.iz_kgm2 * x[2]]);
        }
        if let (Some(f), Some(mount)) = (fx, self.imu) {
            let (vy, r) = (self.measured[1], self.measured[2]);
            let g = mount.pitch_gain;
            let y = f / g + r * vy + r * r * mount.lever_x_m - self.last_v1;
            self.observer.correct_fa(y, mount.accel_variance / (g * g));
        }
        self.disturbance = self.observer.disturbance();
    }

    fn predict(&mut self, u: &DVector<f64>, dt_s: f64) {
        let v = self
            .model
            .delta_phi(&self.measured)
            .map_or([0.0; 2], |(delta, phi)| {
                let a = delta * Vector2::new(u[0], u[1]) + phi;
                [a[0], a[1]]
            });
        self.last_v1 = v[0];
        self.observer.predict(v, dt_s);
        self.disturbance = self.observer.disturbance();
    }

    fn estimate(&self) -> &DVector<f64> {
        &self.measured
    }

    fn disturbance(&self) -> Option<super::DisturbanceEstimate<'_>> {
        let z = self.observer.state().as_slice();
        Some(super::DisturbanceEstimate {
            states: &z[..3],
            disturbance: &self.disturbance,
        })
    }

    fn diagnostic_names(&self) -> Vec<String> {
        vec!["f_a_est".to_owned(), "f_b_est".to_owned()]
    }

    fn diagnostics(&self) -> Vec<f64> {
        self.disturbance.to_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::discretize::expm;

    fn config() -> DfkfConfig {
        DfkfConfig {
            disturbance_jerk_density: [10.0, 1e4],
            output_density: 1e-6,
            measurement_variance: [4e-4, 25.0],
            initial_variance: 1.0,
        }
    }

    #[test]
    fn the_finite_sum_is_the_matrix_exponential() {
        let (a, b) = flat_model();
        let a4 = &a * &a * &a * &a;
        assert!(a4.iter().all(|v| *v == 0.0), "nilpotent of index 4");
        let dt = 0.01;
        let d = discretize(&config(), dt);
        let e = expm(&(&a * dt));
        assert!((&d.phi - &e).amax() < 1e-15);
        // Γ by the augmented exponential [[A, B], [0, 0]].
        let mut m = DMatrix::zeros(NZ + 2, NZ + 2);
        m.view_mut((0, 0), (NZ, NZ)).copy_from(&(&a * dt));
        m.view_mut((0, NZ), (NZ, 2)).copy_from(&(&b * dt));
        let em = expm(&m);
        assert!((&d.gamma - em.view((0, NZ), (NZ, 2))).amax() < 1e-15);
    }

    #[test]
    fn a_constant_disturbance_is_estimated() {
        // Simulate ẏ₁ = v₁ + f_a, ÿ₂ = v₂ + f_b with constant f_a = 0.8, f_b = −300.
        let (fa, fb) = (0.8, -300.0);
        let dt = 0.01;
        let mut obs = DisturbanceObserver::new([10.0, 0.0, 0.0], config());
        let (mut y1, mut y2, mut y2d) = (10.0, 0.0, 0.0);
        for k in 0..1000 {
            let v = [0.1 * f64::from(k % 7) - 0.3, 20.0 * f64::from(k % 5) - 40.0];
            obs.predict(v, dt);
            // Exact integration of the truth over the step.
            y1 += (v[0] + fa) * dt;
            y2 += y2d * dt + 0.5 * (v[1] + fb) * dt * dt;
            y2d += (v[1] + fb) * dt;
            assert!(obs.correct([y1, y2]));
        }
        let [ea, eb] = obs.disturbance();
        assert!((ea - fa).abs() < 1e-3 * fa.abs().max(1.0), "{ea}");
        assert!((eb - fb).abs() < 1e-2 * fb.abs(), "{eb}");
    }

    /// A direct reading of `f_a` is one scalar Kalman update: the estimate moves by
    /// the gain `P₄₄/(P₄₄ + R)` of the innovation, the states correlated with `f_a`
    /// follow, and the covariance stays symmetric and shrinks on `f_a`.
    #[test]
    fn a_direct_reading_of_f_a_is_a_scalar_kalman_update() {
        let mut obs = DisturbanceObserver::new([10.0, 0.0, 0.0], config());
        for _ in 0..10 {
            obs.predict([0.0, 0.0], 0.01);
        }
        let (p, z) = (obs.covariance().clone(), obs.state().clone());
        let (y, var) = (0.4, 0.01);
        assert!(obs.correct_fa(y, var));
        let gain = p.column(3) / (p[(3, 3)] + var);
        let expected = &z + &gain * (y - z[3]);
        assert!((obs.state() - expected).amax() < 1e-12);
        let pn = obs.covariance();
        assert!((pn - pn.transpose()).amax() < 1e-9);
        assert!(pn[(3, 3)] < p[(3, 3)] && pn[(3, 3)] < var);
        assert!(!obs.correct_fa(f64::NAN, var) && !obs.correct_fa(y, 0.0));
    }
}
