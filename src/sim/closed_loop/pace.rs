//! Pacing a run to the wall clock ([`Pace`]): after each control step the loop waits
//! until the wall clock has caught up with `t / realtime` since the first step, so a
//! viewer or a program beside the run sees it at `realtime` simulated seconds per wall
//! second. A run that is slower than that is not slowed further; the run's numbers do
//! not change.

use std::time::{Duration, Instant};

use crate::plant::Plant;
use crate::sim::report::observer::Observer;

/// An observer that paces the loop to `realtime` simulated seconds per wall second.
#[derive(Debug, Clone)]
pub struct Pace {
    realtime: f64,
    started: Option<Instant>,
}

impl Pace {
    /// Pacing at `realtime` simulated seconds per wall second (`None` for a factor that
    /// is not a positive number).
    #[must_use]
    pub fn new(realtime: f64) -> Option<Self> {
        (realtime.is_finite() && realtime > 0.0).then_some(Self {
            realtime,
            started: None,
        })
    }
}

impl Observer for Pace {
    fn step(&mut self, t_s: f64, _plant: &dyn Plant) {
        let started = *self.started.get_or_insert_with(Instant::now);
        let due = Duration::from_secs_f64(t_s.max(0.0) / self.realtime);
        if let Some(wait) = due.checked_sub(started.elapsed()) {
            std::thread::sleep(wait);
        }
    }
}
