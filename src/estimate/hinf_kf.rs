//! The H∞ Kalman filter (chapter (8.66)–(8.67)) and the extended Kalman filter.
//!
//! Measurement update (one sensor set at a time, so sensors at different rates are
//! sequential updates):
//!
//! ```text
//! D = (I − θ W P⁻ + Cᵀ R⁻¹ C P⁻)⁻¹,   K = P⁻ D Cᵀ R⁻¹,   x̂ = x̂⁻ + K (y − h(x̂⁻)),   P = P⁻ D
//! ```
//!
//! Time update: `x̂⁻ ← x̂ + ∫ f(x̂, u) dt` (RK4; nonlinear propagation — the printed
//! `A(k) x(k) + B(k) u(k)` of (8.67) is a typo for the linearized model) and
//! `P⁻ ← A_d P A_dᵀ + Q_d`, with `A_d = e^{A T_s}` of the Jacobian at `(x̂, u)` and `Q_d`
//! the exact (Van Loan) discretization of the continuous process-noise density.
//! (8.67)'s `A P⁻ D Aᵀ` is the same expression, since `P = P⁻ D`.
//!
//! The bound `(P⁻)⁻¹ − θ W + Cᵀ R⁻¹ C ≻ 0` is checked at every update with `θ > 0`;
//! when it fails the update is done with `θ = 0` (the EKF update) and the event is
//! reported and counted, never a panic. With `θ = 0` the filter is an EKF in
//! information form; [`ExtendedKalmanFilter`] is the textbook covariance form.

use nalgebra::{DMatrix, DVector};

use super::MeasurementModel;
use crate::math::angle::wrap_components;
use crate::math::discretize::discretize_with_noise;
use crate::math::integrate::rk4;
use crate::math::linalg;
use crate::model::DynamicModel;

/// Settings shared by both filters.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterConfig {
    /// Continuous process-noise spectral density `Q_c` (n×n, ⪰ 0), in (state unit)²/s.
    /// Larger → the filter trusts the model less and follows measurements faster.
    pub process_noise_density: DMatrix<f64>,
    /// Initial covariance `P₀` (n×n, ≻ 0).
    pub initial_covariance: DMatrix<f64>,
    /// H∞ parameter `θ ≥ 0` (0 = EKF). Larger → more pessimistic, larger gains.
    pub theta: f64,
    /// H∞ weighting `W` (n×n, ⪰ 0), usually `I`.
    pub w: DMatrix<f64>,
    /// RK4 substeps per prediction.
    pub substeps: usize,
}

impl FilterConfig {
    /// Diagonal densities and initial variances, `W = I`.
    #[must_use]
    pub fn diagonal(process_noise_density: &[f64], initial_variance: &[f64], theta: f64) -> Self {
        let n = process_noise_density.len();
        Self {
            process_noise_density: linalg::diag(process_noise_density),
            initial_covariance: linalg::diag(initial_variance),
            theta,
            w: DMatrix::identity(n, n),
            substeps: 4,
        }
    }
}

/// Why an update could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// Dimensions of `y`, `R` or `h` do not agree with each other or the state.
    #[error("measurement dimension mismatch: {what}")]
    Dimension {
        /// Which quantity.
        what: &'static str,
    },
    /// `R` is not symmetric positive definite.
    #[error("measurement covariance R is not positive definite")]
    MeasurementCovariance,
    /// The measurement holds NaN or infinite values (the update is skipped).
    #[error("measurement has non-finite values")]
    NonFiniteMeasurement,
    /// The update matrix was singular or produced a non-finite state (the update is
    /// skipped and the estimate kept).
    #[error("filter update numerically singular")]
    Singular,
}

/// What one measurement update did.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectionReport {
    /// Innovation `y − h(x̂⁻)` (angles wrapped).
    pub innovation: DVector<f64>,
    /// The θ actually used (0 when the positive-definiteness bound failed).
    pub theta_used: f64,
    /// False when `(P⁻)⁻¹ − θW + CᵀR⁻¹C` was not positive definite.
    pub theta_bound_holds: bool,
}

/// Running counts of a filter.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FilterStats {
    /// Predictions made.
    pub predictions: u64,
    /// Measurement updates made.
    pub corrections: u64,
    /// Updates where the θ bound failed and θ = 0 was used.
    pub theta_bound_violations: u64,
    /// Updates rejected (singular or non-finite).
    pub rejected_updates: u64,
}

