//! Telemetry: runs streamed to the rerun viewer, and static SVG figures of a run.
//!
//! Telemetry only observes: [`RerunRecorder`] implements [`Observer`], which sees each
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
//! plots/state/<state>/{truth,reference,estimate}
//! plots/input/<input>
//! plots/estimation_error/<state>
//! plots/lyapunov_v                    V = ½ eᵀPe
//! plots/hinf/{lhs,rhs}                the two sides of the H∞ inequality so far
//! plots/riccati/{solve_time_us,residual,failure}
//! ```

pub mod layout;
pub mod plots;

use std::path::PathBuf;

use rerun::{RecordingStream, TimeColumn};

use layout::{Eye, Node};

use nalgebra::DVector;

use crate::math::angle::wrap_pi;
use crate::plant::rapier::ground::Roughness;
use crate::plant::{BodyPose, Plant};
use crate::sim::scenario::Scenario;
use crate::sim::velocity::{VelocityResult, VelocityRow};
use crate::sim::{Observer, Row, RunResult};

/// The velocity loop's state names (entity paths under `plots/state`).
const VELOCITY_STATES: [&str; 3] = ["vx_mps", "vy_mps", "r_radps"];
use crate::spec::vehicle::VehicleKind;

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// An `.rrd` file.
    Save(PathBuf),
    /// A viewer started from the `rerun` binary on `PATH`.
    Spawn,
    /// A running viewer or server at this gRPC URL.
    Connect(String),
}

/// The default viewer address of `--rerun-connect`.
pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// Telemetry failures.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    /// No `rerun` binary to spawn.
    #[error(
        "--rerun-spawn: no `rerun` viewer on PATH; install one with `pip install rerun-sdk==0.36.3` (or use --rerun-save FILE.rrd)"
    )]
    NoViewer,
    /// The SDK refused (sink could not be opened, serialization).
    #[error("rerun: {0}")]
    Rerun(String),
    /// A figure could not be drawn or written.
    #[error("plot {file}: {message}")]
    Plot {
        /// The figure file.
        file: String,
        /// What went wrong.
        message: String,
    },
}

fn rr<E: std::fmt::Display>(e: E) -> TelemetryError {
    TelemetryError::Rerun(e.to_string())
}

/// Whether an executable named `name` is on `PATH`.
#[must_use]
pub fn on_path(name: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(name).is_file()))
}

/// Opens a recording named `name` on `sink`.
///
/// # Errors
/// [`TelemetryError`] when the sink cannot be opened.
pub fn open(sink: &Sink, name: &str) -> Result<RecordingStream, TelemetryError> {
    let builder = rerun::RecordingStreamBuilder::new("agvlab").recording_name(name);
    match sink {
        Sink::Save(path) => builder.save(path).map_err(rr),
        Sink::Spawn => {
            if !on_path("rerun") {
                return Err(TelemetryError::NoViewer);
            }
            let opts = rerun::SpawnOptions {
                extra_args: vec!["--bind".to_owned(), "127.0.0.1".to_owned()],
                ..rerun::SpawnOptions::default()
            };
            builder.spawn_opts(&opts).map_err(rr)
        }
        Sink::Connect(url) => builder.connect_grpc_opts(url.clone()).map_err(rr),
    }
}

/// Names of the wheels in corner order.
fn wheel_names(kind: VehicleKind) -> &'static [&'static str] {
    match kind {
        VehicleKind::TruckTrailer => &[
            "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr", "wheel_tl", "wheel_tr",
        ],
        VehicleKind::Car | VehicleKind::Ws4 => &["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"],
    }
}

#[allow(clippy::cast_possible_truncation)]
fn f32s<const N: usize>(v: [f64; N]) -> [f32; N] {
    v.map(|x| x as f32)
}

/// Poses sampled during a run.
#[derive(Debug, Default)]
struct Frames {
    times: Vec<f64>,
    chassis: Vec<Vec<BodyPose>>,
    wheels: Vec<Vec<BodyPose>>,
    forces: Vec<Vec<([f64; 3], [f64; 3])>>,
    hitch: Vec<[f64; 3]>,
    disturbance: Vec<([f64; 3], [f64; 3])>,
}

/// A recording stream whose run-specific entities live under a prefix (`runs/hinf/`
/// in a comparison; empty for one run). The scene shared by every run of a world (the
/// ground, its patches, the reference) is logged without it.
struct Out {
    rec: RecordingStream,
    prefix: String,
}

