//! One instance of a unit ([`Instance`]): FMI 2.0's co-simulation state machine over
//! a [`RapierPlant`] — parameters, inputs clamped or refused, `doStep` in whole physics
//! steps (the loop's plant advance, [`crate::plant::advance`]), outputs, the world's
//! sensors sampled as the loop samples them, saved states as clones; every operation
//! returns a [`Status`] and leaves what the master should read in
//! [`Instance::take_messages`]; nothing here panics on what a master passes.

use std::sync::Arc;

use nalgebra::DVector;

use super::definition::Definition;
use super::vocabulary::{Causality, Param, Params, Slot, Status, Type, Variable};
use crate::files::vehicle::VehicleKind;
use crate::model::truck_trailer::TrailerAxleModel;
use crate::plant::rapier::RapierPlant;
use crate::plant::{Plant, PlantFault};

/// Where an instance is in FMI 2.0's co-simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Instantiated,
    Initialization,
    Stepping,
    /// The plant ended (rollover, non-finite state): the message says why.
    Ended,
    Terminated,
}

/// One instance of a unit: parameters, inputs, the plant, the clock.
#[derive(Debug, Clone)]
pub struct Instance {
    def: Arc<Definition>,
    phase: Phase,
    params: Params,
    inputs: Vec<f64>,
    plant: Option<RapierPlant>,
    start_time: f64,
    /// Physics steps taken since the start.
    steps: u64,
    /// The physics step of the built plant, s.
    h: f64,
    real_outputs: Vec<f64>,
    int_outputs: Vec<i32>,
    /// The world's sensors (`--sensors`), sampled on its control grid.
    sensors: Option<SensorRun>,
    /// Clamping warnings so far per input (the first few are logged).
    clamped: Vec<u32>,
    /// Why the plant ended.
    ended: Option<String>,
    messages: Vec<(Status, String)>,
    /// `AGVLAB_INJECT_PANIC_AT_S`: a step across this time panics (for the tests of
    /// the C boundary, as the loop's own).
    inject_panic_at: Option<f64>,
}

/// The world's sensors in an instance: the suite, each sensor's latest reading
/// (values, instant of validity) and count, and the control grid they sample on.
#[derive(Debug, Clone)]
struct SensorRun {
    suite: crate::sensors::SensorSuite,
    latest: Vec<(Vec<f64>, f64)>,
    count: Vec<i32>,
    /// Physics steps per control period.
    every: u64,
}

impl SensorRun {
    /// The sensors due at physics step `steps`, a control instant: they read `plant`
    /// with the input `u` held over the last period, as the loop's do
    /// ([`crate::sensors::SensorSuite::sample_plant`]); times from `start_time`.
    fn sample(&mut self, steps: u64, plant: &dyn Plant, u: &DVector<f64>, start_time: f64) {
        let k = usize::try_from(steps / self.every).unwrap_or(usize::MAX);
        for r in self.suite.sample_plant(k, plant, u) {
            self.latest[r.sensor] = (r.y.iter().copied().collect(), start_time + r.t_valid_s);
            self.count[r.sensor] += 1;
        }
    }
}

/// Clamping warnings logged per input; the rest are counted.
const CLAMP_WARNINGS: u32 = 5;

