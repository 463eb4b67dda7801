"""Gymnasium environments on the Rapier truth plant: an agent steers and drives a
shipped vehicle along a world's reference, one control period per step, through the
vehicle's actuators, with the world's sensors and the scenario's estimator.

- ``TrackingEnv(world, vehicle=None, **overrides)``: one run. Registered as
  ``agvlab/CarTracking-v0`` (car path 3, lane change), ``agvlab/Ws4Tracking-v0`` (4WS
  path 3) and ``agvlab/TruckTracking-v0`` (truck setpoint 1).
- ``TrackingVectorEnv(num_envs, world, …)``: N runs stepped together, a chunk on the
  calling thread and the others on Rust worker threads (``gymnasium.vector.VectorEnv``,
  autoreset on the next step, declared as ``metadata["autoreset_mode"]``).

A single environment steps on the calling thread: the observation, the reward and the
action's meaning are computed in Rust (``agvlab::sim::env``), and the Python layer only
moves arrays. ``fidelity="reduced"`` runs the reduced-fidelity Rapier plant (one rigid
chassis, ray-cast suspension; about 4× cheaper per physics step, validated against the
multibody: docs/src/fidelity.md).

**Observation** (float64, unbounded ``Box``; design state order and units, ``x`` the
scenario's ``state_names``): ``[x̂ − x_d (heading wrapped), x̂, x_d(t + 0.5 s) − x_d(t),
x_d(t + 1 s) − x_d(t), x_d(t + 1.5 s) − x_d(t)]`` — the estimated tracking error, the
estimate, and a preview of the reference (the estimate comes from the scenario's
estimator, H∞ KF by default, never from the truth).

**Action** (float32 ``Box(−1, 1)``), by ``action_mode``:

- ``"absolute"`` (default): the vehicle's inputs scaled to their limits,
  ``u = mid + half · a`` (car ``[T, δ]``, 4WS ``[F, δ_f, δ_r]``, truck ``[v, ω]``);
- ``"residual_feedforward"``: a correction over the reference's feed-forward,
  ``u = u_d + residual_scale · half · a``;
- ``"residual_controller"``: a correction over a built-in controller's command
  (``controller``: ``"hinf"``, ``"lqr"``, ``"pure-pursuit"``, ``"stanley"``),
  ``u = u_ctrl + residual_scale · half · a``: residual learning on H∞ or LQR.

The actuators then rate-limit and saturate ``u`` as for every controller.

**Reward**: ``−dt (w_position (e_X² + e_Y²) + w_heading e_ψ² + w_effort ‖a‖²)`` with
``e`` the truth's tracking error after the step (m, rad; truck: the trailer axle and
the truck's heading) and ``dt`` the control period; weights ``w_position = 1 /m²``,
``w_heading = 1 /rad²``, ``w_effort = 0.01`` by default.

**Termination**: ``terminated`` on a classified failure (diverged, stuck, rollover,
non-finite state); ``truncated`` at the world's duration. A terminated episode is
charged a penalty on its last step: ``termination_penalty`` if given, else
``c_max · (2T − t)`` with ``t`` its end, ``T`` the world's duration and
``c_max = w_position · 25² + w_heading · π² + w_effort · n_inputs`` the largest cost rate
of a running episode (its position error stays under the 25 m of ``diverged``). So an
episode that ends early never scores better than any episode that finishes (``c_max T``,
``env.worst_episode_cost``, is the most one can cost), and one that lasts longer is
charged less. ``info``: ``t_s``, the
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

__all__ = ["TrackingEnv", "TrackingVectorEnv", "PREVIEW_S", "ACTION_MODES"]

#: Preview horizons of the reference in the observation, s.
PREVIEW_S = (0.5, 1.0, 1.5)

#: The action modes (see the module's documentation).
ACTION_MODES = ("absolute", "residual_feedforward", "residual_controller")


def _native(world, vehicle, estimator, plant, fidelity, controller, overrides):
    scenario = agvlab.load(world, vehicle, **overrides)
    try:
        native = scenario._native.with_run(controller, estimator, plant, None, fidelity)
    except _agvlab.SpecFailure as e:
        raise agvlab.ScenarioError(*e.args) from None
    return scenario, native


def _options(scenario, preview_s, w_position, w_heading, w_effort, action_mode,
             residual_scale, termination_penalty):
    if action_mode not in ACTION_MODES:
        raise ValueError(f"action_mode must be one of {ACTION_MODES}, not {action_mode!r}")
    steps = [int(round(p * scenario.control_hz)) for p in preview_s]
    return (steps, float(w_position), float(w_heading), float(w_effort), action_mode,
            float(residual_scale),
            None if termination_penalty is None else float(termination_penalty))


def _built(obj, native_env, action_mode: str) -> None:
    """What both environment classes read off their native side."""
    obj.action_mode = action_mode
    lower, upper = native_env.limits
    obj.input_lower = np.asarray(lower, dtype=np.float64)
    obj.input_upper = np.asarray(upper, dtype=np.float64)
    obj.worst_episode_cost = native_env.worst_episode_cost


def _ended_info(t_s: float, ended) -> dict:
    outcome, message, summary = ended
    return {"t_s": t_s, "outcome": outcome, "message": message,
            "summary": json.loads(summary) if summary else None}


class TrackingEnv(gymnasium.Env):
    """One run of ``world`` stepped by an agent on the calling thread (see the module's
    documentation)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, world: str = "car_path_3", vehicle: str | None = None,
                 estimator: str = "hinf-kf", plant: str = "rapier",
                 preview_s: Sequence[float] = PREVIEW_S, w_position: float = 1.0,
                 w_heading: float = 1.0, w_effort: float = 0.01, *,
                 fidelity: str | None = None, action_mode: str = "absolute",
                 controller: str = "hinf", residual_scale: float = 0.2,
                 termination_penalty: float | None = None, **overrides: Any):
        self.scenario, native = _native(world, vehicle, estimator, plant, fidelity,
                                        controller, overrides)
        options = _options(self.scenario, preview_s, w_position, w_heading, w_effort,
                           action_mode, residual_scale, termination_penalty)
        self._env = _agvlab.Env(native, *options)
        _built(self, self._env, action_mode)
        self.state_names = self.scenario.state_names
        self.input_names = self.scenario.input_names
        self.observation_space = spaces.Box(-np.inf, np.inf, (self._env.obs_len,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (len(self.input_names),), np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        run_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**63))
        obs, t_s = self._env.reset(run_seed)
        return obs, {"t_s": t_s, "seed": run_seed}

    def step(self, action):
        obs, reward, terminated, truncated, t_s, ended = self._env.step(action)
        if ended is None:
            return obs, reward, terminated, truncated, {"t_s": t_s}
        return obs, reward, terminated, truncated, _ended_info(t_s, ended)

    def termination_penalty(self, t_s: float) -> float:
        """The penalty charged on the last step of an episode that ends early at
        ``t_s``."""
        return self._env.termination_penalty(float(t_s))

    def bench_raw(self, actions, seed: int = 0) -> float:
        """Seconds per step of the Rust engine alone stepping the rows of ``actions``
        from ``reset(seed=seed)`` with no Python between the steps (an ended run is
        reset with ``seed + k``): the baseline of ``step``'s cost."""
        return self._env.bench_raw(int(seed), np.asarray(actions, dtype=np.float64))


