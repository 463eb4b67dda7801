//! The unit's variables as the model description lists them: the parameters (the
//! initial state, friction, physics rate, seed), the inputs (`series.csv`'s `u_*`
//! names), the outputs (its `truth_*` names, attitude, tire forces and slips, servo
//! angles, and with `--sensors` each sensor's latest reading), each with its unit,
//! description, start and range.

use super::definition::{
    Definition, DefinitionError, FRICTION_RANGE, PHYSICS_HZ_RANGE, SPEED_RANGE,
};
use super::vocabulary::{Causality, Param, Slot, Type, Variable};
use crate::files::vehicle::{VehicleKind, VehicleSpec};
use crate::model::car::CarModel;
use crate::model::truck_trailer::TrailerAxleModel;
use crate::model::ws4::Ws4Model;
use crate::model::{DynamicModel, ModelForm};

/// The model's state and input names for a vehicle kind (the base design model's:
/// `series.csv`'s `truth_*` and `u_*` columns without the prefix).
pub(super) fn design_names(
    vehicle: &VehicleSpec,
) -> (&'static [&'static str], &'static [&'static str]) {
    match vehicle.vehicle.kind {
        VehicleKind::Car => {
            let m = CarModel::new(vehicle.car_params(), ModelForm::Full);
            (m.state_names(), m.input_names())
        }
        VehicleKind::Ws4 => {
            let m = Ws4Model::new(vehicle.ws4_params(), ModelForm::Full);
            (m.state_names(), m.input_names())
        }
        VehicleKind::TruckTrailer => {
            let m = TrailerAxleModel {
                params: vehicle.truck_params(),
            };
            (m.state_names(), m.input_names())
        }
    }
}

/// The unit of a variable name's suffix (agvlab's names end in their unit).
pub(super) fn unit_of(name: &str) -> &'static str {
    const SUFFIXES: [(&str, &str); 9] = [
        ("_mps2", "m/s2"),
        ("_mps", "m/s"),
        ("_radps", "rad/s"),
        ("_rad", "rad"),
        ("_nm", "N.m"),
        ("_n", "N"),
        ("_m", "m"),
        ("_hz", "Hz"),
        ("_s", "s"),
    ];
    SUFFIXES
        .iter()
        .find(|(s, _)| name.ends_with(s))
        .map_or("", |(_, u)| u)
}

/// What a design state is, for the description.
pub(super) fn describe_state(kind: VehicleKind, name: &str) -> String {
    let truck = kind == VehicleKind::TruckTrailer;
    let what = match name {
        "x_m" => "X of the CoG, world frame",
        "y_m" => "Y of the CoG, world frame",
        "vx_mps" => "longitudinal velocity of the CoG, body frame",
        "vy_mps" => "lateral velocity of the CoG, body frame",
        "r_radps" => "yaw rate",
        "xi_m" => "X of the trailer axle's centre, world frame",
        "yi_m" => "Y of the trailer axle's centre, world frame",
        "theta_rad" if truck => "heading of the tractor",
        "psi_rad" if truck => "heading of the trailer",
        "psi_rad" | "theta_rad" => "heading (yaw angle), continuous over turns",
        _ => "",
    };
    if what.is_empty() {
        format!("truth: {name}")
    } else {
        format!("truth: {what}")
    }
}

/// What an input is, for the description.
pub(super) fn describe_input(name: &str) -> String {
    match name {
        "torque_nm" => "drive torque, in all, split over the driven wheels (negative brakes)",
        "steer_rad" => "front road-wheel steer command (the steering servo tracks it)",
        "traction_n" => "traction force of each axle",
        "steer_front_rad" => "front road-wheel steer command (the steering servo tracks it)",
        "steer_rear_rad" => "rear road-wheel steer command (the steering servo tracks it)",
        "v_mps" => "speed command of the tractor (the plant's (v, omega) adapter turns it into drive torque)",
        "omega_radps" => "yaw-rate command of the tractor (the adapter turns it into a steer angle)",
        _ => name,
    }
    .to_owned()
}

