//! Stability margins of a single-loop transfer function `L(jω)` (negative feedback,
//! critical point −1): gain margin at the phase crossovers, phase margin at the gain
//! crossovers, and the delay margin `PM / ω_c` (the smallest over the crossovers).

use nalgebra::Complex;

/// The margins of one loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// Gain margin, dB (`−20 log₁₀ |L|` at the phase crossover closest to instability;
    /// infinite without a phase crossover in the band).
    pub gain_margin_db: f64,
    /// Frequency of that phase crossover, rad/s (NaN without one).
    pub phase_crossover_radps: f64,
    /// Phase margin, degrees (`180° + ∠L` at the gain crossover with the least margin;
    /// infinite without a gain crossover in the band).
    pub phase_margin_deg: f64,
    /// Frequency of that gain crossover, rad/s (NaN without one).
    pub gain_crossover_radps: f64,
    /// Delay margin, s: the smallest `PM_i / ω_i` over the gain crossovers (infinite
    /// without one).
    pub delay_margin_s: f64,
}

/// The margins of `l` over `[w_min, w_max]` rad/s, sampled at `points` log-spaced
/// frequencies (crossings refined by bisection). The phase is unwrapped continuously
/// from `w_min`.
#[must_use]
pub fn margins(l: impl Fn(f64) -> Complex<f64>, w_min: f64, w_max: f64, points: usize) -> Margins {
    let n = points.max(2);
    #[allow(clippy::cast_precision_loss)]
    let w_at = |i: usize| w_min * (w_max / w_min).powf(i as f64 / (n - 1) as f64);
    let mag = |w: f64| l(w).norm();
    // Unwrapped phase, degrees, along the grid.
    let mut phase = Vec::with_capacity(n);
    let mut prev = f64::NAN;
    for i in 0..n {
        let mut p = l(w_at(i)).arg().to_degrees();
        if prev.is_finite() {
            while p - prev > 180.0 {
                p -= 360.0;
            }
            while p - prev < -180.0 {
                p += 360.0;
            }
        }
        phase.push(p);
        prev = p;
    }
    // The phase near a refined frequency, unwrapped against the grid's neighbour.
    let phase_near = |w: f64, near: f64| {
        let mut p = l(w).arg().to_degrees();
        while p - near > 180.0 {
            p -= 360.0;
        }
        while p - near < -180.0 {
            p += 360.0;
        }
        p
    };
    let bisect = |f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64| {
        let fa = f(a);
        for _ in 0..60 {
            let m = (a * b).sqrt();
            if (f(m) > 0.0) == (fa > 0.0) {
                a = m;
            } else {
                b = m;
            }
        }
        (a * b).sqrt()
    };
    let mut out = Margins {
        gain_margin_db: f64::INFINITY,
        phase_crossover_radps: f64::NAN,
        phase_margin_deg: f64::INFINITY,
        gain_crossover_radps: f64::NAN,
        delay_margin_s: f64::INFINITY,
    };
    for i in 0..n - 1 {
        let (w0, w1) = (w_at(i), w_at(i + 1));
        // Gain crossover: |L| through 1.
        let (g0, g1) = (mag(w0).ln(), mag(w1).ln());
        if g0.is_finite() && g1.is_finite() && (g0 > 0.0) != (g1 > 0.0) {
            let wc = bisect(&|w| mag(w).ln(), w0, w1);
            let p = phase_near(wc, phase[i]);
            // Distance of the phase from the nearest odd multiple of −180°.
            let pm = (p + 180.0).rem_euclid(360.0);
            let pm = if pm > 180.0 { pm - 360.0 } else { pm };
            if pm < out.phase_margin_deg {
                out.phase_margin_deg = pm;
                out.gain_crossover_radps = wc;
            }
            let dm = if pm > 0.0 { pm.to_radians() / wc } else { 0.0 };
            out.delay_margin_s = out.delay_margin_s.min(dm);
        }
        // Phase crossover: the unwrapped phase through an odd multiple of 180°.
        let k = ((phase[i] + 180.0) / 360.0).floor();
        let target = k * 360.0 - 180.0;
        for t in [target, target + 360.0] {
            if (phase[i] - t) * (phase[i + 1] - t) < 0.0 {
                let wp = bisect(&|w| phase_near(w, phase[i]) - t, w0, w1);
                let gm = -20.0 * mag(wp).log10();
                if gm.abs() < out.gain_margin_db.abs() {
                    out.gain_margin_db = gm;
                    out.phase_crossover_radps = wp;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jw(w: f64) -> Complex<f64> {
        Complex::new(0.0, w)
    }

    #[test]
    fn an_integrator_with_a_lag() {
        // L = 1/(s(s+1)): ω_c² √(1 + ω_c²) = 1 ⇒ ω_c = 0.7862; PM = 90° − atan ω_c =
        // 51.83°; the phase never reaches −180°: GM infinite.
        let m = margins(|w| 1.0 / (jw(w) * (jw(w) + 1.0)), 1e-3, 1e3, 2000);
        assert!((m.gain_crossover_radps - 0.786_151).abs() < 1e-5, "{m:?}");
        assert!((m.phase_margin_deg - 51.827).abs() < 1e-2, "{m:?}");
        assert!(m.gain_margin_db.is_infinite());
        let dm = m.phase_margin_deg.to_radians() / m.gain_crossover_radps;
        assert!((m.delay_margin_s - dm).abs() < 1e-12);
    }

    #[test]
    fn a_triple_lag() {
        // L = 2/(s+1)³: phase −180° at ω = √3, |L| = 2/8 ⇒ GM = 20 log₁₀ 4 = 12.041 dB;
        // |L| = 1 at ω = √(2^{2/3} − 1) = 0.76642, PM = 180° − 3 atan ω = 67.47°.
        let m = margins(|w| 2.0 / (jw(w) + 1.0).powi(3), 1e-3, 1e3, 2000);
        assert!(
            (m.phase_crossover_radps - 3f64.sqrt()).abs() < 1e-6,
            "{m:?}"
        );
        assert!((m.gain_margin_db - 12.0412).abs() < 1e-3, "{m:?}");
        assert!((m.gain_crossover_radps - 0.766_421).abs() < 1e-5, "{m:?}");
        let pm = 180.0 - 3.0 * 0.766_421f64.atan().to_degrees();
        assert!((m.phase_margin_deg - pm).abs() < 1e-3, "{m:?}");
    }

    #[test]
    fn a_delay_uses_up_the_delay_margin() {
        // L = e^{−sτ}/(s(s+1)) at τ equal to the delay margin: on the boundary, PM ≈ 0.
        let base = margins(|w| 1.0 / (jw(w) * (jw(w) + 1.0)), 1e-3, 1e3, 2000);
        let tau = base.delay_margin_s;
        let delayed = margins(
            |w| (jw(-w * tau)).exp() / (jw(w) * (jw(w) + 1.0)),
            1e-3,
            1e3,
            4000,
        );
        assert!(delayed.phase_margin_deg.abs() < 1e-3, "{delayed:?}");
    }
}
