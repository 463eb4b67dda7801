#!/usr/bin/env python3
"""Writes agvlab's own OpenDRIVE maps (roads/*.xodr) from their design values.

    python3 roads/generate.py            # rewrites the maps next to this file
    python3 roads/generate.py --check    # exits 1 if a map differs from what it writes

Standard library only. Each road is a list of plan-view segments (line, arc, spiral)
placed end to end: a segment's start pose is the previous one's end pose, computed
here (the spiral by Gauss-Legendre quadrature of its heading), so roads join exactly.
The design values follow AASHTO's *A Policy on Geometric Design of Highways and
Streets* (the "Green Book", 7th ed., 2018): minimum radius R = V^2 / (127 (e + f)),
spiral (clothoid) length L = 0.0214 V^3 / (R C) with C = 1.2 m/s^3, superelevation
e_max 8 %, ramp and rural grades to 5 %; urban streets at 50 km/h. See roads/README.md.
"""

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

# 10-point Gauss-Legendre nodes and weights on [-1, 1] (positive half).
GL_X = [0.1488743389816312, 0.4333953941292472, 0.6794095682990244,
        0.8650633666889845, 0.9739065285171717]
GL_W = [0.2955242247147529, 0.2692667193099963, 0.2190863625159820,
        0.1494513491505806, 0.0666713443086881]


def integrate(f, a, b, panels=64):
    h = (b - a) / panels
    total = 0.0
    for i in range(panels):
        mid = a + (i + 0.5) * h
        for x, w in zip(GL_X, GL_W):
            total += w * 0.5 * h * (f(mid - 0.5 * h * x) + f(mid + 0.5 * h * x))
    return total


def advance(pose, seg):
    """End pose (x, y, hdg) of a segment from `pose`."""
    x, y, h = pose
    kind, length = seg[0], seg[1]
    if kind == "line":
        return (x + length * math.cos(h), y + length * math.sin(h), h)
    if kind == "arc":
        k = seg[2]
        if k == 0.0:
            return advance(pose, ("line", length))
        h1 = h + k * length
        return (x + (math.sin(h1) - math.sin(h)) / k,
                y - (math.cos(h1) - math.cos(h)) / k, h1)
    k0, k1 = seg[2], seg[3]
    rate = (k1 - k0) / length

    def theta(s):
        return h + k0 * s + 0.5 * rate * s * s

    dx = integrate(lambda s: math.cos(theta(s)), 0.0, length)
    dy = integrate(lambda s: math.sin(theta(s)), 0.0, length)
    return (x + dx, y + dy, theta(length))


def fmt(v):
    s = f"{v:.15g}"
    return "0" if s == "-0" else s


