//! The OpenDRIVE reader: an `.xodr` file into roads — plan view, elevation,
//! superelevation, lane offset, lane sections with their lanes' widths, friction and
//! links — and junctions with their connections. Strict: a malformed or missing value
//! the geometry needs is an error `file:line: element/attr = value: why`; an element
//! that changes the geometry and is not read (a lane `border`, a lateral `shape`, …)
//! is named in a warning with its line, never passed over in silence.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::geometry::{PlanView, Segment, Shape};

/// A cubic record `a + b ds + c ds² + d ds³` from `s` on (elevation, superelevation,
/// lane offset, lane width: `s` is the width's `sOffset` in its section).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cubic {
    /// Where it starts, m.
    pub s: f64,
    /// Coefficients `a, b, c, d`.
    pub coefficients: [f64; 4],
}

/// Records in order of `s`: the value at `s` is the last record's at or before it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Profile {
    /// The records.
    pub records: Vec<Cubic>,
}

impl Profile {
    /// Value and slope at `s` (0 and 0 with no record, or before the first).
    #[must_use]
    pub fn at(&self, s: f64) -> (f64, f64) {
        let i = self.records.partition_point(|r| r.s <= s);
        let Some(r) = i.checked_sub(1).and_then(|i| self.records.get(i)) else {
            return (0.0, 0.0);
        };
        let ds = s - r.s;
        let [a, b, c, d] = r.coefficients;
        (
            a + ds * (b + ds * (c + ds * d)),
            b + ds * (2.0 * c + 3.0 * d * ds),
        )
    }
}

/// One lane of a lane section.
#[derive(Debug, Clone, PartialEq)]
pub struct Lane {
    /// Its id: positive left of the reference line, negative right, 0 the centre.
    pub id: i32,
    /// `type` (`driving`, `shoulder`, `border`, …).
    pub kind: String,
    /// Its width along the section, `s` the `sOffset` from the section's start.
    pub width: Profile,
    /// Its friction from `<material>` records (`sOffset`, `friction`), if given.
    pub friction: Vec<(f64, f64)>,
    /// The lane it continues from and into (`<link>`), if given.
    pub predecessor: Option<i32>,
    /// See `predecessor`.
    pub successor: Option<i32>,
}

/// A lane section: its start and its lanes, left (ids > 0) and right (ids < 0).
#[derive(Debug, Clone, PartialEq)]
pub struct LaneSection {
    /// Where it starts along the road, m.
    pub s: f64,
    /// The lanes, ordered by id.
    pub lanes: Vec<Lane>,
}

/// What a road's end links to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkTarget {
    /// Another road, at its `start` or `end`.
    Road {
        /// Its id.
        id: String,
        /// `true`: its start.
        at_start: bool,
    },
    /// A junction.
    Junction {
        /// Its id.
        id: String,
    },
}

/// One `<road>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Road {
    /// Its id.
    pub id: String,
    /// Its name, if given.
    pub name: String,
    /// Its length, m.
    pub length: f64,
    /// The junction it belongs to (`"-1"`: none).
    pub junction: String,
    /// Its predecessor and successor.
    pub predecessor: Option<LinkTarget>,
    /// See `predecessor`.
    pub successor: Option<LinkTarget>,
    /// The reference line.
    pub plan_view: PlanView,
    /// Height of the reference line, m.
    pub elevation: Profile,
    /// Roll of the road about its reference line, rad (positive: the right side down).
    pub superelevation: Profile,
    /// The lane reference's lateral offset from the reference line, m.
    pub lane_offset: Profile,
    /// Its lane sections in order of `s`.
    pub lane_sections: Vec<LaneSection>,
}

/// A junction's connection: from an incoming road into a connecting road, with lane
/// links.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    /// The road coming in.
    pub incoming_road: String,
    /// The road inside the junction.
    pub connecting_road: String,
    /// `true`: the connecting road is entered at its start.
    pub at_start: bool,
    /// `(from, to)` lane ids.
    pub lane_links: Vec<(i32, i32)>,
}

/// One `<junction>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Junction {
    /// Its id.
    pub id: String,
    /// Its connections.
    pub connections: Vec<Connection>,
}

