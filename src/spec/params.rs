//! The documented keys of every input file with their physical ranges: one registry
//! that the validators check against ([`super::Check::range`]) and the book's file
//! tables are generated from ([`markdown`]; a test keeps the two identical).
//!
//! A range is what the physics of a ground vehicle admits, with margin, not what the
//! shipped files use: a value outside it is a typing error or a unit error (a truck of
//! 10⁹ kg, a wheelbase of 10⁹ m), and is rejected with the range in the message.
//! Values inside a range can still make a run meaningless in combination (an H∞ filter
//! θ above the filter's bound, a physics rate too slow for the tire); those are
//! *warnings* ([`crate::sim::setup::Scenario::warnings`]), on stderr and in
//! `summary.json`.

use std::fmt::Write as _;

/// Which kind of file a key belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// `vehicles/*.toml`.
    Vehicle,
    /// `worlds/*.toml`.
    World,
    /// `worlds/sweeps/*.toml`.
    Sweep,
}

/// What values a key admits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// A number in `[lo, hi]`.
    Range(f64, f64),
    /// A list whose every entry is in `[lo, hi]`; the text says its length.
    List(f64, f64, &'static str),
    /// A non-numeric value; the text says which.
    Text(&'static str),
}

/// One documented key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// The file kind.
    pub file: FileKind,
    /// Table path without indices (`chassis`, `sensors`, `ground.patches`).
    pub table: &'static str,
    /// Key (`mass_kg`).
    pub key: &'static str,
    /// Admissible values.
    pub rule: Rule,
    /// What it is (the docs' text, Markdown).
    pub doc: &'static str,
}

const fn p(
    file: FileKind,
    table: &'static str,
    key: &'static str,
    rule: Rule,
    doc: &'static str,
) -> Param {
    Param {
        file,
        table,
        key,
        rule,
        doc,
    }
}

use FileKind::{Sweep as S, Vehicle as V, World as W};
use Rule::{List, Range, Text};

/// Largest duration of a run, s.
pub const MAX_DURATION_S: f64 = 3600.0;
/// Largest number of control steps of a run (series rows: memory).
pub const MAX_CONTROL_STEPS: f64 = 1e6;
/// Largest number of physics steps of a run (time).
pub const MAX_PHYSICS_STEPS: f64 = 1e8;

