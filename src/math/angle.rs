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
