//! Contract: references are consistent with the design model and have the shapes their
//! worlds promise.
//! - `x_d(k+1)` is exactly the design model's RK4 response to `u_d(k)` held over the
//!   control period (bit for bit);
//! - curvature is continuous and the speed profile respects its acceleration limit;
//! - a circle settles at yaw rate v/R, a lane change ends 3.5 m over with the original
//!   heading, the 4WS parallel shift moves 2 m sideways without yaw, the truck turn ends
//!   90° to the left.

use std::path::Path;

use agvlab::math::integrate::rk4;
use agvlab::reference::Profiles;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario, Setup};

fn setup(world: &str) -> (Scenario, Setup) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("worlds")
        .join(format!("{world}.toml"));
    let s = Scenario::load(
        &path,
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Model,
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let setup = Setup::new(&s);
    (s, setup)
}

const WORLDS: [&str; 14] = [
    "car_path_1",
    "car_path_2",
    "car_path_3",
    "car_path_4",
    "car_path_5",
    "ws4_path_1",
    "ws4_path_2",
    "ws4_path_3",
    "ws4_path_4",
    "ws4_path_5",
    "ws4_path_6",
    "truck_setpoint_1",
    "truck_setpoint_2",
    "truck_setpoint_3",
];

#[test]
fn reference_is_the_design_models_response_to_its_feedforward() {
    for world in WORLDS {
        let (s, st) = setup(world);
        let dt = 1.0 / s.world.rates.control_hz;
        let r = &st.reference;
        assert_eq!(r.x.len(), s.world.control_steps() + 1);
        for k in (0..r.x.len() - 1).step_by(37) {
            let next = rk4(&st.design, &r.x[k], &r.u[k], dt, s.world.substeps());
            assert_eq!(next, r.x[k + 1], "{world}: step {k}");
        }
        assert!(
            r.x.iter()
                .flatten()
                .chain(r.u.iter().flatten())
                .all(|v| v.is_finite()),
            "{world}"
        );
    }
}

#[test]
fn curvature_is_continuous_and_acceleration_limited() {
    for world in WORLDS {
        let (s, _) = setup(world);
        let p = Profiles::new(&s.world.reference);
        let h = 1e-4;
        let mut worst_jump = 0.0_f64;
        let mut t = 0.0;
        while t < s.world.world.duration_s {
            let (a, b) = (p.at(t), p.at(t + h));
            worst_jump = worst_jump.max((b.kappa - a.kappa).abs());
            assert!(
                a.a.abs() <= s.world.reference.max_accel_mps2 * (1.0 + 1e-9),
                "{world}: accel {} at {t}",
                a.a
            );
            assert!(
                ((b.v - a.v) / h).abs() <= s.world.reference.max_accel_mps2 * 1.001,
                "{world}: dv/dt at {t}"
            );
            t += 0.01;
        }
        // A jump would show as O(κ); a continuous profile moves O(h κ') in h.
        assert!(
            worst_jump < 1e-4,
            "{world}: curvature jumps by {worst_jump}"
        );
    }
}

#[test]
fn paths_have_the_promised_shapes() {
    // Circle: yaw rate v/R at the end.
    let (s, st) = setup("car_path_2");
    let last = st.reference.x.last().expect("samples");
    let want = s.world.reference.speed_mps / s.world.reference.radius_m.expect("radius");
    assert!(
        (last[5] - want).abs() < 0.03 * want,
        "yaw rate {} vs {want}",
        last[5]
    );
    assert!(
        (last[2] - s.world.reference.speed_mps).abs() < 0.05,
        "speed held: {}",
        last[2]
    );
    // Lane change: 3.5 m over, heading back to zero.
    let (_, st) = setup("car_path_3");
    let last = st.reference.x.last().expect("samples");
    assert!(
        (last[1] - 3.5).abs() < 0.5,
        "lane change offset {}",
        last[1]
    );
    assert!(
        last[4].abs() < 0.01,
        "heading after lane change {}",
        last[4]
    );
    // 4WS parallel shift: 2 m sideways, no yaw.
    let (_, st) = setup("ws4_path_6");
    let max_psi = st
        .reference
        .x
        .iter()
        .map(|x| x[4].abs())
        .fold(0.0, f64::max);
    let last = st.reference.x.last().expect("samples");
    assert!((last[1] - 2.0).abs() < 0.1, "shift {}", last[1]);
    assert!(max_psi < 0.005, "yaw during the shift {max_psi}");
    // Truck turn: truck heading +90°.
    let (_, st) = setup("truck_setpoint_2");
    let last = st.reference.x.last().expect("samples");
    assert!(
        (last[2] - std::f64::consts::FRAC_PI_2).abs() < 0.01,
        "truck heading {}",
        last[2]
    );
    // Accelerating straight line: 8 -> 14 m/s.
    let (_, st) = setup("car_path_1");
    let last = st.reference.x.last().expect("samples");
    assert!(
        (last[2] - 14.0).abs() < 0.05 && last[1].abs() < 1e-9,
        "{last}"
    );
}
