//! What the design models, controllers and filters take from a vehicle file: the model
//! form and parameters per kind, the steering servo's design states, the H∞/LQR
//! tuning (fixed, scheduled or the chapter's), the input and rate limits, and the
//! H∞ Kalman filter's configuration.

use super::*;

impl VehicleSpec {
    /// The design-model form.
    #[must_use]
    pub fn form(&self) -> ModelForm {
        match self.model.form {
            FormName::Full => ModelForm::Full,
            FormName::Affine => ModelForm::Affine,
        }
    }

    /// Car parameters (kind = car; for other kinds the tire stiffness fields are 0).
    #[must_use]
    pub fn car_params(&self) -> CarParams {
        CarParams {
            mass_kg: self.chassis.mass_kg,
            iz_kgm2: self.chassis.iz_kgm2,
            lf_m: self.chassis.lf_m,
            lr_m: self.chassis.lr_m,
            wheel_radius_m: self.wheels.radius_m,
            cf_n_per_rad: self
                .tires
                .front_cornering_stiffness_n_per_rad
                .unwrap_or(0.0),
            cr_n_per_rad: self.tires.rear_cornering_stiffness_n_per_rad.unwrap_or(0.0),
            min_speed_mps: self.model.min_speed_mps,
        }
    }

    /// 4WS parameters.
    #[must_use]
    pub fn ws4_params(&self) -> Ws4Params {
        Ws4Params {
            mass_kg: self.chassis.mass_kg,
            iz_kgm2: self.chassis.iz_kgm2,
            lf_m: self.chassis.lf_m,
            lr_m: self.chassis.lr_m,
            cf_per_rad: self.tires.front_cornering_coeff_per_rad.unwrap_or(0.0),
            cr_per_rad: self.tires.rear_cornering_coeff_per_rad.unwrap_or(0.0),
            drag_kg_per_m: self.aero.as_ref().map_or(0.0, |a| a.drag_kg_per_m),
            min_speed_mps: self.model.min_speed_mps,
        }
    }

    /// Truck–trailer parameters.
    #[must_use]
    pub fn truck_params(&self) -> TruckTrailerParams {
        TruckTrailerParams {
            truck_wheelbase_m: self.chassis.lf_m + self.chassis.lr_m,
            hitch_to_axle_m: self.trailer.as_ref().map_or(1.0, |t| t.hitch_to_axle_m),
        }
    }

    /// The design's servo time constant when `[model] steering = "servo"`, s.
    #[must_use]
    pub fn steering_servo_s(&self) -> Option<f64> {
        (self.model.steering == SteeringName::Servo).then(|| {
            self.model.servo_time_constant_s.unwrap_or(
                crate::plant::rapier::assembly::STEER_DAMPING
                    / crate::plant::rapier::assembly::STEER_STIFFNESS,
            )
        })
    }

