//! Telemetry: runs streamed to the rerun viewer, and static SVG figures of a run.
//!
//! | file | what |
//! |---|---|
//! | `recorder.rs` | [`RerunRecorder`]: the observer of the loop, the series it sends, made of the parts below |
//! | `frames.rs` | the poses sampled during a run and the force arrows at them |
//! | `readings.rs` | the sensors' readings: at validity and arrival, the gate's rejections, GNSS fixes |
//! | `sink.rs` | where a recording goes ([`Sink`]), opening it, the prefixed stream of a comparison's run |
//! | `scene.rs` | the static scene: ground, patches, a road, the vehicle's shapes |
//! | `live.rs` | live streaming to a viewer: what waits for the next send |
//! | `views.rs` | the concrete layouts: chase and overview cameras beside the plots |
//! | `convert.rs` | the numeric conversions they share (`f64` to rerun's `f32`) |
//! | [`layout`] | the generic writer of layouts as rerun blueprints |
//! | [`plots`] | static SVG figures of a run directory |
//!
//! Telemetry only observes: [`RerunRecorder`] implements [`crate::sim::Observer`], which sees each
//! control step's row and the plant read-only, so a run's numbers are the same with or
//! without a sink (tested). Poses are sampled during the run at `poses_hz`. Into a file
//! everything is sent as batched columns (`send_columns`) when the run ends, which keeps
//! the cost of a recording small; to a live viewer ([`RerunRecorder::live`]) the states,
//! inputs, poses and tire forces go out in chunks while the run goes. The layout
//! ([`layout`]) has a chase view that tracks the chassis and a top-down overview. In a
//! comparison ([`RerunRecorder::in_comparison`]) each run's bodies are under
//! `world/runs/<label>/` and its plots under `runs/<label>/plots/`. Entity tree of one
//! run (timeline `sim_time`, seconds; Z up):
//!
//! ```text
//! world                               view coordinates (static)
//! world/ground                        plane or heightfield mesh (static)
//! world/ground/patch_N                surface patches (static)
//! world/reference                     reference path (static)
//! world/trajectory/{truth,estimate}   driven and estimated paths (static, whole run)
//! world/vehicle/chassis               box, pose per frame (truck: the truck)
//! world/vehicle/chassis/camera_rig    invisible points the follow camera tracks
//! world/vehicle/trailer               box, pose per frame (truck)
//! world/vehicle/hitch                 the hitch point per frame (truck)
//! world/vehicle/wheel_{fl,fr,rl,rr,tl,tr}  cylinders that spin and steer (Rapier plant)
//! world/forces/tires                  tire force arrows at the contact points
//! world/forces/disturbance            the world's disturbance force on the chassis
//! world/sensors/<sensor>/{fixes,rejected}   GNSS fixes used and refused (static)
//! plots/state/<state>/{truth,reference,estimate}
//! plots/input/<input>
//! plots/estimation_error/<state>
//! plots/lyapunov_v                    V = ½ eᵀPe
//! plots/hinf/{lhs,rhs}                the two sides of the H∞ inequality so far
//! plots/riccati/{solve_time_us,residual,failure}
//! plots/sensors/<sensor>/<output>/{valid,arrived,rejected,dropped}   readings (points)
//! ```

mod convert;
mod frames;
pub mod layout;
mod live;
pub mod plots;
mod readings;
mod recorder;
mod scene;
mod sink;
mod views;

pub use recorder::RerunRecorder;
pub use sink::{DEFAULT_CONNECT_URL, Sink, TelemetryError, on_path, open};
pub use views::send_comparison_layout;
