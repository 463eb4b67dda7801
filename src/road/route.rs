//! A route: lanes driven one after another across road links and junctions, as one
//! curve parametrized by its arc length — the reference path of a road world.
//!
//! Each leg is a lane of a road, driven the way its traffic goes (right-hand traffic:
//! lanes right of the reference line, ids < 0, along increasing `s`; left lanes
//! against it). A leg's arc length is the integral of its centre's speed `|P′|` over
//! `s` (Gauss–Legendre); a point at arc length `a` is found by Newton on it. Driven
//! against `s`, the heading turns by π and the curvature changes sign.

use super::geometry::Pose;
use super::opendrive::{LinkTarget, Network, Road};
use crate::math::quadrature::gauss_legendre;

/// One lane of a route.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Leg {
    /// The road's id.
    pub road: String,
    /// The lane's id (≠ 0).
    pub lane: i32,
}

/// Why a route cannot be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("route leg {leg} (road {road:?}, lane {lane}): {message}")]
pub struct RouteError {
    /// The leg's index.
    pub leg: usize,
    /// Its road.
    pub road: String,
    /// Its lane.
    pub lane: i32,
    /// Why.
    pub message: String,
}

/// A built leg: where it runs on its road and where it starts on the route.
#[derive(Debug, Clone)]
struct Span {
    road: Road,
    lane: i32,
    /// Along increasing `s`.
    forward: bool,
    /// Its arc length, m.
    length: f64,
    /// Arc length from the route's start to this leg's start, m.
    start: f64,
    /// Arc length from the leg's start at `u = k · panel` m of road (Gauss–Legendre
    /// per panel, summed), the last entry at the road's end.
    table: Vec<f64>,
    /// The panel, m of road.
    panel: f64,
}

/// Legs joined further apart than this are refused, m.
const JOIN_TOLERANCE_M: f64 = 0.05;

/// Panels per metre of road for a leg's arc-length table.
const PANELS_PER_M: f64 = 0.5;

/// A route through a network.
#[derive(Debug, Clone)]
pub struct Route {
    spans: Vec<Span>,
}

/// Where a point of a route lies on its network.
#[derive(Debug, Clone, Copy)]
pub struct Station<'a> {
    /// The road.
    pub road: &'a Road,
    /// Where along the road, m.
    pub s: f64,
    /// The lane driven.
    pub lane: i32,
    /// Whether the route runs along increasing `s` there.
    pub forward: bool,
}

/// A point located against a route: the nearest point of the lane's centre line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Located {
    /// Arc length of the nearest centre-line point, m.
    pub arc_m: f64,
    /// Signed distance from it, m (left of the direction of travel +).
    pub lateral_m: f64,
}

impl Span {
    fn new(road: &Road, lane: i32, start: f64) -> Self {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = ((road.length * PANELS_PER_M).ceil() as usize).max(1);
        #[allow(clippy::cast_precision_loss)]
        let panel = road.length / n as f64;
        let mut span = Self {
            road: road.clone(),
            lane,
            forward: lane < 0,
            length: 0.0,
            start,
            table: Vec::with_capacity(n + 1),
            panel,
        };
        let mut sum = 0.0;
        span.table.push(0.0);
        for k in 0..n {
            #[allow(clippy::cast_precision_loss)]
            let u0 = k as f64 * panel;
            sum += span.arc_between(u0, (u0 + panel).min(road.length));
            span.table.push(sum);
        }
        span.length = sum;
        span
    }

    /// `s` on the road at `u` m of road from the leg's start.
    fn s_at(&self, u: f64) -> f64 {
        if self.forward {
            u
        } else {
            self.road.length - u
        }
    }

    /// Arc length between `u0` and `u1` m of road (one Gauss–Legendre panel).
    fn arc_between(&self, u0: f64, u1: f64) -> f64 {
        gauss_legendre(u0, u1, 1, |v| {
            self.road
                .lane_center(self.lane, self.s_at(v))
                .map_or(1.0, |(_, speed)| speed)
        })
    }

