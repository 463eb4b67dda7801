//! What the recorders see of a control step ([`StepRecord`], with the instant's truth
//! and estimate, [`Sensed`]), and the smallest recorder: the controller's solve
//! statistics ([`ControlStats`]). The others have files of their own: the metrics
//! ([`super::metrics`]), the cross-track distance ([`super::cross_track`]), the rows
//! ([`super::series`]), the judge ([`super::judge`]) and the observer
//! ([`super::observer`], telemetry). Each reads the record and none can change the loop.

use nalgebra::DVector;

use crate::control::{Command, Controller};
use crate::estimate::Estimator;
use crate::plant::Plant;

/// One control instant's truth, estimate and errors (design coordinates, angles
/// wrapped in the errors).
pub(crate) struct Sensed {
    /// The true design state.
    pub(crate) truth: DVector<f64>,
    /// The estimate `x̂`.
    pub(crate) x_hat: DVector<f64>,
    /// `x̂ − x`.
    pub(crate) est_err: DVector<f64>,
    /// `x − x_d`.
    pub(crate) e: DVector<f64>,
    /// The NEES `eᵀP⁻¹e` of the estimation error (`None`: no covariance; infinite:
    /// `P` not positive definite).
    pub(crate) nees: Option<f64>,
}

/// One control step as the loop ran it.
pub(crate) struct StepRecord<'a> {
    /// Time, s.
    pub(crate) t_s: f64,
    /// Control step.
    pub(crate) k: usize,
    /// Control period, s.
    pub(crate) dt_s: f64,
    /// Truth, estimate and their errors at the step.
    pub(crate) sensed: &'a Sensed,
    /// The reference state `x_d(t_k)`.
    pub(crate) x_d: &'a DVector<f64>,
    /// The feed-forward `u_d(t_k)`.
    pub(crate) u_d: &'a DVector<f64>,
    /// The input of the last period: the point (with `x̂`) the controller linearized at.
    pub(crate) linearized_input: &'a DVector<f64>,
    /// The controller's command, its input as applied (after the actuators).
    pub(crate) command: &'a Command,
    /// The blocks and the plant after the step.
    pub(crate) controller: &'a dyn Controller,
    pub(crate) estimator: &'a dyn Estimator,
    pub(crate) plant: &'a dyn Plant,
}

/// The controller's wall-clock solve times and its saturated steps.
pub(crate) struct ControlStats {
    /// Wall-clock time of each controller step that reported one, s.
    pub(crate) solve_times: Vec<f64>,
    /// Control steps where the controller clipped its command.
    pub(crate) saturated_steps: u64,
}

impl ControlStats {
    pub(crate) fn with_capacity(steps: usize) -> Self {
        Self {
            solve_times: Vec::with_capacity(steps),
            saturated_steps: 0,
        }
    }

    pub(crate) fn record(&mut self, step: &StepRecord<'_>) {
        self.solve_times.extend(step.command.solve_time_s);
        self.saturated_steps += u64::from(step.command.saturated);
    }
}
