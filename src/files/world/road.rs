//! `[road]`: a road world's OpenDRIVE map, the route through it and its friction
//! overrides.

use serde::{Deserialize, Serialize};

/// One leg of a road world's route: a lane of a road (`route = [{ road = "1", lane =
/// -1 }, …]`), driven the way its traffic goes (right-hand traffic).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteLeg {
    /// The road's id in the map.
    pub road: String,
    /// The lane's id (< 0: right of the reference line, driven along it).
    pub lane: i32,
}

/// A friction override of a road world (`[[road.friction]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadFriction {
    /// The road's id.
    pub road: String,
    /// The lane (absent: every lane of the road).
    pub lane: Option<i32>,
    /// Tire–road friction coefficient μ there.
    pub friction_coefficient: f64,
}

/// `[road]`: an OpenDRIVE map and a route through it (with `[reference] path =
/// "road"`; `speed_mps` is the speed on straights, `max_accel_mps2` the acceleration
/// out of curves).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadSpec {
    /// The `.xodr` file: relative to the directory that holds `worlds/` (else to the
    /// working directory), or absolute.
    pub opendrive: String,
    /// The lanes driven, in order.
    pub route: Vec<RouteLeg>,
    /// Where on the route the run starts, m of arc length.
    #[serde(default)]
    pub start_m: f64,
    /// Lateral-acceleration limit of the speed profile, m/s².
    #[serde(default = "default_lateral_accel")]
    pub lateral_accel_mps2: f64,
    /// Deceleration limit of the speed profile (braking into curves), m/s².
    #[serde(default = "default_road_decel")]
    pub decel_mps2: f64,
    /// Width of the plant's surface beyond the outermost lanes on each side, m.
    #[serde(default = "default_shoulder")]
    pub shoulder_m: f64,
    /// Friction overrides per road and lane (`[[road.friction]]`; the last listed wins,
    /// over the map's `<material>` friction).
    #[serde(default)]
    pub friction: Vec<RoadFriction>,
}

fn default_lateral_accel() -> f64 {
    2.0
}
fn default_road_decel() -> f64 {
    2.0
}
fn default_shoulder() -> f64 {
    2.0
}
