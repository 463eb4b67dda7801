"""What a control step costs through the ROS 2 graph in lockstep, beside agvlab's
JSON-lines child process and the built-in controller: the car's 20 s lane change
(car_path_3, 2000 control steps), each run's loop wall time (timing.json), medians of
repeats.

    python python/examples/bench_ros2.py [REPEATS]      # default 5; from the checkout

- ROS 2: `agvlab ros2 car_path_3 --lockstep` with examples/ros2/pure_pursuit.py (Cyclone
  DDS, loopback, unicast discovery): each step publishes /clock, /tf, /odom,
  /reference/odom and the sensors, then waits for the /ackermann_cmd stamped for it;
- JSON lines: `agvlab run car_path_3 --controller exec:"python3 examples/controllers/pd_steer.py"`
  (a Python controller over pipes);
- built-in: `agvlab run car_path_3 --controller pure-pursuit`.

Each figure includes the Python controller's own work; the difference per step between
the ROS 2 and the built-in run is the round trip's cost.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples" / "ros2"))


def agvlab_bin() -> str:
    return os.environ.get("AGVLAB_BIN") or shutil.which("agvlab") or str(
        ROOT / "target" / "release" / "agvlab")


def wall(out: Path) -> float:
    return json.loads((out / "timing.json").read_text())["wall_s"]


def main(repeats: int = 5) -> None:
    import ros_msgs

    tmp = Path(tempfile.mkdtemp(prefix="agvlab-bench-ros2-"))
    env = dict(os.environ, CYCLONEDDS_URI=ros_msgs.LOOPBACK, ROS_DOMAIN_ID="23")
    walls: dict[str, list[float]] = {"ros2": [], "exec": [], "builtin": []}
    for i in range(repeats):
        out = tmp / f"ros2-{i}"
        sim = subprocess.Popen([agvlab_bin(), "ros2", "car_path_3", "--lockstep", "--out", str(out)],
                               cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        node = subprocess.Popen([sys.executable, str(ROOT / "examples" / "ros2" / "pure_pursuit.py"),
                                 "--quit-after-idle", "2"], cwd=ROOT, env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        sim.wait(timeout=300)
        node.wait(timeout=60)
        walls["ros2"].append(wall(out))
        for label, ctl in (("exec", 'exec:python3 examples/controllers/pd_steer.py'),
                           ("builtin", "pure-pursuit")):
            out = tmp / f"{label}-{i}"
            subprocess.run([agvlab_bin(), "run", "car_path_3", "--controller", ctl, "--out", str(out)],
                           cwd=ROOT, check=True, capture_output=True)
            walls[label].append(wall(out))
    steps = 2000
    med = {k: statistics.median(v) for k, v in walls.items()}
    print(f"car_path_3, {steps} control steps, loop wall time, medians of {repeats}:")
    for label, what in (("ros2", "ROS 2 lockstep (Cyclone DDS pure-pursuit node)"),
                        ("exec", "JSON lines (exec: python3 pd_steer.py)"),
                        ("builtin", "built-in pure pursuit")):
        print(f"  {what}: {med[label] * 1e3:.0f} ms, {med[label] / steps * 1e6:.0f} us per step")
    print(f"  round trip over the built-in: ROS 2 {(med['ros2'] - med['builtin']) / steps * 1e6:.0f} us, "
          f"JSON lines {(med['exec'] - med['builtin']) / steps * 1e6:.0f} us per step")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
