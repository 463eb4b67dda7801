//! The closed loop, one control period at a time: [`Loop::step`] is the diagram of
//! the module doc in code, and [`drive`] runs it to the end.
//!
//! At the instant `t_k` the sensors have read the plant and the estimator has
//! corrected ([`Loop::sense`]); then reference → controller → actuators
//! ([`Loop::control`]); the recorders tap the step ([`Loop::record`]); the plant
//! advances over the control period with the applied input held and the estimator
//! predicts with it ([`Loop::advance`]); the sensors read the plant at `t_{k+1}`.

use std::time::Instant;

use nalgebra::DVector;

use super::action::ActionMode;
use super::guard;
use super::measurements::Measurements;
use crate::actuators::Actuators;
use crate::control::{Command, ControlContext};
use crate::math::angle::state_difference;
use crate::model::DynamicModel;
use crate::model::any::AnyModel;
use crate::plant::actuated::RateSteered;
use crate::plant::{Plant, PlantFault};
use crate::sim::report::cross_track::CrossTrack;
use crate::sim::report::judge::Judge;
use crate::sim::report::lane::{self, Lanes};
use crate::sim::report::metrics::Metrics;
use crate::sim::report::observer::Observer;
use crate::sim::report::outcome::Outcome;
use crate::sim::report::record::{ControlStats, Sensed, StepRecord};
use crate::sim::report::series::Rows;
use crate::sim::report::trace::Trace;
use crate::sim::setup::{Blocks, Scenario, Setup, build_plant};

/// The loop's blocks, recorders and state between two control instants.
pub(crate) struct Loop {
    pub(crate) setup: Setup,
    pub(crate) dt: f64,
    h: f64,
    sub: usize,
    /// The current control step and its time.
    pub(crate) k: usize,
    pub(crate) t: f64,
    steps: usize,
    pub(crate) plant: Box<dyn Plant>,
    measurements: Measurements,
    pub(crate) actuators: Actuators,
    pub(crate) blocks: Blocks,
    /// What the step at `k` acts on (`None` before the first instant is sensed and
    /// once the run has ended).
    pub(crate) sensed: Option<Sensed>,
    /// How the run ended, once it has.
    pub(crate) outcome: Option<Outcome>,
    /// A panic injected at this time (the panic boundary's test; `drive` only).
    pub(crate) inject: Option<f64>,
    /// How an action given to [`Self::step`] combines with the controller's command.
    pub(crate) action_mode: ActionMode,
    // The recorders.
    judge: Judge,
    metrics: Metrics,
    cross_track: CrossTrack,
    /// A road world's lane recorder.
    lanes: Option<Lanes>,
    stats: ControlStats,
    pub(crate) rows: Rows,
    /// The vehicle as one rigid body at each row (the velocity loop, on a plant of
    /// several bodies).
    rigid: Vec<[f64; 3]>,
    /// Names of `Row::diagnostics`: the controller's, the estimator's, the plant's.
    diagnostic_names: Vec<String>,
}

