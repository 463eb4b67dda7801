//! OpenDRIVE's plan view: a road's reference line as segments — line, arc, spiral
//! (clothoid), poly3 and paramPoly3 — each evaluated from its own equations at a
//! distance `ds` along it, with position, heading and curvature (never from
//! differences of a resampled polyline).
//!
//! - **line** and **arc**: closed forms (the arc's chord as `ds · sinc(κ ds/2)`, exact
//!   and stable as `κ → 0`);
//! - **spiral**: curvature linear in `ds` from `curvStart` to `curvEnd`, heading its
//!   integral, position the integral of the heading's direction by Gauss–Legendre
//!   quadrature on panels short enough that the error is at machine precision (the
//!   tests check it against the Fresnel integrals);
//! - **poly3**: `v(u) = a + b u + c u² + d u³` in the segment's frame, `ds` the arc
//!   length along it (Newton on the quadrature of `√(1 + v′²)`);
//! - **paramPoly3**: `u(p), v(p)` cubics, `p = ds` (`pRange="arcLength"`) or
//!   `p = ds / length` (`"normalized"`), as the standard maps them.

use crate::math::quadrature::gauss_legendre;

/// A point of the reference line: position, heading and signed curvature (left
/// positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// m.
    pub x: f64,
    /// m.
    pub y: f64,
    /// rad, counter-clockwise from `+X`.
    pub heading: f64,
    /// 1/m.
    pub curvature: f64,
}

/// The shape of one plan-view segment.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A straight line.
    Line,
    /// Constant curvature, 1/m.
    Arc {
        /// Curvature.
        curvature: f64,
    },
    /// Curvature linear in `ds`.
    Spiral {
        /// At the start, 1/m.
        curv_start: f64,
        /// At the end, 1/m.
        curv_end: f64,
    },
    /// `v(u) = a + b u + c u² + d u³` in the segment's frame.
    Poly3 {
        /// Coefficients `a, b, c, d`.
        coefficients: [f64; 4],
    },
    /// `u(p)`, `v(p)` cubics in the segment's frame.
    ParamPoly3 {
        /// `aU, bU, cU, dU`.
        u: [f64; 4],
        /// `aV, bV, cV, dV`.
        v: [f64; 4],
        /// `pRange = "normalized"` (`p ∈ [0, 1]`), else `"arcLength"` (`p ∈ [0, length]`).
        normalized: bool,
    },
}

/// One `<geometry>` of a plan view.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Where it starts along the road, m.
    pub s: f64,
    /// Its start, m.
    pub x: f64,
    /// Its start, m.
    pub y: f64,
    /// Its start heading, rad.
    pub hdg: f64,
    /// Its length, m.
    pub length: f64,
    /// Its shape.
    pub shape: Shape,
}

/// A 2-vector for the quadratures.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Xy(f64, f64);

impl std::ops::Add for Xy {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self(self.0 + o.0, self.1 + o.1)
    }
}

impl std::ops::Mul<f64> for Xy {
    type Output = Self;
    fn mul(self, k: f64) -> Self {
        Self(self.0 * k, self.1 * k)
    }
}

/// `sin(x)/x`, 1 at 0.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// `c₀ + c₁ t + c₂ t² + c₃ t³` and its first two derivatives.
fn cubic(c: &[f64; 4], t: f64) -> (f64, f64, f64) {
    (
        c[0] + t * (c[1] + t * (c[2] + t * c[3])),
        c[1] + t * (2.0 * c[2] + 3.0 * c[3] * t),
        2.0 * c[2] + 6.0 * c[3] * t,
    )
}

/// Panels for a quadrature over `length` m whose integrand turns by up to `turn` rad:
/// at most 2 m and 0.1 rad a panel (the 10-point rule is then exact to rounding).
fn panels(length: f64, turn: f64) -> usize {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (length.abs() / 2.0).ceil().max((turn.abs() / 0.1).ceil()) as usize;
    n.clamp(1, 1_000_000)
}