/// A road network.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Network {
    /// `revMajor.revMinor` of the header.
    pub version: (u32, u32),
    /// The roads by id.
    pub roads: BTreeMap<String, Road>,
    /// The junctions by id.
    pub junctions: BTreeMap<String, Junction>,
    /// What was read but not used, with the file's line (unsupported elements that
    /// change the geometry, gaps between plan-view segments).
    pub warnings: Vec<String>,
}

/// A file that cannot be read as a road network.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}: {element}{}: {message}", file.display(), value.as_ref().map_or(String::new(), |v| format!(" = {v:?}")))]
pub struct OpenDriveError {
    /// The file.
    pub file: PathBuf,
    /// Line, 1-based (0: the file as a whole).
    pub line: u32,
    /// The element, and the attribute at fault after a `/` (`geometry/length`).
    pub element: String,
    /// The attribute's value, if one is at fault.
    pub value: Option<String>,
    /// Why.
    pub message: String,
}

/// Plan-view segments further apart than this are reported, m.
const GAP_WARN_M: f64 = 0.01;

/// Elements that change the geometry, which this reader does not evaluate.
const UNSUPPORTED: &[(&str, &str)] = &[
    ("lateralProfile", "shape"),
    ("lateralProfile", "crossfall"),
    ("lane", "border"),
    ("lane", "height"),
    ("road", "surface"),
];

struct Reader<'a, 'input> {
    file: &'a Path,
    doc: &'a roxmltree::Document<'input>,
    warnings: Vec<String>,
}

type Node<'a, 'input> = roxmltree::Node<'a, 'input>;

impl<'a, 'input> Reader<'a, 'input> {
    fn line(&self, pos: usize) -> u32 {
        self.doc.text_pos_at(pos).row
    }

    fn fail(
        &self,
        node: Node<'_, '_>,
        attr: Option<&str>,
        message: impl Into<String>,
    ) -> OpenDriveError {
        let (pos, value) = match attr.and_then(|a| node.attribute_node(a)) {
            Some(a) => (a.range_value().start, Some(a.value().to_owned())),
            None => (node.range().start, None),
        };
        let name = node.tag_name().name();
        OpenDriveError {
            file: self.file.to_owned(),
            line: self.line(pos),
            element: attr.map_or_else(|| name.to_owned(), |a| format!("{name}/{a}")),
            value,
            message: message.into(),
        }
    }

    fn text(&self, node: Node<'_, '_>, attr: &str) -> Result<String, OpenDriveError> {
        node.attribute(attr)
            .map(str::to_owned)
            .ok_or_else(|| self.fail(node, Some(attr), "is required"))
    }