impl Loop {
    /// The loop of `scenario` on `setup` with `blocks`, on `plant` (else the one the
    /// scenario names), before its first instant.
    pub(crate) fn new(
        scenario: &Scenario,
        setup: Setup,
        mut blocks: Blocks,
        plant: Option<Box<dyn Plant>>,
    ) -> Self {
        let w = &scenario.world;
        let dt = 1.0 / w.rates.control_hz;
        let sub = w.substeps();
        let h = w.physics_step_s();
        let steps = w.control_steps();
        let u0 = setup.reference.at(0).1.clone();
        let v0 = setup.initial_speed();
        let plant =
            plant.unwrap_or_else(|| build_plant(scenario, &setup.x0_truth, setup.truth, v0, h));
        // The actuator-aware design steers by rates: the plant behind their integrators.
        let plant: Box<dyn Plant> = match setup.design {
            AnyModel::Actuated(m) => {
                let x0 = setup.design_state(&setup.x0_truth);
                let start: Vec<f64> = (0..m.channels().len())
                    .map(|j| x0[m.command_state(j) + 1])
                    .collect();
                let base = scenario.vehicle.base_input_limits();
                let max_steer = m.channels().iter().map(|&ch| base.upper[ch]).collect();
                Box::new(RateSteered::new(plant, m, max_steer, &start))
            }
            _ => plant,
        };
        // The estimator starts at the true initial state (X, Y are unobservable from
        // the car's sensors, so an initial position error would never be corrected).
        blocks.estimator.start(&setup.design_state(plant.truth()));
        let mut diagnostic_names = blocks.controller.diagnostic_names();
        diagnostic_names.extend(blocks.estimator.diagnostic_names());
        diagnostic_names.extend(plant.diagnostic_names());
        let lanes = scenario
            .road
            .as_ref()
            .zip(w.road.as_ref())
            .map(|(track, spec)| {
                let ch = &scenario.vehicle.chassis;
                let truck = setup.coords != crate::sensors::Coordinates::Planar;
                let front = if truck { ch.lf_m + ch.lr_m } else { ch.lf_m };
                Lanes::new(track.clone(), spec.start_m, front, ch.track_m, truck, dt)
            });
        if lanes.is_some() {
            diagnostic_names.extend(lane::COLUMNS.iter().map(|c| (*c).to_owned()));
        }
        Self {
            lanes,
            metrics: Metrics::for_scenario(scenario, &setup.design, blocks.controller.as_ref()),
            judge: Judge::new(dt, setup.design.nx(), setup.tracks_position()),
            cross_track: CrossTrack::new(&setup, dt),
            measurements: Measurements::new(scenario, &setup, plant.motion().is_some()),
            setup,
            dt,
            h,
            sub,
            k: 0,
            t: 0.0,
            steps,
            actuators: Actuators::new(scenario.limits(), scenario.vehicle.rate_limits(), u0),
            plant,
            blocks,
            sensed: None,
            outcome: None,
            inject: None,
            action_mode: ActionMode::Absolute,
            stats: ControlStats::with_capacity(steps),
            rows: Rows::Held(Vec::with_capacity(steps + 1)),
            rigid: Vec::new(),
            diagnostic_names,
        }
    }

    /// Senses the first instant: the run is ready for its first [`Self::step`] (or has
    /// ended, if the estimator could not start).
    pub(crate) fn start(&mut self) {
        if let Err(o) = self.sense() {
            self.outcome = Some(o);
        }
    }

    /// One control period: the closed loop. `action`: the step's input port, an
    /// input given from outside (an agent's), combined with the controller's command
    /// as [`Self::action_mode`] says. Returns the outcome once the run has ended
    /// (stepping an ended run does nothing).
    pub(crate) fn step(
        &mut self,
        action: Option<&DVector<f64>>,
        observer: &mut dyn Observer,
    ) -> Option<&Outcome> {
        if self.outcome.is_none()
            && let Some(sensed) = self.sensed.take()
        {
            self.outcome = self.period(sensed, action, observer).err();
        }
        self.outcome.as_ref()
    }

    /// The control period that starts at the instant `sensed`; `Err`: the run ends.
    fn period(
        &mut self,
        sensed: Sensed,
        action: Option<&DVector<f64>>,
        observer: &mut dyn Observer,
    ) -> Result<(), Outcome> {
        // Reference → controller (and the action port) → actuators.
        let held = self.actuators.applied().clone();
        let (command, ended) = self.control(&sensed, &held, action);
        // The recorders tap the step (the step that ends a run is still a row, so
        // every run has its first row and every metric a sample).
        self.record(&sensed, &held, command, observer);
        if let Some(o) = ended {
            return Err(o);
        }
        if self.k == self.steps {
            return Err(Outcome::Completed);
        }
        // Plant over the control period → estimator prediction.
        self.advance()?;
        // Sensors → estimator at the next instant.
        self.k += 1;
        self.sense()
    }

