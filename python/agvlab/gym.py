"""Gymnasium environments on the Rapier truth plant: an agent steers and drives a
shipped vehicle along a world's reference, one control period per step, through the
vehicle's actuators, with the world's sensors and the scenario's estimator.

- ``TrackingEnv(world, vehicle=None, **overrides)``: one run. Registered as
  ``agvlab/CarTracking-v0`` (car path 3, lane change), ``agvlab/Ws4Tracking-v0`` (4WS
  path 3) and ``agvlab/TruckTracking-v0`` (truck setpoint 1).
- ``TrackingVectorEnv(num_envs, world, …)``: N runs, each on its own Rust thread,
  stepped together with the GIL released (``gymnasium.vector.VectorEnv``, autoreset on
  the next step).

**Observation** (float64, unbounded ``Box``; design state order and units, ``x`` the
scenario's ``state_names``): ``[x̂ − x_d (heading wrapped), x̂, x_d(t + 0.5 s) − x_d(t),
x_d(t + 1 s) − x_d(t), x_d(t + 1.5 s) − x_d(t)]`` — the estimated tracking error, the
estimate, and a preview of the reference (the estimate comes from the scenario's
estimator, H∞ KF by default, never from the truth).

**Action** (float32 ``Box(−1, 1)``): the vehicle's inputs scaled to their limits,
``u = mid + half · a`` (car ``[T, δ]``, 4WS ``[F, δ_f, δ_r]``, truck ``[v, ω]``); the
actuators then rate-limit them as for every controller.

**Reward**: ``−dt (w_position (e_X² + e_Y²) + w_heading e_ψ² + w_effort ‖a‖²)`` with
``e`` the truth's tracking error after the step (m, rad; truck: the trailer axle and
the truck's heading) and ``dt`` the control period; weights ``w_position = 1 /m²``,
``w_heading = 1 /rad²``, ``w_effort = 0.01`` by default.

**Termination**: ``terminated`` on a classified failure (diverged, stuck, rollover,
non-finite state); ``truncated`` at the world's duration. ``info``: ``t_s``, the
``seed``; at the end ``outcome`` (its kind), ``message`` and ``summary`` (the
``summary.json`` dict of the episode).
"""

from __future__ import annotations

import json
from typing import Any, Sequence

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

import agvlab
from agvlab import _agvlab

__all__ = ["TrackingEnv", "TrackingVectorEnv", "PREVIEW_S"]

#: Preview horizons of the reference in the observation, s.
PREVIEW_S = (0.5, 1.0, 1.5)


def _pool(world, vehicle, num_envs, estimator, plant, preview_s, w_position, w_heading,
          w_effort, overrides):
    scenario = agvlab.load(world, vehicle, **overrides)
    try:
        native = scenario._native.with_run("hinf", estimator, plant, None)
    except _agvlab.SpecFailure as e:
        raise agvlab.ScenarioError(*e.args) from None
    steps = [int(round(p * scenario.control_hz)) for p in preview_s]
    pool = _agvlab.EnvPool(native, num_envs, steps, w_position, w_heading, w_effort)
    lower, upper = (np.asarray(v, dtype=np.float64) for v in pool.limits)
    return scenario, pool, lower, upper


def _check_actions(a, shape) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"action has shape {arr.shape}, not {shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        i = tuple(int(v) for v in np.argwhere(bad)[0])
        raise ValueError(f"action{list(i)} = {arr[i]} is not finite")
    return arr


def _info(t_s: float, outcome: str, message: str, summary: str | None, seed=None) -> dict:
    info: dict[str, Any] = {"t_s": t_s}
    if seed is not None:
        info["seed"] = seed
    if outcome:
        info["outcome"] = outcome
        info["message"] = message
        info["summary"] = json.loads(summary) if summary else None
    return info