impl Out {
    /// `world/…` → `world/<prefix>…` (every run in the world's space), others
    /// `<prefix>…`.
    fn path(&self, path: &str) -> String {
        if self.prefix.is_empty() {
            return path.to_owned();
        }
        match path.strip_prefix("world/") {
            Some(rest) => format!("world/{}{rest}", self.prefix),
            None if path == "world" => format!("world/{}", self.prefix.trim_end_matches('/')),
            None => format!("{}{path}", self.prefix),
        }
    }

    fn log_static(
        &self,
        path: impl AsRef<str>,
        arch: &impl rerun::AsComponents,
    ) -> rerun::RecordingStreamResult<()> {
        self.rec.log_static(self.path(path.as_ref()), arch)
    }

    fn send_columns(
        &self,
        path: impl AsRef<str>,
        indexes: impl IntoIterator<Item = TimeColumn>,
        columns: impl IntoIterator<Item = rerun::SerializedComponentColumn>,
    ) -> rerun::RecordingStreamResult<()> {
        self.rec
            .send_columns(self.path(path.as_ref()), indexes, columns)
    }

    fn flush_blocking(&self) -> Result<(), TelemetryError> {
        self.rec.flush_blocking().map_err(rr)
    }
}

/// Records a run to rerun: an [`Observer`] during the run, [`Self::finish`] after it.
pub struct RerunRecorder {
    rec: Out,
    /// Whether this recorder sends the layout (not when it is one run of a comparison).
    sends_layout: bool,
    every: usize,
    seen: usize,
    frames: Frames,
    kind: VehicleKind,
    /// The vehicle's length (truck: with the trailer), m: the chase camera's scale.
    length_m: f64,
    /// The chassis' first pose (the chase camera's start).
    first_pose: Option<BodyPose>,
    /// The chassis' path at the sampled frames, world `X, Y`.
    path: Vec<[f64; 2]>,
    /// Live streaming, when the sink is a viewer.
    live: Option<Live>,
    /// In a comparison: the run's label and colour.
    label: Option<(String, [u8; 3])>,
    /// The series already named (comparison).
    named: std::cell::RefCell<std::collections::BTreeSet<String>>,
}

/// Live streaming: chunks of rows and frames sent while the run goes.
#[derive(Debug)]
struct Live {
    /// Least wall time between two sends, s.
    every_s: f64,
    /// The last send.
    last: std::time::Instant,
    /// Simulated seconds per wall second to pace the loop to (`--realtime`).
    realtime: Option<f64>,
    /// Wall clock at the first step (pacing).
    started: Option<std::time::Instant>,
    /// Rows not yet sent.
    rows: Vec<Row>,
    /// State names.
    states: Vec<String>,
    /// Input names.
    inputs: Vec<String>,
    /// The reference path (at most 2000 points), for the overview's framing.
    reference_xy: Vec<[f64; 2]>,
    /// Whether the layout went out.
    layout_sent: bool,
}

impl std::fmt::Debug for RerunRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RerunRecorder")
            .field("every", &self.every)
            .finish_non_exhaustive()
    }
}

/// Newtons to metres for the force arrows.
const FORCE_SCALE_M_PER_N: f64 = 1e-4;

impl RerunRecorder {
    /// A recorder on `rec` for `scenario`, sampling poses at `poses_hz` (at most the
    /// control rate). Logs the static scene and the vehicle's shapes at once.
    ///
    /// # Errors
    /// [`TelemetryError::Rerun`] when the SDK refuses a message.
    pub fn new(
        rec: RecordingStream,
        scenario: &Scenario,
        poses_hz: f64,
    ) -> Result<Self, TelemetryError> {
        Self::build(rec, scenario, poses_hz, true)
    }

    /// The recorder; the scene logged, and the vehicle's shapes if `with_shapes` (a
    /// comparison logs them once its prefix is set).
    fn build(
        rec: RecordingStream,
        scenario: &Scenario,
        poses_hz: f64,
        with_shapes: bool,
    ) -> Result<Self, TelemetryError> {
        let control_hz = scenario.world.rates.control_hz;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let every = if poses_hz > 0.0 {
            ((control_hz / poses_hz).round() as usize).max(1)
        } else {
            usize::MAX
        };
        let kind = scenario.vehicle.vehicle.kind;
        let ch = &scenario.vehicle.chassis;
        let length_m = ch.lf_m
            + ch.lr_m
            + 1.2
            + scenario
                .vehicle
                .trailer
                .as_ref()
                .map_or(0.0, |t| t.hitch_to_axle_m + 1.0);
        let me = Self {
            rec: Out {
                rec,
                prefix: String::new(),
            },
            sends_layout: true,
            every,
            seen: 0,
            frames: Frames::default(),
            kind,
            length_m,
            first_pose: None,
            path: Vec::new(),
            live: None,
            label: None,
            named: std::cell::RefCell::default(),
        };
        me.log_scene(scenario)?;
        if with_shapes {
            me.log_static(scenario)?;
        }
        Ok(me)
    }