/// Every documented key, in the docs' order.
pub const PARAMS: &[Param] = &[
    // Vehicle files.
    p(
        V,
        "vehicle",
        "kind",
        Text("`car`, `truck_trailer`, `ws4`"),
        "which design model and plant",
    ),
    p(V, "vehicle", "name", Text("text"), "human-readable name"),
    p(
        V,
        "chassis",
        "mass_kg",
        Range(50.0, 60_000.0),
        "mass (truck: the truck)",
    ),
    p(
        V,
        "chassis",
        "iz_kgm2",
        Range(1.0, 1e6),
        "yaw inertia about the CoG; also `I_z/(m l_f l_r)` within [0.3, 3]",
    ),
    p(
        V,
        "chassis",
        "cog_height_m",
        Range(0.0, 3.0),
        "CoG height above ground",
    ),
    p(V, "chassis", "lf_m", Range(0.1, 10.0), "CoG to front axle"),
    p(V, "chassis", "lr_m", Range(0.1, 10.0), "CoG to rear axle"),
    p(V, "chassis", "track_m", Range(0.3, 4.0), "track width"),
    p(
        V,
        "tires",
        "front_cornering_stiffness_n_per_rad",
        Range(1e3, 2e6),
        "car, truck: front axle (both tires), N/rad",
    ),
    p(
        V,
        "tires",
        "rear_cornering_stiffness_n_per_rad",
        Range(1e3, 2e6),
        "car, truck: rear axle, N/rad",
    ),
    p(
        V,
        "tires",
        "front_cornering_coeff_per_rad",
        Range(1.0, 50.0),
        "ws4: front axle force per unit axle load, 1/rad",
    ),
    p(
        V,
        "tires",
        "rear_cornering_coeff_per_rad",
        Range(1.0, 50.0),
        "ws4: rear, 1/rad",
    ),
    p(
        V,
        "tires",
        "friction_coefficient",
        Range(0.05, 2.0),
        "tire–road μ",
    ),
    p(
        V,
        "tires",
        "model",
        Text("`linear` (default), `magic_formula`"),
        "the truth plant's tire model (the design models stay linear)",
    ),
    p(
        V,
        "tires",
        "lateral_relaxation_length_m",
        Range(0.0, 5.0),
        "linear model: lateral relaxation length (default 0: no lag)",
    ),
    p(
        V,
        "tires",
        "longitudinal_relaxation_length_m",
        Range(0.0, 5.0),
        "linear model: longitudinal relaxation length (default 0)",
    ),
    p(
        V,
        "tires.magic_formula",
        "tir_file",
        Text("path"),
        "a `.tir` property file (MF 5.2/PAC2002, MF 6.1/6.2 at zero camber) for every axle, relative to the vehicle file",
    ),
    p(
        V,
        "tires.magic_formula",
        "match_cornering_stiffness",
        Text("`true`, `false` (default)"),
        "scale each axle's `lambda_Ky` so its cornering stiffness at the static load is the linear file's",
    ),
    p(
        V,
        "tires.magic_formula.front",
        "tir_file",
        Text("path"),
        "this axle's `.tir` file (also `.rear`, `.trailer`)",
    ),
    p(
        V,
        "tires.magic_formula.front",
        "p_Cy1, …",
        Text("numbers"),
        "coefficients by the book's names, overriding the file's (also `.rear`, `.trailer`); see [the tire models](#tire-models)",
    ),
    p(
        V,
        "tires.magic_formula.front",
        "tyre_side",
        Text("`left` (default), `right`"),
        "the side the data describe; the other side's tires are mirrored",
    ),
    p(V, "wheels", "radius_m", Range(0.05, 1.5), "rolling radius"),
    p(
        V,
        "wheels",
        "inertia_kgm2",
        Range(0.001, 100.0),
        "one wheel about its spin axis",
    ),
    p(
        V,
        "steering",
        "max_steer_deg",
        Range(0.1, 80.0),
        "front steer limit",
    ),
    p(
        V,
        "steering",
        "max_rate_degps",
        Range(1.0, 2000.0),
        "steering rate limit (both axles)",
    ),
    p(
        V,
        "steering",
        "max_rear_steer_deg",
        Range(0.1, 80.0),
        "ws4: rear steer limit",
    ),
    p(
        V,
        "drive",
        "layout",
        Text("`fwd`, `rwd`, `awd`"),
        "driven axles",
    ),
    p(
        V,
        "drive",
        "max_torque_nm",
        Range(1.0, 1e5),
        "car: net wheel torque limit (negative brakes)",
    ),
    p(
        V,
        "drive",
        "max_traction_n",
        Range(1.0, 1e6),
        "ws4: traction force limit per axle",
    ),
    p(
        V,
        "drive",
        "max_speed_mps",
        Range(0.1, 70.0),
        "truck: speed command limit",
    ),
    p(
        V,
        "drive",
        "max_yaw_rate_radps",
        Range(0.01, 10.0),
        "truck: yaw-rate command limit",
    ),
    p(
        V,
        "trailer",
        "hitch_to_axle_m",
        Range(0.3, 20.0),
        "truck: hitch to trailer axle, `L_i` of (8.70)",
    ),
    p(
        V,
        "trailer",
        "mass_kg",
        Range(10.0, 60_000.0),
        "truck: trailer mass",
    ),
    p(
        V,
        "trailer",
        "cog_to_axle_m",
        Range(0.0, 18.0),
        "truck, optional (0.4): trailer CoG ahead of its axle, at most 0.9 `L_i` (the tongue carries `m g · this / L_i`)",
    ),
    p(
        V,
        "trailer",
        "cornering_stiffness_n_per_rad",
        Range(1e3, 2e6),
        "truck, optional: trailer axle (default: the truck's rear)",
    ),
    p(
        V,
        "trailer",
        "cog_height_m",
        Range(0.05, 4.0),
        "truck, optional: trailer CoG height (default: the truck's)",
    ),
    p(
        V,
        "hitch",
        "offset_m",
        Range(0.0, 5.0),
        "truck: hitch behind the truck's rear axle (0 in (8.70))",
    ),
    p(
        V,
        "aero",
        "drag_kg_per_m",
        Range(0.0, 20.0),
        "ws4: `½ρC_dA`",
    ),
    p(
        V,
        "suspension",
        "wheel_mass_kg",
        Range(1.0, 500.0),
        "optional (18): per corner; strut and knuckle add 8 kg; four corners under half the vehicle",
    ),
    p(
        V,
        "suspension",
        "natural_frequency_hz",
        Range(0.3, 10.0),
        "optional (1.4): sprung mass on one corner",
    ),
    p(
        V,
        "suspension",
        "damping_ratio",
        Range(0.01, 2.0),
        "optional (0.35)",
    ),
    p(
        V,
        "suspension",
        "travel_m",
        Range(0.01, 0.5),
        "optional (0.12): each way from ride height",
    ),
    p(
        V,
        "suspension",
        "tire_vertical_stiffness_n_per_m",
        Range(1e4, 5e6),
        "optional (250 000)",
    ),
    p(
        V,
        "suspension",
        "tire_vertical_damping_ns_per_m",
        Range(0.0, 1e5),
        "optional (1500)",
    ),
    p(
        V,
        "flatness",
        "poles",
        List(1e-3, 100.0, "2"),
        "car, optional (`[2, 6]`): the `y₁` error pole and the double `y₂` pole, 1/s",
    ),
    p(
        V,
        "flatness",
        "disturbance_jerk_density",
        List(1e-9, 1e9, "2"),
        "car, optional (`[1, 1e4]`): observer noise on `f̈_a`, and on `f̈_b` per unit `(L_f m)² + I_z²`",
    ),
    p(
        V,
        "flatness",
        "unmatched_filter_s",
        Range(1e-3, 100.0),
        "car, optional (0.3): low-pass on the `ẏ₂`-level disturbance estimate that moves the `y₂` reference",
    ),
    p(
        V,
        "model",
        "form",
        Text("`affine` (the chapter's), `full`"),
        "design-model form",
    ),
    p(
        V,
        "model",
        "min_speed_mps",
        Range(0.01, 10.0),
        "slip angles hold `V_x` at least this",
    ),
    p(
        V,
        "model",
        "steering",
        Text("`input` (the chapter's; default), `servo`"),
        "car, ws4: `servo` makes the steering command and the servo's angle design states and the steering rate the input (the rate limit a box on it)",
    ),
    p(
        V,
        "model",
        "servo_time_constant_s",
        Range(1e-3, 1.0),
        "`steering = \"servo\"`, optional (the Rapier plant's servo, 0.03): the design's first-order servo lag",
    ),
    p(
        V,
        "model",
        "steer_rate_weight",
        Range(1e-12, 1e12),
        "`steering = \"servo\"`, optional (1): the steering rate's weight in `R`; the steer angle's `r_weights` entry moves to `Q` of the servo angle",
    ),
    p(
        V,
        "controller",
        "q_diag",
        List(0.0, 1e9, "one per design state"),
        "diagonal of `Q`",
    ),
    p(
        V,
        "controller",
        "r",
        Range(1e-9, 1e9),
        "input weight; `R = r·diag(r_weights)`",
    ),
    p(
        V,
        "controller",
        "r_weights",
        List(1e-12, 1e12, "one per input"),
        "per-input weights",
    ),
    p(
        V,
        "controller",
        "rho",
        Range(1e-3, 1e6),
        "attenuation level ρ",
    ),
    p(
        V,
        "controller",
        "tuning",
        Text("`fixed` (default), `scheduled`, `chapter`"),
        "which weights H∞ and LQR use: the ones above, `[[controller.schedule]]`'s at the estimated `V_x`, or the chapter's `Q = I`, `R = 0.01 I` (with `rho`)",
    ),
    p(
        V,
        "controller.schedule",
        "speed_mps",
        Range(0.0, 100.0),
        "forward speed of this point, increasing; weights interpolate geometrically between points and hold beyond the ends",
    ),
    p(
        V,
        "controller.schedule",
        "q_diag",
        List(0.0, 1e9, "one per design state"),
        "diagonal of `Q` at this speed",
    ),
    p(
        V,
        "controller.schedule",
        "r_weights",
        List(1e-12, 1e12, "one per input"),
        "per-input weights at this speed",
    ),
    p(
        V,
        "controller.schedule",
        "rho",
        Range(1e-3, 1e6),
        "optional (`[controller] rho`): ρ at this speed",
    ),
    p(
        V,
        "estimator",
        "process_noise_density",
        List(0.0, 1e6, "one per design state"),
        "diagonal of the continuous process-noise density, (state unit)²/s",
    ),
    p(
        V,
        "estimator",
        "initial_variance",
        List(1e-12, 1e6, "one per design state"),
        "diagonal of the initial covariance",
    ),
    p(
        V,
        "estimator",
        "servo_noise_density",
        Range(0.0, 1e6),
        "`steering = \"servo\"`, optional (1e-4): process-noise density of the servo angles, rad²/s",
    ),
    p(
        V,
        "estimator",
        "latency_compensation",
        Text("`true` (default) or `false`"),
        "apply a late reading at its instant of validity (else when it arrives)",
    ),
    p(
        V,
        "estimator",
        "gate_probability",
        Range(0.0, 1.0),
        "optional (0: none): innovation gate, the χ² probability a reading's NIS must stay under",
    ),
    p(
        V,
        "estimator",
        "theta",
        Range(0.0, 1e3),
        "H∞ filter θ (0: the EKF); a warning when above the filter's bound `1/λ_max(P₀)`",
    ),
    // World files.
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
    p(
        W,
        "sensors",
        "kind",
        Text("`velocity`, `heading`, `yaw_rate`, `gnss`, `hitch`, `imu`, `wheel_speed`"),
        "what it measures",
    ),
    p(
        W,
        "sensors",
        "rate_hz",
        Range(0.01, 10_000.0),
        "sample rate; `control_hz` a multiple of it",
    ),
    p(
        W,
        "sensors",
        "noise_std",
        Range(0.0, 100.0),
        "white noise per channel per sample (m/s, rad, rad/s or m; imu: the gyro's, rad/s; wheel_speed: rad/s)",
    ),
    p(
        W,
        "sensors",
        "bias",
        Range(-100.0, 100.0),
        "optional (0): constant bias",
    ),
    p(
        W,
        "sensors",
        "dropout_start_s",
        Range(0.0, MAX_DURATION_S),
        "optional: start of a window without readings",
    ),
    p(
        W,
        "sensors",
        "dropout_s",
        Range(0.0, MAX_DURATION_S),
        "optional (0): its length",
    ),
    p(
        W,
        "sensors",
        "latency_s",
        Range(0.0, 5.0),
        "optional (0): time from a reading's instant of validity to its delivery",
    ),
    p(
        W,
        "sensors",
        "latency_jitter_s",
        Range(0.0, 1.0),
        "optional (0): extra delay, uniform in `[0, latency_jitter_s]`",
    ),
    p(
        W,
        "sensors",
        "lever_arm_m",
        List(-20.0, 20.0, "3: forward, left, up"),
        "optional (0): where the antenna or IMU sits, from the reference point (car, 4WS: CoG; truck: tractor rear axle)",
    ),
    p(
        W,
        "sensors",
        "bias_std",
        Range(0.0, 100.0),
        "optional (0): a wandering bias per channel, first-order Gauss–Markov, stationary std (IMU: the gyro's, rad/s)",
    ),
    p(
        W,
        "sensors",
        "bias_time_s",
        Range(0.1, 1e6),
        "optional (300): its correlation time",
    ),
    p(
        W,
        "sensors",
        "outages",
        List(0.0, MAX_DURATION_S, "windows `[start_s, end_s]`"),
        "optional: windows without readings",
    ),
    p(
        W,
        "sensors",
        "outage_rate_per_min",
        Range(0.0, 60.0),
        "optional (0): seeded random outages starting per minute on average",
    ),
    p(
        W,
        "sensors",
        "outage_mean_s",
        Range(0.01, 600.0),
        "optional (5): their mean length (exponential)",
    ),
    p(
        W,
        "sensors",
        "outlier_probability",
        Range(0.0, 1.0),
        "optional (0): chance that a reading is a multipath outlier",
    ),
    p(
        W,
        "sensors",
        "outlier_m",
        Range(0.0, 1000.0),
        "optional (0): the outlier's offset, in a random direction",
    ),
    p(
        W,
        "sensors",
        "accel_noise_std",
        Range(0.0, 100.0),
        "imu, optional (0): white noise of each specific-force channel per sample, m/s²",
    ),
    p(
        W,
        "sensors",
        "accel_bias_std",
        Range(0.0, 10.0),
        "imu, optional (0): the accelerometers' wandering bias, m/s²",
    ),
    p(
        W,
        "sensors",
        "accel_bias_time_s",
        Range(0.1, 1e6),
        "imu, optional (300): its correlation time",
    ),
    p(
        W,
        "sensors",
        "filter_std",
        List(0.0, 100.0, "one per channel, or one for all"),
        "optional (the white noise): the standard deviation the estimator assumes, raised for what its model of the reading leaves out",
    ),
    p(
        W,
        "sensors",
        "gate_probability",
        Range(0.0, 1.0),
        "optional (the vehicle's `[estimator] gate_probability`): this sensor's innovation gate; 0: none",
    ),
    p(
        W,
        "sensors",
        "ticks_per_rev",
        Range(0.0, 1e6),
        "wheel_speed, optional (0: continuous): encoder ticks per revolution",
    ),
    p(
        W,
        "plant",
        "process_noise_scale",
        Range(0.0, 100.0),
        "optional (0), the design-model plant (`--plant model`) only: white process noise of this multiple of the filter's `process_noise_density` on its state (1: the noise the filter assumes, for a consistency check)",
    ),
    p(
        W,
        "plant",
        "fidelity",
        Text("`multibody` (default), `reduced`"),
        "the Rapier plant's fidelity: the multibody (every corner a body on a strut) or the reduced plant (one rigid chassis, ray-cast suspension; see the fidelity page); `--fidelity` overrides it",
    ),
    p(
        W,
        "estimator",
        "process_noise_density",
        List(0.0, 1e6, "one per design state"),
        "optional: replaces the vehicle's for this world's sensors (a gyro-aided heading and GNSS-fixed position need far less than the chapter's direct measurements)",
    ),
    p(
        W,
        "estimator",
        "initial_variance",
        List(1e-12, 1e6, "one per design state"),
        "optional: replaces the vehicle's",
    ),
    p(
        W,
        "estimator",
        "theta",
        Range(0.0, 1e3),
        "optional: replaces the vehicle's",
    ),
    p(
        W,
        "estimator",
        "latency_compensation",
        Text("`true` or `false`"),
        "optional: replaces the vehicle's",
    ),
    p(
        W,
        "estimator",
        "gate_probability",
        Range(0.0, 1.0),
        "optional: replaces the vehicle's",
    ),
    p(
        W,
        "mismatch",
        "iz_scale",
        Range(0.1, 10.0),
        "design model = file × scale (Tables 8.2/8.4: 1 + Δa)",
    ),
    p(W, "mismatch", "mass_scale", Range(0.1, 10.0), ""),
    p(W, "mismatch", "cf_scale", Range(0.1, 10.0), ""),
    p(W, "mismatch", "cr_scale", Range(0.1, 10.0), ""),
    p(
        W,
        "road",
        "opendrive",
        Text("path"),
        "road worlds (`[reference] path = \"road\"`): an OpenDRIVE `.xodr` map, relative to the directory holding `worlds/` (or absolute)",
    ),
    p(
        W,
        "road",
        "route",
        Text("list of { road = \"ID\", lane = N }"),
        "the lanes driven in order, each linked to the next by a road link or a junction connection (right-hand traffic: lanes < 0 along the road's s)",
    ),
    p(
        W,
        "road",
        "start_m",
        Range(0.0, 1e5),
        "optional (0): where on the route the run starts, m of arc length",
    ),
    p(
        W,
        "road",
        "lateral_accel_mps2",
        Range(0.1, 10.0),
        "optional (2): the speed profile's lateral-acceleration limit, v ≤ √(a_y/|κ|)",
    ),
    p(
        W,
        "road",
        "decel_mps2",
        Range(0.1, 10.0),
        "optional (2): braking into curves (accelerating out of them at `max_accel_mps2`)",
    ),
    p(
        W,
        "road",
        "shoulder_m",
        Range(0.0, 50.0),
        "optional (2): the Rapier surface's width beyond the outermost lanes, each side",
    ),
    p(
        W,
        "road.friction",
        "road",
        Text("road id"),
        "friction override (the last listed wins over the map's `<material>`)",
    ),
    p(
        W,
        "road.friction",
        "lane",
        Text("lane id"),
        "optional: one lane (absent: every lane of the road)",
    ),
    p(
        W,
        "road.friction",
        "friction_coefficient",
        Range(0.05, 2.0),
        "μ there",
    ),
    p(
        W,
        "ground",
        "roughness_amplitude_m",
        Range(0.0, 0.5),
        "Rapier terrain, optional (0): > 0 gives a heightfield of seeded bumps",
    ),
    p(
        W,
        "ground",
        "roughness_wavelength_m",
        Range(0.5, 1000.0),
        "optional (4): shortest bump wavelength (up to 4× that)",
    ),
    p(
        W,
        "ground",
        "size_m",
        Range(1.0, 5000.0),
        "optional (400): side of the rough square",
    ),
    p(
        W,
        "ground",
        "cell_m",
        Range(0.05, 50.0),
        "optional (0.5): heightfield cell; at most 4000 cells a side",
    ),
    p(
        W,
        "ground",
        "center_x_m",
        Range(-1e5, 1e5),
        "optional: centre of the rough square",
    ),
    p(W, "ground", "center_y_m", Range(-1e5, 1e5), ""),
    p(
        W,
        "ground.patches",
        "x_min_m",
        Range(-1e5, 1e5),
        "wet or icy area (the last listed wins)",
    ),
    p(
        W,
        "ground.patches",
        "x_max_m",
        Range(-1e5, 1e5),
        "> `x_min_m`",
    ),
    p(W, "ground.patches", "y_min_m", Range(-1e5, 1e5), ""),
    p(
        W,
        "ground.patches",
        "y_max_m",
        Range(-1e5, 1e5),
        "> `y_min_m`",
    ),
    p(
        W,
        "ground.patches",
        "friction_coefficient",
        Range(0.01, 2.0),
        "replaces the vehicle's μ there",
    ),
    p(
        W,
        "ground.patches",
        "cornering_scale",
        Range(0.01, 2.0),
        "optional (1): factor on every slip stiffness there",
    ),
    p(
        W,
        "actuators",
        "lag_s",
        Range(0.0, 2.0),
        "Rapier, optional: first-order lag on every input",
    ),
    p(
        W,
        "actuators",
        "delay_s",
        Range(0.0, 1.0),
        "Rapier, optional: transport delay (whole physics steps)",
    ),
    p(
        W,
        "disturbances",
        "kind",
        Text("`step`, `sine`, `ramp`, `noise`"),
        "unmodelled force on the Rapier chassis (`noise`: seeded, band-limited, std = `magnitude`)",
    ),
    p(
        W,
        "disturbances",
        "channel",
        Text("`fx`, `fy` (body frame, N), `mz` (N·m)"),
        "",
    ),
    p(
        W,
        "disturbances",
        "magnitude",
        Range(-1e6, 1e6),
        "level, amplitude, final value or standard deviation",
    ),
    p(
        W,
        "disturbances",
        "start_s",
        Range(0.0, MAX_DURATION_S),
        "optional (0)",
    ),
    p(
        W,
        "disturbances",
        "end_s",
        Range(0.0, MAX_DURATION_S),
        "optional (the end): > `start_s`",
    ),
    p(
        W,
        "disturbances",
        "period_s",
        Range(0.01, MAX_DURATION_S),
        "sine",
    ),
    p(
        W,
        "disturbances",
        "ramp_s",
        Range(0.01, MAX_DURATION_S),
        "ramp",
    ),
    p(
        W,
        "disturbances",
        "bandwidth_hz",
        Range(0.01, 1000.0),
        "noise",
    ),
    p(
        W,
        "events",
        "t_s",
        Range(0.0, MAX_DURATION_S),
        "Rapier plant change mid-run",
    ),
    p(
        W,
        "events",
        "payload_kg",
        Range(0.0, 20_000.0),
        "mass added at the chassis CoM (inertia in proportion)",
    ),
    p(
        W,
        "events",
        "cornering_scale",
        Range(0.05, 5.0),
        "every tire's slip stiffness from then",
    ),
    // Sweep files.
    p(S, "sweep", "name", Text("text"), "output name"),
    p(S, "sweep", "description", Text("text"), "optional"),
    p(
        S,
        "sweep",
        "seed",
        Text("integer ≥ 0"),
        "case seeds derive from it",
    ),
    p(
        S,
        "sweep",
        "worlds",
        Text("stems in `worlds/` or paths"),
        "at least one",
    ),
    p(
        S,
        "sweep",
        "controllers",
        Text("`hinf`, `hinf-literal`, `lqr`, `pure-pursuit`, `stanley`, `flatness`"),
        "at least one",
    ),
    p(
        S,
        "sweep",
        "estimators",
        Text("`hinf-kf`, `ekf`, `truth`"),
        "optional (the H∞ KF): each path controller runs with each; flatness keeps the DFKF",
    ),
    p(
        S,
        "sweep",
        "estimator_theta",
        Range(0.0, 1e3),
        "optional (the vehicle's): the H∞ KF's θ in every case (the EKF keeps 0)",
    ),
    p(
        S,
        "sweep",
        "vehicle",
        Text("a stem in `vehicles/` or a path"),
        "optional: every world runs on this vehicle (`car_mf`)",
    ),
    p(
        S,
        "sweep",
        "duration_s",
        Range(0.1, MAX_DURATION_S),
        "optional: every case's duration",
    ),
    p(
        S,
        "sweep",
        "fidelity",
        Text("`multibody`, `reduced`"),
        "optional (each world's): the Rapier plant's fidelity in every case; an axis on `fidelity` overrides it",
    ),
    p(
        S,
        "sweep",
        "mode",
        Text("`grid`, `one-at-a-time`"),
        "how axes combine",
    ),
    p(
        S,
        "sweep",
        "samples",
        Range(0.0, 1e6),
        "optional (0): Monte-Carlo samples (integer)",
    ),
    p(
        S,
        "sweep",
        "rmse_threshold_m",
        Range(1e-6, 1e3),
        "optional: a case breaks above this position RMSE",
    ),
    p(
        S,
        "sweep",
        "rmse_threshold_radps",
        Range(1e-6, 1e3),
        "optional: likewise, yaw-rate RMSE (velocity worlds)",
    ),
    p(
        S,
        "sweep",
        "break_on",
        Text("`position`, `cross_track`, `lane`"),
        "optional: which RMSE breaks a case (`lane`: any lane departure on a road world)",
    ),
    p(
        S,
        "axis",
        "parameter",
        Text("one of the sweep parameters"),
        "swept parameter",
    ),
    p(
        S,
        "axis",
        "values",
        List(
            f64::NEG_INFINITY,
            f64::INFINITY,
            "at least one, within the parameter's range",
        ),
        "its values",
    ),
    p(
        S,
        "random",
        "parameter",
        Text("one of the sweep parameters"),
        "drawn parameter",
    ),
    p(S, "random", "distribution", Text("`uniform`, `normal`"), ""),
    p(
        S,
        "random",
        "min",
        Range(f64::NEG_INFINITY, f64::INFINITY),
        "uniform: within the parameter's range",
    ),
    p(
        S,
        "random",
        "max",
        Range(f64::NEG_INFINITY, f64::INFINITY),
        "uniform: ≥ `min`",
    ),
    p(
        S,
        "random",
        "mean",
        Range(f64::NEG_INFINITY, f64::INFINITY),
        "normal: within the parameter's range (draws are clamped to it)",
    ),
    p(S, "random", "std", Range(0.0, 1e6), "normal"),
];

