//! agvlab on a ROS 2 graph: the world's truth plant, sensors, reference and metrics as
//! a ROS 2 node, with the controller a node of any ROS 2 stack (`agvlab ros2`).
//!
//! | file | what |
//! |---|---|
//! | [`msg`] | the messages, as their CDR wire form (checked against Cyclone DDS's bytes) |
//! | [`graph`] | the node (ros2-client over RustDDS: pure Rust, no ROS 2 installation), its topics and QoS, the wait for a command |
//! | [`bridge`] | the graph as the loop's blocks: [`bridge::Ros2Controller`] in the controller's place (lockstep or real time, timeouts and bad commands as `controller_failed`), [`bridge::Ros2Tap`] publishing the sensors' readings |
//!
//! The loop is `agvlab run`'s: the run directory, metrics and outcomes are the same,
//! with `summary.json`'s controller `ros2`.

pub mod bridge;
pub mod graph;
pub mod msg;
