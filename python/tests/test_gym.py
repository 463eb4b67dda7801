"""The Gymnasium environments: the checker, reproducible resets, termination and
truncation, errors naming a bad action, and the vector environment equal to the single
ones run by hand (its threads change nothing)."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import agvlab.gym as ag  # noqa: E402


@pytest.mark.parametrize("env_id", ["agvlab/CarTracking-v0", "agvlab/Ws4Tracking-v0",
                                    "agvlab/TruckTracking-v0"])
def test_registered_environments_pass_the_checker(env_id):
    env = gymnasium.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    env.close()


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(np.append(obs, r))
        if term or trunc:
            break
    return np.concatenate(out)


def test_reset_with_a_seed_reproduces_the_episode():
    env = ag.TrackingEnv("car_path_3", world__world__duration_s=2.0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.05, 0.05, size=(50, 2)).astype(np.float32)
    a, b = rollout(env, 7, actions), rollout(env, 7, actions)
    np.testing.assert_array_equal(a, b)
    c = rollout(env, 8, actions)  # another seed: other sensor noise
    assert not np.array_equal(a, c)


def test_observation_layout_and_reward():
    env = ag.TrackingEnv("car_path_3")
    obs, info = env.reset(seed=3)
    n = len(env.state_names)
    assert obs.shape == (5 * n,)
    e_hat, x_hat = obs[:n], obs[n:2 * n]
    # The estimated error starts at the world's initial offset (Y 0.1 m).
    assert e_hat[1] == pytest.approx(0.1, abs=0.01)
    assert x_hat[2] == pytest.approx(15.0, abs=0.5)
    # The preview of a lane change running along X at 15 m/s: X ahead by V·t.
    assert obs[2 * n] == pytest.approx(7.5, rel=0.02)
    obs, r, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
    assert r < 0 and not term and not trunc
    # The reward is the documented cost: −dt (e_X² + e_Y² + e_ψ² + 0.01‖a‖²) ≈ −dt·0.01.
    assert r == pytest.approx(-0.01 * (0.1 ** 2), rel=0.3)


def test_failures_terminate_and_the_duration_truncates():
    env = ag.TrackingEnv("car_path_3")
    env.reset(seed=1)
    full_left = np.array([0.0, 1.0], dtype=np.float32)
    for _ in range(5000):
        obs, r, term, trunc, info = env.step(full_left)
        if term or trunc:
            break
    assert term and not trunc
    assert info["outcome"] in ("diverged", "stuck")
    assert info["summary"]["outcome"]["kind"] == info["outcome"]
    with pytest.raises(RuntimeError):
        env.step(full_left)
    short = ag.TrackingEnv("car_path_3", world__world__duration_s=1.0)
    short.reset(seed=1)
    steps = 0
    while True:
        steps += 1
        _, _, term, trunc, info = short.step(np.zeros(2, dtype=np.float32))
        if term or trunc:
            break
    assert trunc and not term and steps == 101  # 1 s at 100 Hz: instants 0 … 100
    assert info["outcome"] == "completed"
    assert info["summary"]["sim_s"] == pytest.approx(1.0)


def test_bad_actions_are_errors_naming_them():
    env = ag.TrackingEnv("car_path_3")
    env.reset(seed=1)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"action\[1\] = nan"):
        env.step(np.array([0.0, np.nan]))
    with pytest.raises(agvlab_error()):
        ag.TrackingEnv("car_path_3", world__reference__speed_mps=-1.0)


def agvlab_error():
    import agvlab
    return agvlab.ScenarioError


def test_the_vector_env_is_the_single_envs_on_threads():
    n = 3
    venv = gymnasium.make_vec("agvlab/CarTracking-v0", num_envs=n,
                              vectorization_mode="vector_entry_point",
                              world__world__duration_s=0.5)
    singles = [ag.TrackingEnv("car_path_3", world__world__duration_s=0.5) for _ in range(n)]
    obs, info = venv.reset(seed=10)
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=10 + i)
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(1)
    ended_once = False
    for step in range(60):
        a = rng.uniform(-0.1, 0.1, size=(n, 2)).astype(np.float32)
        obs, rew, term, trunc, info = venv.step(a)
        for i, e in enumerate(singles):
            o, r, t1, t2, _ = e.step(a[i])
            np.testing.assert_array_equal(obs[i], o)
            assert rew[i] == r and term[i] == t1 and trunc[i] == t2
        if trunc.any():
            ended_once = True
            assert (info["outcome"][trunc] == "completed").all()
            break
    assert ended_once  # 0.5 s: 51 steps
    # Next step: autoreset (reward 0, not ended), then running again.
    obs, rew, term, trunc, info = venv.step(np.zeros((n, 2), dtype=np.float32))
    assert (rew == 0).all() and not term.any() and not trunc.any()
    venv.close()
