//! A road world's track: the network read from its `.xodr` file, the route through it,
//! and what the plant, the metrics and the viewer ask of them — the lane's edges where
//! the vehicle is, the road surface's height and bank, its friction, and the surface as
//! triangles.
//!
//! Lateral offsets `t` are measured in the plan view (left of the reference line +).
//! With elevation `z(s)` and superelevation `φ(s)` (positive: the right side down) the
//! surface point at `(s, t)` is at height `z(s) + t · tan φ(s)`, so a lane's plan-view
//! centre line is the same with and without bank.

use std::path::{Path, PathBuf};

use super::opendrive::{Network, Road};
use super::route::{Leg, Located, Route, RouteError};

/// Why a road world's track cannot be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TrackError {
    /// The map is bad.
    #[error(transparent)]
    Map(#[from] Box<super::OpenDriveError>),
    /// The route is.
    #[error(transparent)]
    Route(#[from] RouteError),
}

/// A friction override of a world for one road (and lane, or every lane).
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionOverride {
    /// The road's id.
    pub road: String,
    /// The lane (`None`: every lane of the road).
    pub lane: Option<i32>,
    /// μ.
    pub friction_coefficient: f64,
}

/// The network and the route of a road world.
#[derive(Debug, Clone)]
pub struct RoadTrack {
    /// The `.xodr` file.
    pub file: PathBuf,
    /// The network.
    pub network: Network,
    /// The route.
    pub route: Route,
    /// The legs it was built from.
    pub legs: Vec<Leg>,
    /// The world's friction overrides (the last listed wins).
    pub friction: Vec<FrictionOverride>,
}

impl PartialEq for RoadTrack {
    fn eq(&self, other: &Self) -> bool {
        self.file == other.file && self.legs == other.legs && self.friction == other.friction
    }
}

/// The lane and road around a point of the route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LanePosition {
    /// The nearest centre-line point and the signed offset from it (left +), m.
    pub located: Located,
    /// Distance from the point to the lane's left edge (negative: beyond it), m.
    pub to_left_edge_m: f64,
    /// Distance to the lane's right edge (negative: beyond it), m.
    pub to_right_edge_m: f64,
    /// The lane's width there, m.
    pub lane_width_m: f64,
}

/// The road surface as triangles (world frame, m).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SurfaceMesh {
    /// Vertices.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles (indices into `vertices`, counter-clockwise seen from above).
    pub triangles: Vec<[u32; 3]>,
    /// Each triangle's friction (`None`: the vehicle file's).
    pub friction: Vec<Option<f64>>,
    /// Lane markings: polylines along the lanes' edges (world frame).
    pub markings: Vec<Vec<[f64; 3]>>,
}

/// Stations per metre of road in the surface mesh.
const MESH_STATIONS_PER_M: f64 = 2.0;

impl Road {
    /// Height and superelevation of the reference line at `s`: `(z, φ)`.
    #[must_use]
    pub fn height_and_bank(&self, s: f64) -> (f64, f64) {
        (self.elevation.at(s).0, self.superelevation.at(s).0)
    }

    /// Height of the road surface at `(s, t)`, m.
    #[must_use]
    pub fn surface_height(&self, s: f64, t: f64) -> f64 {
        let (z, phi) = self.height_and_bank(s);
        z + t * phi.tan()
    }

    /// The lateral offsets of every lane boundary at `s`, from the rightmost to the
    /// leftmost, each with the lane to its left (`None` left of the last).
    #[must_use]
    pub fn boundaries(&self, s: f64) -> Vec<(f64, Option<i32>)> {
        let Some(sec) = self.section_at(s) else {
            return Vec::new();
        };
        let ds = s - sec.s;
        let base = self.lane_offset.at(s).0;
        let width = |id: i32| {
            sec.lanes
                .iter()
                .find(|l| l.id == id)
                .map_or(0.0, |l| l.width.at(ds).0)
        };
        let mut right: Vec<i32> = sec.lanes.iter().map(|l| l.id).filter(|&i| i < 0).collect();
        right.sort_unstable();
        let mut left: Vec<i32> = sec.lanes.iter().map(|l| l.id).filter(|&i| i > 0).collect();
        left.sort_unstable();
        let mut out = Vec::with_capacity(right.len() + left.len() + 1);
        // Right side, outermost first.
        let mut t = base - right.iter().map(|&id| width(id)).sum::<f64>();
        for &id in &right {
            out.push((t, Some(id)));
            t += width(id);
        }
        for &id in &left {
            out.push((t, Some(id)));
            t += width(id);
        }
        out.push((t, None));
        out
    }