class Road:
    def __init__(self, rid, name, start, segments, lanes, junction="-1"):
        self.id, self.name, self.junction = rid, name, junction
        self.start, self.segments, self.lanes = start, segments, lanes
        self.elevation = [(0.0, 0.0, 0.0, 0.0, 0.0)]
        self.superelevation = [(0.0, 0.0, 0.0, 0.0, 0.0)]
        self.predecessor = None
        self.successor = None
        self.poses = [start]
        for seg in segments:
            self.poses.append(advance(self.poses[-1], seg))
        self.length = sum(s[1] for s in segments)

    def end(self):
        return self.poses[-1]

    def xml(self):
        out = [f'  <road name="{self.name}" length="{fmt(self.length)}" id="{self.id}" junction="{self.junction}">']
        link = []
        for tag, target in (("predecessor", self.predecessor), ("successor", self.successor)):
            if target is None:
                continue
            kind, tid, contact = target
            if kind == "junction":
                link.append(f'      <{tag} elementType="junction" elementId="{tid}"/>')
            else:
                link.append(f'      <{tag} elementType="road" elementId="{tid}" contactPoint="{contact}"/>')
        if link:
            out += ["    <link>"] + link + ["    </link>"]
        out.append("    <planView>")
        s = 0.0
        for seg, (x, y, h) in zip(self.segments, self.poses):
            head = f'      <geometry s="{fmt(s)}" x="{fmt(x)}" y="{fmt(y)}" hdg="{fmt(h)}" length="{fmt(seg[1])}">'
            if seg[0] == "line":
                body = "<line/>"
            elif seg[0] == "arc":
                body = f'<arc curvature="{fmt(seg[2])}"/>'
            else:
                body = f'<spiral curvStart="{fmt(seg[2])}" curvEnd="{fmt(seg[3])}"/>'
            out.append(head + body + "</geometry>")
            s += seg[1]
        out.append("    </planView>")
        out.append("    <elevationProfile>")
        for (s0, a, b, c, d) in self.elevation:
            out.append(f'      <elevation s="{fmt(s0)}" a="{fmt(a)}" b="{fmt(b)}" c="{fmt(c)}" d="{fmt(d)}"/>')
        out.append("    </elevationProfile>")
        out.append("    <lateralProfile>")
        for (s0, a, b, c, d) in self.superelevation:
            out.append(f'      <superelevation s="{fmt(s0)}" a="{fmt(a)}" b="{fmt(b)}" c="{fmt(c)}" d="{fmt(d)}"/>')
        out.append("    </lateralProfile>")
        out.append('    <lanes>\n      <laneSection s="0">')
        left = [l for l in self.lanes if l[0] > 0]
        right = [l for l in self.lanes if l[0] < 0]

        def lane_xml(lane):
            lid, kind, width = lane[0], lane[1], lane[2]
            friction = lane[3] if len(lane) > 3 else None
            mat = f'<material sOffset="0" friction="{fmt(friction)}"/>' if friction else ""
            return (f'          <lane id="{lid}" type="{kind}" level="false">'
                    f'<width sOffset="0" a="{fmt(width)}" b="0" c="0" d="0"/>{mat}</lane>')
        if left:
            out.append("        <left>")
            out += [lane_xml(l) for l in sorted(left, key=lambda l: -l[0])]
            out.append("        </left>")
        out.append('        <center><lane id="0" type="none" level="false"/></center>')
        if right:
            out.append("        <right>")
            out += [lane_xml(l) for l in sorted(right, key=lambda l: -l[0])]
            out.append("        </right>")
        out.append("      </laneSection>\n    </lanes>")
        out.append("  </road>")
        return "\n".join(out)


def offset_pose(pose, t):
    """The point `t` left of `pose` with the same heading."""
    x, y, h = pose
    return (x - t * math.sin(h), y + t * math.cos(h), h)


def grade_profile(points, length):
    """Elevation records for grades `points` = [(s_start_of_vertical_curve, length_of_curve,
    grade_after)], starting at z0 with grade 0: constant grades joined by parabolic
    vertical curves. Returns (records, z_end, grade_end)."""
    records = []
    z, g, s = 0.0, 0.0, 0.0
    for (s_vc, l_vc, g_next) in points:
        if s_vc > s:
            records.append((s, z, g, 0.0, 0.0))
            z += g * (s_vc - s)
            s = s_vc
        c = (g_next - g) / (2.0 * l_vc)
        records.append((s, z, g, c, 0.0))
        z += g * l_vc + c * l_vc * l_vc
        g = g_next
        s += l_vc
    if s < length:
        records.append((s, z, g, 0.0, 0.0))
        z += g * (length - s)
    return records, z, g


def shifted(records, z0):
    return [(s, a + z0, b, c, d) for (s, a, b, c, d) in records]


def linear_profile(points):
    """Piecewise-linear records through `points` = [(s, value)]."""
    out = []
    for (s0, v0), (s1, v1) in zip(points, points[1:]):
        out.append((s0, v0, (v1 - v0) / (s1 - s0), 0.0, 0.0))
    s_last, v_last = points[-1]
    out.append((s_last, v_last, 0.0, 0.0, 0.0))
    return out


def document(name, roads, junctions=()):
    head = ('<?xml version="1.0" encoding="UTF-8"?>\n<OpenDRIVE>\n'
            f'  <header revMajor="1" revMinor="6" name="{name}" version="1.0" vendor="agvlab"/>')
    body = [r.xml() for r in roads]
    for jid, jname, conns in junctions:
        j = [f'  <junction id="{jid}" name="{jname}">']
        for i, (inc, conn, contact, links) in enumerate(conns):
            j.append(f'    <connection id="{i}" incomingRoad="{inc}" connectingRoad="{conn}" contactPoint="{contact}">')
            j += [f'      <laneLink from="{a}" to="{b}"/>' for a, b in links]
            j.append("    </connection>")
        j.append("  </junction>")
        body.append("\n".join(j))
    return head + "\n" + "\n".join(body) + "\n</OpenDRIVE>\n"