    /// Sensors → estimator at the current instant: the truth, the corrected estimate
    /// and their errors, kept for the step.
    fn sense(&mut self) -> Result<(), Outcome> {
        #[allow(clippy::cast_precision_loss)]
        let t = self.k as f64 * self.dt;
        self.t = t;
        guard::maybe_inject(self.inject, t);
        let angles = self.setup.design.angle_states();
        let estimator = self.blocks.estimator.as_mut();
        let truth = self.setup.design_state(self.plant.truth());
        if self.k > 0 {
            // Model–plant gap ẋ_truth − f_design(x_truth, u), the input held over the
            // last period.
            let u = self.actuators.applied();
            let gap =
                self.setup.design_state(&self.plant.derivative(u)) - self.setup.design.f(&truth, u);
            self.metrics.record_gap(&gap);
        }
        let u = self.actuators.applied();
        self.measurements
            .correct(estimator, self.k, t, self.plant.as_ref(), u, &truth);
        if let Some(message) = estimator.failure() {
            return Err(Outcome::EstimatorFailed { t_s: t, message });
        }
        let x_hat = estimator.estimate().clone();
        let est_err = state_difference(&x_hat, &truth, angles);
        let nees = estimator.covariance().map(|p| {
            p.clone()
                .cholesky()
                .map_or(f64::INFINITY, |c| est_err.dot(&c.solve(&est_err)))
        });
        self.judge.estimate(t, nees);
        if !x_hat.iter().chain(truth.iter()).all(|v| v.is_finite()) {
            return Err(Outcome::NonFiniteState { t_s: t });
        }
        let e = state_difference(&truth, self.setup.reference.at(self.k).0, angles);
        self.sensed = Some(Sensed {
            truth,
            x_hat,
            est_err,
            e,
            nees,
        });
        Ok(())
    }

    /// Reference → controller → actuators: the command as applied (`held`, the input
    /// of the last period, when the step fails), and the outcome when the run ends
    /// with this step. A given `action` enters after the controller, before the
    /// actuators.
    fn control(
        &mut self,
        s: &Sensed,
        held: &DVector<f64>,
        action: Option<&DVector<f64>>,
    ) -> (Command, Option<Outcome>) {
        let t = self.t;
        let controller = self.blocks.controller.as_mut();
        if let Some(lost) = self.judge.lost(t, &s.e) {
            // A lost vehicle keeps the input it had.
            let n = controller.diagnostic_names().len();
            let command = Command::new(held.clone()).with_diagnostics(vec![f64::NAN; n]);
            return (command, Some(lost));
        }
        let (x_d, u_d) = self.setup.reference.at(self.k);
        let mut command = controller.step(&ControlContext {
            t_s: t,
            k: self.k,
            dt_s: self.dt,
            x_hat: &s.x_hat,
            covariance: self.blocks.estimator.covariance(),
            x_d,
            u_d,
            reference: &self.setup.reference,
            disturbance: self.blocks.estimator.disturbance(),
        });
        if let Some(a) = action {
            self.action_mode.combine(&mut command.u, a);
        }
        // A controller that cannot go on, or a law that cannot be evaluated: the input
        // stays as it was.
        let failed = match &command.failure {
            Some(message) => Some(Outcome::ControllerFailed {
                t_s: t,
                message: message.clone(),
            }),
            None => command
                .singular
                .then_some(Outcome::FlatnessSingular { t_s: t }),
        };
        if failed.is_some() {
            let u = held.clone();
            return (Command { u, ..command }, failed);
        }
        let u = self.actuators.apply(&command.u, self.dt).clone();
        controller.set_applied_input(&u);
        let non_finite = !u.iter().all(|v| v.is_finite());
        let ended = non_finite.then_some(Outcome::NonFiniteState { t_s: t });
        (Command { u, ..command }, ended)
    }

