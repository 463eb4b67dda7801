//! The viewer's layouts (the concrete views; [`super::layout`] writes them as rerun
//! blueprints): a chase view that tracks the chassis above a top-down overview of the
//! run's extent, beside the plots of a path run, a velocity run or a comparison.

use rerun::RecordingStream;

use super::convert::f32s;
use super::layout::{self, Eye, Node};
use super::sink::TelemetryError;
use crate::plant::BodyPose;
use crate::sim::RunResult;

/// The velocity loop's state names (entity paths under `plots/state`).
pub(super) const VELOCITY_STATES: [&str; 3] = ["vx_mps", "vy_mps", "r_radps"];

/// The camera column of every layout: the chase view `follow` (3 parts) above the
/// top-down overview (2 parts), both of the whole world.
fn cameras(follow: String, chase: Eye, overview: Eye) -> Node {
    let view = |name: String, eye: Eye| Node::Spatial3D {
        name,
        origin: "world".to_owned(),
        contents: Vec::new(),
        eye: Some(eye),
    };
    Node::Vertical(
        vec![view(follow, chase), view("overview".to_owned(), overview)],
        vec![3.0, 2.0],
    )
}

/// Sends the layout of a comparison of the runs `labels` (recorded with
/// [`super::RerunRecorder::in_comparison`]; the runs' bodies under `world/runs/<label>/`, their
/// plots under `runs/<label>/plots/`): a chase view of the first run and an overview of
/// every run's path and vehicle, and per state and per input one plot that overlays the
/// runs (the first run's reference once). `xy`: the reference path (world `X, Y`);
/// `length_m`: the vehicle's length.
///
/// # Errors
/// [`TelemetryError::Rerun`].
pub fn send_comparison_layout(
    rec: &RecordingStream,
    labels: &[String],
    states: &[String],
    inputs: &[String],
    xy: &[[f64; 2]],
    length_m: f64,
) -> Result<(), TelemetryError> {
    // The chase camera starts at the path's start, looking along it.
    let first = match (xy.first(), xy.get(xy.len().min(20).saturating_sub(1))) {
        (Some(a), Some(b)) => {
            let h = 0.5 * (b[1] - a[1]).atan2(b[0] - a[0]);
            Some(BodyPose {
                translation: [a[0], a[1], 0.5],
                rotation: [0.0, 0.0, h.sin(), h.cos()],
            })
        }
        _ => None,
    };
    let (mut chase, overview) = eyes(first.as_ref(), xy, length_m);
    let lead = labels.first().cloned().unwrap_or_default();
    chase.tracking = Some(format!("world/runs/{lead}/vehicle/chassis/camera_rig"));
    let state_plots = states
        .iter()
        .map(|n| Node::TimeSeries {
            name: n.clone(),
            contents: std::iter::once(format!("runs/{lead}/plots/state/{n}/reference"))
                .chain(
                    labels
                        .iter()
                        .map(|r| format!("runs/{r}/plots/state/{n}/truth")),
                )
                .collect(),
        })
        .collect();
    let input_plots = inputs
        .iter()
        .map(|u| Node::TimeSeries {
            name: u.clone(),
            contents: labels
                .iter()
                .map(|r| format!("runs/{r}/plots/input/{u}"))
                .collect(),
        })
        .collect();
    let root = Node::Horizontal(vec![
        cameras(format!("follow {lead}"), chase, overview),
        Node::Tabs(vec![
            Node::Grid("states".to_owned(), state_plots),
            Node::Grid("inputs".to_owned(), input_plots),
        ]),
    ]);
    layout::send(rec, &root)
}

/// The panels of a path run: states, inputs, estimator, controller, the plant's
/// attitude when it reports one (`attitude`: the Rapier plant), and one plot per output
/// of each sensor (`sensors`: entity names and outputs) with its readings.
pub(super) fn path_panels(
    states: &[String],
    attitude: bool,
    lane: bool,
    sensors: &[(String, Vec<String>)],
) -> Node {
    let mut tabs = vec![
        Node::Grid(
            "states".to_owned(),
            states
                .iter()
                .map(|n| Node::series(n.clone(), &format!("plots/state/{n}")))
                .collect(),
        ),
        Node::series("inputs", "plots/input"),
        Node::series("estimator", "plots/estimation_error"),
        Node::Grid(
            "controller".to_owned(),
            vec![
                Node::series("Riccati solve time (µs)", "plots/riccati/solve_time_us"),
                Node::TimeSeries {
                    name: "Riccati residual and failures".to_owned(),
                    contents: vec![
                        "plots/riccati/residual".to_owned(),
                        "plots/riccati/failure".to_owned(),
                    ],
                },
                Node::series("V = ½ e^T P e", "plots/lyapunov_v"),
                Node::series("H∞ inequality", "plots/hinf"),
            ],
        ),
    ];
    if !sensors.is_empty() {
        tabs.push(Node::Grid(
            "sensors".to_owned(),
            sensors
                .iter()
                .flat_map(|(name, outputs)| {
                    outputs.iter().map(move |o| {
                        Node::series(format!("{name} {o}"), &format!("plots/sensors/{name}/{o}"))
                    })
                })
                .collect(),
        ));
    }
    if lane {
        tabs.push(Node::Grid(
            "lane".to_owned(),
            vec![
                Node::series(
                    "offset from the lane centre (m, left +)",
                    "plots/lane/lane_offset_m",
                ),
                Node::TimeSeries {
                    name: "to the lane's edges (m; < 0: outside)".to_owned(),
                    contents: vec![
                        "plots/lane/lane_left_m".to_owned(),
                        "plots/lane/lane_right_m".to_owned(),
                    ],
                },
                Node::series(
                    "lateral acceleration (m/s²)",
                    "plots/lane/lateral_accel_mps2",
                ),
                Node::series("along the route (m)", "plots/lane/route_arc_m"),
            ],
        ));
    }
    if attitude {
        tabs.push(Node::Grid(
            "plant".to_owned(),
            vec![
                Node::series("roll (rad, right side down +)", "plots/plant/roll_rad"),
                Node::series("pitch (rad)", "plots/plant/pitch_rad"),
                Node::series("wheels off the ground", "plots/plant/wheels_lifted"),
            ],
        ));
    }
    Node::Tabs(tabs)
}

