//! What the sensors mounted on the chassis read of the truth plant's body: a GNSS
//! antenna's position at its lever arm (so roll, pitch and yaw move it), an IMU's yaw
//! rate and specific force in its own frame (gravity, roll and pitch included), and the
//! wheels' spin angles the encoders count.

use nalgebra::{DVector, Vector3};

use super::model::Geometry;
use crate::model::GRAVITY_MPS2;
use crate::plant::BodyMotion;

/// The antenna's horizontal position at `lever` (body frame) on the body.
#[must_use]
pub fn antenna(m: &BodyMotion, lever: [f64; 3]) -> DVector<f64> {
    let p = m.position + m.rotation * Vector3::from(lever);
    DVector::from_column_slice(&[p.x, p.y])
}

/// The IMU at `lever`: `[ω_z, f_x, f_y]` in its frame (the body's axes), with the
/// specific force `f = a_P − g` of the point `P` (`a_P = a + α × ρ + ω × (ω × ρ)`,
/// `g = (0, 0, −9.81)` m/s² in the world). The suite hands it the mean accelerations
/// over the IMU's sample period (a real IMU reports its integrated velocity change per
/// sample, not the instantaneous acceleration of the last millisecond).
#[must_use]
pub fn imu(m: &BodyMotion, lever: [f64; 3]) -> DVector<f64> {
    let rho = m.rotation * Vector3::from(lever);
    let w = m.angular_velocity;
    let a_p = m.acceleration + m.angular_acceleration.cross(&rho) + w.cross(&w.cross(&rho));
    let f_world = a_p + Vector3::new(0.0, 0.0, GRAVITY_MPS2);
    let inv = m.rotation.inverse();
    let f = inv * f_world;
    let w_body = inv * w;
    DVector::from_column_slice(&[w_body.z, f.x, f.y])
}

/// Each wheel's rolling rate of the body's motion, rad/s, without slip (a plant
/// without spinning wheels): the wheel centre's velocity along the wheel, steered by
/// `steer = (front, rear)`.
#[must_use]
pub fn rolling_rates(m: &BodyMotion, g: &Geometry, steer: (f64, f64)) -> [f64; 4] {
    let inv = m.rotation.inverse();
    let v = inv * m.velocity;
    let r = (inv * m.angular_velocity).z;
    let mut out = [0.0; 4];
    for (o, &(xw, yw)) in out.iter_mut().zip(g.wheels().iter()) {
        let delta = if xw > 0.0 { steer.0 } else { steer.1 };
        let (s, c) = delta.sin_cos();
        *o = ((v.x - r * yw) * c + (v.y + r * xw) * s) / g.wheel_radius_m;
    }
    out
}

/// An encoder of `ticks_per_rev` (0: continuous) on each wheel: the rate it reports
/// from the angles at the start and the end of a sample period `period_s`, rad/s —
/// whole ticks counted, times the tick's angle, over the period.
#[must_use]
pub fn encoder_rates(before: &[f64], after: &[f64], ticks_per_rev: f64, period_s: f64) -> Vec<f64> {
    before
        .iter()
        .zip(after)
        .map(|(a, b)| {
            if ticks_per_rev > 0.0 {
                let tick = std::f64::consts::TAU / ticks_per_rev;
                ((b / tick).floor() - (a / tick).floor()) * tick / period_s
            } else {
                (b - a) / period_s
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn at_rest() -> BodyMotion {
        BodyMotion::planar(0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    }

    #[test]
    fn an_imu_at_rest_reads_gravity_through_its_tilt() {
        // Level: no horizontal specific force. Rolled by φ (right side down): f_y =
        // g sin φ... with the body's y axis tilted up on the left, gravity's reaction
        // points up the world z, whose body-y component is +g sin φ.
        let mut m = at_rest();
        assert!(imu(&m, [0.0; 3]).iter().all(|v| v.abs() < 1e-12));
        let phi = 0.05;
        m.rotation = UnitQuaternion::from_euler_angles(phi, 0.0, 0.0);
        let y = imu(&m, [0.0; 3]);
        assert!((y[2] - GRAVITY_MPS2 * phi.sin()).abs() < 1e-12, "{y}");
        // Pitched nose down by θ (positive about y in Z-up, X-forward: the nose goes
        // down): the reaction to gravity has a body-x component −g sin θ.
        m.rotation = UnitQuaternion::from_euler_angles(0.0, phi, 0.0);
        let y = imu(&m, [0.0; 3]);
        assert!((y[1] + GRAVITY_MPS2 * phi.sin()).abs() < 1e-12, "{y}");
    }

    #[test]
    fn an_imu_off_the_centre_of_a_steady_turn_reads_the_centripetal_acceleration() {
        // Steady turn: V_x = 10 m/s, r = 0.5 rad/s, no side slip: a_y = r V_x at the CoG;
        // an IMU 1 m ahead also sees −r² × 1 m along x.
        let m = BodyMotion::planar(0.0, 0.0, 0.0, 10.0, 0.0, 0.5, 0.0, 0.0, 0.0);
        let y = imu(&m, [1.0, 0.0, 0.0]);
        assert!((y[0] - 0.5).abs() < 1e-12);
        assert!((y[1] + 0.25).abs() < 1e-12, "{y}");
        assert!((y[2] - 5.0).abs() < 1e-12, "{y}");
    }

    #[test]
    fn an_antenna_on_a_rolled_body_moves_sideways() {
        let mut m = at_rest();
        m.rotation = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0);
        let p = antenna(&m, [0.0, 0.0, 1.5]);
        // Rolled right side down (positive about x): the top moves to −y.
        assert!((p[1] + 1.5 * 0.1f64.sin()).abs() < 1e-12, "{p}");
    }

    #[test]
    fn an_encoder_counts_whole_ticks() {
        // 100 ticks per turn, 0.355 turns in 0.1 s: 35 ticks counted.
        let tau = std::f64::consts::TAU;
        let r = encoder_rates(&[0.0], &[0.355 * tau], 100.0, 0.1);
        assert!((r[0] - 35.0 * tau / 100.0 / 0.1).abs() < 1e-9, "{r:?}");
        let r = encoder_rates(&[0.0], &[0.355 * tau], 0.0, 0.1);
        assert!((r[0] - 0.355 * tau / 0.1).abs() < 1e-9);
    }
}
