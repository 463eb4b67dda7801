//! Shared helpers for the integration tests: the crate root, shipped files and
//! scenarios, seeded random points and finite differences.
#![allow(dead_code)]

use agvlab::model::DynamicModel;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A seeded, platform-independent random stream.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A point drawn uniformly from the box `[lo_i, hi_i]`.
pub fn uniform_point(rng: &mut ChaCha8Rng, bounds: &[(f64, f64)]) -> DVector<f64> {
    DVector::from_iterator(
        bounds.len(),
        bounds.iter().map(|&(lo, hi)| rng.random_range(lo..=hi)),
    )
}

/// Standard normal sample (Box–Muller).
pub fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Richardson-extrapolated central differences of `g` along direction `j` of `z`:
/// `(4 D(h/2) − D(h))/3` with `D(h) = (g(z + h e_j) − g(z − h e_j))/2h`, which is
/// accurate to O(h⁴); `h = 1e-3·max(1, |z_j|)`.
fn richardson<G: Fn(&DVector<f64>) -> DVector<f64>>(
    g: G,
    z: &DVector<f64>,
    j: usize,
) -> DVector<f64> {
    let h = 1e-3 * z[j].abs().max(1.0);
    let d = |h: f64| {
        let (mut zp, mut zm) = (z.clone(), z.clone());
        zp[j] += h;
        zm[j] -= h;
        (g(&zp) - g(&zm)) / (zp[j] - zm[j])
    };
    (d(0.5 * h) * 4.0 - d(h)) / 3.0
}

/// The finite-difference Jacobian of `g` at `x` (see [`richardson`]).
pub fn jacobian_fd<G: Fn(&DVector<f64>) -> DVector<f64>>(g: G, x: &DVector<f64>) -> DMatrix<f64> {
    let ny = g(x).len();
    let mut c = DMatrix::zeros(ny, x.len());
    for j in 0..x.len() {
        c.set_column(j, &richardson(&g, x, j));
    }
    c
}

/// Finite-difference Jacobians of `f` (see [`richardson`]).
pub fn fd_jacobians<M: DynamicModel>(
    model: &M,
    x: &DVector<f64>,
    u: &DVector<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::zeros(x.len(), x.len());
    let mut b = DMatrix::zeros(x.len(), u.len());
    for j in 0..x.len() {
        a.set_column(j, &richardson(|xx| model.f(xx, u), x, j));
    }
    for j in 0..u.len() {
        b.set_column(j, &richardson(|uu| model.f(x, uu), u, j));
    }
    (a, b)
}

/// Largest entry-wise relative error of `analytic` against `fd`, where entry `(i, j)` is
/// compared relative to `max(|analytic_ij|, 1e-7·row_scale_i)` and `row_scale_i` is the
/// largest magnitude in row `i` of `[A B]` (so structurally tiny entries next to large
/// ones are judged at the finite-difference noise level of their row).
pub fn max_relative_error(
    analytic: &DMatrix<f64>,
    fd: &DMatrix<f64>,
    row_scale: &DVector<f64>,
) -> f64 {
    let mut worst = 0.0_f64;
    for i in 0..analytic.nrows() {
        for j in 0..analytic.ncols() {
            let denom = analytic[(i, j)].abs().max(1e-7 * row_scale[i]).max(1e-12);
            worst = worst.max((analytic[(i, j)] - fd[(i, j)]).abs() / denom);
        }
    }
    worst
}

/// Row scales of `[A B]`.
pub fn row_scales(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DVector<f64> {
    DVector::from_iterator(
        a.nrows(),
        (0..a.nrows()).map(|i| a.row(i).amax().max(b.row(i).amax())),
    )
}

/// The crate root (vehicles/, worlds/).
pub fn root() -> &'static std::path::Path {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A shipped vehicle file, `vehicles/<stem>.toml`.
pub fn vehicle(stem: &str) -> agvlab::files::vehicle::VehicleSpec {
    agvlab::files::vehicle::VehicleSpec::load(&root().join("vehicles").join(format!("{stem}.toml")))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A shipped world, `worlds/<stem>.toml`, with its default vehicle and these choices.
pub fn scenario(
    world: &str,
    controller: agvlab::sim::setup::ControllerChoice,
    estimator: agvlab::sim::setup::EstimatorChoice,
    plant: agvlab::sim::setup::PlantChoice,
) -> agvlab::sim::setup::Scenario {
    agvlab::sim::setup::Scenario::load(
        &root().join("worlds").join(format!("{world}.toml")),
        None,
        controller,
        estimator,
        plant,
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Prints the checks' table and asserts each was measured and passed.
pub fn assert_checks_pass(checks: &[agvlab::plant::validate::CheckResult]) {
    eprint!("{}", agvlab::plant::validate::table(checks));
    for c in checks {
        assert!(c.measured.is_finite(), "{}: not measured", c.name);
        assert!(
            c.pass,
            "{}: {} vs {} ({})",
            c.name, c.measured, c.reference, c.comparison
        );
    }
}

/// A run's summary as the mode the test ran: a test of a path run reads its path
/// figures, a test of a velocity run its velocity figures (and fails loudly if the run
/// was of the other mode).
pub trait SummaryOf {
    /// The path run's summary.
    fn expect_path(&self) -> &agvlab::sim::report::metrics::PathSummary;
    /// The velocity run's summary.
    fn expect_velocity(&self) -> &agvlab::sim::report::velocity::VelocitySummary;
    /// The path run's summary, owned.
    fn into_path(self) -> agvlab::sim::report::metrics::PathSummary;
    /// The velocity run's summary, owned.
    fn into_velocity(self) -> agvlab::sim::report::velocity::VelocitySummary;
}

impl SummaryOf for agvlab::sim::Summary {
    fn expect_path(&self) -> &agvlab::sim::report::metrics::PathSummary {
        self.path().expect("a path run")
    }
    fn expect_velocity(&self) -> &agvlab::sim::report::velocity::VelocitySummary {
        self.velocity().expect("a velocity run")
    }
    fn into_path(self) -> agvlab::sim::report::metrics::PathSummary {
        match self {
            Self::Path(s) => *s,
            Self::Velocity(_) => panic!("a path run"),
        }
    }
    fn into_velocity(self) -> agvlab::sim::report::velocity::VelocitySummary {
        match self {
            Self::Velocity(s) => *s,
            Self::Path(_) => panic!("a velocity run"),
        }
    }
}
