//! The world file's checks: every key against its documented range (`spec::params`),
//! and what ranges cannot say (rates that divide each other, a run's length in steps,
//! the keys each path, sensor kind and disturbance kind needs, windows that end after
//! they start), each failure located at its key and line.
//!
//! One check per table, called in the file's order (`[world]`, `[rates]`, the run's
//! length, `[reference]`, `[road]`, `[initial_offset]`, `[[sensors]]`, `[plant]`,
//! `[estimator]`, `[mismatch]`, `[ground]`, `[actuators]`, `[[events]]`,
//! `[[disturbances]]`), so the errors of a file come in that order.

use super::*;
use crate::files::params::{MAX_CONTROL_STEPS, MAX_PHYSICS_STEPS};

impl WorldSpec {
    pub(super) fn validate(&self, c: &mut Check<'_>) {
        self.validate_header(c);
        self.validate_rates(c);
        self.validate_length(c);
        self.validate_reference(c);
        self.validate_road(c);
        self.validate_initial_offset(c);
        self.validate_sensors(c);
        self.validate_plant(c);
        self.validate_estimator(c);
        self.validate_mismatch(c);
        self.validate_ground(c);
        self.validate_actuators(c);
        self.validate_events(c);
        self.validate_disturbances(c);
    }

    /// `[world]`: the duration, and a vehicle named by its file stem.
    fn validate_header(&self, c: &mut Check<'_>) {
        c.range("world", "duration_s", self.world.duration_s);
        if self.world.vehicle.is_empty() || self.world.vehicle.contains(['/', '\\', '.']) {
            c.fail(
                "world",
                "vehicle",
                format!("{:?}", self.world.vehicle),
                "must be a file stem under vehicles/ (e.g. \"car\")",
            );
        }
    }

    /// `[rates]`: the ranges, and a whole number of physics steps per control step.
    fn validate_rates(&self, c: &mut Check<'_>) {
        let rates = &self.rates;
        c.range("rates", "physics_hz", rates.physics_hz);
        c.range("rates", "control_hz", rates.control_hz);
        let ratio = rates.physics_hz / rates.control_hz;
        if ratio.is_finite() && (ratio < 1.0 || (ratio - ratio.round()).abs() > 1e-9) {
            c.fail(
                "rates",
                "control_hz",
                rates.control_hz,
                "physics_hz must be an integer multiple of control_hz",
            );
        }
    }

    /// Bounds that keep a run's memory and time finite (series rows, physics steps),
    /// checked only when the duration and the rates are valid themselves.
    fn validate_length(&self, c: &mut Check<'_>) {
        let rates = &self.rates;
        let d = self.world.duration_s;
        if !c.failed() && d * rates.control_hz > MAX_CONTROL_STEPS {
            c.fail(
                "world",
                "duration_s",
                d,
                format!(
                    "duration_s × control_hz = {:.3e} control steps; at most {MAX_CONTROL_STEPS:e} (series memory)",
                    d * rates.control_hz
                ),
            );
        }
        if !c.failed() && d * rates.physics_hz > MAX_PHYSICS_STEPS {
            c.fail(
                "world",
                "duration_s",
                d,
                format!(
                    "duration_s × physics_hz = {:.3e} physics steps; at most {MAX_PHYSICS_STEPS:e}",
                    d * rates.physics_hz
                ),
            );
        }
    }

    /// `[reference]`: the speed profile, then the keys of its path.
    fn validate_reference(&self, c: &mut Check<'_>) {
        let r = &self.reference;
        c.range("reference", "speed_mps", r.speed_mps);
        c.range("reference", "speed_change_mps", r.speed_change_mps);
        let final_speed = r.speed_mps + r.speed_change_mps;
        if !(final_speed > 0.0 && final_speed <= 70.0) {
            c.fail(
                "reference",
                "speed_change_mps",
                r.speed_change_mps,
                "the final speed speed_mps + speed_change_mps must be > 0 and <= 70",
            );
        }
        c.range("reference", "max_accel_mps2", r.max_accel_mps2);
        c.range("reference", "start_s", r.start_s);
        c.range("reference", "ramp_s", r.ramp_s);
        self.validate_path(c);
    }