    /// The design inputs that are steering angles (car: δ; 4WS: δ_f, δ_r).
    #[must_use]
    pub fn steer_inputs(&self) -> &'static [usize] {
        match self.vehicle.kind {
            VehicleKind::Car => &[1],
            VehicleKind::Ws4 => &[1, 2],
            VehicleKind::TruckTrailer => &[],
        }
    }

    /// The controller tuning `[controller] tuning` names: the fixed weights, the
    /// speed schedule, or the chapter's `Q = I`, `R = 0.01 I`. With
    /// `[model] steering = "servo"` the weights are the actuator-aware model's: per
    /// steering channel `Q` gains 0 on the command `δ_c` and `r·w_δ` on the servo angle
    /// `δ` (the input form's steering cost, moved to the state), the rate `ν` takes
    /// `w_δ`'s place in `R` with weight `steer_rate_weight`, and the disturbance input
    /// `L` has no channel on the commands (they are the controller's own integrators).
    #[must_use]
    pub fn tuning(&self) -> HinfTuning {
        let c = &self.controller;
        let (n, m) = self.design_dims();
        let mut t = match c.tuning {
            TuningName::Fixed | TuningName::Scheduled => {
                HinfTuning::new(c.q_diag.clone(), c.r, c.r_weights.clone(), c.rho)
            }
            TuningName::Chapter => HinfTuning::new(vec![1.0; n], 0.01, vec![1.0; m], c.rho),
        };
        if c.tuning == TuningName::Scheduled && !c.schedule.is_empty() {
            let schedule = Schedule {
                speed_state: 2,
                points: c
                    .schedule
                    .iter()
                    .map(|p| SchedulePoint {
                        speed_mps: p.speed_mps,
                        q_diag: p.q_diag.clone(),
                        r_weights: p.r_weights.clone(),
                        rho: p.rho.unwrap_or(c.rho),
                    })
                    .collect(),
            };
            // The fixed weights in force before the first step: the schedule's lowest.
            (t.q_diag, t.r_weights, t.rho) = schedule.at(0.0);
            t.schedule = Some(schedule);
        }
        if self.steering_servo_s().is_some() {
            let channels = self.steer_inputs();
            let rate_w = self.model.steer_rate_weight;
            let r = t.r;
            let augment = |q: &mut Vec<f64>, w: &mut Vec<f64>| {
                if w.is_empty() {
                    *w = vec![1.0; m];
                }
                for &ch in channels {
                    q.extend([0.0, r * w[ch]]);
                    w[ch] = rate_w;
                }
            };
            augment(&mut t.q_diag, &mut t.r_weights);
            // The commands are the controller's own integrators: no disturbance enters
            // them (L has no column there); the servo angles keep theirs.
            let mut l = vec![1.0; n];
            for _ in channels {
                l.extend([0.0, 1.0]);
            }
            t.disturbance_input = DisturbanceInput::Diagonal(l);
            if let Some(s) = &mut t.schedule {
                for p in &mut s.points {
                    augment(&mut p.q_diag, &mut p.r_weights);
                }
            }
        }
        t
    }

    /// Box limits of the design model's inputs: the actuators' (with
    /// `steering = "servo"`, the steering-rate limit on each rate input).
    #[must_use]
    pub fn input_limits(&self) -> InputLimits {
        let mut lim = self.base_input_limits();
        if self.steering_servo_s().is_some() {
            for (&ch, rate) in self.steer_inputs().iter().zip(self.steer_rate_limits()) {
                lim.lower[ch] = -rate;
                lim.upper[ch] = rate;
            }
        }
        lim
    }

    /// The steering-rate limit of each steering input, rad/s.
    pub(super) fn steer_rate_limits(&self) -> Vec<f64> {
        let rate = self.steering.max_rate_degps.to_radians();
        vec![rate; self.steer_inputs().len()]
    }

    /// Actuator limits of the base model's inputs (the steer angles' box; what the
    /// geometric baselines saturate against).
    #[must_use]
    pub fn base_input_limits(&self) -> InputLimits {
        let steer = self.steering.max_steer_deg.to_radians();
        match self.vehicle.kind {
            VehicleKind::Car => {
                InputLimits::symmetric(&[self.drive.max_torque_nm.unwrap_or(0.0), steer])
            }
            VehicleKind::Ws4 => InputLimits::symmetric(&[
                self.drive.max_traction_n.unwrap_or(0.0),
                steer,
                self.steering.max_rear_steer_deg.unwrap_or(0.0).to_radians(),
            ]),
            VehicleKind::TruckTrailer => {
                let v = self.drive.max_speed_mps.unwrap_or(0.0);
                let w = self.drive.max_yaw_rate_radps.unwrap_or(0.0);
                InputLimits {
                    lower: nalgebra::DVector::from_column_slice(&[-v, -w]),
                    upper: nalgebra::DVector::from_column_slice(&[v, w]),
                }
            }
        }
    }

    /// Steering-rate limits per design input, units/s (`None` for non-steering inputs).
    #[must_use]
    pub fn rate_limits(&self) -> Vec<Option<f64>> {
        let rate = self.steering.max_rate_degps.to_radians();
        if self.steering_servo_s().is_some() {
            // The rates are the inputs: their box is the limit.
            return vec![None; self.design_dims().1];
        }
        match self.vehicle.kind {
            VehicleKind::Car => vec![None, Some(rate)],
            VehicleKind::Ws4 => vec![None, Some(rate), Some(rate)],
            VehicleKind::TruckTrailer => vec![None, None],
        }
    }

    /// Default filter configuration.
    #[must_use]
    pub fn filter_config(&self) -> FilterConfig {
        let e = &self.estimator;
        let (mut noise, mut var) = (e.process_noise_density.clone(), e.initial_variance.clone());
        if self.steering_servo_s().is_some() {
            // Per channel: the command is the integral of the applied rate (exact); the
            // servo angle follows it with the servo's lag and this noise.
            for _ in self.steer_inputs() {
                noise.extend([0.0, e.servo_noise_density]);
                var.extend([1e-12, 1e-6]);
            }
        }
        FilterConfig::diagonal(&noise, &var, e.theta)
    }
}