class TrackingVectorEnv(VectorEnv):
    """``num_envs`` runs of ``world`` stepped together: a chunk on the calling thread, the
    others on Rust worker threads (``threads``, default the machine's cores); an ended
    run is reset on the next step (its reward 0)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, world: str = "car_path_3", vehicle: str | None = None,
                 estimator: str = "hinf-kf", plant: str = "rapier",
                 preview_s: Sequence[float] = PREVIEW_S, w_position: float = 1.0,
                 w_heading: float = 1.0, w_effort: float = 0.01, *,
                 fidelity: str | None = None, action_mode: str = "absolute",
                 controller: str = "hinf", residual_scale: float = 0.2,
                 termination_penalty: float | None = None, threads: int | None = None,
                 **overrides: Any):
        self.num_envs = int(num_envs)
        self.scenario, native = _native(world, vehicle, estimator, plant, fidelity,
                                        controller, overrides)
        options = _options(self.scenario, preview_s, w_position, w_heading, w_effort,
                           action_mode, residual_scale, termination_penalty)
        self._pool = _agvlab.EnvPool(native, self.num_envs, *options, threads)
        _built(self, self._pool, action_mode)
        self.threads = self._pool.threads
        self._nu = len(self.scenario.input_names)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (self._pool.obs_len,),
                                                   np.float64)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self._nu,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._any_reset = False
        self._all = np.ones(self.num_envs, dtype=bool)

    def _draw(self) -> int:
        return int(self.np_random.integers(0, 2**63))

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        if seed is None:
            seeds = [self._draw() for _ in range(self.num_envs)]
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
        obs, _, _, _, t_s, _ = self._pool.step(np.zeros((self.num_envs, self._nu)), seeds)
        self._autoreset[:] = False
        self._any_reset = False
        return obs, {"t_s": t_s, "_t_s": self._all, "seed": np.array(seeds, dtype=np.int64),
                     "_seed": self._all}

    def step(self, actions):
        seeds = None
        if self._any_reset:
            seeds = [self._draw() if r else None for r in self._autoreset]
        obs, rew, term, trunc, t_s, ended = self._pool.step(actions, seeds)
        info: dict[str, Any] = {"t_s": t_s, "_t_s": self._all}
        self._any_reset = bool(ended)
        if ended:
            self._autoreset = term | trunc
            outcome = np.full(self.num_envs, None, dtype=object)
            summary = np.full(self.num_envs, None, dtype=object)
            mask = np.zeros(self.num_envs, dtype=bool)
            for i, kind, _message, text in ended:
                outcome[i] = kind
                summary[i] = json.loads(text) if text else None
                mask[i] = True
            info.update(outcome=outcome, _outcome=mask, summary=summary, _summary=mask)
        return obs, rew, term, trunc, info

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