    fn number(&self, node: Node<'_, '_>, attr: &str) -> Result<f64, OpenDriveError> {
        let text = self.text(node, attr)?;
        let v: f64 = text
            .trim()
            .parse()
            .map_err(|_| self.fail(node, Some(attr), "is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.fail(node, Some(attr), "must be finite"))
        }
    }

    fn non_negative(&self, node: Node<'_, '_>, attr: &str) -> Result<f64, OpenDriveError> {
        let v = self.number(node, attr)?;
        if v < 0.0 {
            return Err(self.fail(node, Some(attr), "must be ≥ 0"));
        }
        Ok(v)
    }

    fn integer(&self, node: Node<'_, '_>, attr: &str) -> Result<i32, OpenDriveError> {
        self.text(node, attr)?
            .trim()
            .parse()
            .map_err(|_| self.fail(node, Some(attr), "is not an integer"))
    }

    fn cubic(&self, node: Node<'_, '_>, s_attr: &str) -> Result<Cubic, OpenDriveError> {
        Ok(Cubic {
            s: self.non_negative(node, s_attr)?,
            coefficients: [
                self.number(node, "a")?,
                self.number(node, "b")?,
                self.number(node, "c")?,
                self.number(node, "d")?,
            ],
        })
    }

    fn warn(&mut self, node: Node<'_, '_>, what: &str) {
        let line = self.line(node.range().start);
        self.warnings
            .push(format!("{}:{line}: {what}", self.file.display()));
    }

    /// The sorted profile of the `name` children of `parent` (their start in `s_attr`).
    fn profile(
        &self,
        parent: Option<Node<'_, '_>>,
        name: &str,
        s_attr: &str,
    ) -> Result<Profile, OpenDriveError> {
        let mut records = Vec::new();
        for n in parent
            .into_iter()
            .flat_map(|p| p.children())
            .filter(|n| n.has_tag_name(name))
        {
            records.push(self.cubic(n, s_attr)?);
        }
        check_sorted(self, parent, name, &records)?;
        Ok(Profile { records })
    }

    fn geometry(&self, g: Node<'_, '_>) -> Result<Segment, OpenDriveError> {
        let shape_node = g
            .children()
            .find(roxmltree::Node::is_element)
            .ok_or_else(|| self.fail(g, None, "has no line, arc, spiral, poly3 or paramPoly3"))?;
        let shape = match shape_node.tag_name().name() {
            "line" => Shape::Line,
            "arc" => Shape::Arc {
                curvature: self.number(shape_node, "curvature")?,
            },
            "spiral" => Shape::Spiral {
                curv_start: self.number(shape_node, "curvStart")?,
                curv_end: self.number(shape_node, "curvEnd")?,
            },
            "poly3" => Shape::Poly3 {
                coefficients: [
                    self.number(shape_node, "a")?,
                    self.number(shape_node, "b")?,
                    self.number(shape_node, "c")?,
                    self.number(shape_node, "d")?,
                ],
            },
            "paramPoly3" => {
                let c = |p: &str| -> Result<[f64; 4], OpenDriveError> {
                    Ok([
                        self.number(shape_node, &format!("a{p}"))?,
                        self.number(shape_node, &format!("b{p}"))?,
                        self.number(shape_node, &format!("c{p}"))?,
                        self.number(shape_node, &format!("d{p}"))?,
                    ])
                };
                let normalized = match shape_node.attribute("pRange") {
                    None | Some("normalized") => true,
                    Some("arcLength") => false,
                    Some(_) => {
                        return Err(self.fail(
                            shape_node,
                            Some("pRange"),
                            "must be \"arcLength\" or \"normalized\"",
                        ));
                    }
                };
                Shape::ParamPoly3 {
                    u: c("U")?,
                    v: c("V")?,
                    normalized,
                }
            }
            other => {
                return Err(self.fail(
                    shape_node,
                    None,
                    format!("{other:?} is not a plan-view geometry (line, arc, spiral, poly3, paramPoly3)"),
                ));
            }
        };
        let length = self.number(g, "length")?;
        if length <= 0.0 {
            return Err(self.fail(g, Some("length"), "must be > 0"));
        }
        Ok(Segment {
            s: self.non_negative(g, "s")?,
            x: self.number(g, "x")?,
            y: self.number(g, "y")?,
            hdg: self.number(g, "hdg")?,
            length,
            shape,
        })
    }

    fn link(&self, node: Option<Node<'_, '_>>) -> Result<Option<LinkTarget>, OpenDriveError> {
        let Some(n) = node else { return Ok(None) };
        let id = self.text(n, "elementId")?;
        match n.attribute("elementType") {
            Some("road") => {
                let at_start = match n.attribute("contactPoint") {
                    Some("start") => true,
                    Some("end") => false,
                    _ => {
                        return Err(self.fail(
                            n,
                            Some("contactPoint"),
                            "a road link needs contactPoint \"start\" or \"end\"",
                        ));
                    }
                };
                Ok(Some(LinkTarget::Road { id, at_start }))
            }
            Some("junction") => Ok(Some(LinkTarget::Junction { id })),
            _ => Err(self.fail(n, Some("elementType"), "must be \"road\" or \"junction\"")),
        }
    }

    fn lane(&mut self, n: Node<'_, '_>) -> Result<Lane, OpenDriveError> {
        for child in n.children().filter(Node::is_element) {
            let name = child.tag_name().name();
            if UNSUPPORTED.contains(&("lane", name)) {
                self.warn(
                    child,
                    &format!("lane/{name} is not read (it changes the lane's geometry)"),
                );
            }
        }
        let width = self.profile(Some(n), "width", "sOffset")?;
        let mut friction = Vec::new();
        for m in n.children().filter(|c| c.has_tag_name("material")) {
            let f = self.number(m, "friction")?;
            if !(0.0..=3.0).contains(&f) {
                return Err(self.fail(m, Some("friction"), "must be within [0, 3]"));
            }
            friction.push((self.non_negative(m, "sOffset")?, f));
        }
        let link = n.children().find(|c| c.has_tag_name("link"));
        let linked = |name: &str| -> Result<Option<i32>, OpenDriveError> {
            match link.and_then(|l| l.children().find(|c| c.has_tag_name(name))) {
                Some(p) => Ok(Some(self.integer(p, "id")?)),
                None => Ok(None),
            }
        };
        Ok(Lane {
            id: self.integer(n, "id")?,
            kind: n.attribute("type").unwrap_or("none").to_owned(),
            width,
            friction,
            predecessor: linked("predecessor")?,
            successor: linked("successor")?,
        })
    }

    fn road(&mut self, r: Node<'_, '_>) -> Result<Road, OpenDriveError> {
        let id = self.text(r, "id")?;
        let length = self.number(r, "length")?;
        let child = |name: &str| r.children().find(|c| c.has_tag_name(name));
        let plan = child("planView").ok_or_else(|| self.fail(r, None, "has no planView"))?;
        let mut segments = Vec::new();
        for g in plan.children().filter(|c| c.has_tag_name("geometry")) {
            segments.push(self.geometry(g)?);
        }
        if segments.is_empty() {
            return Err(self.fail(plan, None, "has no geometry"));
        }
        for pair in segments.windows(2) {
            if pair[1].s < pair[0].s {
                return Err(self.fail(
                    plan,
                    None,
                    format!("geometry s = {} comes after s = {}", pair[1].s, pair[0].s),
                ));
            }
        }
        let plan_view = PlanView { segments };
        // Gaps between consecutive segments (the file's own inconsistency).
        for (i, pair) in plan_view.segments.windows(2).enumerate() {
            let end = pair[0].pose(pair[0].length);
            let gap = (end.x - pair[1].x).hypot(end.y - pair[1].y);
            if gap > GAP_WARN_M {
                let g = plan
                    .children()
                    .filter(|c| c.has_tag_name("geometry"))
                    .nth(i + 1);
                if let Some(g) = g {
                    self.warn(g, &format!("road {id}: this geometry starts {gap:.3} m from where the one before ends"));
                }
            }
        }
        let lateral = child("lateralProfile");
        for c in lateral
            .into_iter()
            .flat_map(|l| l.children())
            .filter(Node::is_element)
        {
            let name = c.tag_name().name();
            if UNSUPPORTED.contains(&("lateralProfile", name)) {
                self.warn(
                    c,
                    &format!(
                        "lateralProfile/{name} is not read (it changes the road's cross-section)"
                    ),
                );
            }
        }
        for c in r.children().filter(Node::is_element) {
            let name = c.tag_name().name();
            if UNSUPPORTED.contains(&("road", name)) {
                self.warn(c, &format!("road/{name} is not read"));
            }
        }
        let lanes = child("lanes").ok_or_else(|| self.fail(r, None, "has no lanes"))?;
        let lane_offset = self.profile(Some(lanes), "laneOffset", "s")?;
        let mut lane_sections = Vec::new();
        for sec in lanes.children().filter(|c| c.has_tag_name("laneSection")) {
            let mut ls = Vec::new();
            for side in ["left", "center", "right"] {
                for group in sec.children().filter(|c| c.has_tag_name(side)) {
                    for l in group.children().filter(|c| c.has_tag_name("lane")) {
                        let lane = self.lane(l)?;
                        let ok = match side {
                            "left" => lane.id > 0,
                            "right" => lane.id < 0,
                            _ => lane.id == 0,
                        };
                        if !ok {
                            return Err(self.fail(
                                l,
                                Some("id"),
                                format!("is not a {side} lane id"),
                            ));
                        }
                        ls.push(lane);
                    }
                }
            }
            ls.sort_by_key(|l| l.id);
            lane_sections.push(LaneSection {
                s: self.non_negative(sec, "s")?,
                lanes: ls,
            });
        }
        if lane_sections.is_empty() {
            return Err(self.fail(lanes, None, "has no laneSection"));
        }
        let link = child("link");
        let end = |name: &str| link.and_then(|l| l.children().find(|c| c.has_tag_name(name)));
        Ok(Road {
            name: r.attribute("name").unwrap_or("").to_owned(),
            length,
            junction: r.attribute("junction").unwrap_or("-1").to_owned(),
            predecessor: self.link(end("predecessor"))?,
            successor: self.link(end("successor"))?,
            plan_view,
            elevation: self.profile(child("elevationProfile"), "elevation", "s")?,
            superelevation: self.profile(lateral, "superelevation", "s")?,
            lane_offset,
            lane_sections,
            id,
        })
    }

    fn junction(&self, j: Node<'_, '_>) -> Result<Junction, OpenDriveError> {
        let mut connections = Vec::new();
        for c in j.children().filter(|c| c.has_tag_name("connection")) {
            let at_start = match c.attribute("contactPoint") {
                Some("start") => true,
                Some("end") => false,
                _ => {
                    return Err(self.fail(c, Some("contactPoint"), "must be \"start\" or \"end\""));
                }
            };
            let mut lane_links = Vec::new();
            for l in c.children().filter(|l| l.has_tag_name("laneLink")) {
                lane_links.push((self.integer(l, "from")?, self.integer(l, "to")?));
            }
            connections.push(Connection {
                incoming_road: self.text(c, "incomingRoad")?,
                connecting_road: self.text(c, "connectingRoad")?,
                at_start,
                lane_links,
            });
        }
        Ok(Junction {
            id: self.text(j, "id")?,
            connections,
        })
    }
}

fn check_sorted(
    r: &Reader<'_, '_>,
    parent: Option<Node<'_, '_>>,
    name: &str,
    records: &[Cubic],
) -> Result<(), OpenDriveError> {
    if let (Some(p), Some(bad)) = (parent, records.windows(2).find(|w| w[1].s < w[0].s)) {
        return Err(r.fail(
            p,
            None,
            format!(
                "{name} records out of order (s = {} after {})",
                bad[1].s, bad[0].s
            ),
        ));
    }
    Ok(())
}

impl Network {
    /// Reads an OpenDRIVE file.
    ///
    /// # Errors
    /// [`OpenDriveError`] with the file and line: not readable, not XML, not
    /// OpenDRIVE, or a value the geometry needs missing or malformed.
    pub fn load(path: &Path) -> Result<Self, OpenDriveError> {
        let text = std::fs::read_to_string(path).map_err(|e| OpenDriveError {
            file: path.to_owned(),
            line: 0,
            element: "file".to_owned(),
            value: None,
            message: format!("cannot be read: {e}"),
        })?;
        Self::parse(path, &text)
    }