impl Instance {
    /// A new instance of `def` with the default parameters and start inputs.
    #[must_use]
    pub fn new(def: Arc<Definition>) -> Self {
        let inputs = def
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Input)
            .map(|v| v.start.unwrap_or(0.0))
            .collect::<Vec<_>>();
        Self {
            phase: Phase::Instantiated,
            params: def.defaults,
            clamped: vec![0; inputs.len()],
            inputs,
            plant: None,
            start_time: 0.0,
            steps: 0,
            h: 1.0 / def.defaults.physics_hz,
            real_outputs: vec![f64::NAN; def.n_real_outputs],
            int_outputs: vec![0; def.n_int_outputs],
            sensors: None,
            ended: None,
            messages: Vec::new(),
            inject_panic_at: crate::sim::closed_loop::guard::injected_panic_time(),
            def,
        }
    }

    /// The definition.
    #[must_use]
    pub fn definition(&self) -> &Arc<Definition> {
        &self.def
    }

    /// The messages since the last call, with their status.
    pub fn take_messages(&mut self) -> Vec<(Status, String)> {
        std::mem::take(&mut self.messages)
    }

    fn fail(&mut self, status: Status, message: String) -> Status {
        self.messages.push((status, message));
        status
    }

    fn variable(&mut self, vr: u32, ty: Type) -> Result<Variable, Status> {
        match self.def.variables.get(vr as usize) {
            Some(v) if v.ty == ty => Ok(v.clone()),
            Some(v) => Err(self.fail(
                Status::Error,
                format!(
                    "value reference {vr} is {} of type {}, not {}",
                    v.name,
                    v.ty.as_str(),
                    ty.as_str()
                ),
            )),
            None => Err(self.fail(
                Status::Error,
                format!(
                    "no variable has value reference {vr} (this unit has {})",
                    self.def.variables.len()
                ),
            )),
        }
    }

    /// `fmi2SetupExperiment`: the start time (the world's timed disturbances and events
    /// count from it). Only before initialization.
    pub fn setup_experiment(&mut self, start_time: f64) -> Status {
        if self.phase != Phase::Instantiated {
            return self.fail(
                Status::Error,
                "fmi2SetupExperiment is only allowed before fmi2EnterInitializationMode".into(),
            );
        }
        if !start_time.is_finite() {
            return self.fail(
                Status::Error,
                format!("startTime = {start_time}: not a finite time"),
            );
        }
        self.start_time = start_time;
        Status::Ok
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Status {
        if self.phase != Phase::Instantiated {
            return self.fail(
                Status::Error,
                "fmi2EnterInitializationMode is only allowed once, after fmi2Instantiate".into(),
            );
        }
        self.phase = Phase::Initialization;
        Status::Ok
    }

    /// `fmi2ExitInitializationMode`: builds the plant from the parameters.
    pub fn exit_initialization(&mut self) -> Status {
        if self.phase != Phase::Initialization {
            return self.fail(
                Status::Error,
                "fmi2ExitInitializationMode is only allowed in initialization mode".into(),
            );
        }
        self.ensure_plant();
        self.phase = Phase::Stepping;
        Status::Ok
    }

    fn ensure_plant(&mut self) {
        if self.plant.is_none() {
            self.h = self.def.physics_step(self.params.physics_hz);
            self.plant = Some(self.def.build(&self.params));
            self.steps = 0;
            self.sensors = self.def.sensor_suite(self.params.seed).map(|suite| {
                let n = suite.sensors().len();
                let period = self
                    .def
                    .world_scenario
                    .as_ref()
                    .map_or(0.01, |b| 1.0 / b.0.world.rates.control_hz);
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let every = (period / self.h).round().max(1.0) as u64;
                SensorRun {
                    suite,
                    latest: vec![(Vec::new(), f64::NAN); n],
                    count: vec![0; n],
                    every,
                }
            });
            if let (Some(run), Some(plant)) = (self.sensors.as_mut(), self.plant.as_ref()) {
                let u = DVector::from_column_slice(&self.inputs);
                run.sample(self.steps, plant, &u, self.start_time);
            }
            self.refresh_outputs();
        }
    }

    /// `fmi2SetReal` of one variable.
    pub fn set_real(&mut self, vr: u32, value: f64) -> Status {
        let v = match self.variable(vr, Type::Real) {
            Ok(v) => v,
            Err(s) => return s,
        };
        if !value.is_finite() {
            return self.fail(
                Status::Error,
                format!(
                    "{} = {value}: not a finite number (the value is not taken)",
                    v.name
                ),
            );
        }
        match v.slot {
            Slot::Param(p) => self.set_param(&v, p, value),
            Slot::Input(i) => {
                if matches!(self.phase, Phase::Terminated) {
                    return self.fail(
                        Status::Error,
                        format!("{}: the instance is terminated", v.name),
                    );
                }
                let (lo, hi) = v.range.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                let clamped = value.clamp(lo, hi);
                self.inputs[i] = clamped;
                #[allow(clippy::float_cmp)]
                if clamped != value {
                    self.clamped[i] += 1;
                    let n = self.clamped[i];
                    if n <= CLAMP_WARNINGS {
                        let more = if n == CLAMP_WARNINGS {
                            " (further clampings of this input are not reported)"
                        } else {
                            ""
                        };
                        return self.fail(
                            Status::Warning,
                            format!(
                                "{} = {value} is outside [{lo}, {hi}]: clamped to {clamped}{more}",
                                v.name
                            ),
                        );
                    }
                }
                Status::Ok
            }
            Slot::Output(_) | Slot::IntOutput(_) => self.fail(
                Status::Error,
                format!("{} is an output: it cannot be set", v.name),
            ),
        }
    }

    fn set_param(&mut self, v: &Variable, p: Param, value: f64) -> Status {
        if !matches!(self.phase, Phase::Instantiated | Phase::Initialization) {
            return self.fail(
                Status::Error,
                format!(
                    "{} is a fixed parameter: set it before fmi2ExitInitializationMode",
                    v.name
                ),
            );
        }
        if let Some((lo, hi)) = v.range
            && !(lo..=hi).contains(&value)
        {
            return self.fail(
                Status::Error,
                format!(
                    "{} = {value} is outside [{lo}, {hi}] (the value is not taken)",
                    v.name
                ),
            );
        }
        let q = &mut self.params;
        match p {
            Param::X => q.x_m = value,
            Param::Y => q.y_m = value,
            Param::Heading => q.heading_rad = value,
            Param::TrailerHeading => q.trailer_heading_rad = value,
            Param::Speed => q.speed_mps = value,
            Param::Friction => q.friction = value,
            Param::PhysicsHz => q.physics_hz = value,
            Param::Seed => {
                // Integer-valued, set through fmi2SetInteger's range check.
                #[allow(clippy::cast_possible_truncation)]
                let seed = value as i32;
                q.seed = seed;
            }
        }
        // Built again when next needed.
        self.plant = None;
        Status::Ok
    }

    /// `fmi2SetInteger` of one variable.
    pub fn set_integer(&mut self, vr: u32, value: i32) -> Status {
        let v = match self.variable(vr, Type::Integer) {
            Ok(v) => v,
            Err(s) => return s,
        };
        match v.slot {
            Slot::Param(p) => self.set_param(&v, p, f64::from(value)),
            _ => self.fail(
                Status::Error,
                format!("{} is an output: it cannot be set", v.name),
            ),
        }
    }

    /// `fmi2GetReal` of one variable.
    ///
    /// # Errors
    /// The status of a bad value reference.
    pub fn get_real(&mut self, vr: u32) -> Result<f64, Status> {
        let v = self.variable(vr, Type::Real)?;
        Ok(match v.slot {
            Slot::Param(p) => {
                let q = &self.params;
                match p {
                    Param::X => q.x_m,
                    Param::Y => q.y_m,
                    Param::Heading => q.heading_rad,
                    Param::TrailerHeading => q.trailer_heading_rad,
                    Param::Speed => q.speed_mps,
                    Param::Friction => q.friction,
                    Param::PhysicsHz => q.physics_hz,
                    Param::Seed => f64::from(q.seed),
                }
            }
            Slot::Input(i) => self.inputs[i],
            Slot::Output(i) => {
                self.outputs_ready(&v.name)?;
                self.real_outputs[i]
            }
            // An Integer output's slot is never a Real's (the type is checked above).
            Slot::IntOutput(_) => f64::NAN,
        })
    }

    /// Outputs exist from initialization on (the plant built when first needed).
    fn outputs_ready(&mut self, name: &str) -> Result<(), Status> {
        if self.phase == Phase::Instantiated {
            return Err(self.fail(
                Status::Error,
                format!("{name}: outputs are available from fmi2EnterInitializationMode on"),
            ));
        }
        self.ensure_plant();
        Ok(())
    }

    /// `fmi2GetInteger` of one variable.
    ///
    /// # Errors
    /// The status of a bad value reference.
    pub fn get_integer(&mut self, vr: u32) -> Result<i32, Status> {
        let v = self.variable(vr, Type::Integer)?;
        match v.slot {
            Slot::Param(_) | Slot::Input(_) | Slot::Output(_) => Ok(self.params.seed),
            Slot::IntOutput(i) => {
                self.outputs_ready(&v.name)?;
                Ok(self.int_outputs[i])
            }
        }
    }

    /// The time of the plant, s.
    #[must_use]
    pub fn time(&self) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let t = self.start_time + self.steps as f64 * self.h;
        t
    }

    /// `fmi2DoStep`: advances from `t` by `step` with the inputs held, in whole physics
    /// steps.
    pub fn do_step(&mut self, t: f64, step: f64) -> Status {
        match self.phase {
            Phase::Stepping => {}
            Phase::Ended => {
                let why = self.ended.clone().unwrap_or_default();
                return self.fail(
                    Status::Error,
                    format!(
                        "fmi2DoStep: the plant has ended ({why}); restore a saved state or reset"
                    ),
                );
            }
            _ => {
                return self.fail(
                    Status::Error,
                    "fmi2DoStep is only allowed after fmi2ExitInitializationMode".into(),
                );
            }
        }
        let h = self.h;
        if !(step > 0.0) || !step.is_finite() {
            return self.fail(
                Status::Error,
                format!("communicationStepSize = {step}: must be a positive time"),
            );
        }
        let n = (step / h).round();
        #[allow(clippy::cast_precision_loss)]
        if n < 1.0 || (n * h - step).abs() > 1e-9 * step.max(h) || n > u32::MAX as f64 {
            return self.fail(
                Status::Error,
                format!(
                    "communicationStepSize = {step} s is not a whole number of physics steps of {h} s ({} Hz): use a multiple, or set physics_hz",
                    self.params.physics_hz
                ),
            );
        }
        let now = self.time();
        if (t - now).abs() > 0.01 * h + 1e-9 * now.abs() {
            return self.fail(
                Status::Error,
                format!("currentCommunicationPoint = {t} s, but the plant is at {now} s (steps must follow one another; restore a saved state to go back)"),
            );
        }
        if let Some(at) = self.inject_panic_at
            && (now..now + step).contains(&at)
        {
            panic!("injected panic at t = {at} s (AGVLAB_INJECT_PANIC_AT_S)");
        }
        let u = DVector::from_column_slice(&self.inputs);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = n as u64;
        let (Some(plant), start) = (self.plant.as_mut(), self.steps) else {
            return self.fail(
                Status::Error,
                "fmi2DoStep: no plant (initialization did not complete)".into(),
            );
        };
        let (sensors, t0) = (&mut self.sensors, self.start_time);
        let advanced = crate::plant::advance(plant, &u, h, n, |plant, done| {
            if let Some(run) = sensors.as_mut()
                && (start + done).is_multiple_of(run.every)
            {
                run.sample(start + done, plant, &u, t0);
            }
        });
        match advanced {
            Ok(()) => self.steps = start + n,
            Err((fault, done)) => {
                // A rollover is a step taken (the chassis tipped during it); a
                // non-finite state is not.
                self.steps = start + done + u64::from(fault == PlantFault::Rollover);
                self.refresh_outputs();
                let why = match fault {
                    PlantFault::Rollover => format!("rollover at t = {} s", self.time()),
                    PlantFault::NonFinite => format!(
                        "the plant's state stopped being finite at t = {} s",
                        self.time() + h
                    ),
                };
                self.phase = Phase::Ended;
                self.ended = Some(why.clone());
                return self.fail(
                    Status::Discard,
                    format!("fmi2DoStep: {why}; the plant has ended (fmi2Terminated)"),
                );
            }
        }
        self.refresh_outputs();
        Status::Ok
    }

    fn refresh_outputs(&mut self) {
        let Some(plant) = self.plant.as_ref() else {
            return;
        };
        let truth = plant.truth();
        let mut out = Vec::with_capacity(self.real_outputs.len());
        let motion = plant.motion();
        match self.def.kind {
            VehicleKind::TruckTrailer => {
                out.extend(TrailerAxleModel::from_full(truth).iter());
                out.extend([truth[0], truth[1]]);
                let (speed, yaw_rate) = motion.as_ref().map_or((f64::NAN, f64::NAN), |m| {
                    let body = m.rotation.inverse() * m.velocity;
                    (body.x, m.angular_velocity.z)
                });
                out.extend([speed, yaw_rate]);
            }
            VehicleKind::Car | VehicleKind::Ws4 => out.extend(truth.iter()),
        }
        out.push(motion.as_ref().map_or(f64::NAN, |m| m.position.z));
        let diag = plant.diagnostics();
        out.extend([diag[0], diag[1]]);
        let servos = plant.steer_servos().map_or([f64::NAN; 2], |(a, _)| a);
        out.push(servos[0]);
        if self.def.kind == VehicleKind::Ws4 {
            out.push(servos[1]);
        }
        for (t, fz) in plant.tire_states().iter().zip(plant.normal_loads()) {
            out.extend([t.fx_n, t.fy_n, fz, t.slip_angle_rad, t.slip_ratio]);
        }
        #[allow(clippy::cast_possible_truncation)]
        let lifted = diag[2] as i32;
        let mut ints = vec![lifted];
        if let Some(run) = &self.sensors {
            use crate::estimate::MeasurementModel as _;
            for (i, sensor) in run.suite.sensors().iter().enumerate() {
                let (y, t_valid) = &run.latest[i];
                let channels = sensor.model.output_names().len();
                out.extend((0..channels).map(|j| y.get(j).copied().unwrap_or(f64::NAN)));
                out.push(*t_valid);
                ints.push(run.count[i]);
            }
        }
        debug_assert_eq!(ints.len(), self.int_outputs.len());
        ints.resize(self.int_outputs.len(), 0);
        self.int_outputs = ints;
        debug_assert_eq!(out.len(), self.real_outputs.len());
        out.resize(self.real_outputs.len(), f64::NAN);
        self.real_outputs = out;
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        self.phase = Phase::Terminated;
        Status::Ok
    }

    /// `fmi2Reset`: back to just after instantiation, with the default parameters.
    pub fn reset(&mut self) {
        let def = Arc::clone(&self.def);
        *self = Self::new(def);
    }

    /// Whether the plant has ended (`fmi2Terminated`).
    #[must_use]
    pub fn has_ended(&self) -> bool {
        self.phase == Phase::Ended
    }

    /// Why the plant ended, if it has.
    #[must_use]
    pub fn ended_because(&self) -> Option<&str> {
        self.ended.as_deref()
    }

    /// The plant (after initialization).
    #[must_use]
    pub fn plant(&self) -> Option<&RapierPlant> {
        self.plant.as_ref()
    }

    /// The Real outputs in value-reference order (after initialization).
    #[must_use]
    pub fn real_outputs(&self) -> &[f64] {
        &self.real_outputs
    }

    /// Pushes an informational message (the FFI layer logs it when logging is on).
    pub fn note(&mut self, message: String) {
        self.messages.push((Status::Ok, message));
    }

    /// Replaces this instance's state with a saved one (`fmi2SetFMUstate`), keeping
    /// the messages not yet taken.
    ///
    /// # Errors
    /// When the saved state is of another unit.
    pub fn restore(&mut self, saved: &Self) -> Status {
        if !Arc::ptr_eq(&self.def, &saved.def) && self.def.file.fmu.guid != saved.def.file.fmu.guid
        {
            return self.fail(
                Status::Error,
                "fmi2SetFMUstate: the state is of another FMU".into(),
            );
        }
        let messages = std::mem::take(&mut self.messages);
        *self = saved.clone();
        self.messages = messages;
        Status::Ok
    }
}