/// Propagates `(x, P)` over `dt_secs`: nonlinear RK4 for `x`, linearized for `P`.
fn propagate<M: DynamicModel>(
    model: &M,
    x: &DVector<f64>,
    p: &DMatrix<f64>,
    u: &DVector<f64>,
    dt_secs: f64,
    qc: &DMatrix<f64>,
    substeps: usize,
) -> (DVector<f64>, DMatrix<f64>) {
    let a = model.jacobians(x, u).a;
    let (ad, qd) = discretize_with_noise(&a, qc, dt_secs);
    let x_next = rk4(model, x, u, dt_secs, substeps);
    let p_next = &ad * p * ad.transpose() + qd;
    (x_next, linalg::symmetric_part(&p_next))
}

fn check_measurement(
    h: &dyn MeasurementModel,
    y: &DVector<f64>,
    r: &DMatrix<f64>,
) -> Result<(), FilterError> {
    let ny = h.ny();
    if y.len() != ny {
        return Err(FilterError::Dimension {
            what: "y length differs from the sensor set's outputs",
        });
    }
    if r.shape() != (ny, ny) {
        return Err(FilterError::Dimension {
            what: "R must be ny×ny",
        });
    }
    if !y.iter().all(|v| v.is_finite()) {
        return Err(FilterError::NonFiniteMeasurement);
    }
    Ok(())
}

fn innovation(h: &dyn MeasurementModel, x: &DVector<f64>, y: &DVector<f64>) -> DVector<f64> {
    let mut nu = y - h.h(x);
    wrap_components(&mut nu, h.angle_outputs());
    nu
}

/// The H∞ Kalman filter on design model `M`.
#[derive(Debug, Clone)]
pub struct HinfKalmanFilter<M: DynamicModel> {
    model: M,
    x: DVector<f64>,
    p: DMatrix<f64>,
    config: FilterConfig,
    stats: FilterStats,
    label: &'static str,
}

impl<M: DynamicModel> HinfKalmanFilter<M> {
    /// A filter starting at `x0` with the configuration's `P₀`.
    #[must_use]
    pub fn new(model: M, x0: DVector<f64>, config: FilterConfig) -> Self {
        let p = config.initial_covariance.clone();
        Self {
            model,
            x: x0,
            p,
            config,
            stats: FilterStats::default(),
            label: "hinf-kf",
        }
    }

    /// The name the filter reports as a loop block (`hinf-kf` unless set; the CLI's
    /// `ekf` is this filter with θ = 0).
    #[must_use]
    pub fn with_label(mut self, label: &'static str) -> Self {
        self.label = label;
        self
    }

    /// The current estimate (a posteriori after [`correct`](Self::correct), a priori
    /// after [`predict`](Self::predict)).
    pub fn estimate(&self) -> &DVector<f64> {
        &self.x
    }

    /// The current covariance.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Running counts.
    pub fn stats(&self) -> FilterStats {
        self.stats
    }

    /// The filter's own design model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// Puts the filter back at `(x, P)` (a time-ordered block rewinding to an earlier
    /// instant).
    pub fn reset(&mut self, x: DVector<f64>, p: DMatrix<f64>) {
        self.x = x;
        self.p = p;
    }

    /// Time update over `dt_secs` with the applied input `u` held.
    pub fn predict(&mut self, u: &DVector<f64>, dt_secs: f64) {
        let (x, p) = propagate(
            &self.model,
            &self.x,
            &self.p,
            u,
            dt_secs,
            &self.config.process_noise_density,
            self.config.substeps,
        );
        self.x = x;
        self.p = p;
        self.stats.predictions += 1;
    }

    /// Measurement update with sensor set `h`, reading `y` and covariance `R`.
    ///
    /// # Errors
    /// [`FilterError`]; the estimate is left unchanged.
    pub fn correct(
        &mut self,
        h: &dyn MeasurementModel,
        y: &DVector<f64>,
        r: &DMatrix<f64>,
    ) -> Result<CorrectionReport, FilterError> {
        let n = self.x.len();
        check_measurement(h, y, r)?;
        let r_inv = r
            .clone()
            .cholesky()
            .ok_or(FilterError::MeasurementCovariance)?
            .inverse();
        let c = h.jacobian(&self.x);
        if c.shape() != (h.ny(), n) {
            return Err(FilterError::Dimension {
                what: "C must be ny×nx",
            });
        }
        let ct_rinv = c.transpose() * &r_inv;
        let info = &ct_rinv * &c; // CᵀR⁻¹C
        let eye = DMatrix::<f64>::identity(n, n);
        let theta = self.config.theta;
        let mut theta_used = theta;
        let mut bound_holds = true;
        if theta > 0.0 {
            let bound = self
                .p
                .clone()
                .cholesky()
                .map(|ch| ch.inverse() - &self.config.w * theta + &info);
            bound_holds =
                bound.is_some_and(|b| linalg::is_positive_definite(&linalg::symmetric_part(&b)));
            if !bound_holds {
                theta_used = 0.0;
                self.stats.theta_bound_violations += 1;
            }
        }
        let m = &eye - &self.config.w * (theta_used * &self.p) + &info * &self.p;
        let Some(d) = m.try_inverse() else {
            self.stats.rejected_updates += 1;
            return Err(FilterError::Singular);
        };
        let nu = innovation(h, &self.x, y);
        let p_d = &self.p * d;
        let k = &p_d * ct_rinv;
        let x_new = &self.x + &k * &nu;
        if !x_new.iter().all(|v| v.is_finite()) || !p_d.iter().all(|v| v.is_finite()) {
            self.stats.rejected_updates += 1;
            return Err(FilterError::Singular);
        }
        self.x = x_new;
        self.p = linalg::symmetric_part(&p_d);
        self.stats.corrections += 1;
        Ok(CorrectionReport {
            innovation: nu,
            theta_used,
            theta_bound_holds: bound_holds,
        })
    }
}

