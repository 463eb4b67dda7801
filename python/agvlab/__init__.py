"""agvlab from Python: the Rapier truth plant, the chapter's controllers and filters,
and your own controller or estimator inside the Rust loop.

>>> import agvlab
>>> s = agvlab.load("car_path_3", world__duration_s=5)
>>> r = agvlab.run(s)                       # H-infinity + H-infinity KF on Rapier
>>> r.outcome
'completed'

``r.summary`` is the ``summary.json`` dict, ``r.series`` the ``series.csv`` columns as
numpy arrays (``r.series["truth_y_m"]``).

Everything runs in Rust with the GIL released; a Python controller or estimator is
called back once per control step. Files and overrides are validated exactly as
`agvlab run` validates them, and the same world and seed give the same numbers (and
the same bytes in the run directory) as the command line.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from . import _agvlab

__all__ = [
    "ScenarioError",
    "InternalError",
    "Scenario",
    "RunResult",
    "load",
    "run",
    "linearize",
    "sweep",
    "reproduce",
    "source_root",
]

InternalError = _agvlab.InternalError


class ScenarioError(ValueError):
    """A bad world, vehicle or sweep file, override or choice.

    Attributes: ``message`` (the whole text, as the command line prints it), ``file``,
    ``key`` (dotted, e.g. ``reference.speed_mps``), ``value`` (as written) and ``line``
    (1-based, or None).
    """

    def __init__(self, message: str, file: str = "", key: str = "", value: str = "",
                 line: int | None = None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.key = key
        self.value = value
        self.line = line


def _spec_errors(fn):
    """Re-raises the native ``SpecFailure`` as :class:`ScenarioError`."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except _agvlab.SpecFailure as e:
            raise ScenarioError(*e.args) from None

    return wrapper


def source_root() -> Path | None:
    """The agvlab checkout whose ``worlds/`` and ``vehicles/`` names resolve against
    (``$AGVLAB_ROOT``, else the working directory if it has ``worlds/``, else the
    checkout the package was built from), or None."""
    for root in (os.environ.get("AGVLAB_ROOT"), os.getcwd(), _agvlab.SOURCE_ROOT):
        if root and (Path(root) / "worlds").is_dir():
            return Path(root)
    return None


def _resolve(given: str | os.PathLike, folder: str) -> str:
    p = Path(given)
    if p.is_file():
        return str(p)
    if len(p.parts) == 1 and p.suffix == "":
        root = source_root()
        if root is not None and (root / folder / f"{p}.toml").is_file():
            return str(root / folder / f"{p}.toml")
    return str(p)  # the native loader reports it, listing the names it knows


def _toml_literal(value: Any) -> str:
    """A Python value as a TOML literal."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, np.generic):
        return _toml_literal(value.item())
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_literal(v) for v in list(value)) + "]"
    raise TypeError(f"an override value must be a number, bool, string or list, not {value!r}")


def _split_overrides(overrides: Mapping[str, Any]) -> tuple[list, list]:
    world, vehicle = [], []
    for key, value in overrides.items():
        dotted = key.replace("__", ".")
        target, _, rest = dotted.partition(".")
        if target not in ("world", "vehicle") or not rest:
            raise ScenarioError(
                f"override {key!r}: name the file first, world.<table>.<key> or "
                f"vehicle.<table>.<key> (in keyword form world__<table>__<key>)",
                key=dotted,
            )
        (world if target == "world" else vehicle).append((rest, _toml_literal(value)))
    return world, vehicle


class Scenario:
    """A world (and vehicle) as loaded and validated, with its overrides."""

    def __init__(self, native: _agvlab.Scenario):
        self._native = native

    world_name = property(lambda self: self._native.world_name)
    vehicle_name = property(lambda self: self._native.vehicle_name)
    vehicle_kind = property(lambda self: self._native.vehicle_kind)
    world_file = property(lambda self: self._native.world_file)
    vehicle_file = property(lambda self: self._native.vehicle_file)
    duration_s = property(lambda self: self._native.duration_s)
    control_hz = property(lambda self: self._native.control_hz)
    seed = property(lambda self: self._native.seed)
    state_names = property(lambda self: list(self._native.state_names))
    input_names = property(lambda self: list(self._native.input_names))
    velocity_setpoints = property(lambda self: self._native.velocity_setpoints)

    def reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference at the control instants, as the loop samples it: ``(t_s, x_d,
        u_d)`` with ``x_d`` of shape (steps + 1, len(state_names)) (``series.csv``'s
        ``ref_*`` columns) and ``u_d`` the feed-forward, (steps + 1, len(input_names)).
        For a master stepping the FMU of this world (``agvlab fmu``)."""
        return self._native.reference()

    def resolved_toml(self) -> str:
        """The scenario as ``scenario.resolved.toml`` records it."""
        return self._native.resolved_toml()

    def __repr__(self) -> str:
        return (f"Scenario(world={self.world_name!r}, vehicle={self.vehicle_name!r}, "
                f"kind={self.vehicle_kind!r})")


@_spec_errors
def load(world: str | os.PathLike, vehicle: str | os.PathLike | None = None,
         overrides: Mapping[str, Any] | None = None, **kw_overrides: Any) -> Scenario:
    """Loads a world (a file, or a name in ``worlds/``) and its vehicle (default: the
    world's), with overrides of file keys by dotted name: ``"world.reference.speed_mps":
    20`` in ``overrides``, or ``world__reference__speed_mps=20`` as a keyword; arrays of
    tables by index (``world.sensors.1.noise_std``). Validated exactly like the files:
    a bad value raises :class:`ScenarioError` naming the file, key and value."""
    both = dict(overrides or {})
    both.update(kw_overrides)
    w, v = _split_overrides(both)
    native = _agvlab.load(
        _resolve(world, "worlds"),
        None if vehicle is None else _resolve(vehicle, "vehicles"),
        w,
        v,
    )
    return Scenario(native)