def motorway_ramp():
    """A cloverleaf loop ramp leaving a motorway: 400 m of mainline with a 3.5 m
    deceleration lane, a diverging spiral, the loop (50 km/h design speed: R = 75 m >=
    2500 / (127 (0.08 + 0.19)) = 73 m; spirals 60 m >= 0.0214 * 50^3 / (75 * 1.2) = 30 m;
    e = 8 % run off along the spirals; a +4 % grade climbing to the crossing road),
    and 150 m of merge onto the crossing road. Mainline 3.75 m lanes, ramp 4.0 m (AASHTO's loop-ramp width)."""
    lanes_main = [(-1, "driving", 3.75), (-2, "driving", 3.75), (-3, "driving", 3.5),
                  (-4, "shoulder", 3.0), (1, "driving", 3.75), (2, "driving", 3.75),
                  (3, "shoulder", 3.0)]
    main = Road(1, "mainline", (0.0, 0.0, 0.0), [("line", 400.0)], lanes_main)
    cont = Road(2, "mainline continued", main.end(), [("line", 100.0)],
                [(-1, "driving", 3.75), (-2, "driving", 3.75), (-3, "shoulder", 3.0),
                 (1, "driving", 3.75), (2, "driving", 3.75), (3, "shoulder", 3.0)],
                junction="100")
    # The exit: its reference line is the mainline's lane -3 inner edge (t = -7.5).
    exit_start = offset_pose(main.end(), -7.5)
    r_div = 300.0
    diverge = Road(3, "exit diverge", exit_start,
                   [("spiral", 80.0, 0.0, -1.0 / r_div)],
                   [(-1, "driving", 3.5), (-2, "shoulder", 2.5)], junction="100")
    r_loop, l_sp = 75.0, 60.0
    # The loop turns right by 270 deg in all (the diverge's share included).
    turned = 80.0 / (2.0 * r_div)
    arc_angle = 1.5 * math.pi - turned - (l_sp / (2.0 * r_div) + l_sp / (2.0 * r_loop)) - l_sp / (2.0 * r_loop)
    # The loop's 4.0 m lane continues the diverge's 3.5 m one: its reference line 0.25 m
    # further left, so the lane centres meet.
    loop = Road(4, "loop ramp", offset_pose(diverge.end(), 0.25),
                [("arc", 40.0, -1.0 / r_div),
                 ("spiral", l_sp, -1.0 / r_div, -1.0 / r_loop),
                 ("arc", (arc_angle - 40.0 / r_div) * r_loop, -1.0 / r_loop),
                 ("spiral", l_sp, -1.0 / r_loop, 0.0)],
                [(-1, "driving", 4.0), (-2, "shoulder", 2.5)])
    merge = Road(5, "merge", loop.end(), [("line", 150.0)],
                 [(-1, "driving", 4.0), (-2, "shoulder", 2.5)])
    # Grades: level mainline; the loop climbs at +4 % after a 60 m vertical curve and
    # levels out over the last 80 m, crossing over the mainline.
    e = 0.08
    s1 = 40.0 + l_sp
    arc_len = loop.segments[2][1]
    recs, z_loop, g_loop = grade_profile([(10.0, 60.0, 0.04),
                                          (loop.length - 90.0, 80.0, 0.0)], loop.length)
    loop.elevation = recs
    merge.elevation = [(0.0, z_loop, g_loop, 0.0, 0.0)]
    # Superelevation (positive: the right side down, into this right-hand loop).
    diverge.superelevation = linear_profile([(0.0, 0.0), (80.0, 0.02)])
    loop.superelevation = linear_profile([(0.0, 0.02), (40.0, 0.02), (s1, e),
                                          (s1 + arc_len, e), (loop.length, 0.0)])
    main.successor = ("junction", 100, None)
    cont.predecessor = ("road", 1, "end")
    diverge.predecessor = ("road", 1, "end")
    diverge.successor = ("road", 4, "start")
    loop.predecessor = ("road", 3, "end")
    loop.successor = ("road", 5, "start")
    merge.predecessor = ("road", 4, "end")
    junctions = [(100, "exit", [(1, 2, "start", [(-1, -1), (-2, -2)]),
                                (1, 3, "start", [(-3, -1)])])]
    return document("motorway_ramp", [main, cont, diverge, loop, merge], junctions)


