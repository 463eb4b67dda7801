//! The manoeuvre a world asks the vehicle to drive (its `[reference]` table,
//! [`ReferenceSpec`]): the path's shape ([`PathKind`]), the speed profile, and the
//! velocity setpoints of the §8.5 loop. The world file's checks of these keys are
//! the world file's (`spec::world`); the reference is built from them here.

use serde::{Deserialize, Serialize};

/// Reference path shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PathKind {
    /// Straight line at constant (or ramped) speed.
    Straight,
    /// Constant-radius circle entered through a curvature ramp.
    Circle,
    /// Single lane change (one sine period of curvature).
    LaneChange,
    /// Slalom: sinusoidal heading with smooth start and end.
    Slalom,
    /// Figure-eight: a left circle, then a right circle.
    FigureEight,
    /// Lateral shift without yaw, by in-phase front and rear steering (4WS).
    ParallelShift,
    /// Turn onto a new heading (truck setpoint 2).
    Turn,
    /// Velocity setpoints `V_x`, `r` for the flatness controller (§8.5): piecewise
    /// constant at `setpoint_times_s`, smoothed by a third-order filter.
    Velocity,
    /// A route through an OpenDRIVE map (`[road]`): the lane's centre line, the speed
    /// lowered in curves to the lateral-acceleration limit.
    Road,
}

impl PathKind {
    /// The file-format name.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Straight => "straight",
            Self::Circle => "circle",
            Self::LaneChange => "lane_change",
            Self::Slalom => "slalom",
            Self::FigureEight => "figure_eight",
            Self::ParallelShift => "parallel_shift",
            Self::Turn => "turn",
            Self::Velocity => "velocity",
            Self::Road => "road",
        }
    }
}

/// `[reference]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Path shape.
    pub path: PathKind,
    /// Initial speed, m/s.
    pub speed_mps: f64,
    /// Speed change during the run, m/s (0: constant speed).
    #[serde(default)]
    pub speed_change_mps: f64,
    /// Acceleration limit of the speed profile, m/s².
    #[serde(default = "default_accel")]
    pub max_accel_mps2: f64,
    /// Start of the manoeuvre (and of the speed change), s.
    #[serde(default = "default_start")]
    pub start_s: f64,
    /// Circle / figure-eight radius, m.
    pub radius_m: Option<f64>,
    /// Lane change / parallel shift lateral offset, m.
    pub lateral_offset_m: Option<f64>,
    /// Duration of one lane change / shift, or slalom period, s.
    pub period_s: Option<f64>,
    /// Slalom heading amplitude, degrees.
    pub heading_amplitude_deg: Option<f64>,
    /// Slalom: number of periods.
    pub cycles: Option<u32>,
    /// Turn: heading change, degrees.
    pub heading_change_deg: Option<f64>,
    /// Curvature ramp duration (circle, figure-eight, turn), s.
    #[serde(default = "default_ramp")]
    pub ramp_s: f64,
    /// Velocity: times at which the setpoints below take effect, s (first 0).
    pub setpoint_times_s: Option<Vec<f64>>,
    /// Velocity: `V_x` setpoints, m/s.
    pub setpoint_vx_mps: Option<Vec<f64>>,
    /// Velocity: yaw-rate setpoints, rad/s (`V_y` follows from the steady state).
    pub setpoint_r_radps: Option<Vec<f64>>,
    /// Velocity: time constant of each of the setpoint filter's three stages, s.
    #[serde(default = "default_setpoint_filter")]
    pub setpoint_filter_s: f64,
}

fn default_setpoint_filter() -> f64 {
    0.3
}

fn default_accel() -> f64 {
    1.0
}
fn default_start() -> f64 {
    2.0
}
fn default_ramp() -> f64 {
    2.0
}