class RunResult:
    """What a run produced: ``summary`` (the ``summary.json`` dict), ``series`` (a dict
    of numpy arrays by ``series.csv`` column), ``outcome`` (its kind: ``completed``,
    ``diverged``, ``controller_failed``, …)."""

    def __init__(self, summary: dict, columns: Sequence[str], data: np.ndarray, outcome: str,
                 out: str | None):
        self.summary = summary
        self.columns = list(columns)
        self._data = data
        self.series = {name: data[:, i] for i, name in enumerate(self.columns)}
        self.outcome = outcome
        self.out = out

    @property
    def completed(self) -> bool:
        """Whether the run reached its end."""
        return self.outcome == "completed"

    def to_pandas(self):
        """The series as a pandas DataFrame (pandas must be installed)."""
        import pandas as pd  # optional dependency

        return pd.DataFrame(self._data, columns=self.columns)

    def __repr__(self) -> str:
        return (f"RunResult(outcome={self.outcome!r}, controller={self.summary.get('controller')!r}, "
                f"rows={self._data.shape[0]})")


def _as_scenario(scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    return load(scenario)


@_spec_errors
def run(scenario: Scenario | str | os.PathLike, controller: str | object = "hinf",
        estimator: str | object = "hinf-kf", plant: str = "rapier", seed: int | None = None,
        out: str | os.PathLike | None = None, rerun_save: str | os.PathLike | None = None,
        compensate: bool = True, exec_timeout_s: float = 10.0) -> RunResult:
    """Runs ``scenario`` (a :class:`Scenario`, or a world name or file).

    ``controller``: a name (``hinf``, ``hinf-literal``, ``lqr``, ``pure-pursuit``,
    ``stanley``, ``flatness``, ``exec:CMD``) or an object with
    ``step(t, x_hat, x_d, u_d) -> u`` (or ``(u, {name: value})`` with a
    ``diagnostic_names`` list), optionally ``reset()``, ``set_applied_input(u)`` and
    ``name``. ``estimator``: a name (``hinf-kf``, ``ekf``, ``truth``, ``dfkf``,
    ``exec:CMD``) or an object with ``correct(measurements)``, ``predict(u, dt)``,
    ``estimate() -> x_hat``, optionally ``reset(x0)``, ``covariance()`` and ``name``
    (each measurement a dict: ``name``, ``kind``, ``y``, ``covariance``, ``t_valid_s``:
    the instant it is valid for, earlier than now for a sensor with latency). An exception
    inside them ends the run as ``controller_failed`` / ``estimator_failed`` with the
    traceback in ``summary["outcome"]["message"]``. ``out``: write the run directory
    (the same files as ``agvlab run --out``); ``rerun_save``: write an ``.rrd``."""
    s = _as_scenario(scenario)
    ctl_name, ctl_obj = (controller, None) if isinstance(controller, str) else ("hinf", controller)
    est_name, est_obj = (estimator, None) if isinstance(estimator, str) else ("hinf-kf", estimator)
    summary_json, names, data, outcome = _agvlab.run(
        s._native,
        controller=ctl_name,
        estimator=est_name,
        controller_obj=ctl_obj,
        estimator_obj=est_obj,
        plant=plant,
        seed=seed,
        out=None if out is None else str(out),
        rerun_save=None if rerun_save is None else str(rerun_save),
        compensate=compensate,
        exec_timeout_s=exec_timeout_s,
    )
    return RunResult(json.loads(summary_json), names, data, outcome,
                     None if out is None else str(out))


def linearize(scenario: Scenario | str | os.PathLike, x: Sequence[float] | None = None,
              u: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``A = ∂f/∂x`` and ``B = ∂f/∂u`` of the scenario's design model (the one the
    controllers use: the vehicle file's form and the world's parameter mismatch) at
    ``(x, u)``, by default the reference's first sample. States and inputs in the
    order of ``Scenario.state_names`` and ``Scenario.input_names``."""
    s = _as_scenario(scenario)
    as_array = lambda v: None if v is None else np.ascontiguousarray(v, dtype=np.float64)
    return _agvlab.linearize(s._native, as_array(x), as_array(u))


@_spec_errors
def sweep(file: str | os.PathLike, out: str | os.PathLike | None = None, jobs: int | None = None,
          shard: str | None = None, series: str | None = None) -> str:
    """Runs (or resumes) a sweep file (``agvlab sweep``); returns its summary text.
    ``series``: ``all``, ``failed`` or ``none``."""
    args = ["sweep", _resolve(file, os.path.join("worlds", "sweeps"))]
    if out is not None:
        args += ["--out", str(out)]
    if jobs is not None:
        args += ["--jobs", str(jobs)]
    if shard is not None:
        args += ["--shard", shard]
    if series is not None:
        args += ["--series", series]
    return _agvlab.cli(args)


@_spec_errors
def reproduce(table: str = "all", out: str | os.PathLike | None = None,
              plant: str | None = None) -> str:
    """Regenerates the chapter's tables (``agvlab reproduce``); returns the printed
    tables. ``table``: ``8.1``, ``8.2``, ``8.3``, ``8.4``, ``truck`` or ``all``."""
    args = ["reproduce", table]
    root = source_root()
    if root is not None:
        args += ["--worlds", str(root / "worlds")]
    if out is not None:
        args += ["--out", str(out)]
    if plant is not None:
        args += ["--plant", plant]
    return _agvlab.cli(args)
