//! Live streaming to a viewer: chunks of rows and frames sent while the run goes, the
//! layout at the first pose, and pacing to the wall clock (`--realtime`).

use super::layout;
use super::recorder::{Frames, RerunRecorder, f32s};
use super::sink::{TelemetryError, rr};
use super::views::{path_panels, velocity_panels};
use crate::plant::Plant;
use crate::sim::Row;

/// Live streaming: chunks of rows and frames sent while the run goes.
#[derive(Debug)]
pub(super) struct Live {
    /// Least wall time between two sends, s.
    pub(super) every_s: f64,
    /// The last send.
    pub(super) last: std::time::Instant,
    /// Simulated seconds per wall second to pace the loop to (`--realtime`).
    pub(super) realtime: Option<f64>,
    /// Wall clock at the first step (pacing).
    pub(super) started: Option<std::time::Instant>,
    /// Rows not yet sent.
    pub(super) rows: Vec<Row>,
    /// State names.
    pub(super) states: Vec<String>,
    /// Input names.
    pub(super) inputs: Vec<String>,
    /// The reference path (at most 2000 points), for the overview's framing.
    pub(super) reference_xy: Vec<[f64; 2]>,
    /// Whether the layout went out.
    pub(super) layout_sent: bool,
}

impl RerunRecorder {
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

    /// Live: sends the rows and frames gathered since the last send, then forgets them.
    pub(super) fn flush(&mut self) -> Result<(), TelemetryError> {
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
    pub(super) fn send_live_layout(&mut self, attitude: bool) -> Result<(), TelemetryError> {
        let Some(live) = self.live.as_ref() else {
            return Ok(());
        };
        let panels = if live.reference_xy.is_empty() && live.states.len() == 3 {
            velocity_panels()
        } else {
            path_panels(
                &live.states,
                attitude,
                self.road.is_some(),
                &self.readings.sensors(),
            )
        };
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
}

impl RerunRecorder {
    /// Live: the layout at the first step, pacing, and a send every `every_s` of wall
    /// time. Errors of a live viewer (gone away) end the streaming, never the run.
    pub(super) fn live_step(&mut self, t_s: f64, plant: &dyn Plant, k: usize) {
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