class TrackingEnv(gymnasium.Env):
    """One run of ``world`` stepped by an agent (see the module's documentation)."""

    metadata = {"render_modes": []}

    def __init__(self, world: str = "car_path_3", vehicle: str | None = None,
                 estimator: str = "hinf-kf", plant: str = "rapier",
                 preview_s: Sequence[float] = PREVIEW_S, w_position: float = 1.0,
                 w_heading: float = 1.0, w_effort: float = 0.01, **overrides: Any):
        self.scenario, self._pool, self.input_lower, self.input_upper = _pool(
            world, vehicle, 1, estimator, plant, preview_s, w_position, w_heading, w_effort,
            overrides)
        self.state_names = self.scenario.state_names
        self.input_names = self.scenario.input_names
        self.observation_space = spaces.Box(-np.inf, np.inf, (self._pool.obs_len,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (len(self.input_names),), np.float32)
        self._nu = len(self.input_names)
        self._running = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        run_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**63))
        obs, _, _, _, info = self._pool.round(np.zeros((1, self._nu)), [run_seed])
        self._running = True
        t_s, outcome, message, summary = info[0]
        return obs[0], _info(t_s, outcome, message, summary, run_seed)

    def step(self, action):
        if not self._running:
            raise RuntimeError("step() before reset(), or after the episode ended")
        a = _check_actions(action, (self._nu,))
        obs, rew, term, trunc, info = self._pool.round(a[None, :], [None])
        if term[0] or trunc[0]:
            self._running = False
        t_s, outcome, message, summary = info[0]
        return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), _info(
            t_s, outcome, message, summary)

    def close(self):
        self._pool.close()


class TrackingVectorEnv(VectorEnv):
    """``num_envs`` runs of ``world``, each on its own Rust thread, stepped together
    with the GIL released; an ended run is reset on the next step (its reward 0)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, world: str = "car_path_3", vehicle: str | None = None,
                 estimator: str = "hinf-kf", plant: str = "rapier",
                 preview_s: Sequence[float] = PREVIEW_S, w_position: float = 1.0,
                 w_heading: float = 1.0, w_effort: float = 0.01, **overrides: Any):
        self.num_envs = int(num_envs)
        self.scenario, self._pool, self.input_lower, self.input_upper = _pool(
            world, vehicle, self.num_envs, estimator, plant, preview_s, w_position, w_heading,
            w_effort, overrides)
        self._nu = len(self.scenario.input_names)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (self._pool.obs_len,),
                                                   np.float64)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self._nu,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    def _draw(self) -> int:
        return int(self.np_random.integers(0, 2**63))

    def _infos(self, info, seeds=None) -> dict:
        t = np.array([i[0] for i in info])
        ended = np.array([bool(i[1]) for i in info])
        out: dict[str, Any] = {"t_s": t, "_t_s": np.ones(self.num_envs, dtype=bool)}
        if seeds is not None:
            out["seed"] = np.array([s if s is not None else -1 for s in seeds], dtype=np.int64)
            out["_seed"] = np.array([s is not None for s in seeds])
        if ended.any():
            out["outcome"] = np.array([i[1] for i in info], dtype=object)
            out["_outcome"] = ended
            out["summary"] = np.array([json.loads(i[3]) if i[3] else None for i in info],
                                      dtype=object)
            out["_summary"] = ended
        return out

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        if seed is None:
            seeds = [self._draw() for _ in range(self.num_envs)]
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
        obs, _, _, _, info = self._pool.round(np.zeros((self.num_envs, self._nu)), seeds)
        self._autoreset[:] = False
        return obs, self._infos(info, seeds)

    def step(self, actions):
        a = _check_actions(actions, (self.num_envs, self._nu))
        seeds = [self._draw() if r else None for r in self._autoreset]
        obs, rew, term, trunc, info = self._pool.round(a, seeds)
        rew = np.asarray(rew, dtype=np.float64)
        term = np.asarray(term, dtype=bool)
        trunc = np.asarray(trunc, dtype=bool)
        rew[self._autoreset] = 0.0
        term[self._autoreset] = False
        trunc[self._autoreset] = False
        self._autoreset = term | trunc
        return obs, rew, term, trunc, self._infos(info)

    def close_extras(self, **kwargs):
        self._pool.close()


def _register():
    for env_id, world in (("agvlab/CarTracking-v0", "car_path_3"),
                          ("agvlab/Ws4Tracking-v0", "ws4_path_3"),
                          ("agvlab/TruckTracking-v0", "truck_setpoint_1")):
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="agvlab.gym:TrackingEnv",
                               vector_entry_point="agvlab.gym:TrackingVectorEnv",
                               kwargs={"world": world})


_register()
