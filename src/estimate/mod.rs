//! Estimators: each owns its own copy of a design model and sees only measurements `y`
//! and the applied input `u`, never the truth.
//!
//! - [`hinf_kf::HinfKalmanFilter`]: the chapter's H∞ Kalman filter (8.66)–(8.67) with
//!   nonlinear propagation of the estimate; `θ = 0` is the extended Kalman filter.
//! - [`hinf_kf::ExtendedKalmanFilter`]: the textbook EKF (covariance form, Joseph
//!   update), kept as an independent implementation the `θ = 0` case is tested against.
//! - [`dfkf::DisturbanceObserver`]: the derivative-free Kalman filter on the flat form
//!   of the velocity model (§8.5.4), estimating the lumped disturbances `f_a, f_b`;
//!   [`dfkf::DfkfEstimator`] is its block on the velocity loop's sensors.
//! - [`fusion::TimeOrdered`]: the H∞ KF as the loop's block, fusing the readings in
//!   the order of their validity (late ones re-applied where they belong) with
//!   innovation gates.
//! - [`FullState`]: perfect state feedback, for diagnosis (`--estimator truth`).
//! - [`measurement`]: sensor models `y = h(x)` with Jacobians `C = ∂h/∂x`.
//! - [`observability`]: rank tests that show which sensor sets can estimate what.
//!
//! Every estimator implements [`Estimator`], the block the loop
//! ([`crate::sim::Run`]) holds: bring your own by implementing it.

pub mod dfkf;
pub mod exec;
pub mod fusion;
pub mod hinf_kf;
pub mod measurement;
pub mod observability;

use nalgebra::{DMatrix, DVector};

pub use measurement::MeasurementModel;

use crate::sensors::kind::SensorKind;

/// Where a measurement comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// A world's `[[sensors]]` entry of this kind.
    Sensor(SensorKind),
    /// The whole design state, noise-free (only for an estimator whose
    /// [`Estimator::wants_full_state`] is true: perfect feedback, for diagnosis).
    FullState,
}

/// One measurement due at a control instant.
#[derive(Clone, Copy)]
pub struct Measurement<'a> {
    /// What produced it.
    pub source: Source,
    /// The sensor's name (`sensors[1]:heading`), or `full_state`.
    pub name: &'a str,
    /// Its model `y = h(x)` on the design state, with the Jacobian and which outputs
    /// are angles (innovations in them are wrapped).
    pub model: &'a dyn MeasurementModel,
    /// The reading.
    pub y: &'a DVector<f64>,
    /// Its declared noise covariance `R` (a sensor's bias is not in it: the
    /// estimator does not know the bias).
    pub covariance: &'a DMatrix<f64>,
    /// The instant the reading is valid for, s: the current control instant, or
    /// earlier for a sensor with latency (an estimator that fuses in time order
    /// applies it there).
    pub t_valid_s: f64,
}

impl std::fmt::Debug for Measurement<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Measurement")
            .field("source", &self.source)
            .field("name", &self.name)
            .field("y", &self.y)
            .field("t_valid_s", &self.t_valid_s)
            .finish_non_exhaustive()
    }
}

/// What a disturbance observer estimates beyond the design state: its own filtered
/// states (in its coordinates; the DFKF: the flat outputs `[y₁, y₂, ẏ₂]`) and the
/// lumped disturbances (the DFKF: `[f̂_a, f̂_b]`). A controller that compensates
/// disturbances reads it from [`crate::control::ControlContext::disturbance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceEstimate<'a> {
    /// The observer's filtered states, in its own coordinates.
    pub states: &'a [f64],
    /// The lumped disturbance estimates.
    pub disturbance: &'a [f64],
}

