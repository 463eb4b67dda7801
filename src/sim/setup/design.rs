//! What the controller and the estimator are designed on, built from a scenario
//! ([`Setup`]): the design model (the file's form, the mismatched parameters), the truth
//! model of the design-model plant, the coordinates of truth and design states, the
//! initial truth and the reference — for the path loop or the §8.5 velocity loop
//! ([`Mode`]).

use nalgebra::DVector;

use super::choices::ControllerChoice;
use super::scenario::{Scenario, ScenarioError};
use crate::files::vehicle::VehicleKind;
use crate::model::ModelForm;
use crate::model::any::AnyModel;
use crate::model::car::CarModel;
use crate::model::truck_trailer::{TrailerAxleModel, TruckTrailerModel};
use crate::model::velocity3::Velocity3Model;
use crate::model::ws4::Ws4Model;
use crate::reference::flat::{self, FlatSetpoints};
use crate::reference::{self, Reference};
use crate::sensors::Coordinates;

/// The path reference of a `velocity` world for the car: the design model under the
/// flatness law (no disturbance) along the flat reference of the setpoints.
fn velocity_reference(
    s: &Scenario,
    design: &CarModel,
    x0: &DVector<f64>,
    dt: f64,
    steps: usize,
    sub: usize,
) -> Reference {
    use crate::control::flatness::{FlatnessController, FlatnessGains};
    let v3 = Velocity3Model::new(design.params, ModelForm::Affine);
    let flat = crate::reference::flat::build(&s.world.reference, &v3, dt, steps).ok();
    let poles = s.vehicle.flatness.poles;
    let ctl = FlatnessController::new(
        v3,
        FlatnessGains::from_poles(poles[0], poles[1]),
        Some(s.limits()),
    );
    let mut x = x0.clone();
    if let Some(first) = flat.as_ref().and_then(|f| f.states.first()) {
        x[2] = first[0];
        x[3] = first[1];
        x[5] = first[2];
    }
    let mut xs = Vec::with_capacity(steps + 1);
    let mut us = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let vel = DVector::from_column_slice(&[x[2], x[3], x[5]]);
        let fr = flat
            .as_ref()
            .and_then(|f| f.flat.get(k).copied())
            .unwrap_or_default();
        let u = ctl
            .step(&vel, None, &fr, [0.0, 0.0])
            .map_or_else(|_| DVector::zeros(2), |st| st.u);
        xs.push(x.clone());
        if k < steps {
            x = crate::math::integrate::rk4(design, &x, &u, dt, sub);
        }
        us.push(u);
    }
    Reference {
        dt_s: dt,
        x: xs,
        u: us,
    }
}

/// Which loop a scenario runs: the path loop (every controller but flatness) or the
/// §8.5 velocity loop (flatness control of `[V_x, V_y, r]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Pose tracking of the world's reference path.
    Path,
    /// Velocity tracking of the flat setpoints.
    Velocity,
}

/// The models and initial conditions built from a scenario.
#[derive(Debug, Clone)]
pub struct Setup {
    /// What the controller and estimator know (mismatched parameters, file's form).
    pub design: AnyModel,
    /// The truth model of the model plant (full form, the file's parameters).
    pub truth: AnyModel,
    /// Coordinates of truth and design states.
    pub coords: Coordinates,
    /// Initial truth state (plant coordinates).
    pub x0_truth: DVector<f64>,
    /// The reference.
    pub reference: Reference,
    /// The velocity loop's flat-output reference (the flatness law tracks it; `None`
    /// in the path loop).
    pub flat_reference: Option<FlatSetpoints>,
}

impl Setup {
    /// The setup of the loop the scenario's controller runs in: [`Setup::velocity`]
    /// for flatness control, [`Setup::new`] for every other.
    ///
    /// # Errors
    /// As [`Setup::velocity`].
    pub fn of(s: &Scenario) -> Result<Self, ScenarioError> {
        if s.run.controller == ControllerChoice::Flatness {
            Self::velocity(s)
        } else {
            Ok(Self::new(s))
        }
    }

    /// Which loop this setup is for.
    #[must_use]
    pub fn mode(&self) -> Mode {
        if self.flat_reference.is_some() {
            Mode::Velocity
        } else {
            Mode::Path
        }
    }