/// The panels of a velocity run (§8.5): velocities, inputs, disturbance observer.
pub(super) fn velocity_panels() -> Node {
    Node::Tabs(vec![
        Node::Grid(
            "velocities".to_owned(),
            VELOCITY_STATES
                .iter()
                .map(|n| Node::series(*n, &format!("plots/state/{n}")))
                .collect(),
        ),
        Node::series("inputs", "plots/input"),
        Node::Grid(
            "disturbance observer".to_owned(),
            vec![
                Node::series("f_a (m/s²)", "plots/disturbance/f_a"),
                Node::series("f_b (kg·m²/s³)", "plots/disturbance/f_b"),
            ],
        ),
    ])
}

/// The chase eye (behind and above the chassis at its first pose, `3 L` back, `1.2 L`
/// up, tracking the chassis' camera rig, whose bounding radius sets the distance) and the overview eye (above the centre of `xy`,
/// far enough to frame it with a 15 % margin and tilted 20° so the up axis stays `+Z`).
pub(super) fn eyes(first: Option<&BodyPose>, xy: &[[f64; 2]], length_m: f64) -> (Eye, Eye) {
    let (p0, heading) = first.map_or(([0.0, 0.0, 0.5], 0.0), |p| {
        let [x, y, z, w] = p.rotation;
        let heading = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        (p.translation, heading)
    });
    let back = 3.0 * length_m;
    let chase = Eye {
        position: f32s([
            p0[0] - back * heading.cos(),
            p0[1] - back * heading.sin(),
            p0[2] + 1.2 * length_m,
        ]),
        look_target: f32s(p0),
        up: [0.0, 0.0, 1.0],
        tracking: Some("world/vehicle/chassis/camera_rig".to_owned()),
    };
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in xy.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    if !lo[0].is_finite() {
        (lo, hi) = ([p0[0] - 10.0, p0[1] - 10.0], [p0[0] + 10.0, p0[1] + 10.0]);
    }
    let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    // A 60° vertical field of view sees 1.15 d at distance d, and the overview panel
    // is about twice as wide as it is high: frame both extents with a 15 % margin.
    let (dx, dy) = (hi[0] - lo[0], hi[1] - lo[1]);
    let distance = (dy / 1.15).max(dx / 2.3).max(4.0 * length_m) * 1.15;
    let tilt = 20f64.to_radians();
    let overview = Eye {
        position: f32s([
            centre[0],
            centre[1] - distance * tilt.sin(),
            distance * tilt.cos(),
        ]),
        look_target: f32s([centre[0], centre[1], 0.0]),
        up: [0.0, 0.0, 1.0],
        tracking: None,
    };
    (chase, overview)
}

/// The extent (world `X, Y` of the driven and the reference paths) and the panels of a
/// finished path run whose sensors are `sensors` (entity names and outputs).
pub(super) fn path_run_panels(
    result: &RunResult,
    sensors: &[(String, Vec<String>)],
) -> (Vec<[f64; 2]>, Node) {
    let xy: Vec<[f64; 2]> = result
        .rows
        .iter()
        .flat_map(|r| [[r.truth[0], r.truth[1]], [r.reference[0], r.reference[1]]])
        .collect();
    let attitude = result.diagnostic_names.iter().any(|n| n == "roll_rad");
    let lane = result.diagnostic_names.iter().any(|n| n == "lane_offset_m");
    let panels = path_panels(&result.state_names, attitude, lane, sensors);
    (xy, panels)
}

/// The layout of one run: a chase view that follows the chassis from its `first` pose
/// (a vehicle `length_m` long) above a top-down overview of the run's extent `xy`
/// (world points), beside `panels`.
pub(super) fn run_layout(
    first: Option<&BodyPose>,
    length_m: f64,
    xy: &[[f64; 2]],
    panels: Node,
) -> Node {
    let (chase, overview) = eyes(first, xy, length_m);
    Node::Horizontal(vec![cameras("follow".to_owned(), chase, overview), panels])
}
