//! The ROS 2 messages the node speaks, as their CDR wire form (XCDR1, field order of
//! the `.msg` definitions; fixed arrays without a length, sequences with one): each
//! struct is the `pkg/msg/Type` of the same name, its DDS type `pkg::msg::dds_::Type_`
//! ([`MessageType::TYPE`]).

use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

/// A message type's package and name (`("nav_msgs", "Odometry")`).
pub trait MessageType {
    /// `(package, name)`.
    const TYPE: (&'static str, &'static str);
}

macro_rules! message_type {
    ($t:ty, $pkg:literal, $name:literal) => {
        impl MessageType for $t {
            const TYPE: (&'static str, &'static str) = ($pkg, $name);
        }
    };
}

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `[0, 1e9)`.
    pub nanosec: u32,
}

impl Time {
    /// The time `t_s` seconds (non-negative; rounded to the nanosecond).
    #[must_use]
    pub fn from_secs(t_s: f64) -> Self {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let ns = (t_s.max(0.0) * 1e9).round() as u64;
        Self {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: u32::try_from(ns % 1_000_000_000).unwrap_or(0),
        }
    }

    /// The time in seconds.
    #[must_use]
    pub fn secs(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// The stamp.
    pub stamp: Time,
    /// The frame.
    pub frame_id: String,
}

impl Header {
    /// A header at `t_s` in `frame`.
    #[must_use]
    pub fn at(t_s: f64, frame: &str) -> Self {
        Self {
            stamp: Time::from_secs(t_s),
            frame_id: frame.to_owned(),
        }
    }
}

/// `geometry_msgs/Point`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// X, m.
    pub x: f64,
    /// Y, m.
    pub y: f64,
    /// Z, m.
    pub z: f64,
}

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// X.
    pub x: f64,
    /// Y.
    pub y: f64,
    /// Z.
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// X.
    pub x: f64,
    /// Y.
    pub y: f64,
    /// Z.
    pub z: f64,
    /// W.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::yaw(0.0)
    }
}

impl Quaternion {
    /// A rotation by `yaw` about Z.
    #[must_use]
    pub fn yaw(yaw: f64) -> Self {
        let (s, c) = (0.5 * yaw).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    /// From `[x, y, z, w]`.
    #[must_use]
    pub fn of(q: [f64; 4]) -> Self {
        Self {
            x: q[0],
            y: q[1],
            z: q[2],
            w: q[3],
        }
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/PoseWithCovariance`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6×6 over `(x, y, z, roll, pitch, yaw)`.
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

/// `geometry_msgs/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

/// `geometry_msgs/TwistWithCovariance`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Row-major 6×6.
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

/// `geometry_msgs/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// Parent → child.
    pub transform: Transform,
}

/// `geometry_msgs/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}
message_type!(PoseStamped, "geometry_msgs", "PoseStamped");

/// `nav_msgs/Odometry`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the pose's frame (`odom`).
    pub header: Header,
    /// The twist's frame (`base_link`).
    pub child_frame_id: String,
    /// Pose in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// Twist in `child_frame_id`.
    pub twist: TwistWithCovariance,
}
message_type!(Odometry, "nav_msgs", "Odometry");

/// `nav_msgs/Path`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Path {
    /// Stamp and frame.
    pub header: Header,
    /// The poses.
    pub poses: Vec<PoseStamped>,
}
message_type!(Path, "nav_msgs", "Path");

/// `tf2_msgs/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}
message_type!(TfMessage, "tf2_msgs", "TFMessage");

/// `rosgraph_msgs/Clock`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Clock {
    /// The simulated time.
    pub clock: Time,
}
message_type!(Clock, "rosgraph_msgs", "Clock");

/// `sensor_msgs/Imu`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Imu {
    /// Stamp (the instant of validity) and the sensor's frame.
    pub header: Header,
    /// Orientation (unknown: covariance `[-1, 0, …]`).
    pub orientation: Quaternion,
    /// Its covariance.
    pub orientation_covariance: [f64; 9],
    /// Angular velocity, rad/s.
    pub angular_velocity: Vector3,
    /// Its covariance.
    pub angular_velocity_covariance: [f64; 9],
    /// Specific force, m/s².
    pub linear_acceleration: Vector3,
    /// Its covariance.
    pub linear_acceleration_covariance: [f64; 9],
}
message_type!(Imu, "sensor_msgs", "Imu");

