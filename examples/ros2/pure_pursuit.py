"""A ROS 2 pure-pursuit node for agvlab's car, over Eclipse Cyclone DDS (no ROS 2
installation: `pip install cyclonedds`), with ROS 2's topic and type names: it reads
/odom, /reference/path and /reference/odom and answers each odometry with an
ackermann_msgs/AckermannDriveStamped on /ackermann_cmd, stamped as the odometry was
(agvlab's lockstep waits for that stamp).

    agvlab ros2 car_path_3 --lockstep &
    python examples/ros2/pure_pursuit.py [--vehicle vehicles/car.toml] [--stop-after S]

The law is agvlab's built-in pure pursuit's (Coulter 1992): look-ahead 0.5 s x V + 3 m
from the rear axle to the first reference rear-axle point at least that far, steer
atan(2 l sin(alpha) / L_d); the speed asked is the reference's. --stop-after S stops
answering from t = S, --nan-after S answers with a NaN steer from t = S (agvlab ends the
run as controller_failed either way).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import tomllib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import ros_msgs as m  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default=str(Path(__file__).resolve().parents[2] / "vehicles" / "car.toml"))
    ap.add_argument("--stop-after", type=float, default=None)
    ap.add_argument("--nan-after", type=float, default=None,
                    help="from t = S answer with a NaN steering angle (a malformed command)")
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    ap.add_argument("--quit-after-idle", type=float, default=10.0,
                    help="exit when no odometry has come for this long once the run started, s")
    a = ap.parse_args(argv)

    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    chassis = tomllib.loads(Path(a.vehicle).read_text())["chassis"]
    lr, wheelbase = chassis["lr_m"], chassis["lf_m"] + chassis["lr_m"]

    dp = DomainParticipant(a.domain)
    qos, latched = m.default_qos(), m.latched_qos()
    odom_r = DataReader(dp, Topic(dp, "rt/odom", m.Odometry, qos=qos), qos=qos)
    ref_r = DataReader(dp, Topic(dp, "rt/reference/odom", m.Odometry, qos=qos), qos=qos)
    path_r = DataReader(dp, Topic(dp, "rt/reference/path", m.Path, qos=latched), qos=latched)
    cmd_w = DataWriter(dp, Topic(dp, "rt/ackermann_cmd", m.AckermannDriveStamped, qos=qos), qos=qos)

    path: list[tuple[float, float]] = []   # the reference's rear-axle points
    dt = 0.01
    refs: dict[tuple[int, int], float] = {}  # the reference speed by stamp
    pending: dict[tuple[int, int], m.Odometry] = {}
    last_seen = None
    answered = 0

    def rear(x, y, yaw):
        return x - lr * math.cos(yaw), y - lr * math.sin(yaw)

    def yaw_of(q):
        return 2.0 * math.atan2(q.z, q.w)

    while True:
        for p in path_r.take(N=4):
            if isinstance(p, m.Path) and p.poses:
                path = [rear(s.pose.position.x, s.pose.position.y, yaw_of(s.pose.orientation))
                        for s in p.poses]
                if len(p.poses) > 1:
                    t0, t1 = (s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec for s in p.poses[:2])
                    dt = t1 - t0
        for r in ref_r.take(N=64):
            if isinstance(r, m.Odometry):
                refs[(r.header.stamp.sec, r.header.stamp.nanosec)] = r.twist.twist.linear.x
        for o in odom_r.take(N=64):
            if isinstance(o, m.Odometry):
                pending[(o.header.stamp.sec, o.header.stamp.nanosec)] = o
                last_seen = time.monotonic()
        for stamp in sorted(pending):
            if not path or stamp not in refs:
                continue
            o = pending.pop(stamp)
            t = stamp[0] + 1e-9 * stamp[1]
            if a.stop_after is not None and t >= a.stop_after:
                continue
            x, y, yaw = o.pose.pose.position.x, o.pose.pose.position.y, yaw_of(o.pose.pose.orientation)
            speed = o.twist.twist.linear.x
            rx, ry = rear(x, y, yaw)
            ld = 0.5 * abs(speed) + 3.0
            k = min(int(round(t / dt)), len(path) - 1)
            target = next((q for q in path[k:] if math.hypot(q[0] - rx, q[1] - ry) >= ld), path[-1])
            alpha = math.remainder(math.atan2(target[1] - ry, target[0] - rx) - yaw, 2.0 * math.pi)
            steer = math.atan(2.0 * wheelbase * math.sin(alpha) / ld)
            if a.nan_after is not None and t >= a.nan_after:
                steer = float("nan")
            cmd = m.AckermannDriveStamped(
                header=m.Header(stamp=m.Time(sec=stamp[0], nanosec=stamp[1]), frame_id="base_link"),
                drive=m.AckermannDrive(steering_angle=steer, speed=refs[stamp]))
            cmd_w.write(cmd)
            answered += 1
            refs = {s: v for s, v in refs.items() if s >= stamp}
        if last_seen is not None and time.monotonic() - last_seen > a.quit_after_idle:
            print(f"pure_pursuit: {answered} commands; no odometry for {a.quit_after_idle} s, leaving",
                  file=sys.stderr)
            return 0
        time.sleep(0.0002)


if __name__ == "__main__":
    sys.exit(main())
