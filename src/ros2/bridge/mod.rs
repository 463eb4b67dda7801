//! The ROS 2 graph as the loop's blocks: [`Ros2Controller`] takes the controller's
//! place (it publishes the step's clock, transforms, odometry and reference sample,
//! then waits for the command that answers them), [`Ros2Tap`] wraps the estimator and
//! publishes each sensor reading it is handed as its standard message.
//!
//! | file | what |
//! |---|---|
//! | [`controller`] | the controller's place: the settings, pacing, the command's wait and its meaning |
//! | [`frames`] | the vehicle's frames and the odometry and transforms of a design state |
//! | [`tap`] | the sensors' topics and the estimator's tap |

pub mod controller;
pub mod frames;
pub mod tap;

pub use controller::{BridgeConfig, Pacing, Ros2Controller};
pub use frames::Frames;
pub use tap::{Ros2Tap, sensor_topics};
