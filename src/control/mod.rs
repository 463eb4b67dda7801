//! Controllers: each turns an estimate `x̂` and a reference sample `(x_d, u_d)` into an
//! input `u`, plus per-step diagnostics.
//!
//! - [`hinf::HinfController`]: the chapter's nonlinear H∞ controller (Jacobian
//!   linearization at `(x̂, u_prev)` and a Riccati solve at every step); with
//!   `ρ = ∞` it is the LQR baseline ([`hinf::HinfTuning::lqr`]).
//! - [`flatness::FlatnessController`]: flatness-based velocity control of the 3-DOF
//!   model (§8.5.3); [`flatness::SetpointController`] is its block on the flat
//!   setpoint reference, with the disturbance observer's compensation.
//! - [`geometric::GeometricController`]: the pure-pursuit and Stanley baselines with a
//!   PI speed loop.
//!
//! Every controller implements [`Controller`], the block the loop
//! ([`crate::sim::Run`]) holds: bring your own by implementing it.

pub mod exec;
pub mod flatness;
pub mod geometric;
pub mod hinf;

use nalgebra::{DMatrix, DVector};

use crate::estimate::DisturbanceEstimate;
use crate::reference::Reference;

/// What a controller sees at one control instant.
#[derive(Debug, Clone, Copy)]
pub struct ControlContext<'a> {
    /// Time, s.
    pub t_s: f64,
    /// Control step index (`t_s = k · dt_s`).
    pub k: usize,
    /// Control period, s.
    pub dt_s: f64,
    /// The estimate `x̂` in design coordinates (the design model's state order).
    pub x_hat: &'a DVector<f64>,
    /// The estimator's covariance of `x̂`, when it has one.
    pub covariance: Option<&'a DMatrix<f64>>,
    /// The reference state `x_d(t_k)`.
    pub x_d: &'a DVector<f64>,
    /// The feed-forward input `u_d(t_k)`.
    pub u_d: &'a DVector<f64>,
    /// The whole sampled reference (path followers look ahead along it).
    pub reference: &'a Reference,
    /// A disturbance observer's estimate beyond `x̂`, when the estimator is one (the
    /// flatness law compensates with it).
    pub disturbance: Option<DisturbanceEstimate<'a>>,
}

/// A controller's answer for one control step.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    /// The command in the design model's input order (the actuators rate-limit and
    /// saturate it before it reaches the plant).
    pub u: DVector<f64>,
    /// Values of [`Controller::diagnostic_names`], in that order (NaN where a value
    /// does not exist this step); they become `series.csv` columns and rerun series.
    pub diagnostics: Vec<f64>,
    /// Wall-clock time of the step's own computation, s (`timing.json`; never in the
    /// deterministic outputs). `None`: not measured.
    pub solve_time_s: Option<f64>,
    /// The step's own solve (Riccati, optimization, …) failed and the controller fell
    /// back (e.g. to its last good gain). A second of consecutive failures classifies
    /// the run `riccati_infeasible`.
    pub solve_failed: bool,
    /// The controller cannot go on (an external controller exited, answered garbage,
    /// …): the run ends as `controller_failed` with this message, its files written.
    pub failure: Option<String>,
    /// The law cannot be evaluated at this estimate (flatness: `V_x` below the model's
    /// minimum, or `det Δ ≈ 0`): the step is recorded with the input held and the run
    /// ends as `flatness_singular`.
    pub singular: bool,
    /// The controller clipped its command at its input limits (counted in the velocity
    /// loop's `saturated_steps`).
    pub saturated: bool,
}

impl Command {
    /// The command `u`, with no diagnostics, no timing and no failure.
    #[must_use]
    pub fn new(u: DVector<f64>) -> Self {
        Self {
            u,
            diagnostics: Vec::new(),
            solve_time_s: None,
            solve_failed: false,
            failure: None,
            singular: false,
            saturated: false,
        }
    }

    /// With the values of [`Controller::diagnostic_names`].
    #[must_use]
    pub fn with_diagnostics(mut self, diagnostics: Vec<f64>) -> Self {
        self.diagnostics = diagnostics;
        self
    }
}

/// A feedback controller: the block between the estimator and the actuators.
///
/// The loop calls [`Controller::step`] at the control rate, then tells the controller
/// the input that was actually applied after the actuators' rate and box limits
/// ([`Controller::set_applied_input`]). Everything else is optional.
///
/// A proportional steering law on the lateral error, as a sketch:
///
/// ```
/// use agvlab::control::{Command, ControlContext, Controller};
///
/// struct Proportional;
///
/// impl Controller for Proportional {
///     fn name(&self) -> &str {
///         "proportional"
///     }
///     fn step(&mut self, c: &ControlContext<'_>) -> Command {
///         let mut u = c.u_d.clone();
///         u[1] -= 0.1 * (c.x_hat[1] - c.x_d[1]); // car: [torque, steer]
///         Command::new(u)
///     }
/// }
/// ```
///
/// `examples/custom_controller.rs` runs a complete one on the Rapier car.
pub trait Controller: Send {
    /// A short name for outputs (`hinf`, `stanley`, …).
    fn name(&self) -> &str;
    /// The command at this control instant.
    fn step(&mut self, ctx: &ControlContext<'_>) -> Command;
    /// The input actually applied after the actuators' limits (H∞ linearizes at it).
    fn set_applied_input(&mut self, _u: &DVector<f64>) {}
    /// Names of the per-step diagnostics (`series.csv` columns), with units in the
    /// name as elsewhere (`riccati_residual`, `lyapunov_v`).
    fn diagnostic_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// `P` of the quadratic Lyapunov function `V = ½ eᵀPe` the controller works with,
    /// when it has one (the H∞ inequality (8.63) is checked against it).
    fn lyapunov_matrix(&self) -> Option<&DMatrix<f64>> {
        None
    }
    /// Riccati statistics, for controllers that solve Riccati equations
    /// (`summary.json` `riccati`).
    fn riccati_stats(&self) -> Option<hinf::RiccatiStats> {
        None
    }
    /// The run is over (`outcome`: its `kind`); an external controller is told and
    /// stopped.
    fn finish(&mut self, _outcome: &str) {}
}

/// Box limits on the inputs (saturation), in the model's input units.
#[derive(Debug, Clone, PartialEq)]
pub struct InputLimits {
    /// Lower bound per input.
    pub lower: DVector<f64>,
    /// Upper bound per input.
    pub upper: DVector<f64>,
}

impl InputLimits {
    /// Symmetric limits `[-max, max]`.
    #[must_use]
    pub fn symmetric(max: &[f64]) -> Self {
        let upper = DVector::from_column_slice(max);
        Self {
            lower: -&upper,
            upper,
        }
    }

    /// Clamps `u` into the box; returns whether any component was clipped. NaN inputs
    /// are mapped to the nearest bound of zero's side (a controller never emits NaN).
    #[must_use]
    pub fn saturate(&self, u: &DVector<f64>) -> (DVector<f64>, bool) {
        let mut clipped = false;
        let out = DVector::from_iterator(
            u.len(),
            u.iter().enumerate().map(|(i, &v)| {
                let (lo, hi) = (self.lower[i], self.upper[i]);
                let c = if v.is_nan() {
                    0.0_f64.clamp(lo, hi)
                } else {
                    v.clamp(lo, hi)
                };
                if c != v {
                    clipped = true;
                }
                c
            }),
        );
        (out, clipped)
    }
}
