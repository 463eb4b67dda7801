//! Real roads: OpenDRIVE road networks as worlds.
//!
//! | file | what |
//! |---|---|
//! | `geometry.rs` | the plan view: line, arc, spiral, poly3 and paramPoly3 segments, each evaluated from its own equations (position, heading, curvature) |
//! | `lanes.rs` | a lane's centre line: its offset from the lane offset and widths, its pose with the offset curve's exact heading and curvature |
//! | `route.rs` | a route: lanes driven one after another across links and junctions, one curve by arc length |
//! | `speed.rs` | a route's speed profile: the world's speed, the lateral-acceleration limit in curves, braking and accelerating at the longitudinal limits |
//! | `track.rs` | a road world's track: the network and route, the lane around a point, the surface's height, bank and friction, the surface as triangles |
//! | `opendrive.rs` | the `.xodr` reader: roads (plan view, elevation, superelevation, lane offset, lane sections, friction, links) and junctions, with located errors and warnings for what it does not read |

pub mod geometry;
pub mod lanes;
pub mod opendrive;
pub mod route;
pub mod speed;
pub mod track;

pub use geometry::{PlanView, Pose, Segment, Shape};
pub use opendrive::{Network, OpenDriveError};
pub use route::{Leg, Located, Route, RouteError, Station};
pub use speed::{SpeedLimits, SpeedProfile};
pub use track::{FrictionOverride, LanePosition, RoadTrack, SurfaceMesh, TrackError};
