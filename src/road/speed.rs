//! The speed profile of a route: the world's speed, lowered where the curvature asks
//! more lateral acceleration than the limit, `v ≤ √(a_y,max / |κ|)`, and joined by
//! braking and accelerating at the longitudinal limits (a backward pass for braking
//! into a curve, a forward pass for accelerating out of it), on a grid of arc length
//! (each point limited by the largest curvature within half a step of it).

use super::route::Route;

/// Limits of a speed profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimits {
    /// The speed on a straight, m/s.
    pub speed_mps: f64,
    /// The largest lateral acceleration, m/s².
    pub lateral_mps2: f64,
    /// The largest acceleration, m/s².
    pub accel_mps2: f64,
    /// The largest deceleration, m/s² (positive).
    pub decel_mps2: f64,
}

/// Speeds at arc lengths `k · step_m` along a route.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedProfile {
    /// Grid step, m.
    pub step_m: f64,
    /// Speed at each grid point, m/s.
    pub speed_mps: Vec<f64>,
}

impl SpeedProfile {
    /// The profile of `route` under `limits`, on a grid of `step_m`.
    #[must_use]
    pub fn of(route: &Route, limits: &SpeedLimits, step_m: f64) -> Self {
        let length = route.length();
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = (length / step_m).ceil() as usize + 1;
        let mut v: Vec<f64> = (0..n)
            .map(|i| {
                // The largest curvature within half a step each side: a curve that
                // begins between two grid points limits the one before it.
                #[allow(clippy::cast_precision_loss)]
                let at = i as f64 * step_m;
                let k = [at - 0.5 * step_m, at, at + 0.5 * step_m]
                    .into_iter()
                    .map(|a| route.pose(a.clamp(0.0, length)).curvature.abs())
                    .fold(0.0, f64::max);
                let curve = if k > 0.0 {
                    (limits.lateral_mps2 / k).sqrt()
                } else {
                    f64::INFINITY
                };
                limits.speed_mps.min(curve)
            })
            .collect();
        Self::join(&mut v, limits, step_m);
        Self {
            step_m,
            speed_mps: v,
        }
    }

    /// The passes: `v_i² ≤ v_{i±1}² + 2 a Δs` backward with the deceleration, forward
    /// with the acceleration.
    fn join(v: &mut [f64], limits: &SpeedLimits, step: f64) {
        for i in (0..v.len().saturating_sub(1)).rev() {
            v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * limits.decel_mps2 * step).sqrt());
        }
        for i in 1..v.len() {
            v[i] = v[i].min((v[i - 1] * v[i - 1] + 2.0 * limits.accel_mps2 * step).sqrt());
        }
    }

    /// The speed at arc length `a` (linear between grid points).
    #[must_use]
    pub fn at(&self, a: f64) -> f64 {
        let x = (a / self.step_m).max(0.0);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let i = (x.floor() as usize).min(self.speed_mps.len().saturating_sub(1));
        let j = (i + 1).min(self.speed_mps.len() - 1);
        #[allow(clippy::cast_precision_loss)]
        let f = (x - i as f64).clamp(0.0, 1.0);
        self.speed_mps[i] * (1.0 - f) + self.speed_mps[j] * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::{Leg, Network};
    use std::path::Path;

    /// 200 m of straight, then an arc of radius 50 m: at 2 m/s² the curve allows
    /// 10 m/s; the straight's 20 m/s brakes to it at 3 m/s² over (20² − 10²)/(2·3) =
    /// 50 m before the curve.
    #[test]
    fn curves_lower_the_speed_and_braking_reaches_it_in_time() {
        let lanes = r#"<lanes><laneSection s="0"><center><lane id="0" type="none"/></center>
            <right><lane id="-1" type="driving"><width sOffset="0" a="0" b="0" c="0" d="0"/></lane></right>
          </laneSection></lanes>"#;
        let text = format!(
            r#"<OpenDRIVE><header revMajor="1" revMinor="6"/>
  <road id="1" length="300" junction="-1">
    <planView>
      <geometry s="0" x="0" y="0" hdg="0" length="200"><line/></geometry>
      <geometry s="200" x="200" y="0" hdg="0" length="100"><arc curvature="0.02"/></geometry>
    </planView>{lanes}
  </road>
</OpenDRIVE>"#
        );
        let net = Network::parse(Path::new("s.xodr"), &text).expect("reads");
        let route = Route::new(
            &net,
            &[Leg {
                road: "1".into(),
                lane: -1,
            }],
        )
        .expect("route");
        let limits = SpeedLimits {
            speed_mps: 20.0,
            lateral_mps2: 2.0,
            accel_mps2: 1.0,
            decel_mps2: 3.0,
        };
        let p = SpeedProfile::of(&route, &limits, 0.5);
        assert!((p.at(100.0) - 20.0).abs() < 1e-12);
        assert!((p.at(250.0) - 10.0).abs() < 1e-9);
        // Braking starts 50 m before the curve: v² = 10² + 2·3·(200 − a).
        for a in [150.0_f64, 170.0, 190.0] {
            let want = (100.0 + 6.0 * (200.0 - a)).sqrt();
            assert!((p.at(a) - want).abs() < 0.05, "{a}: {} vs {want}", p.at(a));
        }
        assert!((p.at(149.0) - 20.0).abs() < 0.05);
        // Never above either limit.
        for (i, v) in p.speed_mps.iter().enumerate() {
            #[allow(clippy::cast_precision_loss)]
            let k = route.pose(i as f64 * 0.5).curvature.abs();
            assert!(*v <= 20.0 + 1e-12 && v * v * k <= 2.0 + 1e-9);
        }
    }
}