    /// The lane's edges at `s`: `(t_right, t_left)` (`None`: no such lane there).
    #[must_use]
    pub fn lane_edges(&self, lane: i32, s: f64) -> Option<(f64, f64)> {
        let b = self.boundaries(s);
        let i = b.iter().position(|&(_, l)| l == Some(lane))?;
        Some((b[i].0, b.get(i + 1)?.0))
    }

    /// The friction of the lane at `s` from the map's `<material>` records.
    #[must_use]
    pub fn lane_friction(&self, lane: i32, s: f64) -> Option<f64> {
        let sec = self.section_at(s)?;
        let l = sec.lanes.iter().find(|l| l.id == lane)?;
        let ds = s - sec.s;
        l.friction
            .iter()
            .rev()
            .find(|(off, _)| *off <= ds)
            .map(|&(_, f)| f)
    }
}

impl RoadTrack {
    /// Reads `file` and builds the route through `legs`.
    ///
    /// # Errors
    /// [`TrackError`].
    pub fn load(
        file: &Path,
        legs: Vec<Leg>,
        friction: Vec<FrictionOverride>,
    ) -> Result<Self, TrackError> {
        let network = Network::load(file).map_err(Box::new)?;
        let route = Route::new(&network, &legs)?;
        Ok(Self {
            file: file.to_path_buf(),
            network,
            route,
            legs,
            friction,
        })
    }

    /// The track of `network` (read from `file`) through `legs`.
    ///
    /// # Errors
    /// [`RouteError`] when the legs do not make a route.
    pub fn from_network(
        file: PathBuf,
        network: Network,
        legs: Vec<Leg>,
        friction: Vec<FrictionOverride>,
    ) -> Result<Self, RouteError> {
        let route = Route::new(&network, &legs)?;
        Ok(Self {
            file,
            network,
            route,
            legs,
            friction,
        })
    }

    /// The friction at `(road, lane, s)`: the world's override, else the map's.
    #[must_use]
    pub fn friction(&self, road: &Road, lane: i32, s: f64) -> Option<f64> {
        self.friction
            .iter()
            .rev()
            .find(|f| f.road == road.id && f.lane.is_none_or(|l| l == lane))
            .map(|f| f.friction_coefficient)
            .or_else(|| road.lane_friction(lane, s))
    }

    /// The driven lane around `(x, y)`, located from arc length `hint`.
    #[must_use]
    pub fn lane_position(&self, x: f64, y: f64, hint: f64) -> LanePosition {
        let located = self.route.locate(x, y, hint);
        let st = self.route.station(located.arc_m);
        let (tr, tl) = st.road.lane_edges(st.lane, st.s).unwrap_or((0.0, 0.0));
        let center = st
            .road
            .lane_center_offset(st.lane, st.s)
            .map_or(0.5 * (tr + tl), |c| c.0);
        // In the direction of travel: driven against s, left and right swap.
        let (left, right) = if st.forward {
            (tl - center, center - tr)
        } else {
            (center - tr, tl - center)
        };
        LanePosition {
            located,
            to_left_edge_m: left - located.lateral_m,
            to_right_edge_m: right + located.lateral_m,
            lane_width_m: tl - tr,
        }
    }

    /// Height and bank of the surface under the route's centre line at arc `a`, and the
    /// grade along it: `(z, bank, grade)`, bank positive when the surface falls to the
    /// right of the direction of travel, grade positive uphill (rad).
    #[must_use]
    pub fn surface_at(&self, a: f64) -> (f64, f64, f64) {
        let st = self.route.station(a);
        let t = st
            .road
            .lane_center_offset(st.lane, st.s)
            .map_or(0.0, |c| c.0);
        let (z, phi) = st.road.height_and_bank(st.s);
        let slope = st.road.elevation.at(st.s).1;
        let sign = if st.forward { 1.0 } else { -1.0 };
        (z + t * phi.tan(), sign * phi, (sign * slope).atan())
    }

    /// The edges along the route every `step_m` of arc: the driven lane's left and
    /// right edges and the roads' outermost edges, left and right of the direction of
    /// travel (plan view, m).
    #[must_use]
    pub fn edges(&self, step_m: f64) -> [Vec<[f64; 2]>; 4] {
        let mut out: [Vec<[f64; 2]>; 4] = Default::default();
        let length = self.route.length();
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = ((length / step_m).ceil() as usize).max(1);
        for i in 0..=n {
            #[allow(clippy::cast_precision_loss)]
            let a = length * i as f64 / n as f64;
            let st = self.route.station(a);
            let Some(r) = st.road.plan_view.pose(st.s) else {
                continue;
            };
            let b = st.road.boundaries(st.s);
            let Some((tr, tl)) = st.road.lane_edges(st.lane, st.s) else {
                continue;
            };
            let (lo, hi) = (b.first().map_or(tr, |x| x.0), b.last().map_or(tl, |x| x.0));
            let (sn, cs) = r.heading.sin_cos();
            let at = |t: f64| [r.x - sn * t, r.y + cs * t];
            let ts = if st.forward {
                [tl, tr, hi, lo]
            } else {
                [tr, tl, lo, hi]
            };
            for (line, t) in out.iter_mut().zip(ts) {
                line.push(at(t));
            }
        }
        out
    }