/// The textbook extended Kalman filter (covariance form, Joseph-form update): an
/// independent implementation for checking [`HinfKalmanFilter`] at `θ = 0`.
#[derive(Debug, Clone)]
pub struct ExtendedKalmanFilter<M: DynamicModel> {
    model: M,
    x: DVector<f64>,
    p: DMatrix<f64>,
    config: FilterConfig,
}

impl<M: DynamicModel> ExtendedKalmanFilter<M> {
    /// A filter starting at `x0` with the configuration's `P₀` (θ and W are ignored).
    #[must_use]
    pub fn new(model: M, x0: DVector<f64>, config: FilterConfig) -> Self {
        let p = config.initial_covariance.clone();
        Self {
            model,
            x: x0,
            p,
            config,
        }
    }

    /// The current estimate.
    pub fn estimate(&self) -> &DVector<f64> {
        &self.x
    }

    /// The current covariance.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Time update (identical to the H∞ filter's).
    pub fn predict(&mut self, u: &DVector<f64>, dt_secs: f64) {
        let (x, p) = propagate(
            &self.model,
            &self.x,
            &self.p,
            u,
            dt_secs,
            &self.config.process_noise_density,
            self.config.substeps,
        );
        self.x = x;
        self.p = p;
    }

    /// Measurement update `K = P Cᵀ (C P Cᵀ + R)⁻¹`, `P = (I − KC) P (I − KC)ᵀ + K R Kᵀ`.
    ///
    /// # Errors
    /// [`FilterError`]; the estimate is left unchanged.
    pub fn correct(
        &mut self,
        h: &dyn MeasurementModel,
        y: &DVector<f64>,
        r: &DMatrix<f64>,
    ) -> Result<DVector<f64>, FilterError> {
        let n = self.x.len();
        check_measurement(h, y, r)?;
        let c = h.jacobian(&self.x);
        let s = &c * &self.p * c.transpose() + r;
        let s_chol = s.cholesky().ok_or(FilterError::Singular)?;
        let k = s_chol.solve(&(&c * &self.p)).transpose();
        let nu = innovation(h, &self.x, y);
        let ikc = DMatrix::<f64>::identity(n, n) - &k * &c;
        self.x = &self.x + &k * &nu;
        self.p =
            linalg::symmetric_part(&(&ikc * &self.p * ikc.transpose() + &k * r * k.transpose()));
        Ok(nu)
    }
}

/// The H∞ Kalman filter as a loop block (`--estimator hinf-kf`, and `ekf` with θ = 0).
/// A rejected update (a non-finite reading, a singular innovation) keeps the estimate;
/// θ-bound failures are counted.
impl<M: DynamicModel> super::Estimator for HinfKalmanFilter<M> {
    fn name(&self) -> &str {
        self.label
    }
    fn start(&mut self, x0: &DVector<f64>) {
        self.x.clone_from(x0);
    }
    fn correct(&mut self, measurements: &[super::Measurement<'_>]) {
        for m in measurements {
            let _ = HinfKalmanFilter::correct(self, m.model, m.y, m.covariance);
        }
    }
    fn predict(&mut self, u: &DVector<f64>, dt_s: f64) {
        HinfKalmanFilter::predict(self, u, dt_s);
    }
    fn estimate(&self) -> &DVector<f64> {
        &self.x
    }
    fn covariance(&self) -> Option<&DMatrix<f64>> {
        Some(&self.p)
    }
    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![("theta_bound_violations", self.stats.theta_bound_violations)]
    }
}
