//! A lane's centre line from the road's reference line: the lateral offset `t(s)` of
//! the lane's centre (the lane offset plus the widths of the lanes between it and the
//! reference line, plus half its own), and the offset curve's pose with its exact
//! heading and curvature.
//!
//! With the reference line `R(s)`, its unit tangent `T`, normal `N` (left) and
//! curvature `κ` (`T′ = κ N`, `N′ = −κ T`), the lane's centre `P = R + t N` has
//!
//! ```text
//! P′  = (1 − κ t) T + t′ N
//! P″  = (−κ′ t − 2 κ t′) T + (κ (1 − κ t) + t″) N
//! heading   = ψ + atan2(t′, 1 − κ t)
//! curvature = (P′ × P″) / |P′|³
//! ```
//!
//! `t′, t″` are the cubic profiles' own derivatives; `κ′` is the spiral's rate (0 on
//! lines and arcs, a central difference of the analytic curvature inside a poly3 or
//! paramPoly3 segment).

use super::geometry::{Pose, Shape};
use super::opendrive::{Cubic, LaneSection, Profile, Road};

/// Value, slope and second derivative of a cubic profile at `s` (zeros before its
/// first record).
fn profile3(p: &Profile, s: f64) -> (f64, f64, f64) {
    let i = p.records.partition_point(|r| r.s <= s);
    let Some(r) = i.checked_sub(1).and_then(|i| p.records.get(i)) else {
        return (0.0, 0.0, 0.0);
    };
    cubic3(r, s - r.s)
}

fn cubic3(r: &Cubic, ds: f64) -> (f64, f64, f64) {
    let [a, b, c, d] = r.coefficients;
    (
        a + ds * (b + ds * (c + ds * d)),
        b + ds * (2.0 * c + 3.0 * d * ds),
        2.0 * c + 6.0 * d * ds,
    )
}

impl Road {
    /// The lane section that holds `s`.
    #[must_use]
    pub fn section_at(&self, s: f64) -> Option<&LaneSection> {
        let i = self.lane_sections.partition_point(|l| l.s <= s);
        self.lane_sections.get(i.saturating_sub(1))
    }

    /// The lateral offset of lane `lane`'s centre from the reference line at `s`,
    /// with its first two derivatives in `s` (`None`: the section has no such lane,
    /// or `lane` is the centre lane 0).
    #[must_use]
    pub fn lane_center_offset(&self, lane: i32, s: f64) -> Option<(f64, f64, f64)> {
        let sec = self.section_at(s)?;
        if lane == 0 {
            return None;
        }
        let ds = s - sec.s;
        let side = f64::from(lane.signum());
        let (mut t, mut dt, mut ddt) = profile3(&self.lane_offset, s);
        let mut found = false;
        // From the centre outwards to the lane itself.
        let mut ids: Vec<i32> = sec
            .lanes
            .iter()
            .map(|l| l.id)
            .filter(|id| id.signum() == lane.signum() && id.abs() <= lane.abs())
            .collect();
        ids.sort_by_key(|id| id.abs());
        for id in ids {
            let l = sec.lanes.iter().find(|l| l.id == id)?;
            let (w, dw, ddw) = profile3(&l.width, ds);
            let share = if id == lane {
                found = true;
                0.5
            } else {
                1.0
            };
            t += side * share * w;
            dt += side * share * dw;
            ddt += side * share * ddw;
        }
        found.then_some((t, dt, ddt))
    }

    /// The pose of lane `lane`'s centre at `s` along the road, with its exact heading
    /// and curvature, and the speed `|P′|` of the centre per metre of `s` (`None`: no
    /// such lane there).
    #[must_use]
    pub fn lane_center(&self, lane: i32, s: f64) -> Option<(Pose, f64)> {
        let (t, dt, ddt) = self.lane_center_offset(lane, s)?;
        let r = self.plan_view.pose(s)?;
        let k = r.curvature;
        let dk = self.curvature_rate(s);
        let (a_t, a_n) = (1.0 - k * t, dt);
        let (b_t, b_n) = (-dk * t - 2.0 * k * dt, k * (1.0 - k * t) + ddt);
        let speed = a_t.hypot(a_n);
        let (sn, cs) = r.heading.sin_cos();
        Some((
            Pose {
                x: r.x - sn * t,
                y: r.y + cs * t,
                heading: r.heading + a_n.atan2(a_t),
                curvature: (a_t * b_n - a_n * b_t) / speed.powi(3),
            },
            speed,
        ))
    }

