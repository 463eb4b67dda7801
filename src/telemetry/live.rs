//! Live streaming to a viewer: what the recorder holds between two sends (the rows not
//! yet sent, the names of their columns, the reference path the layout frames at the
//! first step) and when a send is due. Pacing the run to the wall clock (`--realtime`)
//! is the loop's ([`crate::sim::closed_loop::Pace`]).

use nalgebra::DVector;

use super::layout::Node;
use super::views::{path_panels, velocity_panels};
use crate::sim::Row;

/// Live streaming: chunks of rows and frames sent while the run goes.
#[derive(Debug)]
pub(super) struct Live {
    /// Least wall time between two sends, s.
    every_s: f64,
    /// The last send.
    last: std::time::Instant,
    /// Rows not yet sent.
    rows: Vec<Row>,
    /// State names.
    states: Vec<String>,
    /// Input names.
    inputs: Vec<String>,
    /// The reference path (at most 2000 points), for the overview's framing.
    pub(super) reference_xy: Vec<[f64; 2]>,
    /// Whether the layout went out.
    pub(super) layout_sent: bool,
}

impl Live {
    /// Streaming that sends at most every `every_s` of wall time (0: every step).
    pub(super) fn new(every_s: f64) -> Self {
        Self {
            every_s,
            last: std::time::Instant::now(),
            rows: Vec::new(),
            states: Vec::new(),
            inputs: Vec::new(),
            reference_xy: Vec::new(),
            layout_sent: false,
        }
    }

    /// The run's state and input names and its reference (kept as at most 2000 points),
    /// at its start.
    pub(super) fn start(
        &mut self,
        states: &[&str],
        inputs: &[&str],
        reference: Option<&[DVector<f64>]>,
    ) {
        self.states = states.iter().map(|s| (*s).to_owned()).collect();
        self.inputs = inputs.iter().map(|s| (*s).to_owned()).collect();
        if let Some(x) = reference {
            let step = x.len().div_ceil(2000).max(1);
            self.reference_xy = x.iter().step_by(step).map(|v| [v[0], v[1]]).collect();
        }
    }

    /// Keeps a row of the loop until the next send.
    pub(super) fn push(&mut self, row: &Row) {
        self.rows.push(row.clone());
    }

    /// The rows not yet sent with the state and input names; the send is now.
    pub(super) fn take(&mut self) -> (Vec<Row>, Vec<String>, Vec<String>) {
        let rows = std::mem::take(&mut self.rows);
        let (states, inputs) = (self.states.clone(), self.inputs.clone());
        self.last = std::time::Instant::now();
        (rows, states, inputs)
    }

    /// Whether the next send is due (`every_s` of wall time since the last).
    pub(super) fn due(&self) -> bool {
        self.last.elapsed().as_secs_f64() >= self.every_s
    }

    /// The panels of the live layout: a velocity run's (no reference path, three
    /// states), else a path run's (see [`path_panels`]).
    pub(super) fn panels(
        &self,
        attitude: bool,
        lane: bool,
        sensors: &[(String, Vec<String>)],
    ) -> Node {
        if self.reference_xy.is_empty() && self.states.len() == 3 {
            velocity_panels()
        } else {
            path_panels(&self.states, attitude, lane, sensors)
        }
    }
}