impl Definition {
    #[allow(clippy::too_many_lines)]
    pub(super) fn make_variables(&self) -> Result<Vec<Variable>, DefinitionError> {
        let d = &self.defaults;
        let truck = self.kind == VehicleKind::TruckTrailer;
        let mut v = Vec::new();
        let mut param = |name: &str,
                         ty: Type,
                         description: &str,
                         start: f64,
                         range: Option<(f64, f64)>,
                         p: Param| {
            v.push(Variable {
                name: name.to_owned(),
                ty,
                causality: Causality::Parameter,
                unit: unit_of(name),
                description: description.to_owned(),
                start: Some(start),
                range,
                slot: Slot::Param(p),
            });
        };
        let (pos, heading) = if truck {
            (
                "the tractor's rear-axle centre",
                "initial heading of the tractor",
            )
        } else {
            ("the CoG", "initial heading")
        };
        param(
            "initial_x_m",
            Type::Real,
            &format!("initial X of {pos}, world frame"),
            d.x_m,
            None,
            Param::X,
        );
        param(
            "initial_y_m",
            Type::Real,
            &format!("initial Y of {pos}, world frame"),
            d.y_m,
            None,
            Param::Y,
        );
        param(
            "initial_heading_rad",
            Type::Real,
            heading,
            d.heading_rad,
            None,
            Param::Heading,
        );
        if truck {
            param(
                "initial_trailer_heading_rad",
                Type::Real,
                "initial heading of the trailer (on the hitch)",
                d.trailer_heading_rad,
                None,
                Param::TrailerHeading,
            );
        }
        param(
            "initial_speed_mps",
            Type::Real,
            "initial forward speed (rolling wheels, straight ahead)",
            d.speed_mps,
            Some(SPEED_RANGE),
            Param::Speed,
        );
        param(
            "friction_coefficient",
            Type::Real,
            "tire-road friction where no ground patch or road lane sets its own",
            d.friction,
            Some(FRICTION_RANGE),
            Param::Friction,
        );
        param(
            "physics_hz",
            Type::Real,
            "physics rate; a communication step must be a whole number of physics steps",
            d.physics_hz,
            Some(PHYSICS_HZ_RANGE),
            Param::PhysicsHz,
        );
        param(
            "seed",
            Type::Integer,
            "seed of the terrain's random profile and the disturbances' noise",
            f64::from(d.seed),
            Some((0.0, f64::from(i32::MAX))),
            Param::Seed,
        );
        let (states, inputs) = design_names(&self.file.vehicle);
        let limits = self.file.vehicle.base_input_limits();
        for (i, name) in inputs.iter().enumerate() {
            let full = format!("u_{name}");
            let start = if truck && i == 0 { d.speed_mps } else { 0.0 };
            v.push(Variable {
                unit: unit_of(&full),
                description: format!("{}; held over the step", describe_input(name)),
                name: full,
                ty: Type::Real,
                causality: Causality::Input,
                start: Some(start.clamp(limits.lower[i], limits.upper[i])),
                range: Some((limits.lower[i], limits.upper[i])),
                slot: Slot::Input(i),
            });
        }
        let (mut reals, mut ints) = (0, 0);
        let mut output = |v: &mut Vec<Variable>, name: String, description: String, ty: Type| {
            let slot = if ty == Type::Real {
                reals += 1;
                Slot::Output(reals - 1)
            } else {
                ints += 1;
                Slot::IntOutput(ints - 1)
            };
            v.push(Variable {
                unit: unit_of(&name),
                name,
                ty,
                causality: Causality::Output,
                description,
                start: None,
                range: None,
                slot,
            });
        };
        for name in states {
            output(
                &mut v,
                format!("truth_{name}"),
                describe_state(self.kind, name),
                Type::Real,
            );
        }
        if truck {
            output(
                &mut v,
                "tractor_x_m".into(),
                "X of the tractor's rear-axle centre".into(),
                Type::Real,
            );
            output(
                &mut v,
                "tractor_y_m".into(),
                "Y of the tractor's rear-axle centre".into(),
                Type::Real,
            );
            output(
                &mut v,
                "tractor_speed_mps".into(),
                "forward speed of the tractor's rear-axle centre".into(),
                Type::Real,
            );
            output(
                &mut v,
                "tractor_yaw_rate_radps".into(),
                "yaw rate of the tractor".into(),
                Type::Real,
            );
        }
        output(&mut v, "z_m".into(), "height of the reference point (car, 4WS: the CoG; truck: the tractor's rear-axle centre)".into(), Type::Real);
        output(
            &mut v,
            "roll_rad".into(),
            "chassis roll (Z-Y-X), positive right side down".into(),
            Type::Real,
        );
        output(
            &mut v,
            "pitch_rad".into(),
            "chassis pitch (Z-Y-X), positive nose down".into(),
            Type::Real,
        );
        output(
            &mut v,
            "servo_front_rad".into(),
            "front road-wheel steer angle (the steering servo's)".into(),
            Type::Real,
        );
        if self.kind == VehicleKind::Ws4 {
            output(
                &mut v,
                "servo_rear_rad".into(),
                "rear road-wheel steer angle (the steering servo's)".into(),
                Type::Real,
            );
        }
        let corners = self.build(&self.defaults).corner_names();
        let mut unique = corners.clone();
        unique.sort();
        unique.dedup();
        if unique.len() != corners.len() {
            return Err(DefinitionError(format!(
                "the plant's corners do not have distinct names: {}",
                corners.join(", ")
            )));
        }
        for c in &corners {
            for (q, what) in [
                ("fx_n", "longitudinal tire force (wheel frame)"),
                ("fy_n", "lateral tire force (wheel frame)"),
                ("fz_n", "normal load"),
                ("slip_angle_rad", "slip angle"),
                ("slip_ratio", "slip ratio"),
            ] {
                output(
                    &mut v,
                    format!("tire_{c}_{q}"),
                    format!("{what} of wheel {c}"),
                    Type::Real,
                );
            }
        }
        output(
            &mut v,
            "wheels_lifted".into(),
            "wheels without ground contact load".into(),
            Type::Integer,
        );
        if let (Some(suite), Some(b)) = (self.sensor_suite(d.seed), &self.world_scenario) {
            use crate::estimate::MeasurementModel as _;
            for (i, (sensor, spec)) in suite.sensors().iter().zip(&b.0.world.sensors).enumerate() {
                let kind = spec.kind.as_str();
                let at = format!("sensor{i}_{kind}");
                for channel in sensor.model.output_names() {
                    output(
                        &mut v,
                        format!("{at}_{channel}"),
                        format!(
                            "sensors[{i}] ({kind}): {channel} of the latest reading to arrive (NaN before the first)"
                        ),
                        Type::Real,
                    );
                }
                output(
                    &mut v,
                    format!("{at}_t_valid_s"),
                    format!(
                        "sensors[{i}] ({kind}): the instant the latest reading is valid for (its latency before it arrived)"
                    ),
                    Type::Real,
                );
                output(
                    &mut v,
                    format!("{at}_count"),
                    format!("sensors[{i}] ({kind}): readings arrived so far"),
                    Type::Integer,
                );
            }
        }
        Ok(v)
    }
}