def rural_road():
    """A two-lane rural road, 80 km/h design speed: R = 250 m >= 6400 / (127 (0.08 +
    0.14)) = 229 m; spirals 70 m >= 0.0214 * 80^3 / (250 * 1.2) = 36.5 m; e = 6 % run
    off along the spirals; grades +5 % and -4 % joined by vertical curves (K = 30 m/%
    crest, 25 m/% sag); 3.5 m lanes, 2 m shoulders. A left curve, a tangent, a right
    curve."""
    r, ls = 250.0, 70.0
    defl = math.radians(40.0)
    arc = r * defl - ls
    segs = [("line", 150.0), ("spiral", ls, 0.0, 1.0 / r), ("arc", arc, 1.0 / r),
            ("spiral", ls, 1.0 / r, 0.0), ("line", 200.0), ("spiral", ls, 0.0, -1.0 / r),
            ("arc", arc, -1.0 / r), ("spiral", ls, -1.0 / r, 0.0), ("line", 150.0)]
    lanes = [(-1, "driving", 3.5), (-2, "shoulder", 2.0), (1, "driving", 3.5), (2, "shoulder", 2.0)]
    road = Road(1, "rural road", (0.0, 0.0, 0.0), segs, lanes)
    s_c1 = 150.0
    s_t = s_c1 + 2 * ls + arc
    s_c2 = s_t + 200.0
    end_c2 = s_c2 + 2 * ls + arc
    recs, _, _ = grade_profile([(60.0, 125.0, 0.05), (420.0, 270.0, -0.04),
                                (end_c2 - 60.0, 100.0, 0.0)], road.length)
    road.elevation = recs
    e = 0.06
    road.superelevation = linear_profile([
        (0.0, 0.0), (s_c1, 0.0), (s_c1 + ls, -e), (s_c1 + ls + arc, -e), (s_t, 0.0),
        (s_c2, 0.0), (s_c2 + ls, e), (s_c2 + ls + arc, e), (end_c2, 0.0), (road.length, 0.0)])
    return document("rural_road", [road])


def test_track():
    """A closed handling loop: two 300 m straights, two 180 deg curves of R = 100 m with
    60 m spirals (0.0214 * 90^3 / (100 * 1.2) = 130 m would suit 90 km/h; at the
    loop's 20 m/s, 72 km/h: 67 m, so 60 m asks C = 1.3 m/s^3), banked 8 % (e_max), level.
    One road whose successor is itself, so a route may lap it."""
    r, ls = 100.0, 60.0
    arc = math.pi * r - ls
    half = [("line", 300.0), ("spiral", ls, 0.0, 1.0 / r), ("arc", arc, 1.0 / r),
            ("spiral", ls, 1.0 / r, 0.0)]
    road = Road(1, "test track", (0.0, 0.0, 0.0), half + half,
                [(-1, "driving", 3.75), (-2, "driving", 3.75), (-3, "shoulder", 3.0),
                 (1, "shoulder", 1.0)])
    e = 0.08
    s = [0.0]
    for seg in half + half:
        s.append(s[-1] + seg[1])
    # Left curves: the left side down, negative superelevation.
    road.superelevation = linear_profile([
        (s[0], 0.0), (s[1], 0.0), (s[2], -e), (s[3], -e), (s[4], 0.0),
        (s[5], 0.0), (s[6], -e), (s[7], -e), (s[8], 0.0)])
    road.predecessor = ("road", 1, "end")
    road.successor = ("road", 1, "start")
    return document("test_track", [road])