    /// The keys the reference's path needs (a road path: a `[road]` table).
    fn validate_path(&self, c: &mut Check<'_>) {
        let r = &self.reference;
        let need = |c: &mut Check<'_>, key: &str, v: Option<f64>| match v {
            Some(v) => c.range("reference", key, v),
            None => c.fail(
                "reference",
                key,
                "",
                format!("required for path = \"{}\"", r.path.as_str()),
            ),
        };
        match r.path {
            PathKind::Straight => {}
            PathKind::Velocity => validate_setpoints(c, r),
            PathKind::Circle | PathKind::FigureEight => need(c, "radius_m", r.radius_m),
            PathKind::LaneChange | PathKind::ParallelShift => {
                need(c, "lateral_offset_m", r.lateral_offset_m);
                need(c, "period_s", r.period_s);
            }
            PathKind::Slalom => {
                need(c, "period_s", r.period_s);
                need(c, "heading_amplitude_deg", r.heading_amplitude_deg);
                match r.cycles {
                    Some(n) => c.range("reference", "cycles", f64::from(n)),
                    None => c.fail(
                        "reference",
                        "cycles",
                        "",
                        "required for path = \"slalom\", >= 1",
                    ),
                }
            }
            PathKind::Turn => need(c, "heading_change_deg", r.heading_change_deg),
            PathKind::Road => {
                if self.road.is_none() {
                    c.fail(
                        "reference",
                        "path",
                        "\"road\"",
                        "needs a [road] table: opendrive = \"roads/NAME.xodr\" and a route",
                    );
                }
            }
        }
    }

    /// `[road]`, if any: driven by a road path, a map, a route and the speed profile's
    /// limits.
    fn validate_road(&self, c: &mut Check<'_>) {
        let Some(road) = &self.road else {
            return;
        };
        let r = &self.reference;
        if r.path != PathKind::Road {
            c.fail(
                "reference",
                "path",
                format!("{:?}", r.path.as_str()),
                "a world with a [road] table drives it: path = \"road\"",
            );
        }
        if road.opendrive.trim().is_empty() {
            c.fail("road", "opendrive", "\"\"", "must name a .xodr file");
        }
        if road.route.is_empty() {
            c.fail(
                "road",
                "route",
                "[]",
                "must list at least one leg, { road = \"ID\", lane = -1 }",
            );
        }
        c.range("road", "start_m", road.start_m);
        c.range("road", "lateral_accel_mps2", road.lateral_accel_mps2);
        c.range("road", "decel_mps2", road.decel_mps2);
        c.range("road", "shoulder_m", road.shoulder_m);
        for (i, f) in road.friction.iter().enumerate() {
            c.range(
                &format!("road.friction[{i}]"),
                "friction_coefficient",
                f.friction_coefficient,
            );
        }
    }

    /// `[initial_offset]`: the ranges, and a start that does not drive backwards.
    fn validate_initial_offset(&self, c: &mut Check<'_>) {
        let o = &self.initial_offset;
        c.range("initial_offset", "x_m", o.x_m);
        c.range("initial_offset", "y_m", o.y_m);
        c.range("initial_offset", "heading_rad", o.heading_rad);
        c.range("initial_offset", "speed_mps", o.speed_mps);
        if self.reference.speed_mps + o.speed_mps < 0.0 {
            c.fail(
                "initial_offset",
                "speed_mps",
                o.speed_mps,
                "the initial speed speed_mps + initial_offset.speed_mps must be >= 0",
            );
        }
    }

    /// `[[sensors]]`: at least one, each checked on its own.
    fn validate_sensors(&self, c: &mut Check<'_>) {
        if self.sensors.is_empty() {
            c.fail(
                "",
                "sensors",
                "[]",
                "at least one [[sensors]] entry is required",
            );
        }
        for (i, s) in self.sensors.iter().enumerate() {
            validate_sensor(c, &format!("sensors[{i}]"), s, self.rates.control_hz);
        }
    }

    /// `[plant]`.
    fn validate_plant(&self, c: &mut Check<'_>) {
        c.range(
            "plant",
            "process_noise_scale",
            self.plant.process_noise_scale,
        );
    }

    /// `[estimator]`: the numbers the world retunes (the lists are checked against the
    /// vehicle's design state, in [`EstimatorRetune::apply_to`]).
    fn validate_estimator(&self, c: &mut Check<'_>) {
        let e = &self.estimator;
        for (k, v) in [("theta", e.theta), ("gate_probability", e.gate_probability)] {
            if let Some(v) = v {
                c.range("estimator", k, v);
            }
        }
    }

    /// `[mismatch]`.
    fn validate_mismatch(&self, c: &mut Check<'_>) {
        let m = &self.mismatch;
        for (k, v) in [
            ("iz_scale", m.iz_scale),
            ("mass_scale", m.mass_scale),
            ("cf_scale", m.cf_scale),
            ("cr_scale", m.cr_scale),
        ] {
            c.range("mismatch", k, v);
        }
    }

    /// `[ground]`: the ranges, a heightfield of bounded size, and patches that are
    /// areas.
    fn validate_ground(&self, c: &mut Check<'_>) {
        let g = &self.ground;
        for (k, v) in [
            ("roughness_amplitude_m", g.roughness_amplitude_m),
            ("roughness_wavelength_m", g.roughness_wavelength_m),
            ("size_m", g.size_m),
            ("cell_m", g.cell_m),
            ("center_x_m", g.center_x_m),
            ("center_y_m", g.center_y_m),
        ] {
            c.range("ground", k, v);
        }
        if g.roughness_amplitude_m > 0.0 && g.size_m / g.cell_m > 4000.0 {
            c.fail(
                "ground",
                "cell_m",
                g.cell_m,
                format!(
                    "size_m / cell_m = {:.0} cells per side; at most 4000 (memory)",
                    g.size_m / g.cell_m
                ),
            );
        }
        for (i, p) in g.patches.iter().enumerate() {
            let t = format!("ground.patches[{i}]");
            for (k, v) in [
                ("x_min_m", p.x_min_m),
                ("x_max_m", p.x_max_m),
                ("y_min_m", p.y_min_m),
                ("y_max_m", p.y_max_m),
                ("friction_coefficient", p.friction_coefficient),
                ("cornering_scale", p.cornering_scale),
            ] {
                c.range(&t, k, v);
            }
            if !(p.x_max_m > p.x_min_m) {
                c.fail(&t, "x_max_m", p.x_max_m, "must be > x_min_m");
            }
            if !(p.y_max_m > p.y_min_m) {
                c.fail(&t, "y_max_m", p.y_max_m, "must be > y_min_m");
            }
        }
    }

    /// `[actuators]`.
    fn validate_actuators(&self, c: &mut Check<'_>) {
        let a = &self.actuators;
        c.range("actuators", "lag_s", a.lag_s);
        c.range("actuators", "delay_s", a.delay_s);
    }

    /// `[[events]]`: each changes something.
    fn validate_events(&self, c: &mut Check<'_>) {
        for (i, e) in self.events.iter().enumerate() {
            let t = format!("events[{i}]");
            c.range(&t, "t_s", e.t_s);
            if let Some(p) = e.payload_kg {
                c.range(&t, "payload_kg", p);
            }
            if let Some(k) = e.cornering_scale {
                c.range(&t, "cornering_scale", k);
            }
            if e.payload_kg.is_none() && e.cornering_scale.is_none() {
                c.fail(
                    &t,
                    "t_s",
                    e.t_s,
                    "an event needs payload_kg or cornering_scale",
                );
            }
        }
    }

    /// `[[disturbances]]`: a window that ends after it starts, and the key of its kind.
    fn validate_disturbances(&self, c: &mut Check<'_>) {
        for (i, d) in self.disturbances.iter().enumerate() {
            let t = format!("disturbances[{i}]");
            c.range(&t, "magnitude", d.magnitude);
            c.range(&t, "start_s", d.start_s);
            if let Some(e) = d.end_s {
                c.range(&t, "end_s", e);
                if !(e > d.start_s) {
                    c.fail(&t, "end_s", e, "must be > start_s");
                }
            }
            let need = |c: &mut Check<'_>, key: &str, v: Option<f64>, what: &str| match v {
                Some(v) => c.range(&t, key, v),
                None => c.fail(&t, key, "", format!("required for kind = \"{what}\"")),
            };
            match d.kind {
                DisturbanceKind::Step => {}
                DisturbanceKind::Sine => need(c, "period_s", d.period_s, "sine"),
                DisturbanceKind::Ramp => need(c, "ramp_s", d.ramp_s, "ramp"),
                DisturbanceKind::Noise => need(c, "bandwidth_hz", d.bandwidth_hz, "noise"),
            }
        }
    }
}