/// `sensor_msgs/NavSatStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct NavSatStatus {
    /// Fix status (0: fix, 2: ground-based augmentation, e.g. RTK).
    pub status: i8,
    /// Services (1: GPS).
    pub service: u16,
}

/// `sensor_msgs/NavSatFix`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct NavSatFix {
    /// Stamp (the instant of validity) and the antenna's frame.
    pub header: Header,
    /// Status.
    pub status: NavSatStatus,
    /// Latitude, degrees.
    pub latitude: f64,
    /// Longitude, degrees.
    pub longitude: f64,
    /// Altitude, m.
    pub altitude: f64,
    /// ENU covariance, m².
    pub position_covariance: [f64; 9],
    /// 2: diagonal known.
    pub position_covariance_type: u8,
}
message_type!(NavSatFix, "sensor_msgs", "NavSatFix");

/// `geometry_msgs/PoseWithCovarianceStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovarianceStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: PoseWithCovariance,
}
message_type!(
    PoseWithCovarianceStamped,
    "geometry_msgs",
    "PoseWithCovarianceStamped"
);

/// `sensor_msgs/JointState`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions.
    pub position: Vec<f64>,
    /// Velocities.
    pub velocity: Vec<f64>,
    /// Efforts.
    pub effort: Vec<f64>,
}
message_type!(JointState, "sensor_msgs", "JointState");

/// `ackermann_msgs/AckermannDrive`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AckermannDrive {
    /// Front road-wheel steer angle, rad.
    pub steering_angle: f32,
    /// Its rate, rad/s (0: as fast as possible).
    pub steering_angle_velocity: f32,
    /// Speed, m/s.
    pub speed: f32,
    /// Acceleration, m/s² (a feed-forward of the speed loop here).
    pub acceleration: f32,
    /// Jerk, m/s³ (not used).
    pub jerk: f32,
}

/// `ackermann_msgs/AckermannDriveStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct AckermannDriveStamped {
    /// Stamp: the control instant the command answers.
    pub header: Header,
    /// The command.
    pub drive: AckermannDrive,
}
message_type!(
    AckermannDriveStamped,
    "ackermann_msgs",
    "AckermannDriveStamped"
);

#[cfg(test)]
mod tests {
    use super::*;

    /// CDR little-endian with its encapsulation header.
    fn cdr<T: Serialize>(v: &T) -> Vec<u8> {
        let mut out = vec![0, 1, 0, 0];
        out.extend(cdr_encoding::to_vec::<_, byteorder::LittleEndian>(v).expect("serializes"));
        out
    }

    fn hex(b: &[u8]) -> String {
        b.iter().map(|x| format!("{x:02x}")).collect()
    }

    /// Byte vectors written by Eclipse Cyclone DDS 11.0.1's Python binding.
    #[test]
    fn the_wire_form_is_cyclone_dds_s() {
        let h = Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "odom".into(),
        };
        assert_eq!(hex(&cdr(&h)), "000100000100000002000000050000006f646f6d00");
        let js = JointState {
            header: h,
            name: vec!["a".into(), "bc".into()],
            position: vec![1.0, 2.0],
            velocity: vec![],
            effort: vec![],
        };
        let expected = [
            "000100000100000002000000050000006f646f6d00", // header
            "000000",                                     // to 4
            "02000000",                                   // 2 names
            "02000000",
            "6100",
            "0000", // "a", to 4
            "03000000",
            "626300",
            "00",       // "bc", to 4
            "02000000", // 2 positions
            "00000000", // to 8
            "000000000000f03f",
            "0000000000000040", // 1.0, 2.0
            "00000000",
            "00000000", // no velocities, efforts
        ]
        .concat();
        assert_eq!(hex(&cdr(&js)), expected);
    }

    #[test]
    fn times_round_to_the_nanosecond() {
        assert_eq!(
            Time::from_secs(12.34),
            Time {
                sec: 12,
                nanosec: 340_000_000
            }
        );
        assert!((Time::from_secs(0.01).secs() - 0.01).abs() < 1e-12);
    }
}