impl Segment {
    /// The pose at `ds` m from the segment's start (clamped to `[0, length]`).
    #[must_use]
    pub fn pose(&self, ds: f64) -> Pose {
        let ds = ds.clamp(0.0, self.length);
        let (local, heading, curvature) = match &self.shape {
            Shape::Line => (Xy(ds, 0.0), 0.0, 0.0),
            Shape::Arc { curvature: k } => {
                let half = 0.5 * k * ds;
                let chord = ds * sinc(half);
                (Xy(chord * half.cos(), chord * half.sin()), k * ds, *k)
            }
            Shape::Spiral {
                curv_start,
                curv_end,
            } => {
                let rate = if self.length > 0.0 {
                    (curv_end - curv_start) / self.length
                } else {
                    0.0
                };
                let theta = |u: f64| u * (curv_start + 0.5 * rate * u);
                let turn = curv_start.abs().max(curv_end.abs()) * ds;
                let p = gauss_legendre(0.0, ds, panels(ds, turn), |u| {
                    let (s, c) = theta(u).sin_cos();
                    Xy(c, s)
                });
                (p, theta(ds), curv_start + rate * ds)
            }
            Shape::Poly3 { coefficients: c } => {
                let u = self.poly3_u(c, ds);
                let (v, dv, ddv) = cubic(c, u);
                let q = 1.0 + dv * dv;
                (Xy(u, v), dv.atan(), ddv / (q * q.sqrt()))
            }
            Shape::ParamPoly3 { u, v, normalized } => {
                let p = if *normalized {
                    if self.length > 0.0 {
                        ds / self.length
                    } else {
                        0.0
                    }
                } else {
                    ds
                };
                let (pu, du, ddu) = cubic(u, p);
                let (pv, dv, ddv) = cubic(v, p);
                let q = du * du + dv * dv;
                let k = if q > 0.0 {
                    (du * ddv - dv * ddu) / (q * q.sqrt())
                } else {
                    0.0
                };
                (Xy(pu, pv), dv.atan2(du), k)
            }
        };
        let (s, c) = self.hdg.sin_cos();
        Pose {
            x: self.x + c * local.0 - s * local.1,
            y: self.y + s * local.0 + c * local.1,
            heading: self.hdg + heading,
            curvature,
        }
    }

    /// The poly3's `u` at arc length `ds`: Newton on `∫₀ᵘ √(1 + v′²) = ds`.
    fn poly3_u(&self, c: &[f64; 4], ds: f64) -> f64 {
        let speed = |u: f64| {
            let (_, dv, _) = cubic(c, u);
            (1.0 + dv * dv).sqrt()
        };
        let arc = |u: f64| {
            let turn = (cubic(c, u).1.atan() - c[1].atan()).abs();
            gauss_legendre(0.0, u, panels(u, turn), speed)
        };
        let mut u = ds / speed(0.0).max(1.0);
        for _ in 0..50 {
            let step = (arc(u) - ds) / speed(u);
            u -= step;
            if step.abs() < 1e-12 * self.length.max(1.0) {
                break;
            }
        }
        u
    }
}

/// A road's plan view: its segments in order of `s`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanView {
    /// The segments.
    pub segments: Vec<Segment>,
}

impl PlanView {
    /// The road's length, m (the last segment's end).
    #[must_use]
    pub fn length(&self) -> f64 {
        self.segments.last().map_or(0.0, |g| g.s + g.length)
    }

