//! Fusion in time order: the H∞ Kalman filter (and the EKF, its θ = 0 case) as a loop
//! block that applies each reading at the instant it is valid for, gates outliers by
//! their innovation, and keeps the consistency figures.
//!
//! **Delayed readings, exactly.** The block keeps a bounded history: for each recent
//! control instant the prior `(x̂⁻, P⁻)`, the readings applied there, and the input
//! applied over the period after it. A reading that arrives late is inserted at its
//! instant of validity; the filter is rewound to that instant's prior, and every
//! instant from there to now is redone — its readings re-applied in their order, the
//! prediction redone with the input that was applied. The result is what the filter
//! would have computed had the reading arrived on time (the same arithmetic, in time
//! order), at a cost of one prediction and the readings' updates per instant redone. A
//! reading older than the history (`history_s`) is dropped and counted as late.
//! With compensation off, a late reading is applied when it arrives, as if current.
//!
//! **The gate.** Each reading's normalized innovation squared `NIS = νᵀ S⁻¹ ν`,
//! `S = C P⁻ Cᵀ + R`, is compared with the χ² quantile of its sensor's gate probability
//! (`ny` degrees of freedom); above it the reading is rejected and counted. The NIS of
//! every reading (rejected or not) is averaged per sensor: on a consistent filter its
//! mean is `ny`.

use std::collections::VecDeque;

use nalgebra::{DMatrix, DVector};

use super::hinf_kf::HinfKalmanFilter;
use super::{Estimator, Measurement, MeasurementModel};
use crate::math::angle::wrap_components;
use crate::math::chi2;
use crate::model::DynamicModel;

/// How the block fuses.
#[derive(Debug, Clone, PartialEq)]
pub struct FusionConfig {
    /// Apply a late reading at its instant of validity (else when it arrives).
    pub latency_compensation: bool,
    /// How far back readings can be re-applied, s (0: no history is kept).
    pub history_s: f64,
    /// The gate probability per sensor name (`sensors[2]:gnss`); absent or 0: no
    /// gate.
    pub gates: Vec<(String, f64)>,
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            latency_compensation: true,
            history_s: 0.0,
            gates: Vec::new(),
        }
    }
}

/// What one sensor's readings did in the filter.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorFusion {
    /// The sensor's name.
    pub name: String,
    /// Its outputs.
    pub ny: usize,
    /// Readings applied.
    pub used: u64,
    /// Readings the gate rejected.
    pub rejected: u64,
    /// Readings older than the history (dropped).
    pub late: u64,
    /// Readings applied after their instant of validity (delayed).
    pub delayed: u64,
    /// Sum of the NIS of every reading gated (rejected or not).
    pub nis_sum: f64,
    /// How many NIS values the sum holds.
    pub nis_count: u64,
}

/// What the block did with one reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Applied (at its instant of validity, or when it arrived).
    Applied,
    /// Its innovation failed the gate.
    Rejected,
    /// Older than the history: dropped.
    Dropped,
}

/// A reading kept to be re-applied.
struct Kept {
    model: Box<dyn MeasurementModel + Send>,
    y: DVector<f64>,
    r: DMatrix<f64>,
    /// Whether the gate let it through (decided once, when it was first applied).
    accepted: bool,
}

/// One instant of the history.
struct Slot {
    t_s: f64,
    x_prior: DVector<f64>,
    p_prior: DMatrix<f64>,
    readings: Vec<Kept>,
    /// The input applied over the period after it, and the period.
    next: Option<(DVector<f64>, f64)>,
}

/// The H∞ KF (or EKF) fusing in time order, with gates (see the module doc).
pub struct TimeOrdered<M: DynamicModel> {
    filter: HinfKalmanFilter<M>,
    config: FusionConfig,
    history: VecDeque<Slot>,
    sensors: Vec<SensorFusion>,
    /// Gate thresholds per sensor (∞: no gate).
    thresholds: Vec<f64>,
    /// The current control instant.
    t_s: f64,
    /// What became of each reading of the last `correct`, in order.
    verdicts: Vec<Verdict>,
}

/// Instants closer than this are the same, s.
const SAME_INSTANT_S: f64 = 1e-9;

impl<M: DynamicModel> TimeOrdered<M> {
    /// The block around `filter`.
    #[must_use]
    pub fn new(filter: HinfKalmanFilter<M>, config: FusionConfig) -> Self {
        Self {
            filter,
            config,
            history: VecDeque::new(),
            sensors: Vec::new(),
            thresholds: Vec::new(),
            t_s: 0.0,
            verdicts: Vec::new(),
        }
    }