    /// Arc length from the leg's start to `u` m of road.
    fn arc(&self, u: f64) -> f64 {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let k = ((u / self.panel).floor().max(0.0) as usize).min(self.table.len() - 2);
        #[allow(clippy::cast_precision_loss)]
        let u0 = k as f64 * self.panel;
        self.table[k] + self.arc_between(u0, u)
    }

    /// The pose `u` m of road from the leg's start, in the direction of travel.
    fn pose(&self, u: f64) -> Option<Pose> {
        let (p, _) = self.road.lane_center(self.lane, self.s_at(u))?;
        Some(if self.forward {
            p
        } else {
            Pose {
                heading: p.heading + std::f64::consts::PI,
                curvature: -p.curvature,
                ..p
            }
        })
    }

    /// The road `u` at arc length `a` from the leg's start (the table's panel, then
    /// Newton on the arc length inside it).
    fn u_at(&self, a: f64) -> f64 {
        let k = self
            .table
            .partition_point(|&t| t <= a)
            .saturating_sub(1)
            .min(self.table.len() - 2);
        let (t0, t1) = (self.table[k], self.table[k + 1]);
        #[allow(clippy::cast_precision_loss)]
        let u0 = k as f64 * self.panel;
        let frac = if t1 > t0 { (a - t0) / (t1 - t0) } else { 0.0 };
        let mut u = (u0 + frac.clamp(0.0, 1.0) * self.panel).clamp(0.0, self.road.length);
        for _ in 0..30 {
            let speed = self
                .road
                .lane_center(self.lane, self.s_at(u))
                .map_or(1.0, |(_, v)| v)
                .max(1e-6);
            let step = (self.arc(u) - a) / speed;
            u = (u - step).clamp(0.0, self.road.length);
            if step.abs() < 1e-10 {
                break;
            }
        }
        u
    }
}

/// Whether the end of `from` (driven `forward`) links to road `to` in `net`: its
/// successor (predecessor, driven backwards) is `to`, or a junction with a connection
/// from `from` into `to`, or `to` links back to it.
fn linked(net: &Network, from: &Road, forward: bool, to: &Road) -> bool {
    let end = if forward {
        &from.successor
    } else {
        &from.predecessor
    };
    let names = |target: &Option<LinkTarget>, id: &str| match target {
        Some(LinkTarget::Road { id: r, .. }) => r == id,
        Some(LinkTarget::Junction { id: j }) => net.junctions.get(j).is_some_and(|j| {
            j.connections.iter().any(|c| {
                (c.incoming_road == from.id && c.connecting_road == id)
                    || (c.incoming_road == id && c.connecting_road == from.id)
            })
        }),
        None => false,
    };
    names(end, &to.id) || names(&to.predecessor, &from.id) || names(&to.successor, &from.id)
}

