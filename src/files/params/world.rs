//! The world file's keys (`worlds/*.toml`) of the run itself, in the docs' order:
//! `[world]`, `[rates]`, `[reference]`, `[initial_offset]`. The sensors follow
//! (`world_sensors`), then the plant (`world_plant`).

use super::key::FileKind::World as W;
use super::key::Rule::{List, Range, Text};
use super::key::{MAX_DURATION_S, Param, p};

/// The world file's documented keys of the run, in the docs' order.
pub(super) const KEYS: &[Param] = &[
    p(W, "world", "name", Text("text"), "run directory name"),
    p(W, "world", "description", Text("text"), "one line"),
    p(
        W,
        "world",
        "vehicle",
        Text("a stem in `vehicles/`"),
        "default vehicle",
    ),
    p(
        W,
        "world",
        "duration_s",
        Range(0.01, MAX_DURATION_S),
        "simulated time; `duration_s × control_hz` ≤ 10⁶ and `× physics_hz` ≤ 10⁸",
    ),
    p(
        W,
        "world",
        "seed",
        Text("integer ≥ 0"),
        "seed of every random stream",
    ),
    p(
        W,
        "rates",
        "physics_hz",
        Range(50.0, 20_000.0),
        "plant integration rate, a multiple of `control_hz`; a warning below 10× the wheel-hop frequency",
    ),
    p(
        W,
        "rates",
        "control_hz",
        Range(1.0, 10_000.0),
        "control and estimation rate",
    ),
    p(
        W,
        "reference",
        "path",
        Text(
            "`straight`, `circle`, `lane_change`, `slalom`, `figure_eight`, `parallel_shift`, `turn`, `velocity`, `road`",
        ),
        "car: all but `parallel_shift`, `turn`; 4WS: all but `velocity`, `turn`; truck: `straight`, `turn`, `circle`",
    ),
    p(
        W,
        "reference",
        "speed_mps",
        Range(0.1, 70.0),
        "initial speed",
    ),
    p(
        W,
        "reference",
        "speed_change_mps",
        Range(-70.0, 70.0),
        "optional (0): speed change; the final speed stays in (0, 70]",
    ),
    p(
        W,
        "reference",
        "max_accel_mps2",
        Range(0.01, 20.0),
        "optional (1): acceleration limit of the speed profile",
    ),
    p(
        W,
        "reference",
        "start_s",
        Range(0.0, MAX_DURATION_S),
        "optional (2): start of the manoeuvre",
    ),
    p(
        W,
        "reference",
        "ramp_s",
        Range(0.01, 600.0),
        "optional (2): curvature ramp (circle, figure-eight, turn)",
    ),
    p(
        W,
        "reference",
        "radius_m",
        Range(1.0, 10_000.0),
        "circle, figure-eight",
    ),
    p(
        W,
        "reference",
        "lateral_offset_m",
        Range(-50.0, 50.0),
        "lane change, parallel shift",
    ),
    p(
        W,
        "reference",
        "period_s",
        Range(0.1, 600.0),
        "lane change, shift duration; slalom period",
    ),
    p(
        W,
        "reference",
        "heading_amplitude_deg",
        Range(0.1, 90.0),
        "slalom",
    ),
    p(
        W,
        "reference",
        "cycles",
        Range(1.0, 1000.0),
        "slalom periods (integer)",
    ),
    p(
        W,
        "reference",
        "heading_change_deg",
        Range(-180.0, 180.0),
        "turn",
    ),
    p(
        W,
        "reference",
        "setpoint_times_s",
        List(0.0, MAX_DURATION_S, "from 0, increasing"),
        "velocity: when each setpoint takes effect",
    ),
    p(
        W,
        "reference",
        "setpoint_vx_mps",
        List(1.0, 70.0, "as many as the times"),
        "velocity: `V_x` setpoints",
    ),
    p(
        W,
        "reference",
        "setpoint_r_radps",
        List(-5.0, 5.0, "as many as the times"),
        "velocity: yaw-rate setpoints",
    ),
    p(
        W,
        "reference",
        "setpoint_filter_s",
        Range(1e-3, 100.0),
        "velocity, optional (0.3): each of three smoothing stages",
    ),
    p(
        W,
        "initial_offset",
        "x_m",
        Range(-25.0, 25.0),
        "truth minus reference at t = 0",
    ),
    p(W, "initial_offset", "y_m", Range(-25.0, 25.0), ""),
    p(
        W,
        "initial_offset",
        "heading_rad",
        Range(-std::f64::consts::PI, std::f64::consts::PI),
        "",
    ),
    p(
        W,
        "initial_offset",
        "speed_mps",
        Range(-50.0, 50.0),
        "car, ws4",
    ),
];
