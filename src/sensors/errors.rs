//! How real sensors err beyond white noise, each a seeded process of its own stream
//! (so a sensor's white noise is the same draw whether or not these are on): a
//! wandering bias (first-order Gauss–Markov), outages (listed windows and seeded random
//! ones), multipath outliers, and a delivery delay with jitter.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// The stream of a sensor's process: `sensor index + STREAM_STRIDE × process`.
const STREAM_STRIDE: u64 = 1 << 20;

/// A random stream for process `process` (1, 2, …) of sensor `sensor`.
pub(crate) fn stream(seed: u64, sensor: usize, process: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(sensor as u64 + STREAM_STRIDE * process);
    rng
}

/// A first-order Gauss–Markov bias per channel: `b_{k+1} = φ b_k + σ √(1 − φ²) w_k`
/// with `φ = e^{−Δt/τ}`, started from its stationary distribution `N(0, σ²)`, so its
/// standard deviation is `σ` at every instant and its correlation `e^{−|Δt|/τ}`. For
/// `τ` much longer than the run it is a random walk of density `σ √(2/τ)`.
#[derive(Debug, Clone)]
pub struct GaussMarkov {
    std: Vec<f64>,
    time_s: Vec<f64>,
    value: Vec<f64>,
    rng: ChaCha8Rng,
    started: bool,
}

impl GaussMarkov {
    /// A bias of stationary deviations `std` and correlation times `time_s` per
    /// channel.
    #[must_use]
    pub fn new(std: Vec<f64>, time_s: Vec<f64>, rng: ChaCha8Rng) -> Self {
        let n = std.len();
        Self {
            std,
            time_s,
            value: vec![0.0; n],
            rng,
            started: false,
        }
    }

    /// Whether any channel wanders.
    #[must_use]
    pub fn is_active(&self) -> bool {
        self.std.iter().any(|s| *s > 0.0)
    }

    /// The bias after `dt_s` more (the first call draws the start).
    pub fn advance(&mut self, dt_s: f64) -> &[f64] {
        for i in 0..self.value.len() {
            let s = self.std[i];
            if s <= 0.0 {
                continue;
            }
            let w: f64 = self.rng.sample(StandardNormal);
            if self.started {
                let phi = (-dt_s / self.time_s[i]).exp();
                self.value[i] = phi * self.value[i] + s * (1.0 - phi * phi).sqrt() * w;
            } else {
                self.value[i] = s * w;
            }
        }
        self.started = true;
        &self.value
    }
}

/// When a sensor is silent: the listed windows and seeded random outages (a Poisson
/// process of `rate_per_min`, exponential lengths of mean `mean_s`).
#[derive(Debug, Clone)]
pub struct Outages {
    windows: Vec<[f64; 2]>,
    rate_per_s: f64,
    mean_s: f64,
    next: [f64; 2],
    rng: ChaCha8Rng,
    /// The random windows drawn so far (for the record and the viewer).
    pub drawn: Vec<[f64; 2]>,
}

impl Outages {
    /// Outages of `windows` and, with `rate_per_min > 0`, random ones.
    #[must_use]
    pub fn new(windows: Vec<[f64; 2]>, rate_per_min: f64, mean_s: f64, rng: ChaCha8Rng) -> Self {
        let mut o = Self {
            windows,
            rate_per_s: rate_per_min / 60.0,
            mean_s,
            next: [f64::INFINITY; 2],
            rng,
            drawn: Vec::new(),
        };
        if o.rate_per_s > 0.0 {
            o.next = o.draw_after(0.0);
        }
        o
    }

    fn exponential(&mut self, mean: f64) -> f64 {
        let u: f64 = self.rng.random_range(f64::MIN_POSITIVE..1.0);
        -mean * u.ln()
    }

    fn draw_after(&mut self, t: f64) -> [f64; 2] {
        let start = t + self.exponential(1.0 / self.rate_per_s);
        let end = start + self.exponential(self.mean_s);
        self.drawn.push([start, end]);
        [start, end]
    }

    /// Whether the sensor is out at `t_s` (times must not decrease between calls).
    pub fn is_out(&mut self, t_s: f64) -> bool {
        while t_s >= self.next[1] {
            self.next = self.draw_after(self.next[1]);
        }
        (t_s >= self.next[0] && t_s < self.next[1])
            || self.windows.iter().any(|w| t_s >= w[0] && t_s < w[1])
    }
}

/// Multipath outliers: with probability `p`, a reading is offset by `size` in a
/// uniformly random direction of its channels.
#[derive(Debug, Clone)]
pub struct Outliers {
    probability: f64,
    size: f64,
    rng: ChaCha8Rng,
}

