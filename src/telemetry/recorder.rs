//! The recorder ([`RerunRecorder`]): an observer of the loop that samples poses during
//! the run and sends the states, inputs, diagnostics, trajectories and frames when it
//! ends (or in chunks, live).

use rerun::{RecordingStream, TimeColumn};

use nalgebra::DVector;

use super::convert::f32s;
use super::frames::Frames;
use super::layout::{self, Node};
use super::live::Live;
use super::readings::ReadingTraces;
use super::scene;
use super::sink::{Out, TelemetryError, rr};
use super::views::{self, VELOCITY_STATES, velocity_panels};
use crate::files::vehicle::VehicleKind;
use crate::math::angle::wrap_pi;
use crate::plant::{BodyPose, Plant};
use crate::sim::setup::Scenario;
use crate::sim::{Arrived, Observer, Row, RunResult, Summary};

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
    /// The sensors' readings.
    readings: ReadingTraces,
    /// A road world's track: paths are drawn on its surface.
    road: Option<std::sync::Arc<crate::road::RoadTrack>>,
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
    fn ground_z(&self, x: f64, y: f64, hint: &mut f64) -> f64 {
        self.road.as_ref().map_or(0.0, |t| {
            let at = t.route.locate(x, y, *hint);
            *hint = at.arc_m;
            t.surface_at(at.arc_m).0
        })
    }
}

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
            readings: ReadingTraces::default(),
            road: scenario.road.clone(),
        };
        scene::log_scene(&me.rec.rec, scenario)?;
        if with_shapes {
            scene::log_vehicle(&me.rec, scenario, me.length_m)?;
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
        scene::log_vehicle(&me.rec, scenario, me.length_m)?;
        Ok(me)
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
        self.frames.send(rec, self.kind)?;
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
        self.frames.send(&self.rec, self.kind)?;
        if self.sends_layout && !self.live.as_ref().is_some_and(|l| l.layout_sent) {
            let xy = self.path.clone();
            layout::send(&self.rec.rec, &self.layout(&xy, velocity_panels()))?;
        }
        self.rec.flush_blocking()?;
        Ok(())
    }
}

impl RerunRecorder {
    /// Streams the run while it goes (for a viewer): the layout at the first step, then
    /// the states, inputs, poses and tire forces every 0.1 s of wall time; the rest
    /// (diagnostics, trajectories) when it ends. The run's numbers do not change: the
    /// recorder only observes. (Pacing the run to the wall clock for a viewer is the
    /// loop's: [`crate::sim::Run::paced`], [`crate::sim::closed_loop::Pace`].)
    #[must_use]
    pub fn live(self) -> Self {
        self.live_every(0.1)
    }

    /// [`Self::live`], sending at most every `every_s` of wall time (0: every step).
    #[must_use]
    pub fn live_every(mut self, every_s: f64) -> Self {
        self.live = Some(Live::new(every_s));
        self
    }

    /// Live: sends the rows and frames gathered since the last send, then forgets them.
    fn flush(&mut self) -> Result<(), TelemetryError> {
        let Some(live) = self.live.as_mut() else {
            return Ok(());
        };
        let (rows, states, inputs) = live.take();
        if !rows.is_empty() {
            self.send_state_series(&rows, &states, &inputs)?;
        }
        self.frames.send(&self.rec, self.kind)?;
        self.frames = Frames::default();
        Ok(())
    }

    /// Live: the layout, once the first pose is known.
    fn send_live_layout(&mut self, attitude: bool) -> Result<(), TelemetryError> {
        let Some(live) = self.live.as_ref() else {
            return Ok(());
        };
        let panels = live.panels(attitude, self.road.is_some(), &self.readings.sensors());
        let xy = live.reference_xy.clone();
        if !xy.is_empty() {
            // The path to come, at once (the end of the run logs it in full).
            self.rec
                .log_static(
                    "world/reference",
                    &rerun::LineStrips3D::new([{
                        let mut hint = 0.0;
                        xy.iter()
                            .map(|p| {
                                f32s([p[0], p[1], self.ground_z(p[0], p[1], &mut hint) + 0.05])
                            })
                            .collect::<Vec<_>>()
                    }])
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

    /// Live: the layout at the first step, and a send when one is due. Errors of a
    /// live viewer (gone away) end the streaming, never the run.
    fn live_step(&mut self, plant: &dyn Plant, k: usize) {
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
        if live.due() && self.flush().is_err() {
            self.live = None;
        }
    }

    /// A path run's layout: its extent and panels beside the cameras.
    fn blueprint(&self, result: &RunResult) -> Result<(), TelemetryError> {
        let (xy, panels) = views::path_run_panels(result, &self.readings.sensors());
        layout::send(&self.rec.rec, &self.layout(&xy, panels))
    }

    /// The layout: the chase view from the chassis' first pose (live: its pose at the
    /// first step; else the first sampled one) above the overview of `xy`, beside
    /// `panels`.
    fn layout(&self, xy: &[[f64; 2]], panels: Node) -> Node {
        let first = self
            .first_pose
            .as_ref()
            .or_else(|| self.frames.first_chassis());
        views::run_layout(first, self.length_m, xy, panels)
    }
}

impl Observer for RerunRecorder {
    fn start(&mut self, states: &[&str], inputs: &[&str], reference: Option<&[DVector<f64>]>) {
        if let Some(live) = self.live.as_mut() {
            live.start(states, inputs, reference);
        }
    }

    fn row(&mut self, row: &Row) {
        if let Some(live) = self.live.as_mut() {
            live.push(row);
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
                self.live_step(plant, k);
            }
            return;
        }
        let v = plant.visual();
        if let Some(c) = v.chassis.first() {
            self.path.push([c.translation[0], c.translation[1]]);
        }
        self.frames.push(t_s, v);
        if self.live.is_some() {
            self.live_step(plant, k);
        }
    }
}
