//! The telemetry tap: an [`Observer`] sees each control step's row, the readings the
//! estimator was handed and the plant, and cannot change any (the rerun recorder is
//! one).

use nalgebra::DVector;

use super::rows::Row;
use crate::estimate::fusion::Verdict;
use crate::plant::Plant;
use crate::sensors::Reading;

/// The readings that arrived at one control instant, as the recorders see them.
#[derive(Debug, Clone, Copy)]
pub struct Arrived<'a> {
    /// The sensors' names by index (`sensors[0]:gnss`).
    pub names: &'a [String],
    /// The readings, each with its instants of validity and arrival.
    pub readings: &'a [Reading],
    /// What the estimator did with each, in the same order (empty: it does not say).
    pub verdicts: &'a [Verdict],
}

/// A read-only observer of the loop (telemetry): it sees each control step's row and
/// the plant, and cannot change either.
pub trait Observer {
    /// Called once before the first step with the design model's state and input names
    /// and the reference states per control step (their first two coordinates are the
    /// path's `X, Y`), when the run tracks a position.
    fn start(&mut self, _states: &[&str], _inputs: &[&str], _reference: Option<&[DVector<f64>]>) {}

    /// Called once per control step with the step's row, just before [`Self::step`].
    fn row(&mut self, _row: &Row) {}

    /// Called once per control step with the readings that arrived at its instant
    /// (after [`Self::row`]).
    fn readings(&mut self, _arrived: &Arrived<'_>) {}

    /// Called once per control step at time `t_s`, after the step's row is recorded
    /// and before the plant advances.
    fn step(&mut self, t_s: f64, plant: &dyn Plant);
}

/// The observer that observes nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn step(&mut self, _t_s: f64, _plant: &dyn Plant) {}
}

/// Several observers watching one run, each called in turn (in the order given).
pub struct Observers<'a>(pub Vec<&'a mut dyn Observer>);

impl Observer for Observers<'_> {
    fn start(&mut self, states: &[&str], inputs: &[&str], reference: Option<&[DVector<f64>]>) {
        for o in &mut self.0 {
            o.start(states, inputs, reference);
        }
    }

    fn row(&mut self, row: &Row) {
        for o in &mut self.0 {
            o.row(row);
        }
    }

    fn readings(&mut self, arrived: &Arrived<'_>) {
        for o in &mut self.0 {
            o.readings(arrived);
        }
    }

    fn step(&mut self, t_s: f64, plant: &dyn Plant) {
        for o in &mut self.0 {
            o.step(t_s, plant);
        }
    }
}