/// A state estimator: the block between the sensors and the controller.
///
/// At each control instant the loop hands it the measurements due
/// ([`Estimator::correct`]) and reads [`Estimator::estimate`]; after the plant has
/// advanced one control period it calls [`Estimator::predict`] with the input that was
/// applied. The estimate is in the design model's state order and units; angle states
/// are continuous (they count whole turns), like every series agvlab writes.
pub trait Estimator: Send {
    /// A short name for outputs (`hinf-kf`, `ekf`, …).
    fn name(&self) -> &str;
    /// Starts from `x0`, the true initial state in design coordinates (the loop calls
    /// this once before the first step: the shipped worlds start the estimate at the
    /// true pose, since `X, Y` are unobservable from the car's sensors).
    fn start(&mut self, _x0: &DVector<f64>) {}
    /// Measurement update with the readings due now (possibly none).
    fn correct(&mut self, measurements: &[Measurement<'_>]);
    /// Time update over `dt_s` with the applied input `u` held.
    fn predict(&mut self, u: &DVector<f64>, dt_s: f64);
    /// The current estimate `x̂`.
    fn estimate(&self) -> &DVector<f64>;
    /// Its covariance, when the estimator has one (NEES and the consistency check use
    /// it).
    fn covariance(&self) -> Option<&DMatrix<f64>> {
        None
    }
    /// A disturbance observer's estimate beyond `x̂` ([`DisturbanceEstimate`]).
    fn disturbance(&self) -> Option<DisturbanceEstimate<'_>> {
        None
    }
    /// Names of the per-step diagnostics (`series.csv` columns after the
    /// controller's; the DFKF: `f_a_est`, `f_b_est`).
    fn diagnostic_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Values of [`Estimator::diagnostic_names`] after this step's correction, in that
    /// order.
    fn diagnostics(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Counters for `summary.json` (the H∞ filter: `theta_bound_violations`).
    fn counters(&self) -> Vec<(&'static str, u64)> {
        Vec::new()
    }
    /// What each sensor's readings did (applied, gated out, late, the NIS), for an
    /// estimator that keeps such figures ([`fusion::TimeOrdered`]).
    fn fusion(&self) -> Vec<fusion::SensorFusion> {
        Vec::new()
    }
    /// What became of each measurement handed to the last [`Self::correct`], in its
    /// order (empty: the estimator does not say).
    fn verdicts(&self) -> &[fusion::Verdict] {
        &[]
    }
    /// The estimator cannot go on (an external estimator exited, answered garbage, …):
    /// the loop ends the run as `estimator_failed` with this message.
    fn failure(&self) -> Option<String> {
        None
    }
    /// The run is over (`outcome`: its `kind`); an external estimator is told and
    /// stopped.
    fn finish(&mut self, _outcome: &str) {}
    /// Whether this estimator is fed the true design state ([`Source::FullState`])
    /// instead of the world's sensors: perfect feedback, for diagnosis only.
    fn wants_full_state(&self) -> bool {
        false
    }
}

/// Perfect state feedback: the estimate is the true design state, handed over as a
/// [`Source::FullState`] measurement (`--estimator truth`; for diagnosis only).
#[derive(Debug, Clone, PartialEq)]
pub struct FullState {
    x: DVector<f64>,
}

impl FullState {
    /// Starting at `x0`.
    #[must_use]
    pub fn new(x0: DVector<f64>) -> Self {
        Self { x: x0 }
    }
}

impl Estimator for FullState {
    fn name(&self) -> &str {
        "truth"
    }
    fn start(&mut self, x0: &DVector<f64>) {
        self.x.clone_from(x0);
    }
    fn correct(&mut self, measurements: &[Measurement<'_>]) {
        if let Some(m) = measurements.iter().find(|m| m.source == Source::FullState) {
            self.x.clone_from(m.y);
        }
    }
    fn predict(&mut self, _u: &DVector<f64>, _dt_s: f64) {}
    fn estimate(&self) -> &DVector<f64> {
        &self.x
    }
    fn wants_full_state(&self) -> bool {
        true
    }
}
