//! The loop's failure checks (`Judge`): divergence, stuck, estimator consistency,
//! Riccati feasibility. The physical ones end the run; the algorithmic ones classify a
//! run that otherwise completes (a physical failure that follows is the outcome then).

use std::collections::VecDeque;

use nalgebra::DVector;

use super::outcome::{DIVERGED_M, NEES_LIMIT, Outcome};
use super::record::StepRecord;

/// Window of the stuck check, s.
const STUCK_WINDOW_S: f64 = 3.0;
/// Window of the Riccati-infeasibility and estimator-consistency checks, s.
const FAILURE_WINDOW_S: f64 = 1.0;

/// Progress of truth and reference over a sliding window of control steps.
struct StuckDetector {
    window: usize,
    history: VecDeque<([f64; 2], [f64; 2])>,
}

impl StuckDetector {
    fn new(window: usize) -> Self {
        Self {
            window: window.max(1),
            history: VecDeque::new(),
        }
    }

    /// Records positions (design states 0 and 1); the distance moved when stuck.
    fn update(&mut self, truth: &DVector<f64>, reference: &DVector<f64>) -> Option<f64> {
        self.history
            .push_back(([truth[0], truth[1]], [reference[0], reference[1]]));
        if self.history.len() <= self.window {
            return None;
        }
        let (t0, r0) = self.history.pop_front()?;
        let (t1, r1) = *self.history.back()?;
        let moved = (t1[0] - t0[0]).hypot(t1[1] - t0[1]);
        let wanted = (r1[0] - r0[0]).hypot(r1[1] - r0[1]);
        (wanted >= 3.0 && moved < 0.1 * wanted).then_some(moved)
    }
}

/// Mean over a sliding window of the last `n` values (`None` until it is full).
struct WindowMean {
    values: VecDeque<f64>,
    n: usize,
}

impl WindowMean {
    fn new(n: usize) -> Self {
        Self {
            values: VecDeque::with_capacity(n + 1),
            n,
        }
    }

    fn push(&mut self, v: f64) -> Option<f64> {
        let v = if v.is_finite() { v } else { f64::MAX / 1e3 };
        self.values.push_back(v);
        if self.values.len() > self.n {
            self.values.pop_front();
        }
        #[allow(clippy::cast_precision_loss)]
        (self.values.len() == self.n).then(|| self.values.iter().sum::<f64>() / self.n as f64)
    }
}

/// The loop's failure checks: stuck, estimator consistency, Riccati feasibility. The
/// algorithmic ones do not stop the run (a physical failure may follow, and is the
/// outcome then); they classify a run that otherwise completes.
pub(crate) struct Judge {
    /// Whether design states 0 and 1 are a position (the divergence and stuck
    /// checks; not the velocity loop's).
    positions: bool,
    progress: StuckDetector,
    window: usize,
    nees: WindowMean,
    solve_failing: usize,
    infeasible: Option<Outcome>,
    inconsistent: Option<Outcome>,
    nx: usize,
}

impl Judge {
    pub(crate) fn new(dt: f64, nx: usize, positions: bool) -> Self {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let window = ((FAILURE_WINDOW_S / dt).round() as usize).max(1);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let stuck = StuckDetector::new((STUCK_WINDOW_S / dt).round() as usize);
        Self {
            positions,
            progress: stuck,
            window,
            nees: WindowMean::new(window),
            solve_failing: 0,
            infeasible: None,
            inconsistent: None,
            nx,
        }
    }

    /// Tracking error `e` beyond [`DIVERGED_M`]: the loop has lost the vehicle.
    pub(crate) fn lost(&self, t: f64, e: &DVector<f64>) -> Option<Outcome> {
        let error_m = e[0].hypot(e[1]);
        (self.positions && error_m > DIVERGED_M).then_some(Outcome::Diverged { t_s: t, error_m })
    }

    /// Progress of the truth and the reference over the last 3 s: `stuck`.
    pub(crate) fn stuck(
        &mut self,
        t: f64,
        truth: &DVector<f64>,
        reference: &DVector<f64>,
    ) -> Option<Outcome> {
        if !self.positions {
            return None;
        }
        self.progress
            .update(truth, reference)
            .map(|moved_m| Outcome::Stuck { t_s: t, moved_m })
    }

    /// The estimation error's NEES `eᵀP⁻¹e` at this step (`None`: the estimator has no
    /// covariance; infinite when `P` is not positive definite): the mean over 1 s.
    pub(crate) fn estimate(&mut self, t: f64, nees: Option<f64>) {
        let Some(nees) = nees else {
            return;
        };
        if let Some(mean) = self.nees.push(nees) {
            #[allow(clippy::cast_precision_loss)]
            if mean > NEES_LIMIT * self.nx as f64 && self.inconsistent.is_none() {
                self.inconsistent = Some(Outcome::EstimatorInconsistent {
                    t_s: t,
                    mean_nees: mean,
                });
            }
        }
    }

    /// A controller step: a second of failed solves is `riccati_infeasible`.
    pub(crate) fn control(&mut self, step: &StepRecord<'_>) {
        let (t, cmd) = (step.t_s, step.command);
        if cmd.solve_time_s.is_none() {
            return;
        }
        self.solve_failing = if cmd.solve_failed {
            self.solve_failing + 1
        } else {
            0
        };
        if self.solve_failing >= self.window && self.infeasible.is_none() {
            self.infeasible = Some(Outcome::RiccatiInfeasible { t_s: t });
        }
    }

    /// The outcome of a run that ended as `outcome`.
    pub(crate) fn verdict(&self, outcome: Outcome) -> Outcome {
        match (&outcome, &self.infeasible, &self.inconsistent) {
            (Outcome::Completed, Some(o), _) | (Outcome::Completed, None, Some(o)) => o.clone(),
            _ => outcome,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stuck_means_little_progress_while_the_reference_moves() {
        let v = |x: f64| DVector::from_column_slice(&[x, 0.0, 0.0, 0.0]);
        // Reference at 2 m/s, vehicle at 0.1 m/s: stuck once the 3 s window is full.
        let mut d = StuckDetector::new(300);
        let mut hit = None;
        for k in 0..400 {
            let t = f64::from(k) * 0.01;
            if let Some(m) = d.update(&v(0.1 * t), &v(2.0 * t)) {
                hit = Some((k, m));
                break;
            }
        }
        let (k, moved) = hit.expect("stuck");
        assert_eq!(k, 300);
        assert!((moved - 0.3).abs() < 1e-9, "{moved}");
        // Following the reference, or a reference standing still: never stuck.
        let mut d = StuckDetector::new(300);
        assert!((0..1000).all(|k| {
            let t = f64::from(k) * 0.01;
            d.update(&v(1.9 * t), &v(2.0 * t)).is_none()
        }));
        let mut d = StuckDetector::new(300);
        assert!((0..1000).all(|_| d.update(&v(0.0), &v(1.0)).is_none()));
    }
}
