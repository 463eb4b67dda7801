"""The FMU (`agvlab fmu`) through importers nobody here wrote: FMPy validates it, FMPy's
`simulate_fmu` driven by a run's applied inputs reproduces the run's truth bit for bit
(car, truck, 4WS, a road world), a Python master closing the loop through FMPy tracks
as the same controller does inside `agvlab run`, the C boundary keeps its discipline
(several instances in one process, bad values and a panic reported through the logger,
never a crash), saved states roll back exactly, and libcosim (the Open Simulation
Platform's co-simulation library) replays a run as FMPy does."""

from __future__ import annotations

import csv
import math
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import agvlab

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
H = 0.01  # the shipped worlds' control period, s


def cli_binary() -> str:
    b = os.environ.get("AGVLAB_BIN") or shutil.which("agvlab")
    if b and Path(b).is_file():
        return b
    built = ROOT / "target" / "release" / "agvlab"
    if built.is_file():
        return str(built)
    pytest.skip("no agvlab binary (set AGVLAB_BIN or build with cargo)")


def make_fmu(tmp: Path, vehicle: str, world: str | None = None, sensors: bool = False) -> Path:
    out = tmp / f"{vehicle}-{world or 'flat'}{'-sensors' if sensors else ''}.fmu"
    cmd = [cli_binary(), "fmu", vehicle, "--out", str(out)]
    if world:
        cmd += ["--world", world]
    if sensors:
        cmd += ["--sensors"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if "shared library" in done.stderr and "not built" in done.stderr:
        pytest.skip("the FMU library is not built (cargo build --release -p agvlab-fmu)")
    assert done.returncode == 0, done.stderr
    return out


def run_series(tmp: Path, world: str, vehicle: str | None = None) -> dict[str, np.ndarray]:
    out = tmp / f"run-{world}"
    cmd = [cli_binary(), "run", world, "--out", str(out)]
    if vehicle:
        cmd += ["--vehicle", vehicle]
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    with open(out / "series.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def held(t: np.ndarray, columns: dict[str, np.ndarray]) -> np.ndarray:
    """A zero-order hold for FMPy's Input: each value from its row's time to the next,
    a repeated time stamp at every change (FMPy takes the later row there), on FMPy's
    own grid `k * h` so the times match its communication points exactly."""
    names = list(columns)
    n = len(t) - 1
    rows = [(t[0], *[columns[c][0] for c in names])]
    for k in range(1, n):
        rows.append((t[k], *[columns[c][k - 1] for c in names]))
        rows.append((t[k], *[columns[c][k] for c in names]))
    rows.append((t[n], *[columns[c][n - 1] for c in names]))
    return np.array(rows, dtype=[("time", float)] + [(c, float) for c in names])


# --- FMPy: validation ---------------------------------------------------------------

@pytest.mark.parametrize("vehicle,world", [
    ("car", None), ("car", "car_path_3"), ("truck_trailer", "truck_agv_turn"),
    ("ws4_mf", "ws4_agv_slalom"), ("car", "road_car_urban"),
])
def test_fmpy_validates_the_fmu(tmp_path, vehicle, world):
    fmu = make_fmu(tmp_path, vehicle, world)
    assert validate_fmu(str(fmu)) == []
    # The command line users type, too.
    done = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "No problems found" in done.stdout
    md = fmpy.read_model_description(str(fmu))
    assert md.coSimulation.canGetAndSetFMUstate
    assert md.coSimulation.modelIdentifier == "agvlab"


def test_the_sensors_readings_as_outputs(tmp_path):
    fmu = make_fmu(tmp_path, "car", "car_agv_lane_change_outage", sensors=True)
    assert validate_fmu(str(fmu)) == []
    r = fmpy.simulate_fmu(str(fmu), stop_time=12.0, output_interval=H,
                          output=["sensor0_gnss_x_m", "sensor0_gnss_t_valid_s",
                                  "sensor0_gnss_count", "truth_x_m"])
    # RTK GNSS at 10 Hz, 100 ms late, out from 4 to 9 s (under a bridge): no fix before
    # the first arrives, none during the outage, each valid 0.1 s before it arrived.
    count = r["sensor0_gnss_count"]
    assert count[0] == 0 and np.isnan(r["sensor0_gnss_x_m"][0])
    t = r["time"]
    during = (t > 4.25) & (t < 9.05)
    assert np.ptp(count[during]) == 0, "no fixes in the outage"
    fresh = np.flatnonzero(np.diff(count) > 0) + 1
    lag = t[fresh] - r["sensor0_gnss_t_valid_s"][fresh]
    assert len(fresh) >= 50 and np.all(lag > 0.09) and np.all(lag < 0.13)
    # The fix is the antenna's (0.5 m behind the CoG, heading near 0 here) within the
    # receiver's errors.
    k = fresh[-1]
    valid = int(round(r["sensor0_gnss_t_valid_s"][k] / H))
    assert abs(r["sensor0_gnss_x_m"][k] - (r["truth_x_m"][valid] - 0.5)) < 0.1


# --- FMPy: a run replayed ------------------------------------------------------------

@pytest.mark.parametrize("world,vehicle", [
    ("car_path_3", "car"), ("truck_agv_turn", "truck_trailer"),
    ("ws4_agv_slalom", "ws4_mf"), ("road_car_urban", "car"),
])
def test_simulate_fmu_with_a_runs_inputs_reproduces_its_truth_bit_for_bit(tmp_path, world, vehicle):
    series = run_series(tmp_path, world, vehicle)
    fmu = make_fmu(tmp_path, vehicle, world)
    inputs = [c for c in series if c.startswith("u_")]
    truth = [c for c in series if c.startswith("truth_")]
    n = len(series["t_s"]) - 1
    t = np.arange(n + 1) * H
    result = fmpy.simulate_fmu(str(fmu), stop_time=n * H, output_interval=H,
                               input=held(t, {c: series[c] for c in inputs}), output=truth)
    assert len(result) == n + 1
    for c in truth:
        assert np.array_equal(result[c], series[c]), (
            f"{c}: worst {np.max(np.abs(result[c] - series[c]))}")


# --- FMPy: a Python master closes the loop -------------------------------------------

class Lqr:
    """python-control's LQR on agvlab's linearization at the reference's start:
    u = u_d - K (x - x_d), the heading error wrapped (as python/examples/
    lqr_python_control.py), with the car file's scheduled weights at 15 m/s (its fixed
    weights need the H-infinity KF's smoothing: on the truth they diverge at 8.3 s)."""

    name = "python-control-lqr"

    def __init__(self, scenario: agvlab.Scenario):
        control = pytest.importorskip("control")
        a, b = agvlab.linearize(scenario)
        q = np.diag([400.0, 50.0, 25.0, 0.25, 100.0, 25.0])
        r = np.diag([1e-6, 400.0])
        self.k, _, _ = control.lqr(a, b, q, r)
        self.heading = scenario.state_names.index("psi_rad")

    def step(self, t, x_hat, x_d, u_d):
        e = np.asarray(x_hat, dtype=float) - x_d
        e[self.heading] = math.remainder(e[self.heading], 2.0 * math.pi)
        return u_d - self.k @ e


def position_rmse(x, y, xd, yd) -> float:
    return float(np.sqrt(np.mean((x - xd) ** 2 + (y - yd) ** 2)))


def test_a_python_master_through_fmpy_tracks_as_agvlab_run_does(tmp_path):
    world = "car_path_3"
    scenario = agvlab.load(world)
    fmu = make_fmu(tmp_path, "car", world)
    # The same controller inside agvlab's loop (perfect state feedback, as the master has).
    inside = agvlab.run(scenario, controller=Lqr(scenario), estimator="truth")
    assert inside.completed
    s = inside.series
    rmse_inside = position_rmse(s["truth_x_m"], s["truth_y_m"], s["ref_x_m"], s["ref_y_m"])

    # The master: FMPy's FMU2Slave stepped by hand; the loop's actuator block (steering
    # rate limit, then the box) in Python, as the plant's inputs are the applied inputs.
    t_ref, x_ref, u_ref = scenario.reference()
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    limits = {v.name: (float(v.min), float(v.max)) for v in md.modelVariables
              if v.causality == "input"}
    states = [f"truth_{n}" for n in scenario.state_names]
    inputs = [f"u_{n}" for n in scenario.input_names]
    vehicle = tomllib.loads((ROOT / "vehicles" / "car.toml").read_text())
    rate = [None, math.radians(vehicle["steering"]["max_rate_degps"])]
    unzipped = fmpy.extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="car")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    ctl = Lqr(scenario)
    applied = u_ref[0].copy()
    xs = []
    for k in range(len(t_ref)):
        x = np.array(slave.getReal([vr[n] for n in states]))
        xs.append(x)
        if k + 1 == len(t_ref):
            break
        u = ctl.step(k * H, x, x_ref[k], u_ref[k])
        for i, name in enumerate(inputs):
            v = u[i]
            if rate[i] is not None:
                v = min(max(v, applied[i] - rate[i] * H), applied[i] + rate[i] * H)
            lo, hi = limits[name]
            applied[i] = min(max(v, lo), hi)
        slave.setReal([vr[n] for n in inputs], list(applied))
        slave.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
    slave.terminate()
    slave.freeInstance()
    xs = np.array(xs)
    rmse_master = position_rmse(xs[:, 0], xs[:, 1], x_ref[:, 0], x_ref[:, 1])
    print(f"position RMSE: FMPy master {rmse_master * 1e3:.3f} mm, "
          f"agvlab run {rmse_inside * 1e3:.3f} mm")
    assert rmse_master < 0.2, "the master tracks (a 3.5 m lane change)"
    assert abs(rmse_master - rmse_inside) <= 0.1 * rmse_inside


# --- the C boundary ------------------------------------------------------------------

class Log:
    """Messages the FMU sends to the master's logger."""

    def __init__(self):
        self.lines: list[tuple[int, str, str]] = []

    def __call__(self, env, instance, status, category, message):
        self.lines.append((status, category.decode(), message.decode()))

    def text(self) -> str:
        return "\n".join(m for _, _, m in self.lines)


def slave_of(fmu: Path, name: str, log: Log | None = None, guid: str | None = None):
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
    from fmpy import calloc, free
    from fmpy.logging import addLoggerProxy
    from ctypes import byref

    md = fmpy.read_model_description(str(fmu))
    s = FMU2Slave(guid=guid or md.guid, unzipDirectory=fmpy.extract(str(fmu)),
                  modelIdentifier="agvlab", instanceName=name)
    callbacks = None
    if log is not None:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        s._keep_callbacks = callbacks
    s.instantiate(callbacks=callbacks)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return s, vr


def started(s):
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s


def test_instances_in_one_process_are_independent(tmp_path):
    fmu = make_fmu(tmp_path, "car", "car_path_3")

    def alone(steer):
        s, vr = slave_of(fmu, f"alone{steer}")
        started(s)
        for k in range(150):
            s.setReal([vr["u_steer_rad"]], [steer])
            s.doStep(k * H, H)
        y = s.getReal([vr["truth_x_m"], vr["truth_y_m"], vr["truth_psi_rad"]])
        s.terminate()
        s.freeInstance()
        return y

    # Two instances of the same library, stepped in turn with opposite steering.
    a, vr = slave_of(fmu, "a")
    b, _ = slave_of(fmu, "b")
    started(a)
    started(b)
    for k in range(150):
        a.setReal([vr["u_steer_rad"]], [0.05])
        b.setReal([vr["u_steer_rad"]], [-0.05])
        a.doStep(k * H, H)
        b.doStep(k * H, H)
    ya = a.getReal([vr["truth_x_m"], vr["truth_y_m"], vr["truth_psi_rad"]])
    yb = b.getReal([vr["truth_x_m"], vr["truth_y_m"], vr["truth_psi_rad"]])
    for s in (a, b):
        s.terminate()
        s.freeInstance()
    assert ya == alone(0.05)
    assert yb == alone(-0.05)
    assert ya[1] > 0.5 > -0.5 > yb[1]


def test_bad_values_and_steps_are_reported_through_the_logger(tmp_path):
    fmu = make_fmu(tmp_path, "car", "car_path_3")
    log = Log()
    s, vr = slave_of(fmu, "bad", log)
    with pytest.raises(FMICallException):
        s.setReal([vr["friction_coefficient"]], [9.0])
    assert "friction_coefficient = 9 is outside [0.05, 2]" in log.text()
    started(s)
    with pytest.raises(FMICallException):
        s.setReal([vr["u_steer_rad"]], [float("nan")])
    assert "u_steer_rad = NaN: not a finite number" in log.text()
    s.setReal([vr["u_steer_rad"]], [3.0])  # a warning, not an error: clamped
    assert any(st == 1 and cat == "logStatusWarning" and "clamped to 0.5235987755982988" in m
               for st, cat, m in log.lines)
    with pytest.raises(FMICallException):
        s.doStep(0.0, 0.0105)
    assert "not a whole number of physics steps" in log.text()
    with pytest.raises(FMICallException):
        s.doStep(3.0, H)
    assert "the plant is at 0 s" in log.text()
    s.doStep(0.0, H)  # still usable
    with pytest.raises(FMICallException):
        s.getString([0])
    assert "no String variables" in log.text()
    s.terminate()
    s.freeInstance()
    # A GUID of another FMU: instantiation fails with the reason in the log.
    other = Log()
    with pytest.raises(Exception):
        slave_of(fmu, "other", other, guid="{00000000-0000-0000-0000-000000000000}")
    assert "are of different FMUs" in other.text()


def test_a_panic_is_fatal_for_its_instance_only(tmp_path, monkeypatch):
    fmu = make_fmu(tmp_path, "car", "car_path_3")
    monkeypatch.setenv("AGVLAB_INJECT_PANIC_AT_S", "0.5")
    log = Log()
    s, vr = slave_of(fmu, "doomed", log)
    monkeypatch.delenv("AGVLAB_INJECT_PANIC_AT_S")
    started(s)
    for k in range(50):
        s.doStep(k * H, H)
    with pytest.raises(FMICallException, match="status 4"):
        s.doStep(50 * H, H)
    assert "internal error in fmi2DoStep (a bug in agvlab): injected panic" in log.text()
    with pytest.raises(FMICallException):
        s.getReal([vr["truth_x_m"]])
    assert "only fmi2FreeInstance is allowed" in log.text()
    s.freeInstance()
    # The process and other instances carry on.
    t, vr2 = slave_of(fmu, "fine")
    started(t)
    t.doStep(0.0, H)
    assert t.getReal([vr2["truth_x_m"]])[0] > 0.1
    t.terminate()
    t.freeInstance()


def test_a_saved_state_rolls_back_exactly(tmp_path):
    fmu = make_fmu(tmp_path, "truck_trailer", "truck_agv_turn")
    s, vr = slave_of(fmu, "rollback")
    started(s)
    out = [vr[n] for n in ("truth_xi_m", "truth_yi_m", "truth_psi_rad", "tire_fl_fy_n")]

    def drive(k0, k1):
        for k in range(k0, k1):
            s.setReal([vr["u_v_mps"], vr["u_omega_radps"]], [4.0, 0.2 * math.sin(0.5 * k * H)])
            s.doStep(k * H, H)
        return s.getReal(out)

    drive(0, 100)
    saved = s.getFMUstate()
    first = drive(100, 300)
    s.setFMUstate(saved)
    again = drive(100, 300)
    s.freeFMUstate(saved)
    assert first == again
    s.terminate()
    s.freeInstance()


# --- a second importer: libcosim ---------------------------------------------------

def test_libcosim_replays_a_run(tmp_path):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    world = "car_path_3"
    series = run_series(tmp_path, world)
    fmu = make_fmu(tmp_path, "car", world)
    ex = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu.resolve()), instance_name="car"))
    assert idx >= 0
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    manipulator = CosimManipulator.create_override()
    ex.add_manipulator(manipulator=manipulator)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer=observer)
    inputs = [c for c in series if c.startswith("u_")]
    truth = [c for c in series if c.startswith("truth_")]
    n = len(series["t_s"]) - 1
    got = np.zeros((n, len(truth)))
    for k in range(n):
        manipulator.slave_real_values(idx, [vr[c] for c in inputs],
                                      [float(series[c][k]) for c in inputs])
        assert ex.step()
        got[k] = observer.last_real_values(idx, [vr[c] for c in truth])
    worst = max(float(np.max(np.abs(got[:, j] - series[c][1:]))) for j, c in enumerate(truth))
    print(f"libcosim replay of {world}: worst truth difference {worst}")
    for j, c in enumerate(truth):
        assert np.array_equal(got[:, j], series[c][1:]), c