    /// A recorder for one run of a comparison: its vehicle, trajectories and forces
    /// under `world/runs/<label>/`, its plots under `runs/<label>/plots/`, the shared scene as for one run, no layout (the
    /// comparison sends one for all runs), its series named by `label` and drawn in
    /// `colour`.
    ///
    /// # Errors
    /// [`TelemetryError::Rerun`] when the SDK refuses a message.
    pub fn in_comparison(
        rec: RecordingStream,
        scenario: &Scenario,
        poses_hz: f64,
        label: &str,
        colour: [u8; 3],
    ) -> Result<Self, TelemetryError> {
        let mut me = Self::build(rec, scenario, poses_hz, false)?;
        me.rec.prefix = format!("runs/{label}/");
        me.sends_layout = false;
        me.label = Some((label.to_owned(), colour));
        // The vehicle's shapes, under the prefix.
        me.log_static(scenario)?;
        Ok(me)
    }

    /// Streams the run while it goes (for a viewer): the layout at the first step, then
    /// the states, inputs, poses and tire forces every 0.1 s of wall time; the rest
    /// (diagnostics, trajectories) when it ends. `realtime`: pace the loop to this many
    /// simulated seconds per wall second. The run's numbers do not change: the
    /// recorder only observes.
    #[must_use]
    pub fn live(self, realtime: Option<f64>) -> Self {
        self.live_every(realtime, 0.1)
    }

    /// [`Self::live`], sending at most every `every_s` of wall time (0: every step).
    #[must_use]
    pub fn live_every(mut self, realtime: Option<f64>, every_s: f64) -> Self {
        self.live = Some(Live {
            every_s,
            last: std::time::Instant::now(),
            realtime: realtime.filter(|f| f.is_finite() && *f > 0.0),
            started: None,
            rows: Vec::new(),
            states: Vec::new(),
            inputs: Vec::new(),
            reference_xy: Vec::new(),
            layout_sent: false,
        });
        self
    }

    /// The scene every run of the world shares (not prefixed): the axes, the ground,
    /// its patches.
    fn log_scene(&self, scenario: &Scenario) -> Result<(), TelemetryError> {
        let rec = &self.rec.rec;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(rr)?;
        let g = &scenario.world.ground;
        match Roughness::new(g, scenario.run.seed) {
            Some(rough) => {
                // The heightfield as a mesh (at most 201 × 201 vertices).
                let n = 201usize;
                let step = g.size_m / to_f64(n - 1);
                let mut vertices = Vec::with_capacity(n * n);
                for i in 0..n {
                    for j in 0..n {
                        let x = g.center_x_m - 0.5 * g.size_m + to_f64(j) * step;
                        let y = g.center_y_m - 0.5 * g.size_m + to_f64(i) * step;
                        vertices.push(f32s([x, y, rough.height(x, y)]));
                    }
                }
                let mut triangles = Vec::with_capacity(2 * (n - 1) * (n - 1));
                #[allow(clippy::cast_possible_truncation)]
                for i in 0..n - 1 {
                    for j in 0..n - 1 {
                        let a = (i * n + j) as u32;
                        let b = a + 1;
                        let c = a + n as u32;
                        let d = c + 1;
                        triangles.push([a, b, d]);
                        triangles.push([a, d, c]);
                    }
                }
                rec.log_static(
                    "world/ground",
                    &rerun::Mesh3D::new(vertices)
                        .with_triangle_indices(triangles)
                        .with_albedo_factor(rerun::datatypes::Rgba32::from_rgb(120, 130, 110)),
                )
                .map_err(rr)?;
            }
            None => {
                rec.log_static(
                    "world/ground",
                    &rerun::Boxes3D::from_centers_and_half_sizes(
                        [f32s([g.center_x_m, g.center_y_m, -0.01])],
                        [[500.0, 500.0, 0.01]],
                    )
                    .with_colors([rerun::Color::from_rgb(120, 130, 110)]),
                )
                .map_err(rr)?;
            }
        }
        for (i, p) in g.patches.iter().enumerate() {
            rec.log_static(
                format!("world/ground/patch_{i}"),
                &rerun::Boxes3D::from_centers_and_half_sizes(
                    [f32s([
                        0.5 * (p.x_min_m + p.x_max_m),
                        0.5 * (p.y_min_m + p.y_max_m),
                        0.005,
                    ])],
                    [f32s([
                        0.5 * (p.x_max_m - p.x_min_m),
                        0.5 * (p.y_max_m - p.y_min_m),
                        0.005,
                    ])],
                )
                .with_colors([rerun::Color::from_unmultiplied_rgba(90, 150, 230, 120)])
                .with_labels([format!("μ = {}", p.friction_coefficient)]),
            )
            .map_err(rr)?;
        }
        Ok(())
    }

