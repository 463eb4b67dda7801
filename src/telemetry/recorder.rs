//! The recorder ([`RerunRecorder`]): an observer of the loop that samples poses during
//! the run and sends the states, inputs, diagnostics, trajectories and frames when it
//! ends (or in chunks, live).

use rerun::{RecordingStream, TimeColumn};

use super::layout;
use super::live::Live;
use super::readings::ReadingTraces;
use super::scene::wheel_names;
use super::sink::{Out, TelemetryError, rr};
use super::views::velocity_panels;

use nalgebra::DVector;

use crate::math::angle::wrap_pi;
use crate::plant::{BodyPose, Plant};
use crate::sim::setup::Scenario;
use crate::sim::{Arrived, Observer, Row, RunResult, Summary};

/// The velocity loop's state names (entity paths under `plots/state`).
pub(super) const VELOCITY_STATES: [&str; 3] = ["vx_mps", "vy_mps", "r_radps"];
use crate::spec::vehicle::VehicleKind;

#[allow(clippy::cast_possible_truncation)]
pub(super) fn f32s<const N: usize>(v: [f64; N]) -> [f32; N] {
    v.map(|x| x as f32)
}

/// Poses sampled during a run.
#[derive(Debug, Default)]
pub(super) struct Frames {
    pub(super) times: Vec<f64>,
    pub(super) chassis: Vec<Vec<BodyPose>>,
    pub(super) wheels: Vec<Vec<BodyPose>>,
    pub(super) forces: Vec<Vec<([f64; 3], [f64; 3])>>,
    pub(super) hitch: Vec<[f64; 3]>,
    pub(super) disturbance: Vec<([f64; 3], [f64; 3])>,
}

/// Records a run to rerun: an [`Observer`] during the run, [`Self::finish`] after it.
pub struct RerunRecorder {
    pub(super) rec: Out,
    /// Whether this recorder sends the layout (not when it is one run of a comparison).
    pub(super) sends_layout: bool,
    pub(super) every: usize,
    pub(super) seen: usize,
    pub(super) frames: Frames,
    pub(super) kind: VehicleKind,
    /// The vehicle's length (truck: with the trailer), m: the chase camera's scale.
    pub(super) length_m: f64,
    /// The chassis' first pose (the chase camera's start).
    pub(super) first_pose: Option<BodyPose>,
    /// The chassis' path at the sampled frames, world `X, Y`.
    pub(super) path: Vec<[f64; 2]>,
    /// Live streaming, when the sink is a viewer.
    pub(super) live: Option<Live>,
    /// In a comparison: the run's label and colour.
    pub(super) label: Option<(String, [u8; 3])>,
    /// The series already named (comparison).
    pub(super) named: std::cell::RefCell<std::collections::BTreeSet<String>>,
    /// The sensors' readings.
    pub(super) readings: ReadingTraces,
    /// A road world's track: paths are drawn on its surface.
    pub(super) road: Option<std::sync::Arc<crate::road::RoadTrack>>,
}

impl std::fmt::Debug for RerunRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RerunRecorder")
            .field("every", &self.every)
            .finish_non_exhaustive()
    }
}

impl RerunRecorder {
    /// The ground's height under a path point: a road world's surface at the route's
    /// nearest point (searched on from `hint`), else 0.
    pub(super) fn ground_z(&self, x: f64, y: f64, hint: &mut f64) -> f64 {
        self.road.as_ref().map_or(0.0, |t| {
            let at = t.route.locate(x, y, *hint);
            *hint = at.arc_m;
            t.surface_at(at.arc_m).0
        })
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
    pub(super) fn build(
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
            readings: ReadingTraces::default(),
            road: scenario.road.clone(),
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

    /// Whether the recording streams live to a viewer ([`Self::live`]).
    #[must_use]
    pub fn is_live(&self) -> bool {
        self.live.is_some()
    }

    /// Sends the whole run: series, sampled poses, trajectories, and the blueprint —
    /// the panels of the run's mode.
    ///
    /// # Errors
    /// [`TelemetryError::Rerun`].
    pub fn finish(self, result: &RunResult) -> Result<(), TelemetryError> {
        match result.summary {
            Summary::Path(_) => self.finish_path(result),
            Summary::Velocity(_) => self.finish_velocity(result),
        }
    }

    /// A path run's panels.
    #[allow(clippy::too_many_lines)]
    fn finish_path(mut self, result: &RunResult) -> Result<(), TelemetryError> {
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
                n if crate::sim::report::lane::COLUMNS.contains(&n) => format!("plots/lane/{n}"),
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

        // Paths (static: the whole run), 5 cm above the ground (a road's surface).
        let strip = |f: &dyn Fn(&Row) -> [f64; 2]| -> Vec<[f32; 3]> {
            let mut hint = 0.0;
            rows.iter()
                .map(|r| {
                    let p = f(r);
                    f32s([p[0], p[1], self.ground_z(p[0], p[1], &mut hint) + 0.05])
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

        self.readings.send(rec)?;
        self.send_frames()?;
        if self.sends_layout && !self.live.as_ref().is_some_and(|l| l.layout_sent) {
            self.blueprint(result)?;
        }
        rec.flush_blocking()?;
        Ok(())
    }

    /// Sends the states (truth, reference, estimate), the estimation errors and the
    /// inputs of `rows`.
    pub(super) fn send_state_series(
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

    /// Sends one scalar series on the `sim_time` timeline.
    pub(super) fn series(
        &self,
        path: String,
        times: &[f64],
        values: Vec<f64>,
    ) -> Result<(), TelemetryError> {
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
    pub(super) fn send_frames(&self) -> Result<(), TelemetryError> {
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

    /// A velocity run's panels (flatness + DFKF, §8.5): the velocities against their
    /// setpoints and measurements, the inputs, the lumped disturbances against their
    /// estimates, the chassis path from the sampled poses, and a blueprint.
    fn finish_velocity(mut self, result: &RunResult) -> Result<(), TelemetryError> {
        let live = self.live.is_some();
        if live {
            self.flush()?;
        }
        let rows = &result.rows;
        let times: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
        let col = |f: &dyn Fn(&Row) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
        let diagnostic = |name: &str| result.diagnostic_names.iter().position(|n| n == name);
        let f_hat = [diagnostic("f_a_est"), diagnostic("f_b_est")];
        let f_true =
            |k: usize, i: usize| result.disturbance_truth.get(k).map_or(f64::NAN, |f| f[i]);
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
                col(&|r| r.estimate[i]),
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
                (0..rows.len()).map(|k| f_true(k, i)).collect(),
            )?;
            self.series(
                format!("plots/disturbance/{name}/estimate"),
                &times,
                col(&|r| {
                    f_hat[i]
                        .and_then(|c| r.diagnostics.get(c).copied())
                        .unwrap_or(f64::NAN)
                }),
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

    fn readings(&mut self, arrived: &Arrived<'_>) {
        self.readings.record(arrived);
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
pub(super) fn to_f64(n: usize) -> f64 {
    n as f64
}