    /// The surface of every road of the route, `shoulder_m` wider than its outermost
    /// lanes on each side: strips across the road at `MESH_STATIONS_PER_M`, a vertex
    /// at every lane boundary so each triangle lies in one lane (its friction).
    #[must_use]
    pub fn surface_mesh(&self, shoulder_m: f64) -> SurfaceMesh {
        let mut mesh = SurfaceMesh::default();
        let mut seen: Vec<&str> = Vec::new();
        for road in self.route.roads() {
            if seen.contains(&road.id.as_str()) {
                continue;
            }
            seen.push(&road.id);
            self.add_road(road, shoulder_m, &mut mesh);
        }
        mesh
    }

    fn add_road(&self, road: &Road, shoulder_m: f64, mesh: &mut SurfaceMesh) {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = ((road.length * MESH_STATIONS_PER_M).ceil() as usize).max(1);
        // Boundaries per station; a station whose lane count differs from the next
        // (a lane section starts) is joined by the strip of the section it belongs to.
        #[allow(clippy::cast_precision_loss)]
        let stations: Vec<f64> = (0..=n).map(|i| road.length * i as f64 / n as f64).collect();
        let mut prev: Option<Vec<u32>> = None;
        let mut prev_lanes: Vec<Option<i32>> = Vec::new();
        let mut lines: Vec<Vec<[f64; 3]>> = Vec::new();
        for (k, &s) in stations.iter().enumerate() {
            // The section of the strip ahead (the last station: the one behind).
            let s_sec = if k + 1 < stations.len() { s } else { s - 1e-9 };
            let b = road.boundaries(s_sec.max(0.0));
            let Some(r) = road.plan_view.pose(s) else {
                continue;
            };
            let (sn, cs) = r.heading.sin_cos();
            let b_here = road.boundaries(s);
            // The offsets at `s` of the section the strip uses (a section change at s
            // itself: the new section's widths).
            let offsets: Vec<f64> = if b_here.len() == b.len() {
                b_here.iter().map(|x| x.0).collect()
            } else {
                b.iter().map(|x| x.0).collect()
            };
            let mut ts = Vec::with_capacity(offsets.len() + 2);
            ts.push(offsets.first().copied().unwrap_or(0.0) - shoulder_m);
            ts.extend(offsets.iter().copied());
            ts.push(offsets.last().copied().unwrap_or(0.0) + shoulder_m);
            let lanes: Vec<Option<i32>> =
                std::iter::once(None).chain(b.iter().map(|x| x.1)).collect();
            let first = u32::try_from(mesh.vertices.len()).unwrap_or(u32::MAX);
            let mut row = Vec::with_capacity(ts.len());
            for (j, &t) in ts.iter().enumerate() {
                let v = [r.x - sn * t, r.y + cs * t, road.surface_height(s, t)];
                mesh.vertices.push(v);
                row.push(first + u32::try_from(j).unwrap_or(0));
                if (1..ts.len() - 1).contains(&j) {
                    let i = j - 1;
                    if lines.len() <= i {
                        lines.resize(i + 1, Vec::new());
                    }
                    lines[i].push([v[0], v[1], v[2] + 0.01]);
                }
            }
            if let Some(p) = prev.take()
                && p.len() == row.len()
            {
                for j in 0..row.len() - 1 {
                    let lane = prev_lanes.get(j).copied().flatten();
                    let f = lane.and_then(|l| self.friction(road, l, s));
                    mesh.triangles.push([p[j], row[j + 1], p[j + 1]]);
                    mesh.triangles.push([p[j], row[j], row[j + 1]]);
                    mesh.friction.push(f);
                    mesh.friction.push(f);
                }
            }
            prev = Some(row);
            prev_lanes = lanes;
        }
        mesh.markings
            .extend(lines.into_iter().filter(|l| l.len() > 1));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn network() -> Network {
        // A 100 m line, two lanes right (3.5 m, 3 m), one left; 5 % superelevation and
        // a 2 % grade; the outer right lane wet (μ 0.4).
        let text = r#"<OpenDRIVE><header revMajor="1" revMinor="6"/>
  <road id="1" length="100" junction="-1">
    <planView><geometry s="0" x="0" y="0" hdg="0" length="100"><line/></geometry></planView>
    <elevationProfile><elevation s="0" a="1" b="0.02" c="0" d="0"/></elevationProfile>
    <lateralProfile><superelevation s="0" a="0.05" b="0" c="0" d="0"/></lateralProfile>
    <lanes><laneSection s="0">
      <left><lane id="1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane></left>
      <center><lane id="0" type="none"/></center>
      <right>
        <lane id="-1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>
        <lane id="-2" type="driving"><width sOffset="0" a="3" b="0" c="0" d="0"/><material sOffset="0" friction="0.4"/></lane>
      </right>
    </laneSection></lanes>
  </road>
</OpenDRIVE>"#;
        Network::parse(Path::new("t.xodr"), text).expect("reads")
    }

    fn track(legs: &[(&str, i32)], friction: Vec<FrictionOverride>) -> RoadTrack {
        let network = network();
        let legs: Vec<Leg> = legs
            .iter()
            .map(|&(r, l)| Leg {
                road: r.to_owned(),
                lane: l,
            })
            .collect();
        let route = Route::new(&network, &legs).expect("route");
        RoadTrack {
            file: PathBuf::from("t.xodr"),
            network,
            route,
            legs,
            friction,
        }
    }

    #[test]
    fn lane_edges_offsets_and_surface_follow_the_lanes() {
        let t = track(&[("1", -1)], Vec::new());
        let road = &t.network.roads["1"];
        let b: Vec<f64> = road.boundaries(10.0).iter().map(|x| x.0).collect();
        assert_eq!(b, vec![-6.5, -3.5, 0.0, 3.5]);
        assert_eq!(road.lane_edges(-1, 10.0), Some((-3.5, 0.0)));
        // 0.5 m left of the lane centre (y = −1.75 + 0.5).
        let p = t.lane_position(20.0, -1.25, 0.0);
        assert!((p.located.arc_m - 20.0).abs() < 1e-9);
        assert!((p.located.lateral_m - 0.5).abs() < 1e-12);
        assert!((p.to_left_edge_m - 1.25).abs() < 1e-12);
        assert!((p.to_right_edge_m - 2.25).abs() < 1e-12);
        // Surface: z = 1 + 0.02 s + t tan φ; grade atan 0.02, bank 0.05.
        let (z, bank, grade) = t.surface_at(50.0);
        assert!((z - (2.0 - 1.75 * 0.05f64.tan())).abs() < 1e-12);
        assert!((bank - 0.05).abs() < 1e-15 && (grade - 0.02f64.atan()).abs() < 1e-15);
        // Driven the other way on the left lane: edges and bank swap sides.
        let back = track(&[("1", 1)], Vec::new());
        let q = back.lane_position(80.0, 1.75 + 0.25, 0.0);
        assert!((q.located.lateral_m + 0.25).abs() < 1e-12, "{q:?}");
        // +y is right of travel (west): 1.5 m to the right edge at y = 3.5.
        assert!((q.to_right_edge_m - 1.5).abs() < 1e-12);
        assert!((q.to_left_edge_m - 2.0).abs() < 1e-12);
        let (_, bank, grade) = back.surface_at(10.0);
        assert!((bank + 0.05).abs() < 1e-15 && (grade + 0.02f64.atan()).abs() < 1e-15);
    }

    #[test]
    fn the_mesh_covers_the_road_and_carries_each_lanes_friction() {
        let over = vec![FrictionOverride {
            road: "1".to_owned(),
            lane: Some(1),
            friction_coefficient: 0.7,
        }];
        let t = track(&[("1", -1)], over);
        let m = t.surface_mesh(2.0);
        // 201 stations × 6 vertices (shoulder, 4 boundaries, shoulder); 5 cells each.
        assert_eq!(m.vertices.len(), 201 * 6);
        assert_eq!(m.triangles.len(), 200 * 5 * 2);
        assert_eq!(m.friction.len(), m.triangles.len());
        let cell = |j: usize| m.friction[2 * j];
        assert_eq!(
            [cell(0), cell(1), cell(2), cell(3), cell(4)],
            [None, Some(0.4), None, Some(0.7), None]
        );
        // Every vertex on the surface z = 1 + 0.02 x + y tan φ.
        for v in &m.vertices {
            let want = 1.0 + 0.02 * v[0] + v[1] * 0.05f64.tan();
            assert!((v[2] - want).abs() < 1e-12);
        }
        assert_eq!(m.markings.len(), 4);
    }
}
