"""The Python API against the command line and against independent facts: bit-for-bit
equality with `agvlab run`, located errors, Python blocks in the Rust loop (tracking on
the Rapier plant, exceptions as classified outcomes), determinism, the linearization."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import agvlab

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "python" / "examples"


def cli_binary() -> str | None:
    b = os.environ.get("AGVLAB_BIN") or shutil.which("agvlab")
    if b and Path(b).is_file():
        return b
    built = ROOT / "target" / "release" / "agvlab"
    return str(built) if built.is_file() else None


def short(world: str = "car_path_3", seconds: float = 4.0, **overrides) -> agvlab.Scenario:
    return agvlab.load(world, world__world__duration_s=seconds, **overrides)


# --- the same numbers as the command line -------------------------------------------

@pytest.mark.parametrize(
    "world,controller,estimator,plant",
    [
        ("car_path_3", "hinf", "hinf-kf", "rapier"),
        ("ws4_path_4", "stanley", "ekf", "model"),
        ("truck_setpoint_2", "lqr", "truth", "rapier"),
        ("disturbance_profile_1", "flatness", "dfkf", "rapier"),
        ("road_car_urban", "hinf", "hinf-kf", "rapier"),
    ],
)
def test_run_directory_is_byte_identical_to_the_cli(tmp_path, world, controller, estimator, plant):
    binary = cli_binary()
    if binary is None:
        pytest.skip("no agvlab binary (set AGVLAB_BIN or build with cargo)")
    s = short(world)
    resolved = tmp_path / "scenario.toml"
    # The CLI runs the same scenario from its resolved file (the overrides included).
    ours = agvlab.run(s, controller=controller, estimator=estimator, plant=plant,
                      out=tmp_path / "py")
    resolved.write_text(
        (tmp_path / "py" / "scenario.resolved.toml").read_text()
    )
    subprocess.run([binary, "run", "--resolved", str(resolved), "--out", str(tmp_path / "cli")],
                   check=True, cwd=ROOT, capture_output=True)
    names = ["summary.json", "series.csv", "scenario.resolved.toml"]
    if world.startswith("road_"):
        names.append("lanes.csv")
    for name in names:
        a = (tmp_path / "py" / name).read_bytes()
        b = (tmp_path / "cli" / name).read_bytes()
        assert a == b, f"{world}: {name} differs"
    # The in-memory result is the files' content, number for number.
    import json
    assert ours.summary == json.loads((tmp_path / "cli" / "summary.json").read_text())
    header = (tmp_path / "cli" / "series.csv").read_text().splitlines()[0].split(",")
    assert ours.columns == header
    data = np.genfromtxt(tmp_path / "cli" / "series.csv", delimiter=",", skip_header=1)
    np.testing.assert_array_equal(np.asarray([ours.series[c] for c in header]).T, data)


def test_same_seed_same_numbers_and_another_seed_differs():
    s = short()
    a, b = agvlab.run(s), agvlab.run(s)
    c = agvlab.run(s, seed=12345)
    for col in a.columns:
        np.testing.assert_array_equal(a.series[col], b.series[col])
    assert a.summary == b.summary
    assert not np.array_equal(a.series["est_vy_mps"], c.series["est_vy_mps"])


# --- errors that name the file, key and value ----------------------------------------

def test_a_bad_override_is_the_files_located_error():
    with pytest.raises(agvlab.ScenarioError) as e:
        agvlab.load("car_path_3", world__reference__speed_mps=-3.0)
    err = e.value
    assert isinstance(err, ValueError)
    assert err.file.endswith("car_path_3.toml")
    assert err.key == "reference.speed_mps"
    assert err.value == "-3.0"
    assert err.line is not None
    assert "speed_mps" in str(err)


def test_unknown_keys_files_and_choices_are_errors():
    with pytest.raises(agvlab.ScenarioError) as e:
        agvlab.load("car_path_3", **{"world.reference.sped_mps": 3.0})
    assert "sped_mps" in str(e.value)
    with pytest.raises(agvlab.ScenarioError) as e:
        agvlab.load("no_such_world")
    assert "no_such_world" in str(e.value) and "car_path_3" in str(e.value)
    with pytest.raises(agvlab.ScenarioError):
        agvlab.load("car_path_3", reference__speed_mps=3.0)  # the file is not named
    with pytest.raises(agvlab.ScenarioError) as e:
        agvlab.load("car_path_3", **{"world.sensors.7.noise_std": 0.1})
    assert "sensors" in str(e.value)
    with pytest.raises(ValueError, match="unknown controller"):
        agvlab.run(short(), controller="mpc")
    with pytest.raises(ValueError, match="unknown plant"):
        agvlab.run(short(), plant="mujoco")
    with pytest.raises(agvlab.ScenarioError, match="flatness"):
        agvlab.run(short(), controller="flatness", estimator="dfkf")


def test_vehicle_overrides_reach_the_plant():
    heavy = agvlab.run(short(vehicle__chassis__mass_kg=2500.0))
    light = agvlab.run(short())
    assert heavy.completed and light.completed
    assert heavy.summary["control_effort"]["torque_nm"] > light.summary["control_effort"]["torque_nm"]


# --- Python blocks in the Rust loop ---------------------------------------------------

class PdSteer:
    """Steering on the lateral and heading errors, torque on the speed and along-track
    errors (the lane change runs along X)."""

    name = "pd-steer"
    diagnostic_names = ["lateral_error_m"]

    def __init__(self):
        self.applied = []

    def step(self, t, x_hat, x_d, u_d):
        assert x_hat.shape == (6,) and x_d.shape == (6,) and u_d.shape == (2,)
        e_y = x_hat[1] - x_d[1]
        e_psi = math.remainder(x_hat[4] - x_d[4], 2 * math.pi)
        u = np.array([u_d[0] - 300.0 * (x_hat[2] - x_d[2]) - 150.0 * (x_hat[0] - x_d[0]),
                      u_d[1] - 0.08 * e_y - 0.6 * e_psi - 0.02 * (x_hat[3] - x_d[3])])
        return u, {"lateral_error_m": e_y}

    def set_applied_input(self, u):
        self.applied.append(u.copy())


def test_a_python_controller_tracks_on_the_rapier_plant():
    ctl = PdSteer()
    r = agvlab.run("car_path_3", controller=ctl)
    e = r.summary["rmse"]
    assert r.outcome == "completed"
    assert r.summary["controller"] == "pd-steer"
    assert e["x_m"] < 0.10 and e["y_m"] < 0.10, e
    # Diagnostics are series columns; the applied input came back every step.
    np.testing.assert_allclose(r.series["lateral_error_m"],
                               r.series["est_y_m"] - r.series["ref_y_m"], atol=1e-12)
    assert len(ctl.applied) == len(r.series["t_s"])
    np.testing.assert_array_equal(np.asarray(ctl.applied)[:, 1], r.series["u_steer_rad"])


def test_the_python_control_example_is_as_good_as_hinf():
    pytest.importorskip("control")
    sys.path.insert(0, str(EXAMPLES))
    try:
        import lqr_python_control as ex
    finally:
        sys.path.pop(0)
    rows = ex.main("car_path_3")
    outcome, x, y = rows["python-control LQR"]
    _, hx, hy = rows["H-inf (built-in)"]
    assert outcome == "completed"
    assert x < 0.010 and y < 0.025, rows
    assert y < 1.5 * hy and x < 1.5 * hx, rows


class Raises:
    def step(self, t, x_hat, x_d, u_d):
        if t >= 1.0:
            return 1 / 0
        return u_d


def test_an_exception_in_the_controller_is_controller_failed():
    r = agvlab.run(short(), controller=Raises())
    assert r.outcome == "controller_failed"
    message = r.summary["outcome"]["message"]
    assert "ZeroDivisionError" in message and "Traceback" in message and "step 100" in message
    assert r.summary["outcome"]["t_s"] == pytest.approx(1.0)
    assert r.series["t_s"][-1] == pytest.approx(1.0)


@pytest.mark.parametrize("answer,says", [
    (lambda u_d: [1.0, 2.0, 3.0], "3 inputs, not 2"),
    (lambda u_d: [float("nan"), 0.0], "non-finite"),
    (lambda u_d: "left", "not 2 numbers"),
])
def test_bad_answers_are_controller_failed(answer, says):
    class Bad:
        def step(self, t, x_hat, x_d, u_d):
            return answer(u_d)

    r = agvlab.run(short(seconds=1.0), controller=Bad())
    assert r.outcome == "controller_failed"
    assert says in r.summary["outcome"]["message"]


class HeldSensors:
    """The last velocity and heading readings held, the rest from the reference: a
    plain estimator to exercise the protocol."""

    name = "held-sensors"

    def __init__(self):
        self.kinds = set()
        self.x = None

    def reset(self, x0):
        self.x = np.array(x0, dtype=float)

    def correct(self, measurements):
        for m in measurements:
            self.kinds.add(m["kind"])
            assert m["covariance"].shape == (len(m["y"]), len(m["y"]))
            if m["kind"] == "velocity":
                self.x[2:4] = m["y"]
            elif m["kind"] == "heading":
                self.x[4] = m["y"][0]

    def predict(self, u, dt):
        vx, vy, psi = self.x[2], self.x[3], self.x[4]
        self.x[0] += dt * (vx * math.cos(psi) - vy * math.sin(psi))
        self.x[1] += dt * (vx * math.sin(psi) + vy * math.cos(psi))

    def estimate(self):
        return self.x


def test_a_python_estimator_feeds_the_controller():
    est = HeldSensors()
    r = agvlab.run(short(), estimator=est, plant="model")
    assert r.outcome == "completed", r.summary["outcome"]
    assert r.summary["estimator"] == "held-sensors"
    assert est.kinds == {"velocity", "heading"}
    assert r.summary["estimation_rmse"]["vx_mps"] < 0.05


def test_an_exception_in_the_estimator_is_estimator_failed():
    class Broken(HeldSensors):
        def predict(self, u, dt):
            raise RuntimeError("filter diverged")

    r = agvlab.run(short(), estimator=Broken())
    assert r.outcome == "estimator_failed"
    assert "filter diverged" in r.summary["outcome"]["message"]


# --- the linearization ---------------------------------------------------------------

def test_linearize_matches_the_single_track_model():
    s = agvlab.load("car_path_3")
    a, b = agvlab.linearize(s)
    assert a.shape == (6, 6) and b.shape == (6, 2)
    # Straight ahead at V: Ẏ = V ψ + V_y, so ∂Ẏ/∂ψ = V, ∂Ẏ/∂V_y = 1.
    v = 15.0
    assert a[1, 4] == pytest.approx(v, rel=1e-9)
    assert a[1, 3] == pytest.approx(1.0, rel=1e-9)
    # A steering angle builds lateral velocity: ∂V̇_y/∂δ = C_f / m > 0.
    assert b[3, 1] > 0
    x = np.array([0.0, 0.0, 15.0, 0.0, 0.3, 0.0])
    a2, _ = agvlab.linearize(s, x=x, u=np.zeros(2))
    assert a2[0, 4] == pytest.approx(-15.0 * math.sin(0.3), rel=1e-9)
    with pytest.raises(ValueError, match="entries"):
        agvlab.linearize(s, x=np.zeros(3))


# --- the CLI's sweep and reproduce, and the recording --------------------------------

def test_sweep_and_reproduce_wrap_the_cli(tmp_path):
    sweep_file = tmp_path / "tiny.toml"
    sweep_file.write_text(
        '[sweep]\nname = "tiny"\ndescription = "two short cases"\nseed = 1\n'
        'worlds = ["car_path_3"]\ncontrollers = ["hinf", "stanley"]\nduration_s = 1.0\n'
        'mode = "one-at-a-time"\nrmse_threshold_m = 0.5\n\n'
        '[[axis]]\nparameter = "actuator_lag_s"\nvalues = [0.0]\n'
    )
    text = agvlab.sweep(sweep_file, out=tmp_path / "sweep", jobs=2)
    assert "tiny" in text
    cases = (tmp_path / "sweep" / "cases.csv").read_text().splitlines()
    # One-at-a-time: the nominal case and the axis value, for each controller.
    assert len(cases) == 1 + 4
    assert sum("stanley" in c for c in cases) == 2 and sum(",hinf," in c for c in cases) == 2
    with pytest.raises(agvlab.ScenarioError):
        agvlab.sweep(tmp_path / "missing.toml")
    tables = agvlab.reproduce("truck", out=tmp_path / "tables")
    assert "Truck" in tables or "truck" in tables
    assert (tmp_path / "tables").is_dir()


def test_rerun_save_writes_a_recording(tmp_path):
    rrd = tmp_path / "run.rrd"
    r = agvlab.run(short(seconds=1.0), rerun_save=rrd)
    assert r.completed and rrd.stat().st_size > 10_000


def test_the_gil_is_released_while_rust_runs():
    import threading
    import time

    ticks = 0
    stop = threading.Event()

    def count():
        nonlocal ticks
        while not stop.is_set():
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        started = time.perf_counter()
        agvlab.run("car_path_3")  # 20 s of Rapier: about half a second of Rust
        wall = time.perf_counter() - started
    finally:
        stop.set()
        t.join()
    # A thread blocked on the GIL would not tick at all during the run.
    assert ticks > 0.2 * wall / 0.001, (ticks, wall)