impl Outliers {
    /// Outliers of `probability` and `size`.
    #[must_use]
    pub fn new(probability: f64, size: f64, rng: ChaCha8Rng) -> Self {
        Self {
            probability,
            size,
            rng,
        }
    }

    /// The offset of the next reading (`None`: not an outlier). One draw per reading
    /// whatever the outcome, so the pattern does not depend on the size.
    pub fn draw(&mut self, channels: usize) -> Option<Vec<f64>> {
        if self.probability <= 0.0 {
            return None;
        }
        let hit = self.rng.random_bool(self.probability.clamp(0.0, 1.0));
        let dir: Vec<f64> = (0..channels)
            .map(|_| self.rng.sample::<f64, _>(StandardNormal))
            .collect();
        let norm = dir.iter().map(|v| v * v).sum::<f64>().sqrt();
        (hit && norm > 0.0).then(|| dir.iter().map(|v| self.size * v / norm).collect())
    }
}

/// A delivery delay: `latency_s` plus a uniform jitter in `[0, jitter_s]`.
#[derive(Debug, Clone)]
pub struct Delay {
    latency_s: f64,
    jitter_s: f64,
    rng: ChaCha8Rng,
}

impl Delay {
    /// A delay of `latency_s` with `jitter_s`.
    #[must_use]
    pub fn new(latency_s: f64, jitter_s: f64, rng: ChaCha8Rng) -> Self {
        Self {
            latency_s,
            jitter_s,
            rng,
        }
    }

    /// The next reading's delay, s.
    pub fn draw(&mut self) -> f64 {
        if self.jitter_s > 0.0 {
            self.latency_s + self.rng.random_range(0.0..=self.jitter_s)
        } else {
            self.latency_s
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gauss_markov_bias_has_its_stationary_deviation_and_correlation() {
        let (sigma, tau, dt) = (0.3, 2.0, 0.01);
        let mut b = GaussMarkov::new(vec![sigma], vec![tau], stream(5, 0, 1));
        let xs: Vec<f64> = (0..400_000).map(|_| b.advance(dt)[0]).collect();
        #[allow(clippy::cast_precision_loss)]
        let n = xs.len() as f64;
        let var = xs.iter().map(|x| x * x).sum::<f64>() / n;
        assert!(
            (var.sqrt() / sigma - 1.0).abs() < 0.05,
            "std {}",
            var.sqrt()
        );
        // Correlation at one τ: e⁻¹.
        let lag = (tau / dt) as usize;
        let cov = xs.iter().zip(&xs[lag..]).map(|(a, b)| a * b).sum::<f64>() / (n - lag as f64);
        assert!(
            (cov / var - (-1.0f64).exp()).abs() < 0.05,
            "corr {}",
            cov / var
        );
    }

    #[test]
    fn random_outages_have_their_rate_and_mean_length() {
        let mut o = Outages::new(Vec::new(), 6.0, 2.0, stream(9, 1, 2));
        let dt = 0.01;
        let steps = 3_600_000; // ten hours
        #[allow(clippy::cast_precision_loss)]
        let out = (0..steps).filter(|&k| o.is_out(k as f64 * dt)).count() as f64;
        // Fraction out: rate × mean / (1 + rate × mean) for a renewal process with
        // gaps drawn after each outage ends.
        let (rate, mean) = (6.0 / 60.0, 2.0);
        let expect = rate * mean / (1.0 + rate * mean);
        #[allow(clippy::cast_precision_loss)]
        let frac = out / steps as f64;
        assert!((frac / expect - 1.0).abs() < 0.1, "{frac} vs {expect}");
    }

    #[test]
    fn listed_windows_silence_the_sensor_inside_only() {
        let mut o = Outages::new(vec![[1.0, 2.0]], 0.0, 5.0, stream(1, 0, 2));
        assert!(!o.is_out(0.99) && o.is_out(1.0) && o.is_out(1.99) && !o.is_out(2.0));
    }

    #[test]
    fn outliers_come_at_their_rate_with_their_size() {
        let mut o = Outliers::new(0.02, 5.0, stream(3, 0, 3));
        let hits: Vec<Vec<f64>> = (0..100_000).filter_map(|_| o.draw(2)).collect();
        #[allow(clippy::cast_precision_loss)]
        let rate = hits.len() as f64 / 100_000.0;
        assert!((rate / 0.02 - 1.0).abs() < 0.1, "{rate}");
        assert!(hits.iter().all(|h| (h[0].hypot(h[1]) - 5.0).abs() < 1e-9));
    }
}