    /// The path loop's models, reference and initial states.
    #[must_use]
    pub fn new(s: &Scenario) -> Self {
        let w = &s.world;
        let dt = 1.0 / w.rates.control_hz;
        let steps = w.control_steps();
        let sub = w.substeps();
        let o = &w.initial_offset;
        // Car and 4WS: design state [X, Y, V_x, V_y, ψ, r], the reference starts at the
        // origin at its initial speed, the truth at the world's offset from it.
        let planar_x0 =
            DVector::from_column_slice(&[0.0, 0.0, w.reference.speed_mps, 0.0, 0.0, 0.0]);
        // The truth starts at the world's offset from the reference's first sample.
        let planar = |design: AnyModel, truth: AnyModel, reference: Reference| {
            let r0 = reference.x[0].clone();
            Self {
                design,
                truth,
                coords: Coordinates::Planar,
                x0_truth: DVector::from_column_slice(&[
                    r0[0] + o.x_m,
                    r0[1] + o.y_m,
                    r0[2] + o.speed_mps,
                    0.0,
                    r0[4] + o.heading_rad,
                    0.0,
                ]),
                reference,
                flat_reference: None,
            }
        };
        // A road world: the route's samples, shared by every vehicle's reference.
        let road = s.road.as_ref().zip(w.road.as_ref()).map(|(track, spec)| {
            let profile = reference::road::speed_profile(
                track,
                &w.reference,
                spec.lateral_accel_mps2,
                spec.decel_mps2,
            );
            reference::road::samples(track, &profile, spec.start_m, dt, steps, sub)
        });
        match s.vehicle.vehicle.kind {
            kind @ (VehicleKind::Car | VehicleKind::Ws4) => {
                // The design model, the plant's truth model and the reference: the
                // route's (a road world), the flatness law's along velocity setpoints
                // (the car: a consistent (x_d, u_d) for the path-tracking controllers'
                // comparison with flatness control), else the world's path with the
                // vehicle's feed-forward.
                let velocity = w.reference.path == crate::reference::PathKind::Velocity;
                let (design, truth, reference) = if kind == VehicleKind::Car {
                    let p = s.design_car_params();
                    let design = CarModel::new(p, s.vehicle.form());
                    let reference = match &road {
                        Some(samples) => reference::road::car(&p, samples, dt),
                        None if velocity => {
                            velocity_reference(s, &design, &planar_x0, dt, steps, sub)
                        }
                        None => path_reference(s, &design, &planar_x0, |prof, xd| {
                            reference::car_feedforward(&p, prof, xd)
                        }),
                    };
                    let truth = CarModel::new(s.vehicle.car_params(), ModelForm::Full);
                    (AnyModel::Car(design), AnyModel::Car(truth), reference)
                } else {
                    let p = s.design_ws4_params();
                    let design = Ws4Model::new(p, s.vehicle.form());
                    let reference = match &road {
                        Some(samples) => reference::road::ws4(&p, samples, dt),
                        None => path_reference(s, &design, &planar_x0, |prof, xd| {
                            reference::ws4_feedforward(&p, prof, xd)
                        }),
                    };
                    let truth = Ws4Model::new(s.vehicle.ws4_params(), ModelForm::Full);
                    (AnyModel::Ws4(design), AnyModel::Ws4(truth), reference)
                };
                let (design, reference) = steering_design(s, design, reference);
                planar(design, truth, reference)
            }
            VehicleKind::TruckTrailer => {
                let params = s.vehicle.truck_params();
                let design = TrailerAxleModel { params };
                let reference = if let Some(samples) = &road {
                    reference::road::truck(params.hitch_to_axle_m, samples, dt)
                } else {
                    path_reference(s, &design, &DVector::zeros(4), |prof, _| {
                        reference::truck_feedforward(prof)
                    })
                };
                let r0 = &reference.x[0];
                let start = DVector::from_column_slice(&[
                    r0[0] + o.x_m,
                    r0[1] + o.y_m,
                    r0[2] + o.heading_rad,
                    r0[3] + o.heading_rad,
                ]);
                Self {
                    design: AnyModel::TrailerAxle(design),
                    truth: AnyModel::TruckTrailer(TruckTrailerModel { params }),
                    coords: Coordinates::Truck {
                        hitch_to_axle_m: params.hitch_to_axle_m,
                    },
                    x0_truth: design.to_full(&start),
                    reference,
                    flat_reference: None,
                }
            }
        }
    }

