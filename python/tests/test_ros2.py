"""`agvlab ros2` against a ROS 2 participant nobody here wrote: Eclipse Cyclone DDS's
Python binding (the DDS under rmw_cyclonedds), with ROS 2's topic and type names, on
the loopback interface with unicast discovery. A Python pure-pursuit node drives the
car through the lane change as agvlab's built-in pure pursuit does; a node that stops
answering ends the run as controller_failed, naming the topic."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("cyclonedds")

ROOT = Path(__file__).resolve().parents[2]
NODE = ROOT / "examples" / "ros2" / "pure_pursuit.py"
sys.path.insert(0, str(NODE.parent))
import ros_msgs  # noqa: E402


def cli_binary() -> str:
    b = os.environ.get("AGVLAB_BIN") or shutil.which("agvlab")
    if b and Path(b).is_file():
        return b
    built = ROOT / "target" / "release" / "agvlab"
    if built.is_file():
        return str(built)
    pytest.skip("no agvlab binary (set AGVLAB_BIN or build with cargo)")


def graph_env(domain: int) -> dict:
    env = dict(os.environ)
    env["CYCLONEDDS_URI"] = ros_msgs.LOOPBACK
    env["ROS_DOMAIN_ID"] = str(domain)
    return env


def drive(tmp: Path, domain: int, *node_args: str, timeout_s: float = 3.0, name: str = "ros2"):
    """`agvlab ros2 car_path_3 --lockstep` with the pure-pursuit node beside it."""
    env = graph_env(domain)
    out = tmp / name
    sim = subprocess.Popen([cli_binary(), "ros2", "car_path_3", "--lockstep", "--out", str(out),
                            "--timeout-s", str(timeout_s), "--startup-timeout-s", "60"],
                           cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    node = subprocess.Popen([sys.executable, str(NODE), "--quit-after-idle", "3", *node_args],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        sim_out, sim_err = sim.communicate(timeout=240)
    finally:
        if node.poll() is None:
            try:
                node.wait(timeout=15)
            except subprocess.TimeoutExpired:
                node.kill()
        if sim.poll() is None:
            sim.kill()
    summary = json.loads((out / "summary.json").read_text())
    return sim.returncode, sim_out + sim_err, summary, out


def test_a_cyclone_dds_pure_pursuit_node_drives_the_lane_change(tmp_path):
    rc, text, summary, out = drive(tmp_path, 17)
    assert rc == 0, text
    assert summary["outcome"]["kind"] == "completed"
    assert summary["controller"] == "ros2"
    builtin_dir = tmp_path / "builtin"
    subprocess.run([cli_binary(), "run", "car_path_3", "--controller", "pure-pursuit",
                    "--out", str(builtin_dir)], cwd=ROOT, check=True, capture_output=True)
    builtin = json.loads((builtin_dir / "summary.json").read_text())
    for key in ("x_m", "y_m"):
        ours, theirs = summary["rmse"][key], builtin["rmse"][key]
        print(f"RMSE {key}: through ROS 2 {ours * 1e3:.3f} mm, built-in {theirs * 1e3:.3f} mm")
        assert abs(ours - theirs) <= 0.1 * theirs
    # Lockstep is deterministic: the same node again gives the same series, byte for byte.
    rc, text, _, again = drive(tmp_path, 19, name="again")
    assert rc == 0, text
    assert (again / "series.csv").read_bytes() == (out / "series.csv").read_bytes()


def test_a_node_that_stops_answering_ends_the_run_as_controller_failed(tmp_path):
    rc, text, summary, _ = drive(tmp_path, 18, "--stop-after", "5.0", timeout_s=1.0)
    assert rc == 3, text
    outcome = summary["outcome"]
    assert outcome["kind"] == "controller_failed"
    assert "/ackermann_cmd" in outcome["message"]
    assert abs(outcome["t_s"] - 5.0) < 0.02


def test_a_malformed_command_ends_the_run_as_controller_failed(tmp_path):
    rc, text, summary, _ = drive(tmp_path, 20, "--nan-after", "2.0")
    assert rc == 3, text
    outcome = summary["outcome"]
    assert outcome["kind"] == "controller_failed"
    assert outcome["message"] == "/ackermann_cmd: drive.steering_angle = NaN: not a number"
    assert abs(outcome["t_s"] - 2.0) < 0.02

