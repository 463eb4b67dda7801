//! The χ² distribution: its CDF and quantiles, for innovation gates (NIS) and the
//! consistency bands of NEES and NIS averages.
//!
//! The CDF is the regularized lower incomplete gamma function `P(k/2, x/2)`, by its
//! series for `x < a + 1` and its continued fraction (modified Lentz) beyond; `ln Γ` by
//! the Lanczos approximation (g = 7, 9 terms; relative error below 1e-14). Quantiles
//! bisect the CDF to machine precision.

/// `ln Γ(x)` for `x > 0`.
#[must_use]
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        #[allow(clippy::cast_precision_loss)]
        let k = i as f64;
        a += c / (x + k);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularized lower incomplete gamma function `P(a, x)`, `a > 0`, `x ≥ 0`.
#[must_use]
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let ln_front = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // Series: P = e^{−x} x^a / Γ(a) Σ x^n / (a (a+1) … (a+n)).
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..100_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() + ln_front).exp().min(1.0)
    } else {
        // Continued fraction for Q = 1 − P (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..100_000 {
            #[allow(clippy::cast_precision_loss)]
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - (ln_front.exp() * h)).max(0.0)
    }
}

/// The CDF of χ² with `dof` degrees of freedom at `x`.
#[must_use]
pub fn cdf(x: f64, dof: f64) -> f64 {
    gamma_p(0.5 * dof, 0.5 * x)
}

/// The `p`-quantile of χ² with `dof` degrees of freedom (`0 < p < 1`).
#[must_use]
pub fn quantile(p: f64, dof: f64) -> f64 {
    if p <= 0.0 {
        return 0.0;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let (mut lo, mut hi) = (0.0, dof.max(1.0));
    while cdf(hi, dof) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The two-sided `level` band (e.g. 0.95) of the average of `samples` independent
/// χ²(`dof`) values: `[χ²_{nd}((1−level)/2), χ²_{nd}((1+level)/2)] / n`.
#[must_use]
pub fn average_band(level: f64, dof: f64, samples: usize) -> [f64; 2] {
    if samples == 0 || dof <= 0.0 {
        return [f64::NAN; 2];
    }
    #[allow(clippy::cast_precision_loss)]
    let n = samples as f64;
    let tail = 0.5 * (1.0 - level);
    [
        quantile(tail, n * dof) / n,
        quantile(1.0 - tail, n * dof) / n,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_the_tabulated_ones() {
        // Standard tables (Abramowitz & Stegun 26.8; any statistics text).
        for (p, k, q) in [
            (0.95, 1.0, 3.841_458_820_694_124),
            (0.99, 2.0, 9.210_340_371_976_182),
            (0.999, 3.0, 16.266_236_196_238_13),
            (0.05, 4.0, 0.710_723_021_397_033_8),
            (0.5, 10.0, 9.341_817_765_591_962),
        ] {
            let got = quantile(p, k);
            assert!(
                (got - q).abs() < 1e-9 * q.max(1.0),
                "χ²_{k}({p}) = {got}, not {q}"
            );
        }
    }

    #[test]
    fn the_two_degree_cdf_is_exponential() {
        for x in [0.1_f64, 1.0, 3.0, 10.0, 40.0] {
            let exact = 1.0 - (-0.5 * x).exp();
            assert!((cdf(x, 2.0) - exact).abs() < 1e-14, "{x}");
        }
    }

    #[test]
    fn ln_gamma_matches_factorials() {
        let mut f = 1.0f64;
        for n in 1..20 {
            #[allow(clippy::cast_precision_loss)]
            let x = n as f64;
            assert!(
                (ln_gamma(x) - f.ln()).abs() < 1e-12 * f.ln().abs().max(1.0),
                "{n}"
            );
            f *= x;
        }
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
    }

    #[test]
    fn the_average_band_narrows_around_the_dof() {
        let [lo, hi] = average_band(0.95, 6.0, 1000);
        assert!(lo < 6.0 && 6.0 < hi && hi - lo < 0.8, "{lo} {hi}");
        // Many samples: the band is the normal one, dof ± 1.96 √(2 dof / n).
        let n = 6000;
        let [lo, hi] = average_band(0.95, 6.0, n);
        #[allow(clippy::cast_precision_loss)]
        let half = 1.959_964 * (2.0 * 6.0 / n as f64).sqrt();
        assert!(
            (hi - lo - 2.0 * half).abs() < 0.01 * half,
            "{lo} {hi} vs ±{half}"
        );
    }
}
