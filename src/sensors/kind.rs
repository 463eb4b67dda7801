//! The kinds of sensor a world can mount ([`SensorKind`]), by their file-format names.

use serde::{Deserialize, Serialize};

/// Sensor kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Body velocities `V_x, V_y` (car, ws4).
    Velocity,
    /// Heading (car, ws4: ψ; truck: θ).
    Heading,
    /// Yaw rate r (car, ws4).
    YawRate,
    /// Position: car/ws4 CoG `X, Y`; truck rear-axle centre `x_t, y_t`.
    Gnss,
    /// Hitch angle θ − ψ (truck).
    Hitch,
    /// An IMU on the chassis: yaw rate and the longitudinal and lateral specific force
    /// in its own frame (car, ws4).
    Imu,
    /// Wheel-speed encoders: each wheel's spin rate from ticks counted over the sample
    /// period (car, ws4).
    WheelSpeed,
}

impl SensorKind {
    /// Every kind, in the file format's order.
    pub const ALL: [Self; 7] = [
        Self::Velocity,
        Self::Heading,
        Self::YawRate,
        Self::Gnss,
        Self::Hitch,
        Self::Imu,
        Self::WheelSpeed,
    ];

    /// The file-format name.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Velocity => "velocity",
            Self::Heading => "heading",
            Self::YawRate => "yaw_rate",
            Self::Gnss => "gnss",
            Self::Hitch => "hitch",
            Self::Imu => "imu",
            Self::WheelSpeed => "wheel_speed",
        }
    }
}