    /// Each sensor's figures so far.
    #[must_use]
    pub fn sensors(&self) -> &[SensorFusion] {
        &self.sensors
    }

    /// The filter inside.
    #[must_use]
    pub fn filter(&self) -> &HinfKalmanFilter<M> {
        &self.filter
    }

    /// The index of the sensor named `name` (registered on first sight).
    fn sensor(&mut self, name: &str, ny: usize) -> usize {
        if let Some(i) = self.sensors.iter().position(|s| s.name == name) {
            return i;
        }
        let p = self
            .config
            .gates
            .iter()
            .find(|(n, _)| n == name)
            .map_or(0.0, |(_, p)| *p);
        #[allow(clippy::cast_precision_loss)]
        let threshold = if p > 0.0 && p < 1.0 {
            chi2::quantile(p, ny as f64)
        } else {
            f64::INFINITY
        };
        self.sensors.push(SensorFusion {
            name: name.to_owned(),
            ny,
            used: 0,
            rejected: 0,
            late: 0,
            delayed: 0,
            nis_sum: 0.0,
            nis_count: 0,
        });
        self.thresholds.push(threshold);
        self.sensors.len() - 1
    }

    /// The NIS of a reading at the filter's current prior (`None`: `S` singular).
    fn nis(&self, model: &dyn MeasurementModel, y: &DVector<f64>, r: &DMatrix<f64>) -> Option<f64> {
        let x = self.filter.estimate();
        let p = self.filter.covariance();
        let c = model.jacobian(x);
        let s = &c * p * c.transpose() + r;
        let mut nu = y - model.h(x);
        wrap_components(&mut nu, model.angle_outputs());
        let chol = s.cholesky()?;
        let v = nu.dot(&chol.solve(&nu));
        v.is_finite().then_some(v)
    }

    /// Counts a reading's NIS for `sensor` and decides whether its gate lets it
    /// through.
    fn gate(&mut self, sensor: usize, nis: Option<f64>) -> bool {
        let s = &mut self.sensors[sensor];
        if let Some(v) = nis {
            s.nis_sum += v;
            s.nis_count += 1;
        }
        let accepted = !nis.is_some_and(|v| v > self.thresholds[sensor]);
        if accepted {
            s.used += 1;
        } else {
            s.rejected += 1;
        }
        accepted
    }

    /// Gates and applies a new reading at the filter's current state; returns whether
    /// it was accepted.
    fn apply_new(
        &mut self,
        sensor: usize,
        m: &dyn MeasurementModel,
        y: &DVector<f64>,
        r: &DMatrix<f64>,
    ) -> bool {
        let nis = self.nis(m, y, r);
        let accepted = self.gate(sensor, nis);
        if accepted {
            let _ = self.filter.correct(m, y, r);
        }
        accepted
    }

    /// Redoes the history from instant `from` to now: each instant's accepted
    /// readings re-applied, then the prediction to the next with its input.
    fn replay(&mut self, from: usize) {
        let Some(first) = self.history.get(from) else {
            return;
        };
        self.filter
            .reset(first.x_prior.clone(), first.p_prior.clone());
        for i in from..self.history.len() {
            if i > from {
                let (x, p) = (
                    self.filter.estimate().clone(),
                    self.filter.covariance().clone(),
                );
                let inst = &mut self.history[i];
                inst.x_prior = x;
                inst.p_prior = p;
            }
            let inst = &self.history[i];
            for k in inst.readings.iter().filter(|k| k.accepted) {
                let _ = self.filter.correct(k.model.as_ref(), &k.y, &k.r);
            }
            if let Some((u, dt)) = &inst.next {
                let (u, dt) = (u.clone(), *dt);
                self.filter.predict(&u, dt);
            }
        }
    }
}

impl Verdict {
    fn of(accepted: bool) -> Self {
        if accepted {
            Self::Applied
        } else {
            Self::Rejected
        }
    }

    /// Its name in the outputs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Applied => "applied",
            Self::Rejected => "rejected",
            Self::Dropped => "dropped",
        }
    }
}

