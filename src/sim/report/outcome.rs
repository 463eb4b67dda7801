//! How a run ended: the classified outcome written in `summary.json` (`kind` and its
//! fields) and shown to users as a sentence.

use std::fmt;

use serde::Serialize;

/// Mean NEES per state above which a filter counts as inconsistent
/// ([`Outcome::EstimatorInconsistent`]).
pub const NEES_LIMIT: f64 = 100.0;
/// A tracking error (distance of the truth from the reference) beyond this, m, is
/// [`Outcome::Diverged`]: the loop has lost the vehicle.
pub const DIVERGED_M: f64 = 25.0;

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    /// Ran to the end.
    Completed,
    /// A truth, estimate or command became NaN or infinite.
    NonFiniteState {
        /// Simulated time of the event, s.
        t_s: f64,
    },
    /// A chassis tilted past 60° from upright (Rapier plant).
    Rollover {
        /// Simulated time of the event, s.
        t_s: f64,
    },
    /// The vehicle made under 10 % of the reference's progress over the last 3 s while
    /// the reference moved at least 3 m (bogged down, or spinning its wheels).
    Stuck {
        /// Simulated time of the event, s.
        t_s: f64,
        /// Distance covered in the window, m.
        moved_m: f64,
    },
    /// The flatness law could not be evaluated (`V_x` below the model's minimum, or
    /// `det Δ ≈ 0`).
    FlatnessSingular {
        /// Simulated time of the event, s.
        t_s: f64,
    },
    /// The Riccati equation had no stabilizing solution for a whole second (the
    /// controller held its last good gain meanwhile). Like `EstimatorInconsistent`, this
    /// does not stop the run: it is the outcome of a run that otherwise completed; a
    /// physical failure that follows (rollover, divergence) is the outcome instead.
    RiccatiInfeasible {
        /// Simulated time of the event, s.
        t_s: f64,
    },
    /// The filter's estimation error was inconsistent with its own covariance for a
    /// whole second: the mean normalized estimation error squared `eᵀP⁻¹e` over the
    /// window exceeded [`NEES_LIMIT`] per state (errors beyond about ten
    /// standard deviations: the filter is lost, e.g. after a sensor bias or dropout).
    EstimatorInconsistent {
        /// Simulated time of the event, s.
        t_s: f64,
        /// The window's mean NEES.
        mean_nees: f64,
    },
    /// Tracking error beyond 25 m: the loop has lost the vehicle (runaway).
    Diverged {
        /// Simulated time of the event, s.
        t_s: f64,
        /// Position error at that time, m.
        error_m: f64,
    },
    /// The controller could not go on (an external controller exited, timed out or
    /// answered garbage); the message names the step and what was wrong.
    ControllerFailed {
        /// Simulated time of the step, s.
        t_s: f64,
        /// What was wrong.
        message: String,
    },
    /// The estimator could not go on (an external estimator exited, timed out or
    /// answered garbage); the message names the step and what was wrong.
    EstimatorFailed {
        /// Simulated time of the step, s.
        t_s: f64,
        /// What was wrong.
        message: String,
    },
    /// A panic inside the run: a bug in agvlab, never a property of the input. The
    /// rows up to the failing step are kept; `internal_error.txt` has the backtrace.
    InternalError {
        /// Simulated time of the failing step, s.
        t_s: f64,
        /// The panic message and location.
        message: String,
    },
}

impl Outcome {
    /// The `kind` written in `summary.json` (`completed`, `diverged`, …).
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::NonFiniteState { .. } => "non_finite_state",
            Self::Rollover { .. } => "rollover",
            Self::Stuck { .. } => "stuck",
            Self::FlatnessSingular { .. } => "flatness_singular",
            Self::RiccatiInfeasible { .. } => "riccati_infeasible",
            Self::EstimatorInconsistent { .. } => "estimator_inconsistent",
            Self::Diverged { .. } => "diverged",
            Self::ControllerFailed { .. } => "controller_failed",
            Self::EstimatorFailed { .. } => "estimator_failed",
            Self::InternalError { .. } => "internal_error",
        }
    }

    /// Whether the event ended the run before its duration: not for the algorithmic
    /// failures (`riccati_infeasible`, `estimator_inconsistent`), which classify a run
    /// that went on to its end.
    #[must_use]
    pub fn ends_run_early(&self) -> bool {
        !matches!(
            self,
            Self::Completed | Self::RiccatiInfeasible { .. } | Self::EstimatorInconsistent { .. }
        )
    }

    /// When it happened, s (`None` for a completed run).
    #[must_use]
    pub fn t_s(&self) -> Option<f64> {
        match self {
            Self::Completed => None,
            Self::NonFiniteState { t_s }
            | Self::Rollover { t_s }
            | Self::Stuck { t_s, .. }
            | Self::FlatnessSingular { t_s }
            | Self::RiccatiInfeasible { t_s }
            | Self::EstimatorInconsistent { t_s, .. }
            | Self::Diverged { t_s, .. }
            | Self::ControllerFailed { t_s, .. }
            | Self::EstimatorFailed { t_s, .. }
            | Self::InternalError { t_s, .. } => Some(*t_s),
        }
    }

    /// What happened, without the time: `diverged (position error 25.1 m, limit
    /// 25 m)`, `controller failed: …`.
    #[must_use]
    pub fn reason(&self) -> String {
        let (name, detail) = self.parts();
        format!("{name}{detail}")
    }

    /// The event's name and what follows it (` (…)` or `: message`).
    fn parts(&self) -> (&'static str, String) {
        match self {
            Self::Completed => ("completed", String::new()),
            Self::NonFiniteState { .. } => (
                "non-finite state",
                " (a truth, estimate or command became NaN or infinite)".to_owned(),
            ),
            Self::Rollover { .. } => ("rollover", " (the chassis tilted past 60°)".to_owned()),
            Self::Stuck { moved_m, .. } => (
                "stuck",
                format!(" (moved {moved_m:.2} m in 3 s, under 10 % of the reference's progress)"),
            ),
            Self::FlatnessSingular { .. } => (
                "flatness law singular",
                " (V_x below the model's minimum, or det Δ ≈ 0)".to_owned(),
            ),
            Self::RiccatiInfeasible { .. } => (
                "Riccati equation infeasible",
                " (no stabilizing solution for 1 s)".to_owned(),
            ),
            Self::EstimatorInconsistent { mean_nees, .. } => (
                "estimator inconsistent",
                format!(
                    " (mean NEES {mean_nees:.3e} over 1 s, limit {:.0} per state)",
                    NEES_LIMIT
                ),
            ),
            Self::Diverged { error_m, .. } => (
                "diverged",
                format!(" (position error {error_m:.1} m, limit {DIVERGED_M:.0} m)"),
            ),
            Self::ControllerFailed { message, .. } => ("controller failed", format!(": {message}")),
            Self::EstimatorFailed { message, .. } => ("estimator failed", format!(": {message}")),
            Self::InternalError { message, .. } => {
                ("internal error (a bug in agvlab)", format!(": {message}"))
            }
        }
    }
}

