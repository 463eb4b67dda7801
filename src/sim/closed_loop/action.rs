//! The step's input port: an action given from outside (an agent's) enters the loop
//! after the controller block and before the actuators, and [`ActionMode`] says how it
//! combines with the block's command.

use nalgebra::DVector;

/// What an action given to a stepped run means: the loop's action port combines it
/// with the controller block's command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ActionMode {
    /// The vehicle's inputs themselves (the controller block is the reference's
    /// feed-forward, used only until the first action).
    #[default]
    Absolute,
    /// A correction added to the reference's feed-forward `u_d`.
    ResidualFeedForward,
    /// A correction added to the scenario's own controller's command (its
    /// `run.controller`: H∞, LQR, pure pursuit, …; residual learning).
    ResidualController,
}

impl ActionMode {
    /// Name in the Python options (`absolute`, `residual_feedforward`,
    /// `residual_controller`).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Absolute => "absolute",
            Self::ResidualFeedForward => "residual_feedforward",
            Self::ResidualController => "residual_controller",
        }
    }

    /// The mode of a name ([`Self::as_str`]).
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        [
            Self::Absolute,
            Self::ResidualFeedForward,
            Self::ResidualController,
        ]
        .into_iter()
        .find(|m| m.as_str() == name)
    }

    /// `u` with the action `a` on it: `a` itself (absolute), else `u + a` (a correction
    /// of another length replaces `u`).
    pub(crate) fn combine(self, u: &mut DVector<f64>, a: &DVector<f64>) {
        match self {
            Self::Absolute => u.clone_from(a),
            Self::ResidualFeedForward | Self::ResidualController => {
                if a.len() == u.len() {
                    *u += a;
                } else {
                    u.clone_from(a);
                }
            }
        }
    }
}