impl<M: DynamicModel> Estimator for TimeOrdered<M> {
    fn verdicts(&self) -> &[Verdict] {
        &self.verdicts
    }
    fn name(&self) -> &str {
        Estimator::name(&self.filter)
    }
    fn start(&mut self, x0: &DVector<f64>) {
        Estimator::start(&mut self.filter, x0);
    }
    fn correct(&mut self, measurements: &[Measurement<'_>]) {
        let t = self.history.back().map_or(self.t_s, |h| {
            h.next.as_ref().map_or(h.t_s, |(_, dt)| h.t_s + dt)
        });
        self.t_s = t;
        self.verdicts.clear();
        let keep = self.config.history_s > 0.0;
        if keep {
            self.history.push_back(Slot {
                t_s: t,
                x_prior: self.filter.estimate().clone(),
                p_prior: self.filter.covariance().clone(),
                readings: Vec::new(),
                next: None,
            });
            while self
                .history
                .front()
                .is_some_and(|h| t - h.t_s > self.config.history_s + SAME_INSTANT_S)
            {
                self.history.pop_front();
            }
        }
        for m in measurements {
            let sensor = self.sensor(m.name, m.model.ny());
            let late = t - m.t_valid_s > SAME_INSTANT_S;
            if !late || !self.config.latency_compensation {
                // Current (or compensation off): applied now, in arrival order.
                let accepted = self.apply_new(sensor, m.model, m.y, m.covariance);
                self.verdicts.push(Verdict::of(accepted));
                if late {
                    self.sensors[sensor].delayed += 1;
                }
                if let (true, Some(now)) = (keep, self.history.back_mut()) {
                    now.readings.push(Kept {
                        model: m.model.boxed(),
                        y: m.y.clone(),
                        r: m.covariance.clone(),
                        accepted,
                    });
                }
                continue;
            }
            // Late: at its instant of validity, if the history reaches it.
            let Some(j) = self
                .history
                .iter()
                .position(|h| (h.t_s - m.t_valid_s).abs() <= SAME_INSTANT_S)
            else {
                self.sensors[sensor].late += 1;
                self.verdicts.push(Verdict::Dropped);
                continue;
            };
            self.sensors[sensor].delayed += 1;
            // Gated at that instant, after the readings applied there.
            let inst = &self.history[j];
            self.filter
                .reset(inst.x_prior.clone(), inst.p_prior.clone());
            for k in inst.readings.iter().filter(|k| k.accepted) {
                let _ = self.filter.correct(k.model.as_ref(), &k.y, &k.r);
            }
            let nis = self.nis(m.model, m.y, m.covariance);
            let accepted = self.gate(sensor, nis);
            self.verdicts.push(Verdict::of(accepted));
            self.history[j].readings.push(Kept {
                model: m.model.boxed(),
                y: m.y.clone(),
                r: m.covariance.clone(),
                accepted,
            });
            // From that instant to now again, with it.
            self.replay(j);
        }
    }
    fn predict(&mut self, u: &DVector<f64>, dt_s: f64) {
        if let Some(now) = self.history.back_mut() {
            now.next = Some((u.clone(), dt_s));
        } else {
            self.t_s += dt_s;
        }
        self.filter.predict(u, dt_s);
    }
    fn estimate(&self) -> &DVector<f64> {
        self.filter.estimate()
    }
    fn covariance(&self) -> Option<&DMatrix<f64>> {
        Some(self.filter.covariance())
    }
    fn counters(&self) -> Vec<(&'static str, u64)> {
        Estimator::counters(&self.filter)
    }
    fn fusion(&self) -> Vec<SensorFusion> {
        self.sensors.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::hinf_kf::FilterConfig;
    use crate::model::ModelForm;
    use crate::model::car::{CarModel, CarParams};
    use crate::sensors::kind::SensorKind;
    use crate::sensors::{Coordinates, SensorModel};

    fn filter() -> HinfKalmanFilter<CarModel> {
        let model = CarModel::new(CarParams::mid_size_car(), ModelForm::Full);
        let x0 = DVector::from_column_slice(&[0.0, 0.0, 15.0, 0.0, 0.0, 0.0]);
        let cfg = FilterConfig::diagonal(
            &[1e-4, 1e-4, 0.05, 0.05, 1e-4, 1e-3],
            &[1.0, 1.0, 0.25, 0.25, 0.01, 0.01],
            0.0,
        );
        HinfKalmanFilter::new(model, x0, cfg)
    }

    /// Readings of a gently turning car: heading every step, GNSS every 10th.
    fn readings(k: usize) -> (DVector<f64>, Option<DVector<f64>>) {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * 0.01;
        let heading = DVector::from_column_slice(&[0.02 * t + 0.001 * (7.0 * t).sin()]);
        let gnss = k.is_multiple_of(10).then(|| {
            DVector::from_column_slice(&[15.0 * t + 0.03 * (3.0 * t).cos(), 0.15 * t * t])
        });
        (heading, gnss)
    }

    fn run(
        latency_steps: usize,
        compensation: bool,
        gate: f64,
    ) -> (DVector<f64>, DMatrix<f64>, Vec<SensorFusion>) {
        let heading = SensorModel::new(SensorKind::Heading, Coordinates::Planar);
        let gnss = SensorModel::new(SensorKind::Gnss, Coordinates::Planar);
        let (rh, rg) = (
            DMatrix::from_element(1, 1, 1e-4),
            DMatrix::from_diagonal_element(2, 2, 0.01),
        );
        let mut f = TimeOrdered::new(
            filter(),
            FusionConfig {
                latency_compensation: compensation,
                history_s: 0.5,
                gates: vec![("gnss".to_owned(), gate)],
            },
        );
        let u = DVector::from_column_slice(&[200.0, 0.01]);
        let mut pending: Vec<(usize, DVector<f64>)> = Vec::new();
        for k in 0..300 {
            #[allow(clippy::cast_precision_loss)]
            let t = k as f64 * 0.01;
            let (yh, yg) = readings(k);
            if let Some(y) = yg {
                pending.push((k, y));
            }
            let due: Vec<(usize, DVector<f64>)> = pending
                .iter()
                .filter(|(kv, _)| kv + latency_steps <= k)
                .cloned()
                .collect();
            pending.retain(|(kv, _)| kv + latency_steps > k);
            let mut ms = vec![Measurement {
                source: crate::estimate::Source::Sensor(SensorKind::Heading),
                name: "heading",
                model: &heading,
                y: &yh,
                covariance: &rh,
                t_valid_s: t,
            }];
            #[allow(clippy::cast_precision_loss)]
            let times: Vec<f64> = due.iter().map(|(kv, _)| *kv as f64 * 0.01).collect();
            for ((_, y), tv) in due.iter().zip(&times) {
                ms.push(Measurement {
                    source: crate::estimate::Source::Sensor(SensorKind::Gnss),
                    name: "gnss",
                    model: &gnss,
                    y,
                    covariance: &rg,
                    t_valid_s: *tv,
                });
            }
            f.correct(&ms);
            f.predict(&u, 0.01);
        }
        (
            f.estimate().clone(),
            f.covariance().cloned().unwrap_or_default(),
            f.sensors().to_vec(),
        )
    }

    #[test]
    fn a_late_reading_re_applied_gives_the_estimate_of_an_on_time_one() {
        // The last GNSS reading (k = 290) is valid at 2.90 s; with 5 steps of latency
        // it arrives at 2.95 s, before the end (3.00 s): both runs have used it.
        let (x_on_time, p_on_time, _) = run(0, true, 0.0);
        let (x_late, p_late, s) = run(5, true, 0.0);
        let dx = (&x_late - &x_on_time).amax();
        let dp = (&p_late - &p_on_time).amax();
        assert!(dx < 1e-9 && dp < 1e-12, "Δx {dx:e}, ΔP {dp:e}");
        let g = s.iter().find(|s| s.name == "gnss").expect("gnss");
        assert_eq!((g.used, g.delayed, g.late), (30, 30, 0));
        // Without compensation the same readings, applied late, give another estimate.
        let (x_naive, _, _) = run(5, false, 0.0);
        assert!((&x_naive - &x_on_time).amax() > 1e-4);
    }

    #[test]
    fn a_reading_older_than_the_history_is_dropped_and_counted() {
        let (_, _, s) = run(80, true, 0.0); // 0.8 s against a 0.5 s history
        let g = s.iter().find(|s| s.name == "gnss").expect("gnss");
        assert_eq!(g.used, 0);
        assert!(g.late > 0);
    }

    #[test]
    fn the_gate_rejects_what_its_probability_says() {
        // A gate of probability 1e-9 rejects nearly every reading; 1 − 1e-12 none.
        let (_, _, s) = run(0, true, 1e-9);
        let g = s.iter().find(|s| s.name == "gnss").expect("gnss");
        assert!(g.rejected >= 29, "{g:?}");
        let (_, _, s) = run(0, true, 1.0 - 1e-12);
        let g = s.iter().find(|s| s.name == "gnss").expect("gnss");
        assert_eq!(g.rejected, 0, "{g:?}");
    }
}
