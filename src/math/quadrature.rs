//! Gauss–Legendre quadrature on panels: integrals of smooth functions of one variable
//! to near machine precision (the road geometry's arc lengths and clothoid positions).

/// Nodes of the 10-point Gauss–Legendre rule on `[−1, 1]` (the positive half).
const NODES: [f64; 5] = [
    0.148_874_338_981_631_2,
    0.433_395_394_129_247_2,
    0.679_409_568_299_024_4,
    0.865_063_366_688_984_5,
    0.973_906_528_517_171_7,
];

/// Their weights.
const WEIGHTS: [f64; 5] = [
    0.295_524_224_714_752_9,
    0.269_266_719_309_996_4,
    0.219_086_362_515_982,
    0.149_451_349_150_580_6,
    0.066_671_344_308_688_1,
];

/// `∫ₐᵇ f(t) dt` by the 10-point Gauss–Legendre rule on `panels` equal panels (at
/// least one). The rule is exact for polynomials of degree 19 on each panel; for an
/// analytic integrand its error falls geometrically with the panels.
pub fn gauss_legendre<T, F>(a: f64, b: f64, panels: usize, mut f: F) -> T
where
    T: Default + std::ops::Add<Output = T> + std::ops::Mul<f64, Output = T>,
    F: FnMut(f64) -> T,
{
    let n = panels.max(1);
    #[allow(clippy::cast_precision_loss)]
    let h = (b - a) / n as f64;
    let mut sum = T::default();
    for i in 0..n {
        #[allow(clippy::cast_precision_loss)]
        let mid = a + (i as f64 + 0.5) * h;
        let half = 0.5 * h;
        for (x, w) in NODES.iter().zip(WEIGHTS) {
            sum = sum + f(mid - half * x) * (w * half) + f(mid + half * x) * (w * half);
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::gauss_legendre;

    #[test]
    fn polynomials_of_degree_19_are_exact_and_smooth_functions_converge() {
        // ∫₀² t¹⁹ dt = 2²⁰/20.
        let v: f64 = gauss_legendre(0.0, 2.0, 1, |t| t.powi(19));
        assert!((v - 2f64.powi(20) / 20.0).abs() < 1e-9 * v);
        // ∫₀^π sin = 2; ∫₀¹ eᵗ = e − 1.
        let s: f64 = gauss_legendre(0.0, std::f64::consts::PI, 2, f64::sin);
        assert!((s - 2.0).abs() < 1e-14, "{s}");
        let e: f64 = gauss_legendre(0.0, 1.0, 1, f64::exp);
        assert!((e - (std::f64::consts::E - 1.0)).abs() < 1e-15, "{e}");
    }
}