    /// The run's own bodies (prefixed in a comparison).
    fn log_static(&self, scenario: &Scenario) -> Result<(), TelemetryError> {
        let rec = &self.rec;
        // Body shapes (their poses come per frame).
        let v = &scenario.vehicle;
        let ch = &v.chassis;
        let len = ch.lf_m + ch.lr_m + 1.2;
        rec.log_static(
            "world/vehicle/chassis",
            &rerun::Boxes3D::from_half_sizes([f32s([0.5 * len, 0.5 * ch.track_m, 0.35])])
                .with_colors([rerun::Color::from_rgb(200, 60, 50)]),
        )
        .map_err(rr)?;
        // The chase camera's rig: invisible points around the chassis (it rides on the
        // chassis' transform). A tracking eye stands 1.5 bounding radii from what it
        // tracks, so the rig's radius, 2 L, puts the eye 3 L from the vehicle.
        let r = 2.0 * self.length_m;
        rec.log_static(
            "world/vehicle/chassis/camera_rig",
            &rerun::Points3D::new([
                f32s([r, 0.0, 0.0]),
                f32s([-r, 0.0, 0.0]),
                f32s([0.0, r, 0.0]),
                f32s([0.0, -r, 0.0]),
            ])
            .with_radii([0.001f32])
            .with_colors([rerun::Color::from_unmultiplied_rgba(0, 0, 0, 0)]),
        )
        .map_err(rr)?;
        if let Some(t) = &v.trailer {
            let l = t.hitch_to_axle_m + 1.0;
            rec.log_static(
                "world/vehicle/trailer",
                &rerun::Boxes3D::from_half_sizes([f32s([0.5 * l, 0.5 * ch.track_m, 0.35])])
                    .with_colors([rerun::Color::from_rgb(60, 90, 200)]),
            )
            .map_err(rr)?;
        }
        let r = v.wheels.radius_m;
        // Cylinders are along their Z; the wheel's spin axis is its Y: turn by 90° about X.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        for name in wheel_names(self.kind) {
            rec.log_static(
                format!("world/vehicle/{name}"),
                &rerun::Cylinders3D::from_lengths_and_radii([0.22f32], [f32s([r])[0]])
                    .with_quaternions([rerun::Quaternion::from_xyzw(f32s([s, 0.0, 0.0, s]))])
                    .with_colors([rerun::Color::from_rgb(30, 30, 30)]),
            )
            .map_err(rr)?;
        }
        Ok(())
    }

    /// Sends the whole run: series, sampled poses, trajectories, and the blueprint.
    ///
    /// # Errors
    /// [`TelemetryError::Rerun`].
    #[allow(clippy::too_many_lines)]
    pub fn finish(mut self, result: &RunResult) -> Result<(), TelemetryError> {
        let rows = &result.rows;
        let times: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
        if self.live.is_some() {
            // The states and inputs went out as the run went; the rest follows.
            self.flush()?;
        } else {
            self.send_state_series(rows, &result.state_names, &result.input_names)?;
        }
        let rec = &self.rec;
        let series = |path: String, values: Vec<f64>| self.series(path, &times, values);
        let col = |f: &dyn Fn(&Row) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
        series("plots/hinf/lhs".to_owned(), col(&|r| r.hinf_lhs))?;
        series("plots/hinf/rhs".to_owned(), col(&|r| r.hinf_rhs))?;
        // The controller's diagnostics: the H∞ family's at their documented paths,
        // anyone else's under plots/controller/.
        for (i, name) in result.diagnostic_names.iter().enumerate() {
            let path = match name.as_str() {
                "lyapunov_v" => "plots/lyapunov_v".to_owned(),
                "riccati_residual" => "plots/riccati/residual".to_owned(),
                "roll_rad" | "pitch_rad" | "wheels_lifted" => format!("plots/plant/{name}"),
                other => format!("plots/controller/{other}"),
            };
            let value = |r: &Row| r.diagnostics.get(i).copied().unwrap_or(f64::NAN);
            series(path, col(&value))?;
            if name == "riccati_residual" {
                series(
                    "plots/riccati/failure".to_owned(),
                    col(&|r| if value(r).is_nan() { 1.0 } else { 0.0 }),
                )?;
            }
        }
        // Solve times exist for the controllers that report them.
        if !result.solve_times_s.is_empty() {
            let solve_us: Vec<f64> = result
                .solve_times_s
                .iter()
                .map(|s| s * 1e6)
                .chain(std::iter::repeat(f64::NAN))
                .take(rows.len())
                .collect();
            series("plots/riccati/solve_time_us".to_owned(), solve_us)?;
        }

        // Paths (static: the whole run).
        let strip = |f: &dyn Fn(&Row) -> [f64; 2]| -> Vec<[f32; 3]> {
            rows.iter()
                .map(|r| {
                    let p = f(r);
                    f32s([p[0], p[1], 0.05])
                })
                .collect()
        };
        let paths: [(&str, Vec<[f32; 3]>, rerun::Color); 3] = [
            (
                "world/reference",
                strip(&|r| [r.reference[0], r.reference[1]]),
                rerun::Color::from_rgb(240, 200, 40),
            ),
            (
                "world/trajectory/truth",
                strip(&|r| [r.truth[0], r.truth[1]]),
                rerun::Color::from_rgb(220, 50, 50),
            ),
            (
                "world/trajectory/estimate",
                strip(&|r| [r.estimate[0], r.estimate[1]]),
                rerun::Color::from_rgb(60, 140, 240),
            ),
        ];
        for (path, points, color) in paths {
            rec.log_static(
                path,
                &rerun::LineStrips3D::new([points]).with_colors([color]),
            )
            .map_err(rr)?;
        }

        self.send_frames()?;
        if self.sends_layout && !self.live.as_ref().is_some_and(|l| l.layout_sent) {
            self.blueprint(result)?;
        }
        rec.flush_blocking()?;
        Ok(())
    }

    /// Sends the states (truth, reference, estimate), the estimation errors and the
    /// inputs of `rows`.
    fn send_state_series(
        &self,
        rows: &[Row],
        states: &[String],
        inputs: &[String],
    ) -> Result<(), TelemetryError> {
        let times: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
        let series = |path: String, values: Vec<f64>| self.series(path, &times, values);
        let col = |f: &dyn Fn(&Row) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
        for (i, name) in states.iter().enumerate() {
            series(format!("plots/state/{name}/truth"), col(&|r| r.truth[i]))?;
            series(
                format!("plots/state/{name}/reference"),
                col(&|r| r.reference[i]),
            )?;
            series(
                format!("plots/state/{name}/estimate"),
                col(&|r| r.estimate[i]),
            )?;
            // Angles are continuous in every series; their errors are wrapped.
            let angle = name.ends_with("_rad");
            series(
                format!("plots/estimation_error/{name}"),
                col(&|r| {
                    let e = r.estimate[i] - r.truth[i];
                    if angle { wrap_pi(e) } else { e }
                }),
            )?;
        }
        for (i, name) in inputs.iter().enumerate() {
            series(format!("plots/input/{name}"), col(&|r| r.input[i]))?;
        }
        Ok(())
    }

    /// Live: sends the rows and frames gathered since the last send, then forgets them.
    fn flush(&mut self) -> Result<(), TelemetryError> {
        let Some(live) = self.live.as_mut() else {
            return Ok(());
        };
        let rows = std::mem::take(&mut live.rows);
        let (states, inputs) = (live.states.clone(), live.inputs.clone());
        live.last = std::time::Instant::now();
        if !rows.is_empty() {
            self.send_state_series(&rows, &states, &inputs)?;
        }
        self.send_frames()?;
        self.frames = Frames::default();
        Ok(())
    }

    /// Live: the layout, once the first pose is known.
    fn send_live_layout(&mut self, attitude: bool) -> Result<(), TelemetryError> {
        let Some(live) = self.live.as_ref() else {
            return Ok(());
        };
        let panels = if live.reference_xy.is_empty() && live.states.len() == 3 {
            velocity_panels()
        } else {
            path_panels(&live.states, attitude)
        };
        let xy = live.reference_xy.clone();
        if !xy.is_empty() {
            // The path to come, at once (the end of the run logs it in full).
            self.rec
                .log_static(
                    "world/reference",
                    &rerun::LineStrips3D::new([xy
                        .iter()
                        .map(|p| f32s([p[0], p[1], 0.05]))
                        .collect::<Vec<_>>()])
                    .with_colors([rerun::Color::from_rgb(240, 200, 40)]),
                )
                .map_err(rr)?;
        }
        layout::send(&self.rec.rec, &self.layout(&xy, panels))?;
        if let Some(l) = self.live.as_mut() {
            l.layout_sent = true;
        }
        Ok(())
    }

    /// Sends one scalar series on the `sim_time` timeline.
    fn series(&self, path: String, times: &[f64], values: Vec<f64>) -> Result<(), TelemetryError> {
        // In a comparison the runs' lines are named and coloured by run.
        if let Some((label, [r, g, b])) = &self.label
            && (path.ends_with("/truth") || path.starts_with("plots/input/"))
            && self.named.borrow_mut().insert(path.clone())
        {
            self.rec
                .log_static(
                    &path,
                    &rerun::SeriesLines::new()
                        .with_names([label.as_str()])
                        .with_colors([rerun::Color::from_rgb(*r, *g, *b)]),
                )
                .map_err(rr)?;
        }
        self.rec
            .send_columns(
                path,
                [TimeColumn::new_duration_secs(
                    "sim_time",
                    times.iter().copied(),
                )],
                rerun::Scalars::new(values)
                    .columns_of_unit_batches()
                    .map_err(rr)?,
            )
            .map_err(rr)
    }

    /// Sends the sampled poses, tire forces, disturbance arrows and hitch.
    #[allow(clippy::too_many_lines)]
    fn send_frames(&self) -> Result<(), TelemetryError> {
        let rec = &self.rec;
        // Sampled poses as transform columns.
        let f = &self.frames;
        let ftime = || TimeColumn::new_duration_secs("sim_time", f.times.iter().copied());
        let transforms = |path: String, poses: Vec<BodyPose>| -> Result<(), TelemetryError> {
            let t = rerun::Transform3D::update_fields()
                .with_many_translation(poses.iter().map(|p| f32s(p.translation)))
                .with_many_quaternion(
                    poses
                        .iter()
                        .map(|p| rerun::Quaternion::from_xyzw(f32s(p.rotation))),
                );
            rec.send_columns(path, [ftime()], t.columns_of_unit_batches().map_err(rr)?)
                .map_err(rr)
        };
        let bodies = ["chassis", "trailer"];
        for (b, name) in bodies.iter().enumerate() {
            let poses: Vec<BodyPose> = f.chassis.iter().filter_map(|c| c.get(b).copied()).collect();
            if poses.len() == f.times.len() && !poses.is_empty() {
                transforms(format!("world/vehicle/{name}"), poses)?;
            }
        }
        for (w, name) in wheel_names(self.kind).iter().enumerate() {
            let poses: Vec<BodyPose> = f.wheels.iter().filter_map(|c| c.get(w).copied()).collect();
            if poses.len() == f.times.len() && !poses.is_empty() {
                transforms(format!("world/vehicle/{name}"), poses)?;
            }
        }
        if f.forces.iter().any(|v| !v.is_empty()) {
            let lengths: Vec<usize> = f.forces.iter().map(Vec::len).collect();
            let origins = f.forces.iter().flatten().map(|(o, _)| f32s(*o));
            let vectors = f
                .forces
                .iter()
                .flatten()
                .map(|(_, v)| f32s(v.map(|x| x * FORCE_SCALE_M_PER_N)));
            let arrows = rerun::Arrows3D::update_fields()
                .with_vectors(vectors)
                .with_origins(origins);
            rec.send_columns(
                "world/forces/tires",
                [ftime()],
                arrows.columns(lengths).map_err(rr)?,
            )
            .map_err(rr)?;
        }
        if !f.disturbance.is_empty() && f.disturbance.len() == f.times.len() {
            let arrows = rerun::Arrows3D::update_fields()
                .with_vectors(
                    f.disturbance
                        .iter()
                        .map(|(_, v)| f32s(v.map(|x| x * FORCE_SCALE_M_PER_N))),
                )
                .with_origins(f.disturbance.iter().map(|(o, _)| f32s(*o)))
                .with_colors([rerun::Color::from_rgb(230, 120, 20)].repeat(f.disturbance.len()));
            rec.send_columns(
                "world/forces/disturbance",
                [ftime()],
                arrows.columns_of_unit_batches().map_err(rr)?,
            )
            .map_err(rr)?;
        }
        if !f.hitch.is_empty() && f.hitch.len() == f.times.len() {
            let points = rerun::Points3D::update_fields()
                .with_positions(f.hitch.iter().map(|p| f32s(*p)))
                .with_radii([0.12f32].repeat(f.hitch.len()));
            rec.send_columns(
                "world/vehicle/hitch",
                [ftime()],
                points.columns_of_unit_batches().map_err(rr)?,
            )
            .map_err(rr)?;
        }
        Ok(())
    }

    /// Sends a velocity run (flatness + DFKF, §8.5): the velocities against their
    /// setpoints and measurements, the inputs, the lumped disturbances against their
    /// estimates, the chassis path from the sampled poses, and a blueprint.
    ///
    /// # Errors
    /// [`TelemetryError::Rerun`].
    pub fn finish_velocity(mut self, result: &VelocityResult) -> Result<(), TelemetryError> {
        let live = self.live.is_some();
        if live {
            self.flush()?;
        }
        let rows = &result.rows;
        let times: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
        let col = |f: &dyn Fn(&VelocityRow) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
        // Live, the loop's rows (velocities, their estimates, inputs) went out already.
        for (i, name) in VELOCITY_STATES.iter().enumerate().filter(|_| !live) {
            self.series(
                format!("plots/state/{name}/truth"),
                &times,
                col(&|r| r.truth[i]),
            )?;
            self.series(
                format!("plots/state/{name}/reference"),
                &times,
                col(&|r| r.reference[i]),
            )?;
            self.series(
                format!("plots/state/{name}/estimate"),
                &times,
                col(&|r| r.measured[i]),
            )?;
        }
        for (i, name) in crate::model::car::CarInput::NAMES
            .iter()
            .enumerate()
            .filter(|_| !live)
        {
            self.series(format!("plots/input/{name}"), &times, col(&|r| r.input[i]))?;
        }
        for (i, name) in ["f_a", "f_b"].iter().enumerate() {
            self.series(
                format!("plots/disturbance/{name}/truth"),
                &times,
                col(&|r| r.f_true[i]),
            )?;
            self.series(
                format!("plots/disturbance/{name}/estimate"),
                &times,
                col(&|r| r.f_hat[i]),
            )?;
        }
        let path: Vec<[f32; 3]> = self.path.iter().map(|p| f32s([p[0], p[1], 0.05])).collect();
        self.rec
            .log_static(
                "world/trajectory/truth",
                &rerun::LineStrips3D::new([path])
                    .with_colors([rerun::Color::from_rgb(220, 50, 50)]),
            )
            .map_err(rr)?;
        self.send_frames()?;
        if self.sends_layout && !self.live.as_ref().is_some_and(|l| l.layout_sent) {
            let xy = self.path.clone();
            layout::send(&self.rec.rec, &self.layout(&xy, velocity_panels()))?;
        }
        self.rec.flush_blocking()?;
        Ok(())
    }

    fn blueprint(&self, result: &RunResult) -> Result<(), TelemetryError> {
        let xy: Vec<[f64; 2]> = result
            .rows
            .iter()
            .flat_map(|r| [[r.truth[0], r.truth[1]], [r.reference[0], r.reference[1]]])
            .collect();
        let attitude = result.diagnostic_names.iter().any(|n| n == "roll_rad");
        let panels = path_panels(&result.state_names, attitude);
        layout::send(&self.rec.rec, &self.layout(&xy, panels))
    }

    /// The layout: a chase view that follows the chassis above a top-down overview of
    /// the run's extent `xy` (world points), beside `panels`.
    fn layout(&self, xy: &[[f64; 2]], panels: Node) -> Node {
        let first = self
            .first_pose
            .as_ref()
            .or_else(|| self.frames.chassis.first().and_then(|c| c.first()));
        let (chase, overview) = eyes(first, xy, self.length_m);
        Node::Horizontal(vec![
            Node::Vertical(
                vec![
                    Node::Spatial3D {
                        name: "follow".to_owned(),
                        origin: "world".to_owned(),
                        contents: Vec::new(),
                        eye: Some(chase),
                    },
                    Node::Spatial3D {
                        name: "overview".to_owned(),
                        origin: "world".to_owned(),
                        contents: Vec::new(),
                        eye: Some(overview),
                    },
                ],
                vec![3.0, 2.0],
            ),
            panels,
        ])
    }
}