    /// The pose at `s` along the road (clamped to it; `None` without segments).
    #[must_use]
    pub fn pose(&self, s: f64) -> Option<Pose> {
        let i = self
            .segments
            .partition_point(|g| g.s <= s)
            .saturating_sub(1);
        let g = self.segments.get(i)?;
        Some(g.pose(s - g.s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The Fresnel integrals `C(x) = ∫₀ˣ cos(π t²/2) dt`, `S(x)` likewise with `sin`,
    /// by their power series (exact to about 1e-12 for `|x| ≤ 3`): an evaluation
    /// independent of the quadrature under test.
    fn fresnel(x: f64) -> (f64, f64) {
        let z = 0.5 * PI * x * x;
        let (mut c, mut s) = (0.0, 0.0);
        // cos(z t²)… expanded: C = Σ (−1)ⁿ z²ⁿ x / ((2n)! (4n+1)), S = Σ (−1)ⁿ z²ⁿ⁺¹ x / ((2n+1)! (4n+3)).
        let mut term = x; // zⁿ x / n!
        for n in 0..80 {
            #[allow(clippy::cast_precision_loss)]
            let nf = n as f64;
            if n % 2 == 0 {
                let sign = if n % 4 == 0 { 1.0 } else { -1.0 };
                c += sign * term / (2.0 * nf + 1.0);
            } else {
                let sign = if n % 4 == 1 { 1.0 } else { -1.0 };
                s += sign * term / (2.0 * nf + 1.0);
            }
            term *= z / (nf + 1.0);
        }
        (c, s)
    }

    /// A point of the standard clothoid of `κ(σ) = σ/A²` at arc length `σ` from its
    /// inflection, with its heading `σ²/(2A²)`.
    fn clothoid(a: f64, sigma: f64) -> (f64, f64, f64) {
        let scale = a * PI.sqrt();
        let (c, s) = fresnel(sigma / scale);
        (scale * c, scale * s, sigma * sigma / (2.0 * a * a))
    }

    #[test]
    fn the_fresnel_series_matches_tabulated_values() {
        // Abramowitz & Stegun, Table 7.7: C(1) = 0.7798934004, S(1) = 0.4382591474.
        let (c, s) = fresnel(1.0);
        assert!((c - 0.779_893_400_4).abs() < 1e-10 && (s - 0.438_259_147_4).abs() < 1e-10);
    }

    /// Spirals from zero curvature and from non-zero curvature, turning left and
    /// right, against the standard clothoid through the Fresnel integrals.
    #[test]
    fn spirals_are_the_clothoid_of_the_fresnel_integrals() {
        for &(k0, k1, length) in &[
            (0.0, 0.02, 100.0),
            (0.008, 0.0, 150.0),
            (0.002, 0.01, 80.0),
            (0.0, -0.015, 120.0),
            (-0.004, -0.012, 60.0),
        ] {
            let g = Segment {
                s: 0.0,
                x: 10.0,
                y: -5.0,
                hdg: 0.3,
                length,
                shape: Shape::Spiral {
                    curv_start: k0,
                    curv_end: k1,
                },
            };
            let rate: f64 = (k1 - k0) / length;
            // Mirror a right-turning spiral onto a left-turning one.
            let m = rate.signum();
            let a = 1.0 / rate.abs().sqrt();
            let sigma0 = m * k0 / rate.abs();
            let (x0, y0, phi0) = clothoid(a, sigma0);
            for i in 0..=20 {
                let ds = length * f64::from(i) / 20.0;
                let (x1, y1, phi1) = clothoid(a, sigma0 + ds);
                // From the clothoid's frame at σ₀ into the segment's.
                let (dx, dy) = (x1 - x0, y1 - y0);
                let (s0, c0) = phi0.sin_cos();
                let (lx, ly) = (c0 * dx + s0 * dy, -s0 * dx + c0 * dy);
                let ly = m * ly;
                let (sh, ch) = g.hdg.sin_cos();
                let want = (g.x + ch * lx - sh * ly, g.y + sh * lx + ch * ly);
                let p = g.pose(ds);
                let err = (p.x - want.0).hypot(p.y - want.1);
                assert!(err < 1e-8, "{k0} → {k1}: {err} m at {ds}");
                let heading = g.hdg + m * (phi1 - phi0);
                assert!((p.heading - heading).abs() < 1e-12);
                assert!((p.curvature - (k0 + rate * ds)).abs() < 1e-15);
            }
        }
    }

    /// Arcs in closed form against the quadrature of their heading, and the line as the
    /// limit of a vanishing curvature.
    #[test]
    fn arcs_are_their_heading_integrated_and_tend_to_the_line() {
        for &k in &[0.01, -0.05, 1e-9, 0.2] {
            let g = Segment {
                s: 0.0,
                x: 1.0,
                y: 2.0,
                hdg: -1.0,
                length: 30.0,
                shape: Shape::Arc { curvature: k },
            };
            for i in 0..=10 {
                let ds = 3.0 * f64::from(i);
                let p = g.pose(ds);
                let (qx, qy): (f64, f64) = {
                    let q = gauss_legendre(0.0, ds, 64, |u| {
                        let (s, c) = (g.hdg + k * u).sin_cos();
                        Xy(c, s)
                    });
                    (g.x + q.0, g.y + q.1)
                };
                assert!((p.x - qx).hypot(p.y - qy) < 1e-10, "κ {k} ds {ds}");
            }
        }
        let line = Segment {
            s: 0.0,
            x: 0.0,
            y: 0.0,
            hdg: 0.5,
            length: 10.0,
            shape: Shape::Line,
        };
        let p = line.pose(10.0);
        assert!((p.x - 10.0 * 0.5f64.cos()).abs() < 1e-12 && p.curvature == 0.0);
    }

    /// A poly3's `ds` is its arc length: the chord sum of a fine sampling equals it,
    /// and heading and curvature are the sampled positions' derivatives.
    #[test]
    fn poly3_is_parametrized_by_its_arc_length() {
        let g = Segment {
            s: 0.0,
            x: 0.0,
            y: 0.0,
            hdg: 0.2,
            length: 50.0,
            shape: Shape::Poly3 {
                coefficients: [0.0, 0.05, 0.004, -6e-5],
            },
        };
        check_derivatives(&g);
    }

    /// A paramPoly3 maps `ds` linearly onto `p`, as the standard says; its heading and
    /// curvature are its positions' derivatives in `p`, so in `ds` up to the map's
    /// scale, which the check allows for.
    #[test]
    fn param_poly3_heading_and_curvature_are_its_derivatives() {
        for normalized in [true, false] {
            let length = 40.0;
            let (u, v) = if normalized {
                ([0.0, 39.0, 1.5, -0.5], [0.0, 0.0, 6.0, -2.0])
            } else {
                ([0.0, 1.0, -2e-4, 1e-6], [0.0, 0.0, 4e-3, -5e-5])
            };
            let g = Segment {
                s: 0.0,
                x: 5.0,
                y: 5.0,
                hdg: 1.0,
                length,
                shape: Shape::ParamPoly3 { u, v, normalized },
            };
            // Heading and curvature by differences of the positions in ds.
            let h = 1e-4;
            for i in 1..40 {
                let ds = f64::from(i);
                let (a, b, c) = (g.pose(ds - h), g.pose(ds), g.pose(ds + h));
                let heading = (c.y - a.y).atan2(c.x - a.x);
                assert!((heading - b.heading).abs() < 1e-7, "{normalized} {ds}");
                let turn = (c.heading - a.heading) / (a.x - c.x).hypot(a.y - c.y);
                assert!((turn - b.curvature).abs() < 1e-6, "{normalized} {ds}");
            }
        }
    }

    fn check_derivatives(g: &Segment) {
        let n = 20_000;
        let mut chord = 0.0;
        let mut last = g.pose(0.0);
        for i in 1..=n {
            let p = g.pose(g.length * f64::from(i) / f64::from(n));
            chord += (p.x - last.x).hypot(p.y - last.y);
            last = p;
        }
        assert!((chord - g.length).abs() < 1e-6, "{chord}");
        let h = 1e-4;
        for i in 1..10 {
            let ds = g.length * f64::from(i) / 10.0;
            let (a, b, c) = (g.pose(ds - h), g.pose(ds), g.pose(ds + h));
            let heading = (c.y - a.y).atan2(c.x - a.x);
            assert!((heading - b.heading).abs() < 1e-8);
            assert!(((c.heading - a.heading) / (2.0 * h) - b.curvature).abs() < 1e-7);
            // Unit speed: ds is arc length.
            assert!(((c.x - a.x).hypot(c.y - a.y) / (2.0 * h) - 1.0).abs() < 1e-8);
        }
    }

    #[test]
    fn a_plan_view_finds_the_segment_of_s_and_clamps_at_its_ends() {
        let first = Segment {
            s: 0.0,
            x: 0.0,
            y: 0.0,
            hdg: 0.0,
            length: 10.0,
            shape: Shape::Line,
        };
        let end = first.pose(10.0);
        let second = Segment {
            s: 10.0,
            x: end.x,
            y: end.y,
            hdg: end.heading,
            length: 20.0,
            shape: Shape::Arc { curvature: 0.05 },
        };
        let view = PlanView {
            segments: vec![first, second.clone()],
        };
        assert!((view.length() - 30.0).abs() < 1e-12);
        assert_eq!(view.pose(15.0), Some(second.pose(5.0)));
        assert_eq!(view.pose(-1.0).map(|p| p.x), Some(0.0));
        assert_eq!(view.pose(99.0), Some(second.pose(20.0)));
        assert_eq!(PlanView::default().pose(0.0), None);
    }
}