impl Route {
    /// The route through `legs` of `net`: each road must exist and have the lane at
    /// both its ends, each leg link to the next (a road link or a junction connection),
    /// and the legs' centres meet within 5 cm.
    ///
    /// # Errors
    /// [`RouteError`] naming the leg.
    pub fn new(net: &Network, legs: &[Leg]) -> Result<Self, RouteError> {
        let mut spans: Vec<Span> = Vec::with_capacity(legs.len());
        let mut start = 0.0;
        for (i, leg) in legs.iter().enumerate() {
            let fail = |m: String| RouteError {
                leg: i,
                road: leg.road.clone(),
                lane: leg.lane,
                message: m,
            };
            let road = net
                .roads
                .get(&leg.road)
                .ok_or_else(|| fail("the network has no such road".to_owned()))?;
            if leg.lane == 0 {
                return Err(fail("lane 0 is the reference line, not a lane".to_owned()));
            }
            for s in [0.0, road.length] {
                if road.lane_center(leg.lane, s).is_none() {
                    return Err(fail(format!(
                        "the road has no lane {} at s = {s}",
                        leg.lane
                    )));
                }
            }
            let span = Span::new(road, leg.lane, start);
            if let Some(prev) = spans.last() {
                if !linked(net, &prev.road, prev.forward, road) {
                    return Err(fail(format!(
                        "road {:?} does not link to it (no road link or junction connection)",
                        prev.road.id
                    )));
                }
                let (a, b) = (
                    prev.pose(prev.road.length)
                        .ok_or_else(|| fail("no end".to_owned()))?,
                    span.pose(0.0).ok_or_else(|| fail("no start".to_owned()))?,
                );
                let gap = (a.x - b.x).hypot(a.y - b.y);
                if gap > JOIN_TOLERANCE_M {
                    return Err(fail(format!(
                        "starts {gap:.3} m from where the leg before ends (its lane does not continue this one)"
                    )));
                }
            }
            start += span.length;
            spans.push(span);
        }
        if spans.is_empty() {
            return Err(RouteError {
                leg: 0,
                road: String::new(),
                lane: 0,
                message: "a route needs a leg".to_owned(),
            });
        }
        Ok(Self { spans })
    }

    /// Its length, m.
    #[must_use]
    pub fn length(&self) -> f64 {
        self.spans.last().map_or(0.0, |s| s.start + s.length)
    }

    /// The pose at arc length `a` along the route (clamped to it), heading in the
    /// direction of travel.
    #[must_use]
    pub fn pose(&self, a: f64) -> Pose {
        let (span, local) = self.span_at(a);
        span.pose(span.u_at(local)).unwrap_or(Pose {
            x: f64::NAN,
            y: f64::NAN,
            heading: f64::NAN,
            curvature: f64::NAN,
        })
    }
}

impl Route {
    /// The leg holding arc length `a` (clamped) and `a` from its start.
    fn span_at(&self, a: f64) -> (&Span, f64) {
        let a = a.clamp(0.0, self.length());
        let i = self
            .spans
            .partition_point(|s| s.start <= a)
            .saturating_sub(1)
            .min(self.spans.len() - 1);
        let span = &self.spans[i];
        (span, a - span.start)
    }