/// Sends the layout of a comparison of the runs `labels` (recorded with
/// [`RerunRecorder::in_comparison`]; the runs' bodies under `world/runs/<label>/`, their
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
    let scene: Vec<String> = Vec::new();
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
        Node::Vertical(
            vec![
                Node::Spatial3D {
                    name: format!("follow {lead}"),
                    origin: "world".to_owned(),
                    contents: scene.clone(),
                    eye: Some(chase),
                },
                Node::Spatial3D {
                    name: "overview".to_owned(),
                    origin: "world".to_owned(),
                    contents: scene,
                    eye: Some(overview),
                },
            ],
            vec![3.0, 2.0],
        ),
        Node::Tabs(vec![
            Node::Grid("states".to_owned(), state_plots),
            Node::Grid("inputs".to_owned(), input_plots),
        ]),
    ]);
    layout::send(rec, &root)
}

/// The panels of a path run: states, inputs, estimator, controller, and the plant's
/// attitude when it reports one (`attitude`: the Rapier plant).
fn path_panels(states: &[String], attitude: bool) -> Node {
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
fn velocity_panels() -> Node {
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

impl RerunRecorder {
    /// Live: the layout at the first step, pacing, and a send every `every_s` of wall
    /// time. Errors of a live viewer (gone away) end the streaming, never the run.
    fn live_step(&mut self, t_s: f64, plant: &dyn Plant, k: usize) {
        if k == 0 {
            self.first_pose = plant.visual().chassis.first().copied();
            let attitude = plant.diagnostic_names().iter().any(|n| n == "roll_rad");
            if self.send_live_layout(attitude).is_err() {
                self.live = None;
                return;
            }
        }
        let Some(live) = self.live.as_mut() else {
            return;
        };
        if let Some(factor) = live.realtime {
            let started = *live.started.get_or_insert_with(std::time::Instant::now);
            let due = std::time::Duration::from_secs_f64(t_s / factor);
            if let Some(wait) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        if live.last.elapsed().as_secs_f64() >= live.every_s && self.flush().is_err() {
            self.live = None;
        }
    }
}

/// The chase eye (behind and above the chassis at its first pose, `3 L` back, `1.2 L`
/// up, tracking the chassis' camera rig, whose bounding radius sets the distance) and the overview eye (above the centre of `xy`,
/// far enough to frame it with a 15 % margin and tilted 20° so the up axis stays `+Z`).
fn eyes(first: Option<&BodyPose>, xy: &[[f64; 2]], length_m: f64) -> (Eye, Eye) {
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

impl Observer for RerunRecorder {
    fn start(&mut self, states: &[&str], inputs: &[&str], reference: Option<&[DVector<f64>]>) {
        if let Some(live) = self.live.as_mut() {
            live.states = states.iter().map(|s| (*s).to_owned()).collect();
            live.inputs = inputs.iter().map(|s| (*s).to_owned()).collect();
            if let Some(x) = reference {
                let step = x.len().div_ceil(2000).max(1);
                live.reference_xy = x.iter().step_by(step).map(|v| [v[0], v[1]]).collect();
            }
        }
    }

    fn row(&mut self, row: &Row) {
        if let Some(live) = self.live.as_mut() {
            live.rows.push(row.clone());
        }
    }

    fn step(&mut self, t_s: f64, plant: &dyn Plant) {
        let k = self.seen;
        self.seen += 1;
        if !k.is_multiple_of(self.every) {
            if self.live.is_some() {
                self.live_step(t_s, plant, k);
            }
            return;
        }
        let v = plant.visual();
        if let Some(c) = v.chassis.first() {
            self.path.push([c.translation[0], c.translation[1]]);
        }
        self.frames.times.push(t_s);
        self.frames.chassis.push(v.chassis);
        self.frames.wheels.push(v.wheels);
        self.frames.forces.push(v.tire_forces);
        if let Some(h) = v.hitch {
            self.frames.hitch.push(h);
        }
        if let Some(d) = v.disturbance {
            self.frames.disturbance.push(d);
        }
        if self.live.is_some() {
            self.live_step(t_s, plant, k);
        }
    }
}

#[allow(clippy::cast_precision_loss)]
fn to_f64(n: usize) -> f64 {
    n as f64
}