/// A velocity path's setpoints: three non-empty lists of one length, the times from 0
/// and increasing.
fn validate_setpoints(c: &mut Check<'_>, r: &ReferenceSpec) {
    c.range("reference", "setpoint_filter_s", r.setpoint_filter_s);
    let lists = [
        ("setpoint_times_s", &r.setpoint_times_s),
        ("setpoint_vx_mps", &r.setpoint_vx_mps),
        ("setpoint_r_radps", &r.setpoint_r_radps),
    ];
    let mut len = None;
    for (key, v) in lists {
        match v {
            None => c.fail("reference", key, "", "required for path = \"velocity\""),
            Some(v) if v.is_empty() => c.fail(
                "reference",
                key,
                "[]",
                "must be a non-empty list of finite numbers",
            ),
            Some(v) => {
                c.range_list("reference", key, v, len);
                len = len.or(Some(v.len()));
            }
        }
    }
    if let Some(t) = &r.setpoint_times_s
        && (t.first().is_some_and(|t0| *t0 != 0.0) || t.windows(2).any(|w| !(w[1] > w[0])))
    {
        c.fail(
            "reference",
            "setpoint_times_s",
            format!("{t:?}"),
            "must start at 0 and increase",
        );
    }
}

/// One `[[sensors]]` entry (table `t`): the ranges, a rate that divides the control
/// rate, windows that end after they start, whole encoder ticks, and the keys of other
/// kinds left out.
fn validate_sensor(c: &mut Check<'_>, t: &str, s: &SensorSpec, control_hz: f64) {
    c.range(t, "rate_hz", s.rate_hz);
    let div = control_hz / s.rate_hz;
    if s.rate_hz > 0.0 && div.is_finite() && (div < 1.0 || (div - div.round()).abs() > 1e-9) {
        c.fail(
            t,
            "rate_hz",
            s.rate_hz,
            "control_hz must be an integer multiple of the sensor rate",
        );
    }
    c.range(t, "noise_std", s.noise_std);
    c.range(t, "bias", s.bias);
    c.range(t, "dropout_start_s", s.dropout_start_s);
    c.range(t, "dropout_s", s.dropout_s);
    for (k, v) in [
        ("latency_s", s.latency_s),
        ("latency_jitter_s", s.latency_jitter_s),
        ("bias_std", s.bias_std),
        ("bias_time_s", s.bias_time_s),
        ("outage_rate_per_min", s.outage_rate_per_min),
        ("outage_mean_s", s.outage_mean_s),
        ("outlier_probability", s.outlier_probability),
        ("outlier_m", s.outlier_m),
        ("accel_noise_std", s.accel_noise_std),
        ("accel_bias_std", s.accel_bias_std),
        ("accel_bias_time_s", s.accel_bias_time_s),
        ("ticks_per_rev", s.ticks_per_rev),
    ] {
        c.range(t, k, v);
    }
    for v in s.lever_arm_m {
        c.range(t, "lever_arm_m", v);
    }
    if let Some(g) = s.gate_probability {
        c.range(t, "gate_probability", g);
    }
    for v in &s.filter_std {
        c.range(t, "filter_std", *v);
    }
    for (j, w) in s.outages.iter().enumerate() {
        let key = format!("outages[{j}]");
        c.range(t, "outages", w[0]);
        c.range(t, "outages", w[1]);
        if w[1] < w[0] {
            c.fail(
                t,
                &key,
                format!("{w:?}"),
                "a window is [start_s, end_s] with end_s >= start_s",
            );
        }
    }
    if s.ticks_per_rev != s.ticks_per_rev.round() {
        c.fail(
            t,
            "ticks_per_rev",
            s.ticks_per_rev,
            "a whole number of ticks",
        );
    }
    let accel_keys = s.accel_noise_std != 0.0 || s.accel_bias_std != 0.0;
    if accel_keys && s.kind != SensorKind::Imu {
        c.fail(
            t,
            "accel_noise_std",
            s.accel_noise_std,
            "accel_* keys belong to an imu",
        );
    }
    if s.ticks_per_rev != 0.0 && s.kind != SensorKind::WheelSpeed {
        c.fail(
            t,
            "ticks_per_rev",
            s.ticks_per_rev,
            "ticks_per_rev belongs to a wheel_speed sensor",
        );
    }
}
