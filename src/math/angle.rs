//! Angle helpers.

use std::f64::consts::PI;

/// Wraps an angle to `[-π, π)`.
///
/// Used for every angle error (`ψ̂ − ψ_d`, innovations of heading sensors), so that a
/// vehicle at 359° and a reference at 1° are 2° apart, not 358°.
#[must_use]
pub fn wrap_pi(angle_rad: f64) -> f64 {
    if (-PI..PI).contains(&angle_rad) {
        return angle_rad;
    }
    let wrapped = (angle_rad + PI).rem_euclid(2.0 * PI) - PI;
    // rem_euclid can return exactly 2π for tiny negative inputs after rounding.
    if wrapped >= PI {
        wrapped - 2.0 * PI
    } else {
        wrapped
    }
}

/// The angle equal to `angle_rad` modulo 2π that lies nearest `near_rad`: how a heading
/// read as `atan2` (in `(−π, π]`) is made continuous against the previous sample.
///
/// The convention of every series agvlab writes: headings (and every other angle
/// state) are continuous; only *errors* between angles are wrapped ([`wrap_pi`]).
#[must_use]
pub fn unwrap_near(near_rad: f64, angle_rad: f64) -> f64 {
    near_rad + wrap_pi(angle_rad - near_rad)
}

/// `a − b` with the listed (angle) components wrapped to `[-π, π)`: the error between
/// two states whose angles may differ by whole turns.
#[must_use]
pub fn state_difference(
    a: &nalgebra::DVector<f64>,
    b: &nalgebra::DVector<f64>,
    angle_indices: &[usize],
) -> nalgebra::DVector<f64> {
    let mut d = a - b;
    wrap_components(&mut d, angle_indices);
    d
}

/// Wraps the listed components of `v` to `[-π, π)` in place.
pub fn wrap_components(v: &mut nalgebra::DVector<f64>, angle_indices: &[usize]) {
    for &i in angle_indices {
        v[i] = wrap_pi(v[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_near_follows_a_heading_through_many_turns() {
        // A heading turning at 0.3 rad per sample for 100 samples, read through atan2:
        // unwrapping each reading against the previous result recovers it exactly.
        let mut prev = 0.0;
        for k in 1..=100 {
            let truth = 0.3 * f64::from(k);
            let read = truth.sin().atan2(truth.cos());
            prev = unwrap_near(prev, read);
            assert!((prev - truth).abs() < 1e-9, "{k}: {prev} vs {truth}");
        }
        assert!((unwrap_near(7.0, 0.5) - (0.5 + 2.0 * PI)).abs() < 1e-12);
        assert!((unwrap_near(-7.0, 0.5) - (0.5 - 2.0 * PI)).abs() < 1e-12);
        let a = nalgebra::DVector::from_column_slice(&[1.0, 4.0 * PI + 0.1]);
        let b = nalgebra::DVector::from_column_slice(&[0.5, -0.1]);
        let d = state_difference(&a, &b, &[1]);
        assert!(
            (d[0] - 0.5).abs() < 1e-15 && (d[1] - 0.2).abs() < 1e-12,
            "{d}"
        );
    }

    #[test]
    fn wraps_into_half_open_interval() {
        assert!((wrap_pi(3.0 * PI) - (-PI)).abs() < 1e-12);
        assert!((wrap_pi(-3.0 * PI) - (-PI)).abs() < 1e-12);
        assert!((wrap_pi(2.0 * PI + 0.1) - 0.1).abs() < 1e-12);
        assert!((wrap_pi(-0.1) + 0.1).abs() < 1e-15);
        assert!(
            (wrap_pi(359f64.to_radians() - 1f64.to_radians()) + 2f64.to_radians()).abs() < 1e-12
        );
        for k in -50..50 {
            let a = f64::from(k) * 0.37;
            let w = wrap_pi(a);
            assert!((-PI..PI).contains(&w));
            assert!(
                ((a - w) / (2.0 * PI))
                    .round()
                    .mul_add(-2.0 * PI, a - w)
                    .abs()
                    < 1e-9
            );
        }
    }
}