    /// The recorders tap the step: the judge, the solve statistics, the metrics, the
    /// cross-track distance, the row, and the observer (telemetry).
    fn record(
        &mut self,
        s: &Sensed,
        held: &DVector<f64>,
        command: Command,
        observer: &mut dyn Observer,
    ) {
        let (x_d, u_d) = self.setup.reference.at(self.k);
        let step = StepRecord {
            t_s: self.t,
            k: self.k,
            dt_s: self.dt,
            sensed: s,
            x_d,
            u_d,
            linearized_input: held,
            command: &command,
            controller: self.blocks.controller.as_ref(),
            estimator: self.blocks.estimator.as_ref(),
            plant: self.plant.as_ref(),
        };
        self.judge.control(&step);
        self.stats.record(&step);
        let hinf = self.metrics.record(&step);
        self.cross_track.record(&step);
        let lane = self
            .lanes
            .as_mut()
            .map(|l| l.record(step.plant.truth().as_slice()));
        let row = self.rows.record(
            &step,
            hinf,
            &self.setup.design,
            &self.diagnostic_names,
            lane.as_ref().map_or(&[], |v| v.as_slice()),
        );
        if !self.setup.tracks_position()
            && let Some(v) = self.plant.rigid_velocity()
        {
            self.rigid.push(v);
        }
        observer.row(row);
        observer.readings(&self.measurements.arrived(self.blocks.estimator.as_ref()));
        observer.step(self.t, self.plant.as_ref());
    }

    /// The plant over the control period with the applied input held, then the
    /// estimator's prediction.
    fn advance(&mut self) -> Result<(), Outcome> {
        #[allow(clippy::cast_precision_loss)]
        let t_next = (self.k + 1) as f64 * self.dt;
        let u = self.actuators.applied();
        advance_plant(self.plant.as_mut(), u, self.h, self.sub, t_next)?;
        if let Some(row) = self.rows.last()
            && let Some(o) = self.judge.stuck(self.t, &row.truth, &row.reference)
        {
            return Err(o);
        }
        self.blocks.estimator.predict(u, self.dt);
        Ok(())
    }

    /// The loop's trace once it has ended (`looped`: the panic a step raised, if one
    /// did).
    pub(crate) fn finish(mut self, looped: Result<(), guard::Caught>, wall: Instant) -> Trace {
        let internal_error = looped.err();
        let outcome = match &internal_error {
            Some(c) => Outcome::InternalError {
                t_s: self.t,
                message: c.message.clone(),
            },
            None => self.outcome.take().unwrap_or(Outcome::Completed),
        };
        let outcome = self.judge.verdict(outcome);
        self.blocks.controller.finish(outcome.kind());
        self.blocks.estimator.finish(outcome.kind());
        let (rows, streamed) = self.rows.finish();
        Trace {
            rows,
            streamed,
            cross_track: self.cross_track.rms(),
            lanes: self.lanes.as_ref().map(Lanes::finish),
            outcome,
            metrics: self.metrics,
            solve_times: self.stats.solve_times,
            saturated_steps: self.stats.saturated_steps,
            internal_error,
            plant: self.plant.name().to_owned(),
            blocks: self.blocks,
            diagnostic_names: self.diagnostic_names,
            rigid: self.rigid,
            wall,
            setup: self.setup,
        }
    }
}

/// Runs `l` to its end with `observer` watching every step. A panic in a step (a bug)
/// ends the run as `internal_error` with the rows so far.
pub(crate) fn drive(mut l: Loop, observer: &mut dyn Observer) -> Trace {
    let wall = Instant::now();
    l.inject = guard::injected_panic_time();
    let design = &l.setup.design;
    let reference = l
        .setup
        .tracks_position()
        .then_some(l.setup.reference.x.as_slice());
    observer.start(design.state_names(), design.input_names(), reference);
    let looped = guard::catch(|| {
        l.start();
        while l.step(None, observer).is_none() {}
    });
    l.finish(looped, wall)
}

/// Advances `plant` over one control period: `sub` physics steps of `h` with `u` held;
/// `Err`: the classified fault (at `t_next`).
pub(crate) fn advance_plant(
    plant: &mut dyn Plant,
    u: &DVector<f64>,
    h: f64,
    sub: usize,
    t_next: f64,
) -> Result<(), Outcome> {
    crate::plant::advance(plant, u, h, sub as u64, |_, _| {}).map_err(|(fault, _)| match fault {
        PlantFault::NonFinite => Outcome::NonFiniteState { t_s: t_next },
        PlantFault::Rollover => Outcome::Rollover { t_s: t_next },
    })
}
