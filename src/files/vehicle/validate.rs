//! The vehicle file's checks: every key against its documented range (`spec::params`),
//! and what ranges cannot say (the dynamic index of the inertia, lists as long as the
//! design model's states, a Magic Formula table per axle of the kind, consistent
//! tunings), each failure located at its key and line.

use super::*;

impl VehicleSpec {
    pub(super) fn validate_magic_formula(&self, c: &mut Check<'_>) {
        let kind = self.vehicle.kind;
        let Some(mf) = &self.tires.magic_formula else {
            if self.tires.model == TireModelName::MagicFormula {
                c.fail(
                    "tires",
                    "model",
                    "\"magic_formula\"",
                    "needs a [tires.magic_formula] table (a tir_file, or coefficients per axle)",
                );
            }
            return;
        };
        if self.tires.model != TireModelName::MagicFormula {
            c.fail(
                "tires",
                "model",
                format!("\"{}\"", self.tires.model.as_str()),
                "[tires.magic_formula] is given: set model = \"magic_formula\" (or remove the table)",
            );
            return;
        }
        if kind != VehicleKind::TruckTrailer && mf.trailer.is_some() {
            c.fail(
                "tires.magic_formula.trailer",
                "",
                "",
                format!("not used by kind = \"{}\"; remove it", kind.as_str()),
            );
            return;
        }
        for &axle in axle_names(kind) {
            let table = format!("tires.magic_formula.{axle}");
            let Some(a) = mf.axle(axle) else {
                c.fail(
                    "tires.magic_formula",
                    "",
                    "",
                    format!("no coefficients for the {axle} axle: give tir_file or [{table}]"),
                );
                return;
            };
            if let Some(side) = &a.tyre_side
                && side != "left"
                && side != "right"
            {
                c.fail(&table, "tyre_side", side, "must be \"left\" or \"right\"");
                return;
            }
            // Reported in the axle's table if it is written, else in the common one.
            let at = |c: &Check<'_>, key: &str| {
                if c.has_key(&table, key)
                    || (c.has_table(&table) && !c.has_key("tires.magic_formula", key))
                {
                    table.clone()
                } else {
                    "tires.magic_formula".to_owned()
                }
            };
            for (k, v) in &a.coefficients {
                let table = at(c, k);
                let Some(info) = COEFFICIENTS.iter().find(|i| i.book == k) else {
                    let hint = COEFFICIENTS
                        .iter()
                        .find(|i| i.book.eq_ignore_ascii_case(k) || i.tir.eq_ignore_ascii_case(k))
                        .map_or(String::new(), |i| format!(" (did you mean {}?)", i.book));
                    c.fail(
                        &table,
                        k,
                        v,
                        format!("unknown Magic Formula coefficient{hint}"),
                    );
                    return;
                };
                let positive = matches!(
                    info.book,
                    "F_z0"
                        | "R_0"
                        | "p_Cx1"
                        | "p_Dx1"
                        | "p_Kx1"
                        | "p_Cy1"
                        | "p_Dy1"
                        | "r_Cx1"
                        | "r_Cy1"
                );
                if !v.is_finite() || (positive && *v <= 0.0) {
                    c.fail(
                        &table,
                        k,
                        v,
                        if positive {
                            "must be a finite number > 0"
                        } else {
                            "must be finite"
                        },
                    );
                    return;
                }
                if info.book.starts_with("lambda_") && *v < 0.0 {
                    c.fail(&table, k, v, "a scaling factor must be >= 0");
                    return;
                }
            }
            if let Some(missing) = COEFFICIENTS
                .iter()
                .find(|i| i.default.is_none() && !a.coefficients.contains_key(i.book))
            {
                let t = at(c, missing.book);
                c.fail(
                    &t,
                    missing.book,
                    "",
                    format!(
                        "required for the {axle} axle: {} (or give a tir_file)",
                        missing.doc.trim_end_matches('.')
                    ),
                );
                return;
            }
            let set = a.coefficient_set();
            let road = crate::plant::tire::Road::NOMINAL;
            let ky = set.cornering_stiffness(set.f_z0, &road);
            if !(ky < 0.0) {
                let t = at(c, "p_Ky1");
                c.fail(
                    &t,
                    "p_Ky1",
                    set.p_ky1,
                    format!(
                        "the cornering stiffness at F_z0 is {ky:.0} N/rad: in the ISO-W convention of .tir files it is negative (p_Ky1 < 0), the force opposing the slip"
                    ),
                );
                return;
            }
        }
    }

    #[allow(clippy::too_many_lines)]
    pub(super) fn validate(&self, c: &mut Check<'_>) {
        let ch = &self.chassis;
        c.range("chassis", "mass_kg", ch.mass_kg);
        c.range("chassis", "iz_kgm2", ch.iz_kgm2);
        c.range("chassis", "cog_height_m", ch.cog_height_m);
        c.range("chassis", "lf_m", ch.lf_m);
        c.range("chassis", "lr_m", ch.lr_m);
        c.range("chassis", "track_m", ch.track_m);
        // The dynamic index k² = I_z / (m l_f l_r) of real vehicles is near 1 (0.8–1.2
        // for cars); outside [0.3, 3] the inertia does not belong to this body.
        let index = ch.iz_kgm2 / (ch.mass_kg * ch.lf_m * ch.lr_m);
        if !c.failed() && !(0.3..=3.0).contains(&index) {
            c.fail(
                "chassis",
                "iz_kgm2",
                ch.iz_kgm2,
                format!(
                    "the dynamic index iz_kgm2 / (mass_kg lf_m lr_m) = {index:.3} must be within [0.3, 3]"
                ),
            );
        }
        c.range(
            "tires",
            "friction_coefficient",
            self.tires.friction_coefficient,
        );
        for (key, v) in [
            (
                "lateral_relaxation_length_m",
                self.tires.lateral_relaxation_length_m,
            ),
            (
                "longitudinal_relaxation_length_m",
                self.tires.longitudinal_relaxation_length_m,
            ),
        ] {
            if let Some(v) = v {
                c.range("tires", key, v);
            }
        }
        self.validate_magic_formula(c);
        c.range("wheels", "radius_m", self.wheels.radius_m);
        c.range("wheels", "inertia_kgm2", self.wheels.inertia_kgm2);
        c.range("steering", "max_steer_deg", self.steering.max_steer_deg);
        c.range("steering", "max_rate_degps", self.steering.max_rate_degps);
        if !["fwd", "rwd", "awd"].contains(&self.drive.layout.as_str()) {
            c.fail(
                "drive",
                "layout",
                format!("{:?}", self.drive.layout),
                "must be one of \"fwd\", \"rwd\", \"awd\"",
            );
        }
        c.range("model", "min_speed_mps", self.model.min_speed_mps);
        let su = &self.suspension;
        for (key, v) in [
            ("wheel_mass_kg", su.wheel_mass_kg),
            ("natural_frequency_hz", su.natural_frequency_hz),
            ("damping_ratio", su.damping_ratio),
            ("travel_m", su.travel_m),
            (
                "tire_vertical_stiffness_n_per_m",
                su.tire_vertical_stiffness_n_per_m,
            ),
            (
                "tire_vertical_damping_ns_per_m",
                su.tire_vertical_damping_ns_per_m,
            ),
        ] {
            c.range("suspension", key, v);
        }
        if 4.0 * (su.wheel_mass_kg + 8.0) >= 0.5 * self.chassis.mass_kg {
            c.fail(
                "suspension",
                "wheel_mass_kg",
                su.wheel_mass_kg,
                "four corners (wheel + 8 kg strut and knuckle) must weigh under half the vehicle",
            );
        }
        let kind = self.vehicle.kind;
        let need = |c: &mut Check<'_>, table: &str, key: &str, v: Option<f64>| match v {
            Some(v) => c.range(table, key, v),
            None => c.fail(
                table,
                key,
                "",
                format!("required for kind = \"{}\"", kind.as_str()),
            ),
        };
        let forbid = |c: &mut Check<'_>, table: &str, key: &str, present: bool| {
            if present {
                c.fail(
                    table,
                    key,
                    "",
                    format!("not used by kind = \"{}\"; remove it", kind.as_str()),
                );
            }
        };
        match kind {
            VehicleKind::Car => {
                need(
                    c,
                    "tires",
                    "front_cornering_stiffness_n_per_rad",
                    self.tires.front_cornering_stiffness_n_per_rad,
                );
                need(
                    c,
                    "tires",
                    "rear_cornering_stiffness_n_per_rad",
                    self.tires.rear_cornering_stiffness_n_per_rad,
                );
                need(c, "drive", "max_torque_nm", self.drive.max_torque_nm);
                forbid(c, "trailer", "", self.trailer.is_some());
                forbid(c, "aero", "", self.aero.is_some());
            }
            VehicleKind::Ws4 => {
                need(
                    c,
                    "tires",
                    "front_cornering_coeff_per_rad",
                    self.tires.front_cornering_coeff_per_rad,
                );
                need(
                    c,
                    "tires",
                    "rear_cornering_coeff_per_rad",
                    self.tires.rear_cornering_coeff_per_rad,
                );
                need(c, "drive", "max_traction_n", self.drive.max_traction_n);
                need(
                    c,
                    "steering",
                    "max_rear_steer_deg",
                    self.steering.max_rear_steer_deg,
                );
                match &self.aero {
                    Some(a) => c.range("aero", "drag_kg_per_m", a.drag_kg_per_m),
                    None => c.fail(
                        "vehicle",
                        "kind",
                        "",
                        "needs an [aero] table (drag_kg_per_m)",
                    ),
                }
                forbid(c, "trailer", "", self.trailer.is_some());
            }
            VehicleKind::TruckTrailer => {
                need(
                    c,
                    "tires",
                    "front_cornering_stiffness_n_per_rad",
                    self.tires.front_cornering_stiffness_n_per_rad,
                );
                need(
                    c,
                    "tires",
                    "rear_cornering_stiffness_n_per_rad",
                    self.tires.rear_cornering_stiffness_n_per_rad,
                );
                need(c, "drive", "max_speed_mps", self.drive.max_speed_mps);
                need(
                    c,
                    "drive",
                    "max_yaw_rate_radps",
                    self.drive.max_yaw_rate_radps,
                );
                match &self.trailer {
                    Some(t) => {
                        c.range("trailer", "hitch_to_axle_m", t.hitch_to_axle_m);
                        c.range("trailer", "mass_kg", t.mass_kg);
                        c.range("trailer", "cog_to_axle_m", t.cog_to_axle_m);
                        if t.cog_to_axle_m > 0.9 * t.hitch_to_axle_m {
                            c.fail(
                                "trailer",
                                "cog_to_axle_m",
                                t.cog_to_axle_m,
                                format!(
                                    "must be within [0, {}] (0.9 hitch_to_axle_m)",
                                    0.9 * t.hitch_to_axle_m
                                ),
                            );
                        }
                        if let Some(v) = t.cornering_stiffness_n_per_rad {
                            c.range("trailer", "cornering_stiffness_n_per_rad", v);
                        }
                        if let Some(v) = t.cog_height_m {
                            c.range("trailer", "cog_height_m", v);
                        }
                    }
                    None => c.fail(
                        "vehicle",
                        "kind",
                        "",
                        "needs a [trailer] table (hitch_to_axle_m, mass_kg)",
                    ),
                }
                if let Some(h) = &self.hitch {
                    c.range("hitch", "offset_m", h.offset_m);
                }
                forbid(c, "aero", "", self.aero.is_some());
            }
        }
        let (n, m) = self.design_dims();
        let ctl = &self.controller;
        c.range_list("controller", "q_diag", &ctl.q_diag, Some(n));
        c.range("controller", "r", ctl.r);
        c.range_list("controller", "r_weights", &ctl.r_weights, Some(m));
        c.range("controller", "rho", ctl.rho);
        let mut last = f64::NEG_INFINITY;
        for (i, p) in ctl.schedule.iter().enumerate() {
            let t = format!("controller.schedule[{i}]");
            c.range(&t, "speed_mps", p.speed_mps);
            if p.speed_mps <= last {
                c.fail(
                    &t,
                    "speed_mps",
                    p.speed_mps,
                    "must increase from point to point",
                );
            }
            last = p.speed_mps;
            c.range_list(&t, "q_diag", &p.q_diag, Some(n));
            c.range_list(&t, "r_weights", &p.r_weights, Some(m));
            if let Some(rho) = p.rho {
                c.range(&t, "rho", rho);
            }
        }
        if ctl.tuning == TuningName::Scheduled {
            if self.vehicle.kind == VehicleKind::TruckTrailer {
                c.fail(
                    "controller",
                    "tuning",
                    "\"scheduled\"",
                    "the truck's design model has no forward speed to schedule on",
                );
            } else if ctl.schedule.is_empty() {
                c.fail(
                    "controller",
                    "tuning",
                    "\"scheduled\"",
                    "needs [[controller.schedule]] points (speed_mps, q_diag, r_weights)",
                );
            }
        }
        if self.model.steering == SteeringName::Servo
            && self.vehicle.kind == VehicleKind::TruckTrailer
        {
            c.fail(
                "model",
                "steering",
                "\"servo\"",
                "the truck's design inputs are speed and yaw rate; it has no steering servo",
            );
        }
        if let Some(tau) = self.model.servo_time_constant_s {
            c.range("model", "servo_time_constant_s", tau);
        }
        c.range("model", "steer_rate_weight", self.model.steer_rate_weight);
        let est = &self.estimator;
        c.range_list(
            "estimator",
            "process_noise_density",
            &est.process_noise_density,
            Some(n),
        );
        c.range_list(
            "estimator",
            "initial_variance",
            &est.initial_variance,
            Some(n),
        );
        c.range("estimator", "theta", est.theta);
        c.range("estimator", "servo_noise_density", est.servo_noise_density);
        c.range("estimator", "gate_probability", est.gate_probability);
        let fl = &self.flatness;
        c.range_list("flatness", "poles", &fl.poles, None);
        c.range_list(
            "flatness",
            "disturbance_jerk_density",
            &fl.disturbance_jerk_density,
            None,
        );
        c.range("flatness", "unmatched_filter_s", fl.unmatched_filter_s);
    }
}
