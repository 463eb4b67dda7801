//! Contract: a user's truth plant runs in the loop (`sim::run_on_plant`).
//! The plant here is written only against the public API: the car's full model with a
//! first-order steering servo and a steady side wind (0.3 m/s² on `V̇_y`), integrated
//! by RK4 at the physics rate. The shipped H∞ + H∞ KF track the lane change on it; the
//! summary names it; the model–plant gap the loop measures on `V_y` is the wind.

use crate::common::SummaryOf as _;
use agvlab::math::integrate::rk4_step;
use agvlab::model::DynamicModel;
use agvlab::model::ModelForm;
use agvlab::model::car::CarModel;
use agvlab::plant::{BodyPose, Plant, PlantFault, PlantVisual};
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario, Setup};
use agvlab::sim::{Blocks, Outcome};
use nalgebra::DVector;

use crate::common;

/// Side wind, m/s² on `V̇_y`.
const WIND: f64 = 0.3;

struct WindyCar {
    model: CarModel,
    x: DVector<f64>,
    steer: f64,
    servo_s: f64,
}

/// The car with the wind: `ẋ = f(x, u) + [0, 0, 0, WIND, 0, 0]`.
struct Windy(CarModel);

impl DynamicModel for Windy {
    fn state_names(&self) -> &'static [&'static str] {
        self.0.state_names()
    }
    fn input_names(&self) -> &'static [&'static str] {
        self.0.input_names()
    }
    fn angle_states(&self) -> &'static [usize] {
        self.0.angle_states()
    }
    fn f(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        let mut d = self.0.f(x, u);
        d[3] += WIND;
        d
    }
    fn jacobians(&self, x: &DVector<f64>, u: &DVector<f64>) -> agvlab::model::Jacobians {
        self.0.jacobians(x, u)
    }
}

impl Plant for WindyCar {
    fn truth(&self) -> &DVector<f64> {
        &self.x
    }
    fn step(&mut self, u: &DVector<f64>, dt_secs: f64) -> Result<(), PlantFault> {
        // The servo, exactly discretized, then the body with the servo's angle held.
        self.steer += (1.0 - (-dt_secs / self.servo_s).exp()) * (u[1] - self.steer);
        let applied = DVector::from_column_slice(&[u[0], self.steer]);
        let next = rk4_step(&Windy(self.model), &self.x, &applied, dt_secs);
        if !next.iter().all(|v| v.is_finite()) {
            return Err(PlantFault::NonFinite);
        }
        self.x = next;
        Ok(())
    }
    fn derivative(&self, u: &DVector<f64>) -> DVector<f64> {
        Windy(self.model).f(&self.x, &DVector::from_column_slice(&[u[0], self.steer]))
    }
    fn name(&self) -> &str {
        "windy-car"
    }
    fn visual(&self) -> PlantVisual {
        PlantVisual {
            chassis: vec![BodyPose::planar(self.x[0], self.x[1], 0.5, self.x[4])],
            ..PlantVisual::default()
        }
    }
}

fn scenario() -> Scenario {
    common::scenario(
        "car_path_3",
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Model,
    )
}

fn windy(s: &Scenario, servo_s: f64) -> agvlab::sim::RunResult {
    let setup = Setup::new(s);
    let plant = WindyCar {
        model: CarModel::new(s.vehicle.car_params(), ModelForm::Full),
        x: setup.x0_truth.clone(),
        steer: 0.0,
        servo_s,
    };
    let blocks = Blocks::of(s, &setup).expect("shipped blocks");
    agvlab::sim::Run::new(s)
        .blocks(blocks)
        .plant(Box::new(plant))
        .go()
        .expect("runs")
}

#[test]
fn the_loop_runs_on_a_users_plant() {
    let s = scenario();
    let calm = agvlab::sim::run(&s).expect("runs").summary.into_path();
    // Wind only (a servo of 1 µs follows the command within each physics step): the
    // gap the loop measures on V̇_y is the wind.
    let wind = windy(&s, 1e-6).summary.into_path();
    let gap = |r: &agvlab::sim::report::metrics::PathSummary| r.model_plant_gap_rms["vy_mps"];
    // Wind and a 50 ms steering servo.
    let both = windy(&s, 0.05).summary.into_path();
    eprintln!(
        "calm (model plant): RMSE X {:.4} Y {:.4} m, gap V_y {:.2e}; wind: X {:.4} Y {:.4}, gap {:.4}; wind + servo: X {:.4} Y {:.4}, gap {:.4}",
        calm.rmse.x_m,
        calm.rmse.y_m,
        gap(&calm),
        wind.rmse.x_m,
        wind.rmse.y_m,
        gap(&wind),
        both.rmse.x_m,
        both.rmse.y_m,
        gap(&both)
    );
    for r in [&wind, &both] {
        assert_eq!(r.outcome, Outcome::Completed);
        assert_eq!(r.plant, "windy-car");
        assert!(r.rmse.x_m < 0.05 && r.rmse.y_m < 0.10, "{:?}", r.rmse);
        assert!(
            r.rmse.y_m > calm.rmse.y_m,
            "the wind costs lateral accuracy"
        );
    }
    assert!((gap(&wind) - WIND).abs() < 0.05 * WIND, "{}", gap(&wind));
    assert!(gap(&calm) < 0.05 * WIND, "{}", gap(&calm));
    // The servo adds its own gap (the design model steers with the command), in
    // quadrature with the wind's: 0.10 m/s² with the shipped (speed-scheduled) weights.
    let servo_part = (gap(&both).powi(2) - gap(&wind).powi(2)).sqrt();
    assert!(servo_part > 0.05, "{servo_part}");
}