def urban_grid():
    """A 3 x 3 grid of four-way junctions, blocks of 120 m between junction centres,
    streets of one 3.25 m lane each way and a 2 m sidewalk-side shoulder; each junction
    20 m across, with connecting roads for every movement (straight: a line; right
    turn: R = 10 m on the reference line, 8.375 m on the lane; left turn: 11.625 m on
    the lane). 50 km/h streets; the turns drive at the lateral limit."""
    pitch, h, w = 120.0, 10.0, 3.25
    street = [(-1, "driving", w), (-2, "shoulder", 2.0), (1, "driving", w), (2, "shoulder", 2.0)]
    roads, junctions = [], []
    next_id = [1]

    def new_id():
        i = next_id[0]
        next_id[0] += 1
        return i

    jid = {(i, j): 1000 + 10 * i + j for i in range(3) for j in range(3)}
    # arms[(i, j)][dir] = (road id, contact point at the junction: "start" or "end").
    dirs = {"E": 0.0, "N": 0.5 * math.pi, "W": math.pi, "S": -0.5 * math.pi}
    arms = {k: {} for k in jid}
    for j in range(3):  # east-west streets at y = j * pitch
        xs = [-pitch / 2] + [i * pitch for i in range(3)] + [2 * pitch + pitch / 2]
        for seg in range(4):
            x0 = xs[seg] + (h if seg > 0 else 0.0)
            x1 = xs[seg + 1] - (h if seg < 3 else 0.0)
            rid = new_id()
            road = Road(rid, f"street y{j} part {seg}", (x0, j * pitch, 0.0), [("line", x1 - x0)], street)
            if seg > 0:
                road.predecessor = ("junction", jid[(seg - 1, j)], None)
                arms[(seg - 1, j)]["E"] = (rid, "start")
            if seg < 3:
                road.successor = ("junction", jid[(seg, j)], None)
                arms[(seg, j)]["W"] = (rid, "end")
            roads.append(road)
    for i in range(3):  # north-south streets at x = i * pitch
        ys = [-pitch / 2] + [j * pitch for j in range(3)] + [2 * pitch + pitch / 2]
        for seg in range(4):
            y0 = ys[seg] + (h if seg > 0 else 0.0)
            y1 = ys[seg + 1] - (h if seg < 3 else 0.0)
            rid = new_id()
            road = Road(rid, f"street x{i} part {seg}", (i * pitch, y0, 0.5 * math.pi), [("line", y1 - y0)], street)
            if seg > 0:
                road.predecessor = ("junction", jid[(i, seg - 1)], None)
                arms[(i, seg - 1)]["N"] = (rid, "start")
            if seg < 3:
                road.successor = ("junction", jid[(i, seg)], None)
                arms[(i, seg)]["S"] = (rid, "end")
            roads.append(road)
    by_id = {r.id: r for r in roads}
    opposite = {"E": "W", "W": "E", "N": "S", "S": "N"}
    right_of = {"E": "S", "S": "W", "W": "N", "N": "E"}  # heading after a right turn
    left_of = {v: k for k, v in right_of.items()}
    for (i, j), arm in arms.items():
        conns = []
        cx, cy = i * pitch, j * pitch
        for come_from, (rid, contact) in arm.items():
            # Travelling into the junction from the `come_from` arm: heading is the
            # direction opposite to that arm.
            heading_dir = opposite[come_from]
            hd = dirs[heading_dir]
            entry = (cx - h * math.cos(hd), cy - h * math.sin(hd), hd)
            lane_in = -1 if contact == "end" else 1
            for movement, out_dir in (("straight", heading_dir), ("right", right_of[heading_dir]),
                                      ("left", left_of[heading_dir])):
                if out_dir not in arm:
                    continue
                if movement == "straight":
                    segs = [("line", 2 * h)]
                elif movement == "right":
                    segs = [("arc", 0.5 * math.pi * h, -1.0 / h)]
                else:
                    segs = [("arc", 0.5 * math.pi * h, 1.0 / h)]
                cid = new_id()
                conn = Road(cid, f"junction {i}{j} {come_from}->{out_dir}", entry, segs,
                            [(-1, "driving", w)], junction=str(jid[(i, j)]))
                out_rid, out_contact = arm[out_dir]
                conn.predecessor = ("road", rid, contact)
                conn.successor = ("road", out_rid, out_contact)
                roads.append(conn)
                lane_out = -1 if out_contact == "start" else 1
                conns.append((rid, cid, "start", [(lane_in, -1)]))
                _ = lane_out
        junctions.append((jid[(i, j)], f"junction {i}{j}", conns))
    _ = by_id
    return document("urban_grid", roads, junctions)


MAPS = {
    "motorway_ramp.xodr": motorway_ramp,
    "rural_road.xodr": rural_road,
    "test_track.xodr": test_track,
    "urban_grid.xodr": urban_grid,
}


def main(argv):
    check = "--check" in argv
    differ = []
    for name, make in MAPS.items():
        text = make()
        path = HERE / name
        if check:
            if not path.exists() or path.read_text() != text:
                differ.append(name)
        else:
            path.write_text(text)
            print(f"wrote {path}")
    if differ:
        print("differ from the generator: " + ", ".join(differ))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