    /// `dκ/ds` of the reference line at `s`.
    fn curvature_rate(&self, s: f64) -> f64 {
        let segs = &self.plan_view.segments;
        let i = segs.partition_point(|g| g.s <= s).saturating_sub(1);
        let Some(g) = segs.get(i) else { return 0.0 };
        match g.shape {
            Shape::Line | Shape::Arc { .. } => 0.0,
            Shape::Spiral {
                curv_start,
                curv_end,
            } => (curv_end - curv_start) / g.length,
            Shape::Poly3 { .. } | Shape::ParamPoly3 { .. } => {
                // Inside the segment: a central difference of its analytic curvature.
                let h = 1e-3_f64.min(0.25 * g.length);
                let ds = (s - g.s).clamp(h, g.length - h);
                (g.pose(ds + h).curvature - g.pose(ds - h).curvature) / (2.0 * h)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::geometry::{PlanView, Segment};
    use super::super::opendrive::{Cubic, Lane, LaneSection, Profile, Road};
    use super::*;

    fn constant(a: f64) -> Profile {
        Profile {
            records: vec![Cubic {
                s: 0.0,
                coefficients: [a, 0.0, 0.0, 0.0],
            }],
        }
    }

    fn lane(id: i32, width: Profile) -> Lane {
        Lane {
            id,
            kind: "driving".into(),
            width,
            friction: Vec::new(),
            predecessor: None,
            successor: None,
        }
    }

    fn road(shape: Shape, lane_offset: Profile, widths: [Profile; 2]) -> Road {
        let [w1, w2] = widths;
        Road {
            id: "1".into(),
            name: String::new(),
            length: 100.0,
            junction: "-1".into(),
            predecessor: None,
            successor: None,
            plan_view: PlanView {
                segments: vec![Segment {
                    s: 0.0,
                    x: 3.0,
                    y: 4.0,
                    hdg: 0.7,
                    length: 100.0,
                    shape,
                }],
            },
            elevation: Profile::default(),
            superelevation: Profile::default(),
            lane_offset,
            lane_sections: vec![LaneSection {
                s: 0.0,
                lanes: vec![
                    lane(-2, w2),
                    lane(-1, w1.clone()),
                    lane(0, Profile::default()),
                    lane(1, w1),
                ],
            }],
        }
    }

    /// On an arc of radius `ρ` a lane at constant offset `t` is the concentric circle of
    /// radius `ρ − t`: its curvature `1/(ρ − t)`, its heading the arc's, its speed
    /// `1 − κ t`.
    #[test]
    fn a_lane_on_an_arc_is_the_concentric_circle() {
        let k = 0.02; // ρ = 50 m
        let r = road(
            Shape::Arc { curvature: k },
            constant(0.25),
            [constant(3.5), constant(3.0)],
        );
        for (lane, t) in [(1, 0.25 + 1.75), (-1, 0.25 - 1.75), (-2, 0.25 - 3.5 - 1.5)] {
            for s in [0.0, 30.0, 99.0] {
                let (p, speed) = r.lane_center(lane, s).expect("lane");
                let c = r.plan_view.pose(s).expect("pose");
                // Centre of the circle: the reference point plus ρ along the normal.
                let (cx, cy) = (c.x - c.heading.sin() / k, c.y + c.heading.cos() / k);
                let radius = (p.x - cx).hypot(p.y - cy);
                assert!(
                    (radius - (1.0 / k - t)).abs() < 1e-9,
                    "lane {lane}: {radius}"
                );
                assert!((p.curvature - 1.0 / (1.0 / k - t)).abs() < 1e-12);
                assert!((p.heading - c.heading).abs() < 1e-12);
                assert!((speed - (1.0 - k * t)).abs() < 1e-12);
            }
        }
        assert!(r.lane_center(2, 10.0).is_none() && r.lane_center(0, 10.0).is_none());
    }

    /// A widening lane on a straight road: the centre's heading and curvature are those
    /// of the curve `(s, t(s))`, checked against differences of its positions.
    #[test]
    fn a_widening_lane_s_heading_and_curvature_are_its_centre_s_derivatives() {
        let widening = Profile {
            records: vec![Cubic {
                s: 0.0,
                coefficients: [3.0, 0.0, 6e-4, -4e-6],
            }],
        };
        let offset = Profile {
            records: vec![Cubic {
                s: 0.0,
                coefficients: [0.0, 0.01, 0.0, 0.0],
            }],
        };
        for shape in [
            Shape::Line,
            Shape::Spiral {
                curv_start: 0.0,
                curv_end: 0.01,
            },
        ] {
            let r = road(shape, offset.clone(), [widening.clone(), constant(3.0)]);
            let h = 1e-4;
            for s in [10.0, 50.0, 90.0] {
                let (a, _) = r.lane_center(-2, s - h).expect("lane");
                let (b, speed) = r.lane_center(-2, s).expect("lane");
                let (c, _) = r.lane_center(-2, s + h).expect("lane");
                let chord = (c.x - a.x).hypot(c.y - a.y);
                assert!(((c.y - a.y).atan2(c.x - a.x) - b.heading).abs() < 1e-8);
                assert!((chord / (2.0 * h) - speed).abs() < 1e-7);
                assert!(
                    ((c.heading - a.heading) / chord - b.curvature).abs() < 1e-6,
                    "{s}"
                );
            }
        }
    }
}
