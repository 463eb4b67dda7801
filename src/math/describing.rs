//! Describing functions: the first-harmonic gain `N(A, ω)` of a nonlinearity driven by
//! `A sin ωt`, for the actuator limits of the steering loop.
//!
//! - [`rate_limiter`]: the output follows the input at a slope of at most `R`. Below
//!   `Aω = R` it passes the sine unchanged (`N = 1`); above, the output lags and, for
//!   `Aω ≫ R`, becomes a triangle wave of amplitude `πR/(2ω)`, whose fundamental is
//!   `4R/(πω)` at −90°. Between, there is no closed form worth its algebra: the
//!   limiter is simulated over periods until periodic and its output's fundamental
//!   taken by quadrature.
//! - [`saturation`]: the classical `N = (2/π)(asin s + s√(1 − s²))`, `s = M/A`, real.

use std::f64::consts::PI;

use nalgebra::Complex;

/// Samples per period of the rate-limiter simulation.
const SAMPLES: usize = 4096;

/// Describing function of a rate limiter of slope `rate` (> 0) for the input
/// `amplitude · sin(ω t)`. It depends on `R/(Aω)` alone (time and amplitude scale out):
/// [`rate_limiter_ratio`].
#[must_use]
pub fn rate_limiter(amplitude: f64, omega: f64, rate: f64) -> Complex<f64> {
    if !(amplitude > 0.0 && omega > 0.0) {
        return Complex::new(1.0, 0.0);
    }
    rate_limiter_ratio(rate / (amplitude * omega))
}

/// The rate limiter's describing function at `s = R/(Aω)` (1 for `s ≥ 1`), by
/// simulating the unit sine `sin τ` through a limiter of slope `s` per radian.
#[must_use]
pub fn rate_limiter_ratio(s: f64) -> Complex<f64> {
    if !(s < 1.0) {
        return Complex::new(1.0, 0.0);
    }
    #[allow(clippy::cast_precision_loss)]
    let h = 2.0 * PI / SAMPLES as f64;
    let step = s.max(0.0) * h;
    let mut y = 0.0_f64;
    let (mut a1, mut b1) = (0.0, 0.0);
    // Three periods to settle (the limiter forgets its start within one), the fourth
    // integrated.
    for k in 0..4 * SAMPLES {
        #[allow(clippy::cast_precision_loss)]
        let t = (k + 1) as f64 * h;
        let (s, c) = t.sin_cos();
        y += (s - y).clamp(-step, step);
        if k >= 3 * SAMPLES {
            b1 += y * s;
            a1 += y * c;
        }
    }
    #[allow(clippy::cast_precision_loss)]
    let scale = 2.0 / SAMPLES as f64;
    Complex::new(b1 * scale, a1 * scale)
}

/// [`rate_limiter_ratio`] tabulated on 400 log-spaced ratios in `[10⁻³, 1]` and
/// interpolated (linearly in `ln s`; below 10⁻³ the triangle-wave limit `4s/π` at −90°):
/// for loops evaluated at thousands of frequencies.
#[derive(Debug, Clone)]
pub struct RateLimiterTable {
    values: Vec<Complex<f64>>,
}

const TABLE_POINTS: usize = 400;
const TABLE_MIN: f64 = 1e-3;

impl Default for RateLimiterTable {
    fn default() -> Self {
        Self::new()
    }
}

impl RateLimiterTable {
    /// Builds the table.
    #[must_use]
    pub fn new() -> Self {
        let values = (0..TABLE_POINTS)
            .map(|i| rate_limiter_ratio(Self::ratio(i)))
            .collect();
        Self { values }
    }

    #[allow(clippy::cast_precision_loss)]
    fn ratio(i: usize) -> f64 {
        TABLE_MIN.powf(1.0 - i as f64 / (TABLE_POINTS - 1) as f64)
    }

    /// `N(A, ω)` for slope `rate`.
    #[must_use]
    pub fn at(&self, amplitude: f64, omega: f64, rate: f64) -> Complex<f64> {
        let s = rate / (amplitude * omega);
        if !(s < 1.0) {
            return Complex::new(1.0, 0.0);
        }
        if s < TABLE_MIN {
            return Complex::new(0.0, -4.0 * s / PI);
        }
        #[allow(clippy::cast_precision_loss)]
        let x = (1.0 - s.ln() / TABLE_MIN.ln()) * (TABLE_POINTS - 1) as f64;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let i = (x.floor() as usize).min(TABLE_POINTS - 2);
        #[allow(clippy::cast_precision_loss)]
        let f = x - i as f64;
        self.values[i] * (1.0 - f) + self.values[i + 1] * f
    }
}

/// Describing function of a saturation at `±limit` (> 0) for the input amplitude
/// `amplitude`.
#[must_use]
pub fn saturation(amplitude: f64, limit: f64) -> f64 {
    if amplitude <= limit {
        return 1.0;
    }
    let s = limit / amplitude;
    2.0 / PI * (s.asin() + s * (1.0 - s * s).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slow_sine_passes_the_rate_limiter() {
        assert_eq!(rate_limiter(0.1, 5.0, 0.6), Complex::new(1.0, 0.0));
        // Just above the threshold the output still all but follows.
        let n = rate_limiter(0.1, 5.0 * 1.001, 0.5);
        assert!((n.norm() - 1.0).abs() < 1e-3 && n.arg().abs() < 0.01, "{n}");
    }

    #[test]
    fn a_fast_sine_becomes_a_triangle_wave() {
        // Aω = 200 R: the triangle wave's fundamental 4R/(πω) behind by (almost) 90°.
        let (a, w, r) = (1.0, 200.0, 1.0);
        let n = rate_limiter(a, w, r);
        let expect = 4.0 * r / (PI * w * a);
        assert!((n.norm() - expect).abs() < 0.01 * expect, "{n} vs {expect}");
        assert!(
            (n.arg().to_degrees() + 90.0).abs() < 5.0,
            "{}",
            n.arg().to_degrees()
        );
    }

    #[test]
    fn the_rate_limiter_lags_more_as_the_input_speeds_up() {
        let lag = |w: f64| -rate_limiter(1.0, w, 1.0).arg();
        let (l2, l4, l8) = (lag(2.0), lag(4.0), lag(8.0));
        assert!(
            0.0 < l2 && l2 < l4 && l4 < l8 && l8 < PI / 2.0,
            "{l2} {l4} {l8}"
        );
    }

    #[test]
    fn the_table_interpolates_the_simulation() {
        let t = RateLimiterTable::new();
        for s in [0.002, 0.05, 0.3, 0.77, 0.99] {
            let (a, b) = (t.at(1.0, 1.0 / s, 1.0), rate_limiter_ratio(s));
            assert!((a - b).norm() < 2e-3, "{s}: {a} vs {b}");
        }
    }

    #[test]
    fn saturation_matches_its_closed_form_limits() {
        assert!((saturation(0.5, 1.0) - 1.0).abs() < 1e-15);
        assert!((saturation(1.0, 1.0) - 1.0).abs() < 1e-15);
        // Far above the limit, a square wave: 4M/(πA).
        let n = saturation(1000.0, 1.0);
        assert!((n - 4.0 / (PI * 1000.0)).abs() < 1e-6, "{n}");
    }
}