    /// Reads `text` as if from `path`.
    ///
    /// # Errors
    /// See [`Self::load`].
    pub fn parse(path: &Path, text: &str) -> Result<Self, OpenDriveError> {
        let doc = roxmltree::Document::parse(text).map_err(|e| OpenDriveError {
            file: path.to_owned(),
            line: e.pos().row,
            element: "xml".to_owned(),
            value: None,
            message: e.to_string(),
        })?;
        let mut r = Reader {
            file: path,
            doc: &doc,
            warnings: Vec::new(),
        };
        let root = doc.root_element();
        if !root.has_tag_name("OpenDRIVE") {
            return Err(r.fail(root, None, "the root element must be OpenDRIVE"));
        }
        let header = root
            .children()
            .find(|c| c.has_tag_name("header"))
            .ok_or_else(|| r.fail(root, None, "has no header"))?;
        let version = (
            u32::try_from(r.integer(header, "revMajor")?).unwrap_or(0),
            u32::try_from(r.integer(header, "revMinor")?).unwrap_or(0),
        );
        let mut roads = BTreeMap::new();
        for n in root.children().filter(|c| c.has_tag_name("road")) {
            let road = r.road(n)?;
            if roads.contains_key(&road.id) {
                return Err(r.fail(n, Some("id"), "is not unique"));
            }
            roads.insert(road.id.clone(), road);
        }
        if roads.is_empty() {
            return Err(r.fail(root, None, "has no road"));
        }
        let mut junctions = BTreeMap::new();
        for n in root.children().filter(|c| c.has_tag_name("junction")) {
            let j = r.junction(n)?;
            for c in &j.connections {
                for road in [&c.incoming_road, &c.connecting_road] {
                    if !roads.contains_key(road) {
                        return Err(r.fail(
                            n,
                            None,
                            format!(
                                "a connection names road {road:?}, which the file does not have"
                            ),
                        ));
                    }
                }
            }
            junctions.insert(j.id.clone(), j);
        }
        Ok(Self {
            version,
            roads,
            junctions,
            warnings: r.warnings,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small network written here: a line and an arc, elevation, superelevation,
    /// two lanes a side, friction on one, a junction connecting it to a second road.
    const NET: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<OpenDRIVE>
  <header revMajor="1" revMinor="6" name="test"/>
  <road id="1" length="60.0" junction="-1">
    <link><successor elementType="junction" elementId="9"/></link>
    <planView>
      <geometry s="0" x="0" y="0" hdg="0" length="20"><line/></geometry>
      <geometry s="20" x="20" y="0" hdg="0" length="40"><arc curvature="0.02"/></geometry>
    </planView>
    <elevationProfile><elevation s="0" a="1" b="0.04" c="0" d="0"/></elevationProfile>
    <lateralProfile><superelevation s="0" a="0" b="0.001" c="0" d="0"/></lateralProfile>
    <lanes>
      <laneOffset s="0" a="0.5" b="0" c="0" d="0"/>
      <laneSection s="0">
        <left><lane id="1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane></left>
        <center><lane id="0" type="none"/></center>
        <right>
          <lane id="-1" type="driving"><link><successor id="-1"/></link><width sOffset="0" a="3.5" b="0" c="0" d="0"/><material sOffset="0" friction="0.6"/></lane>
          <lane id="-2" type="shoulder"><width sOffset="0" a="1.0" b="0" c="0" d="0"/></lane>
        </right>
      </laneSection>
    </lanes>
  </road>
  <road id="2" length="10" junction="9">
    <planView><geometry s="0" x="59" y="16" hdg="0.8" length="10"><line/></geometry></planView>
    <lanes><laneSection s="0"><right><lane id="-1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/><border sOffset="0" a="3" b="0" c="0" d="0"/></lane></right></laneSection></lanes>
  </road>
  <junction id="9">
    <connection id="0" incomingRoad="1" connectingRoad="2" contactPoint="start"><laneLink from="-1" to="-1"/></connection>
  </junction>
</OpenDRIVE>
"#;

    fn parse(text: &str) -> Result<Network, OpenDriveError> {
        Network::parse(Path::new("roads/test.xodr"), text)
    }

    #[test]
    fn a_network_reads_with_its_geometry_profiles_lanes_and_junction() {
        let n = parse(NET).expect("reads");
        assert_eq!(n.version, (1, 6));
        let r = &n.roads["1"];
        assert_eq!(r.plan_view.segments.len(), 2);
        let end = r.plan_view.pose(60.0).expect("pose");
        // The arc of 40 m at κ = 0.02 turns 0.8 rad.
        assert!((end.heading - 0.8).abs() < 1e-12 && (end.curvature - 0.02).abs() < 1e-15);
        assert_eq!(r.elevation.at(10.0), (1.4, 0.04));
        assert!((r.superelevation.at(30.0).0 - 0.03).abs() < 1e-15);
        assert_eq!(r.lane_offset.at(5.0).0, 0.5);
        let lanes = &r.lane_sections[0].lanes;
        assert_eq!(
            lanes.iter().map(|l| l.id).collect::<Vec<_>>(),
            [-2, -1, 0, 1]
        );
        assert_eq!(lanes[1].friction, vec![(0.0, 0.6)]);
        assert_eq!(lanes[1].successor, Some(-1));
        assert_eq!(r.successor, Some(LinkTarget::Junction { id: "9".into() }));
        let j = &n.junctions["9"];
        assert_eq!(j.connections[0].connecting_road, "2");
        assert_eq!(j.connections[0].lane_links, vec![(-1, -1)]);
        // The lane border of road 2 is named, with its line.
        assert_eq!(n.warnings.len(), 1, "{:?}", n.warnings);
        assert!(
            n.warnings[0].contains("roads/test.xodr:26: lane/border is not read"),
            "{:?}",
            n.warnings
        );
    }

    #[test]
    fn bad_values_are_located_by_file_line_element_and_attribute() {
        let cases = [
            (
                NET.replace(r#"length="40"><arc"#, r#"length="forty"><arc"#),
                "roads/test.xodr:8: geometry/length = \"forty\": is not a number",
            ),
            (
                NET.replace(r#"<arc curvature="0.02"/>"#, "<clothoid/>"),
                "roads/test.xodr:8: clothoid: \"clothoid\" is not a plan-view geometry",
            ),
            (
                NET.replace(r#"friction="0.6""#, r#"friction="7""#),
                "roads/test.xodr:18: material/friction = \"7\": must be within [0, 3]",
            ),
            (
                NET.replace(r#"connectingRoad="2""#, r#"connectingRoad="3""#),
                "roads/test.xodr:28: junction: a connection names road \"3\"",
            ),
            (
                NET.replace(
                    r#"<lane id="1" type="driving">"#,
                    r#"<lane id="-5" type="driving">"#,
                ),
                "roads/test.xodr:15: lane/id = \"-5\": is not a left lane id",
            ),
            (NET.replace("</OpenDRIVE>", ""), "roads/test.xodr:"),
        ];
        for (text, want) in cases {
            let e = parse(&text).expect_err("refused").to_string();
            assert!(e.starts_with(want), "{e}\nwanted {want}");
        }
    }

    #[test]
    fn gaps_in_the_plan_view_are_named() {
        let n = parse(&NET.replace(
            r#"x="20" y="0" hdg="0" length="40""#,
            r#"x="20.5" y="0" hdg="0" length="40""#,
        ))
        .expect("reads");
        assert!(
            n.warnings
                .iter()
                .any(|w| w.contains("starts 0.500 m from where the one before ends")),
            "{:?}",
            n.warnings
        );
    }

    /// The public maps a machine has (OpenDRIVE files in `AGVLAB_XODR_DIR`, not part of
    /// the repository): each reads, and its reference line is continuous.
    #[test]
    #[ignore = "needs AGVLAB_XODR_DIR with .xodr files"]
    fn public_maps_read_and_their_reference_lines_are_continuous() {
        let dir = std::env::var("AGVLAB_XODR_DIR").expect("AGVLAB_XODR_DIR");
        let mut seen = 0;
        for entry in std::fs::read_dir(&dir).expect("dir").flatten() {
            let p = entry.path();
            if p.extension().is_none_or(|e| e != "xodr") {
                continue;
            }
            let n = Network::load(&p).unwrap_or_else(|e| panic!("{e}"));
            seen += 1;
            for r in n.roads.values() {
                let segs = &r.plan_view.segments;
                let worst = segs
                    .windows(2)
                    .map(|w| {
                        let e = w[0].pose(w[0].length);
                        (e.x - w[1].x).hypot(e.y - w[1].y)
                    })
                    .fold(0.0, f64::max);
                // The heading at each segment's end against the next one's hdg (the
                // file's author computed it with their own implementation).
                let turn = segs
                    .windows(2)
                    .map(|w| {
                        let e = w[0].pose(w[0].length).heading - w[1].hdg;
                        (e + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                            - std::f64::consts::PI
                    })
                    .fold(0.0, |m: f64, e| m.max(e.abs()));
                let kinds: std::collections::BTreeSet<&str> = segs
                    .iter()
                    .map(|g| match g.shape {
                        Shape::Line => "line",
                        Shape::Arc { .. } => "arc",
                        Shape::Spiral { .. } => "spiral",
                        Shape::Poly3 { .. } => "poly3",
                        Shape::ParamPoly3 { .. } => "paramPoly3",
                    })
                    .collect();
                eprintln!(
                    "{}: road {} {:.1} m, {} segments {kinds:?}, largest gap {worst:.2e} m and heading step {turn:.2e} rad, {} lane sections; warnings {:?}",
                    p.display(),
                    r.id,
                    r.length,
                    segs.len(),
                    r.lane_sections.len(),
                    n.warnings
                );
                assert!(worst < 1e-3, "{}: road {}: gap {worst}", p.display(), r.id);
                assert!(
                    turn < 1e-4,
                    "{}: road {}: heading step {turn}",
                    p.display(),
                    r.id
                );
                assert!((r.plan_view.length() - r.length).abs() < 1e-3 * r.length.max(1.0));
                // Every driving lane's centre, sampled each metre, is finite with a
                // positive speed.
                for sec in &r.lane_sections {
                    for l in sec.lanes.iter().filter(|l| l.kind == "driving") {
                        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                        let n = r.length as usize;
                        for i in 0..=n {
                            #[allow(clippy::cast_precision_loss)]
                            let s = (i as f64).max(sec.s);
                            if let Some((p, speed)) = r.lane_center(l.id, s) {
                                assert!(p.x.is_finite() && p.curvature.is_finite() && speed > 0.0);
                            }
                        }
                    }
                }
            }
        }
        assert!(seen > 0, "no .xodr in {dir}");
    }
}