/// Strips `[n]` indices from a table or key path (`sensors[2]` → `sensors`).
fn strip_indices(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut depth = 0usize;
    for ch in s.chars() {
        match ch {
            '[' => depth += 1,
            ']' => depth = depth.saturating_sub(1),
            _ if depth == 0 => out.push(ch),
            _ => {}
        }
    }
    out
}

/// The registered key `table.key` (indices ignored), if any.
#[must_use]
pub fn lookup(table: &str, key: &str) -> Option<&'static Param> {
    let (t, k) = (strip_indices(table), strip_indices(key));
    PARAMS.iter().find(|p| p.table == t && p.key == k)
}

/// A number as the docs and error messages show it (`60000`, `1e-12`, `3.1416`).
#[must_use]
pub fn show(v: f64) -> String {
    if v.is_infinite() {
        return if v > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        };
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        return format!("{v:e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_owned()
}

/// The rule as text (`[50, 60000]`).
#[must_use]
pub fn rule_text(rule: &Rule) -> String {
    match rule {
        Rule::Range(lo, hi) => format!("[{}, {}]", show(*lo), show(*hi)),
        Rule::List(lo, hi, len) => {
            if lo.is_finite() || hi.is_finite() {
                format!("{len}; each in [{}, {}]", show(*lo), show(*hi))
            } else {
                (*len).to_owned()
            }
        }
        Rule::Text(t) => (*t).to_owned(),
    }
}

/// The Markdown table of a file kind's keys (docs/src/worlds-and-vehicles.md).
#[must_use]
pub fn markdown(file: FileKind) -> String {
    let mut out = String::from("| key | values | meaning |\n|---|---|---|\n");
    for p in PARAMS.iter().filter(|p| p.file == file) {
        let table = if [
            "sensors",
            "disturbances",
            "events",
            "axis",
            "random",
            "ground.patches",
            "road.friction",
        ]
        .contains(&p.table)
        {
            format!("[[{}]]", p.table)
        } else {
            format!("[{}]", p.table)
        };
        let rule = match p.rule {
            Rule::Range(lo, hi) if lo.is_infinite() && hi.is_infinite() => "number".to_owned(),
            r => rule_text(&r),
        };
        let _ = writeln!(out, "| `{table} {}` | {rule} | {} |", p.key, p.doc);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_is_registered_once_and_every_range_is_ordered() {
        let mut seen = std::collections::BTreeSet::new();
        for p in PARAMS {
            assert!(
                seen.insert((p.table, p.key, p.file as u8)),
                "{}.{} registered twice",
                p.table,
                p.key
            );
            if let Rule::Range(lo, hi) | Rule::List(lo, hi, _) = p.rule {
                assert!(lo <= hi, "{}.{}", p.table, p.key);
            }
        }
        assert!(lookup("sensors[3]", "rate_hz").is_some());
        assert!(lookup("flatness", "poles[1]").is_some());
        assert!(lookup("chassis", "no_such_key").is_none());
    }

    #[test]
    fn numbers_show_compactly() {
        assert_eq!(show(60_000.0), "60000");
        assert_eq!(show(0.35), "0.35");
        assert_eq!(show(1e-12), "1e-12");
        assert_eq!(show(2e6), "2e6");
        assert_eq!(show(-std::f64::consts::PI), "-3.1416");
    }
}