    /// Where arc length `a` lies on the network: its road, `s` and lane.
    #[must_use]
    pub fn station(&self, a: f64) -> Station<'_> {
        let (span, local) = self.span_at(a);
        Station {
            road: &span.road,
            s: span.s_at(span.u_at(local)),
            lane: span.lane,
            forward: span.forward,
        }
    }

    /// The roads the route runs on, in order (a road driven twice is listed twice).
    pub fn roads(&self) -> impl Iterator<Item = &Road> {
        self.spans.iter().map(|s| &s.road)
    }

    /// The legs' arc-length spans `[start, end)`, m.
    pub fn leg_spans(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.spans.iter().map(|s| (s.start, s.start + s.length))
    }

    /// The nearest point of the route's centre line to `(x, y)`, searched by Newton
    /// from arc length `hint` (the last located point; the route does not fold back
    /// within a few metres); clamped to the route's ends.
    #[must_use]
    pub fn locate(&self, x: f64, y: f64, hint: f64) -> Located {
        let mut a = hint.clamp(0.0, self.length());
        let mut p = self.pose(a);
        for _ in 0..20 {
            let (sn, cs) = p.heading.sin_cos();
            let (dx, dy) = (x - p.x, y - p.y);
            let along = dx * cs + dy * sn;
            let lateral = -dx * sn + dy * cs;
            // d(along)/da = −(1 − κ · lateral) for the nearest point's condition.
            let denom = (1.0 - p.curvature * lateral).max(0.2);
            let next = (a + along / denom).clamp(0.0, self.length());
            let moved = (next - a).abs();
            a = next;
            p = self.pose(a);
            if moved < 1e-7 {
                break;
            }
        }
        let (sn, cs) = p.heading.sin_cos();
        Located {
            arc_m: a,
            lateral_m: -(x - p.x) * sn + (y - p.y) * cs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// Road 1: a line of 50 m east, then road 2 (its successor): an arc of 40 m turning
    /// left with κ = 0.025, each one lane a side of 3.5 m.
    fn network(successor: &str, x2: f64) -> Network {
        let lanes = r#"<lanes><laneSection s="0">
            <left><lane id="1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane></left>
            <center><lane id="0" type="none"/></center>
            <right><lane id="-1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane></right>
          </laneSection></lanes>"#;
        let text = format!(
            r#"<OpenDRIVE><header revMajor="1" revMinor="6"/>
  <road id="1" length="50" junction="-1">
    <link><successor elementType="road" elementId="{successor}" contactPoint="start"/></link>
    <planView><geometry s="0" x="0" y="0" hdg="0" length="50"><line/></geometry></planView>
    {lanes}
  </road>
  <road id="2" length="40" junction="-1">
    <link><predecessor elementType="road" elementId="1" contactPoint="end"/></link>
    <planView><geometry s="0" x="{x2}" y="0" hdg="0" length="40"><arc curvature="0.025"/></geometry></planView>
    {lanes}
  </road>
  <road id="3" length="10" junction="-1">
    <planView><geometry s="0" x="500" y="0" hdg="0" length="10"><line/></geometry></planView>
    {lanes}
  </road>
</OpenDRIVE>"#
        );
        Network::parse(Path::new("t.xodr"), &text).expect("reads")
    }

    fn leg(road: &str, lane: i32) -> Leg {
        Leg {
            road: road.to_owned(),
            lane,
        }
    }

    /// The right lane along both roads: 50 m of line, then the arc's lane at radius
    /// 40 + 1.75 m, so 40 · 41.75 / 40 m of it; continuous across the join, the
    /// heading and curvature of each part.
    #[test]
    fn a_route_runs_across_the_link_at_the_lanes_arc_length() {
        let net = network("2", 50.0);
        let r = Route::new(&net, &[leg("1", -1), leg("2", -1)]).expect("route");
        let arc = 40.0 * (40.0 + 1.75) / 40.0;
        assert!((r.length() - (50.0 + arc)).abs() < 1e-9, "{}", r.length());
        let p = r.pose(25.0);
        assert!((p.x - 25.0).abs() < 1e-9 && (p.y + 1.75).abs() < 1e-12 && p.heading == 0.0);
        let (a, b) = (r.pose(50.0 - 1e-6), r.pose(50.0 + 1e-6));
        assert!((a.x - b.x).hypot(a.y - b.y) < 1e-5);
        let q = r.pose(50.0 + 0.5 * arc);
        assert!((q.curvature - 1.0 / 41.75).abs() < 1e-12);
        assert!(
            (q.heading - 0.5 * 40.0 * 0.025).abs() < 1e-9,
            "{}",
            q.heading
        );
        // The end: the arc's end on the lane's circle.
        let e = r.pose(r.length());
        let (cx, cy) = (50.0, 40.0);
        assert!(((e.x - cx).hypot(e.y - cy) - 41.75).abs() < 1e-9);
    }

    /// The left lane is driven against `s`: from the end of road 2 back along road 1,
    /// heading turned by π, curvature of the other sign.
    #[test]
    fn left_lanes_run_against_the_reference_line() {
        let net = network("2", 50.0);
        let r = Route::new(&net, &[leg("2", 1), leg("1", 1)]).expect("route");
        let start = r.pose(0.0);
        let arc_end = net.roads["2"].lane_center(1, 40.0).expect("lane").0;
        assert!((start.x - arc_end.x).abs() < 1e-12 && (start.y - arc_end.y).abs() < 1e-12);
        assert!((start.heading - (arc_end.heading + std::f64::consts::PI)).abs() < 1e-12);
        assert!((start.curvature + 1.0 / (40.0 - 1.75)).abs() < 1e-12);
        let end = r.pose(r.length());
        assert!((end.x - 0.0).abs() < 1e-9 && (end.y - 1.75).abs() < 1e-12);
    }

    #[test]
    fn unlinked_or_disjoint_legs_and_missing_lanes_are_refused() {
        let net = network("2", 50.0);
        let e = Route::new(&net, &[leg("1", -1), leg("3", -1)]).expect_err("unlinked");
        assert!(
            e.to_string()
                .contains("leg 1 (road \"3\", lane -1): road \"1\" does not link"),
            "{e}"
        );
        let e = Route::new(&net, &[leg("1", -2)]).expect_err("no lane");
        assert!(e.to_string().contains("no lane -2"), "{e}");
        let e = Route::new(&net, &[leg("9", -1)]).expect_err("no road");
        assert!(e.to_string().contains("no such road"), "{e}");
        // Linked, but road 2 starts 1 m away.
        let far = network("2", 51.0);
        let e = Route::new(&far, &[leg("1", -1), leg("2", -1)]).expect_err("gap");
        assert!(e.to_string().contains("starts 1.000 m from"), "{e}");
    }

    /// Across a junction: road 1 ends in junction 9, whose connection leads into its
    /// connecting road 2 (a quarter circle of radius 20 m), which leads on to road 4.
    #[test]
    fn a_route_crosses_a_junction_by_its_connection() {
        let lane = r#"<lanes><laneSection s="0"><center><lane id="0" type="none"/></center>
            <right><lane id="-1" type="driving"><width sOffset="0" a="3" b="0" c="0" d="0"/></lane></right>
          </laneSection></lanes>"#;
        let quarter = std::f64::consts::FRAC_PI_2 * 20.0;
        let text = format!(
            r#"<OpenDRIVE><header revMajor="1" revMinor="6"/>
  <road id="1" length="30" junction="-1">
    <link><successor elementType="junction" elementId="9"/></link>
    <planView><geometry s="0" x="0" y="0" hdg="0" length="30"><line/></geometry></planView>{lane}
  </road>
  <road id="2" length="{quarter}" junction="9">
    <link><predecessor elementType="road" elementId="1" contactPoint="end"/><successor elementType="road" elementId="4" contactPoint="start"/></link>
    <planView><geometry s="0" x="30" y="0" hdg="0" length="{quarter}"><arc curvature="0.05"/></geometry></planView>{lane}
  </road>
  <road id="4" length="30" junction="-1">
    <link><predecessor elementType="junction" elementId="9"/></link>
    <planView><geometry s="0" x="50" y="20" hdg="{hdg}" length="30"><line/></geometry></planView>{lane}
  </road>
  <junction id="9"><connection id="0" incomingRoad="1" connectingRoad="2" contactPoint="start"><laneLink from="-1" to="-1"/></connection></junction>
</OpenDRIVE>"#,
            hdg = std::f64::consts::FRAC_PI_2
        );
        let net = Network::parse(Path::new("j.xodr"), &text).expect("reads");
        let r = Route::new(&net, &[leg("1", -1), leg("2", -1), leg("4", -1)]).expect("route");
        // The lane's quarter circle has radius 21.5 m.
        let want = 30.0 + std::f64::consts::FRAC_PI_2 * 21.5 + 30.0;
        assert!((r.length() - want).abs() < 1e-9, "{}", r.length());
        let end = r.pose(r.length());
        assert!(
            (end.x - 51.5).abs() < 1e-9 && (end.y - 50.0).abs() < 1e-9,
            "{end:?}"
        );
        assert!((end.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Without the connecting road the legs do not link.
        let e = Route::new(&net, &[leg("1", -1), leg("4", -1)]).expect_err("no link");
        assert!(e.to_string().contains("does not link"), "{e}");
    }
}
