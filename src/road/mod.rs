//! Real roads: OpenDRIVE road networks as worlds.
//!
//! | file | what |
//! |---|---|
//! | `geometry.rs` | the plan view: line, arc, spiral, poly3 and paramPoly3 segments, each evaluated from its own equations (position, heading, curvature) |
//! | `opendrive.rs` | the `.xodr` reader: roads (plan view, elevation, superelevation, lane offset, lane sections, friction, links) and junctions, with located errors and warnings for what it does not read |

pub mod geometry;
pub mod opendrive;

pub use geometry::{PlanView, Pose, Segment, Shape};
pub use opendrive::{Network, OpenDriveError};