/// A sentence: `completed`, or the event at its time with what is known of it:
/// `diverged at t = 11.63 s (position error 25.1 m, limit 25 m)`, `controller failed
/// at t = 0.00 s: …`.
impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (name, detail) = self.parts();
        match self.t_s() {
            Some(t) => write!(f, "{name} at t = {t:.2} s{detail}"),
            None => f.write_str(name),
        }
    }
}

/// A caught panic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Caught {
    /// The panic message, with its source location when the hook recorded it.
    pub message: String,
    /// The backtrace, when the hook recorded it.
    pub backtrace: Option<String>,
}

impl Caught {
    /// The text of `internal_error.txt`.
    #[must_use]
    pub fn report(&self) -> String {
        format!(
            "internal error (a bug in agvlab {}; please report it with this file and \
             scenario.resolved.toml)\n\n{}\n\nbacktrace:\n{}\n",
            env!("CARGO_PKG_VERSION"),
            self.message,
            self.backtrace.as_deref().unwrap_or(
                "(not captured: the panic hook of agvlab::sim::closed_loop::guard was not installed)"
            )
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The form of every outcome's sentence: its name, the time to two decimals, then
    /// what is known of it; never Rust's `Debug` form.
    #[test]
    fn every_outcome_reads_as_a_sentence() {
        let m = || "step 3: exited with status 1".to_owned();
        let cases = [
            (Outcome::Completed, "completed"),
            (
                Outcome::NonFiniteState { t_s: 1.0 },
                "non-finite state at t = 1.00 s (a truth, estimate or command became NaN or infinite)",
            ),
            (
                Outcome::Rollover { t_s: 2.345 },
                "rollover at t = 2.35 s (the chassis tilted past 60°)",
            ),
            (
                Outcome::Stuck {
                    t_s: 3.0,
                    moved_m: 0.214,
                },
                "stuck at t = 3.00 s (moved 0.21 m in 3 s, under 10 % of the reference's progress)",
            ),
            (
                Outcome::FlatnessSingular { t_s: 0.5 },
                "flatness law singular at t = 0.50 s (V_x below the model's minimum, or det Δ ≈ 0)",
            ),
            (
                Outcome::RiccatiInfeasible { t_s: 4.0 },
                "Riccati equation infeasible at t = 4.00 s (no stabilizing solution for 1 s)",
            ),
            (
                Outcome::EstimatorInconsistent {
                    t_s: 5.0,
                    mean_nees: 1234.5,
                },
                "estimator inconsistent at t = 5.00 s (mean NEES 1.234e3 over 1 s, limit 100 per state)",
            ),
            (
                Outcome::Diverged {
                    t_s: 11.634,
                    error_m: 25.06,
                },
                "diverged at t = 11.63 s (position error 25.1 m, limit 25 m)",
            ),
            (
                Outcome::ControllerFailed {
                    t_s: 0.0,
                    message: m(),
                },
                "controller failed at t = 0.00 s: step 3: exited with status 1",
            ),
            (
                Outcome::EstimatorFailed {
                    t_s: 0.01,
                    message: m(),
                },
                "estimator failed at t = 0.01 s: step 3: exited with status 1",
            ),
            (
                Outcome::InternalError {
                    t_s: 7.0,
                    message: "boom at src/x.rs:1".to_owned(),
                },
                "internal error (a bug in agvlab) at t = 7.00 s: boom at src/x.rs:1",
            ),
        ];
        for (o, want) in &cases {
            assert_eq!(o.to_string(), *want, "{}", o.kind());
            // The reason is the sentence without its time.
            if let Some(t) = o.t_s() {
                let at = format!(" at t = {t:.2} s");
                assert_eq!(o.reason(), want.replacen(&at, "", 1), "{}", o.kind());
            }
        }
    }
}