    /// The velocity loop's models and reference (§8.5; `--controller flatness`): the
    /// 3-DOF design model `[V_x, V_y, r]` (affine form, the design parameters), the
    /// car's full model as the truth, the flat setpoint reference and its state
    /// reference; the truth starts at the first reference sample with the world's
    /// offset. The reference has no feed-forward input (`u_d = 0`): the flatness law
    /// computes its own.
    ///
    /// # Errors
    /// [`ScenarioError::Unavailable`] for a vehicle other than the car or setpoints the
    /// flat map cannot invert.
    pub fn velocity(s: &Scenario) -> Result<Self, ScenarioError> {
        let w = &s.world;
        if s.vehicle.vehicle.kind != VehicleKind::Car {
            return Err(ScenarioError::Unavailable(
                "flatness control is defined for the car's 3-DOF model".to_owned(),
            ));
        }
        let dt = 1.0 / w.rates.control_hz;
        let model = Velocity3Model::new(s.design_car_params(), ModelForm::Affine);
        let refs = flat::build(&w.reference, &model, dt, w.control_steps())
            .map_err(|e| ScenarioError::Unavailable(format!("velocity reference: {e}")))?;
        let r0 = refs
            .states
            .first()
            .copied()
            .unwrap_or([w.reference.speed_mps, 0.0, 0.0]);
        let o = &w.initial_offset;
        let x0_truth = DVector::from_column_slice(&[
            o.x_m,
            o.y_m,
            r0[0] + o.speed_mps,
            r0[1],
            o.heading_rad,
            r0[2],
        ]);
        let reference = Reference {
            dt_s: dt,
            x: refs
                .states
                .iter()
                .map(|x| DVector::from_column_slice(x))
                .collect(),
            u: vec![DVector::zeros(2)],
        };
        Ok(Self {
            design: AnyModel::Velocity3(model),
            truth: AnyModel::Car(CarModel::new(s.vehicle.car_params(), ModelForm::Full)),
            coords: Coordinates::Planar,
            x0_truth,
            reference,
            flat_reference: Some(refs),
        })
    }

    /// The speed the Rapier plant starts rolling at besides the truth state: the truck's
    /// kinematic state has none, so it starts at `v_d(0)` (the first input of its
    /// reference; unused for the car and the 4WS vehicle, whose state holds it).
    #[must_use]
    pub fn initial_speed(&self) -> f64 {
        self.reference.at(0).1.get(0).copied().unwrap_or(0.0)
    }

    /// The initial truth in design coordinates.
    #[must_use]
    pub fn x0_design(&self) -> DVector<f64> {
        self.design_state(&self.x0_truth)
    }

    /// The design-coordinate state of a plant-coordinate truth (the velocity loop's
    /// 3-DOF model: `[V_x, V_y, r]` of the car's state; the actuator-aware model: the
    /// truth of the rate-steered plant, [`crate::plant::actuated::RateSteered`], whose
    /// actuator states a base truth lacks and takes from the reference's start).
    #[must_use]
    pub fn design_state(&self, truth: &DVector<f64>) -> DVector<f64> {
        match (&self.coords, &self.design) {
            (Coordinates::Planar, AnyModel::Velocity3(_)) => {
                DVector::from_column_slice(&[truth[2], truth[3], truth[5]])
            }
            (Coordinates::Planar, AnyModel::Actuated(m))
                if truth.len() < crate::model::DynamicModel::nx(m) =>
            {
                let mut x = self.reference.at(0).0.clone();
                x.rows_mut(0, truth.len()).copy_from(truth);
                x
            }
            (Coordinates::Planar, _) => truth.clone(),
            (Coordinates::Truck { .. }, _) => TrailerAxleModel::from_full(truth),
        }
    }

    /// Whether design states 0 and 1 are the tracked point's position (the path
    /// loop's models; the divergence, stuck and cross-track figures use them).
    #[must_use]
    pub fn tracks_position(&self) -> bool {
        !matches!(self.design, AnyModel::Velocity3(_))
    }
}

/// The design model and reference with `[model] steering = "servo"`: the
/// actuator-aware model over `base` and its reference ([`reference::with_servo`]);
/// else `base` and `reference` as they are.
fn steering_design(s: &Scenario, base: AnyModel, reference: Reference) -> (AnyModel, Reference) {
    match base.with_servo(s.vehicle.steering_servo_s()) {
        AnyModel::Actuated(m) => (AnyModel::Actuated(m), reference::with_servo(&reference, &m)),
        other => (other, reference),
    }
}

/// The world's path as the reference of `design` from `x0`, with the feed-forward
/// `feedforward(profile, x_d)` held over each control period ([`reference::build`]).
fn path_reference<M: crate::model::DynamicModel>(
    s: &Scenario,
    design: &M,
    x0: &DVector<f64>,
    feedforward: impl Fn(&reference::ProfileSample, &DVector<f64>) -> DVector<f64>,
) -> Reference {
    let w = &s.world;
    reference::build(
        design,
        &w.reference,
        x0.clone(),
        1.0 / w.rates.control_hz,
        w.control_steps(),
        w.substeps(),
        feedforward,
    )
}
