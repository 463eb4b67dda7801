//! The run's choices besides the files: which controller, estimator and plant run, the
//! seed, and the external blocks (`scenario.resolved.toml`'s `[run]` table).

use serde::{Deserialize, Serialize};

/// Which controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerChoice {
    /// Nonlinear H∞ with feed-forward `u = u_d − K e`.
    Hinf,
    /// The chapter's literal law `u = −K e` (no feed-forward).
    HinfLiteral,
    /// LQR: the same block with ρ = ∞.
    Lqr,
    /// Flatness-based velocity control (§8.5; worlds with `path = "velocity"`, car).
    Flatness,
    /// Baseline: pure pursuit lateral control with a speed loop (`control::geometric`).
    PurePursuit,
    /// Baseline: Stanley lateral control with a speed loop (`control::geometric`).
    Stanley,
}

/// Which estimator runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum EstimatorChoice {
    /// H∞ Kalman filter with the vehicle file's θ.
    HinfKf,
    /// The same filter with θ = 0 (the EKF; equal to the textbook EKF to 1e-15).
    Ekf,
    /// Perfect state feedback (the estimator is bypassed; for diagnosis only).
    Truth,
    /// The derivative-free Kalman filter disturbance observer (with `flatness`).
    Dfkf,
}

/// Which truth plant runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PlantChoice {
    /// The design model (full form, the file's parameters) integrated by RK4.
    Model,
    /// The Rapier multibody plant (the default).
    Rapier,
}

impl ControllerChoice {
    /// Name in outputs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Hinf => "hinf",
            Self::HinfLiteral => "hinf-literal",
            Self::Lqr => "lqr",
            Self::Flatness => "flatness",
            Self::PurePursuit => "pure-pursuit",
            Self::Stanley => "stanley",
        }
    }
}

impl EstimatorChoice {
    /// Name in outputs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::HinfKf => "hinf-kf",
            Self::Ekf => "ekf",
            Self::Truth => "truth",
            Self::Dfkf => "dfkf",
        }
    }
}

impl PlantChoice {
    /// Name in outputs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Model => "model",
            Self::Rapier => "rapier",
        }
    }
}

/// The run's choices besides the files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Choices {
    /// Controller.
    pub controller: ControllerChoice,
    /// Estimator.
    pub estimator: EstimatorChoice,
    /// Plant.
    pub plant: PlantChoice,
    /// Seed of every random stream (the world's unless overridden).
    pub seed: u64,
    /// Flatness control: subtract the observer's disturbance estimate (`--compensate`).
    #[serde(default = "yes")]
    pub compensate: bool,
    /// An external controller: the shell command of `--controller exec:CMD` (it
    /// replaces the built-in controller; see `control::exec`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_exec: Option<String>,
    /// A controller registered by name (`sim::setup::registry`; `lib:NAME` in sweep files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_lib: Option<String>,
    /// An external estimator: the shell command of `--estimator exec:CMD`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator_exec: Option<String>,
    /// Per-step answer timeout of an external controller or estimator, s.
    #[serde(default = "default_exec_timeout")]
    pub exec_timeout_s: f64,
}

impl Choices {
    /// The choices of a run of `controller`, `estimator` and `plant` with `seed`: the
    /// disturbance estimate compensated, no external or registered block, the default
    /// answer timeout of external blocks.
    #[must_use]
    pub fn new(
        controller: ControllerChoice,
        estimator: EstimatorChoice,
        plant: PlantChoice,
        seed: u64,
    ) -> Self {
        Self {
            controller,
            estimator,
            plant,
            seed,
            compensate: true,
            controller_exec: None,
            controller_lib: None,
            estimator_exec: None,
            exec_timeout_s: default_exec_timeout(),
        }
    }
}

/// The per-step answer timeout of an external controller or estimator unless given, s.
pub const DEFAULT_EXEC_TIMEOUT_S: f64 = 10.0;

fn default_exec_timeout() -> f64 {
    DEFAULT_EXEC_TIMEOUT_S
}

fn yes() -> bool {
    true
}
