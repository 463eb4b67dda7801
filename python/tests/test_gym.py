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


def run_to_end(env, seed, action):
    env.reset(seed=seed)
    total = 0.0
    while True:
        obs, r, term, trunc, info = env.step(action)
        total += r
        if term or trunc:
            return total, term, info


def test_the_reduced_plant_is_an_option():
    env = ag.TrackingEnv("car_path_3", fidelity="reduced", action_mode="residual_controller",
                         world__world__duration_s=1.0)
    _, term, info = run_to_end(env, 1, np.zeros(2, dtype=np.float32))
    assert not term and info["summary"]["plant"] == "rapier-reduced"
    with pytest.raises(ValueError, match="fidelity"):
        ag.TrackingEnv("car_path_3", fidelity="coarse")


def test_a_zero_residual_over_hinf_is_the_hinf_run():
    import agvlab
    scenario = agvlab.load("car_path_3", world__world__duration_s=3.0)
    ref = agvlab.run(scenario, controller="hinf", seed=5).summary
    env = ag.TrackingEnv("car_path_3", action_mode="residual_controller", controller="hinf",
                         world__world__duration_s=3.0)
    _, term, info = run_to_end(env, 5, np.zeros(2, dtype=np.float32))
    assert not term
    assert info["summary"]["controller"] == "residual:hinf"
    assert info["summary"]["rmse"] == ref["rmse"]


def test_a_zero_residual_over_the_feedforward_is_the_feedforward():
    import agvlab
    scenario = agvlab.load("car_path_3", world__world__duration_s=1.0)
    _, _, u_d = scenario.reference()
    residual = ag.TrackingEnv("car_path_3", action_mode="residual_feedforward",
                              world__world__duration_s=1.0)
    absolute = ag.TrackingEnv("car_path_3", world__world__duration_s=1.0)
    mid = 0.5 * (absolute.input_lower + absolute.input_upper)
    half = 0.5 * (absolute.input_upper - absolute.input_lower)
    residual.reset(seed=2)
    absolute.reset(seed=2)
    for k in range(len(u_d)):
        o1, _, t1, d1, _ = residual.step(np.zeros(2))
        o2, _, t2, d2, _ = absolute.step((u_d[k] - mid) / half)
        np.testing.assert_allclose(o1, o2, rtol=0, atol=1e-9)
        if t1 or d1:
            assert (t1, d1) == (t2, d2)
            break


def test_an_early_end_never_scores_above_a_finished_episode():
    env = ag.TrackingEnv("car_path_3", fidelity="reduced")
    # The documented bound: (w_position 25² + w_heading π² + w_effort n_inputs) × 20 s,
    # and the penalty c_max (2T − t) from twice it at the start to it at the end.
    bound = (625.0 + np.pi ** 2 + 0.01 * 2) * 20.0
    assert env.worst_episode_cost == pytest.approx(bound, rel=1e-12)
    assert env.termination_penalty(0.0) == pytest.approx(2 * bound, rel=1e-12)
    assert env.termination_penalty(15.0) == pytest.approx(1.25 * bound, rel=1e-12)
    early, term, info = run_to_end(env, 1, np.array([0.0, 1.0], dtype=np.float32))
    assert term and info["outcome"] in ("diverged", "stuck")
    assert early <= -bound
    hinf = ag.TrackingEnv("car_path_3", fidelity="reduced", action_mode="residual_controller")
    finished, term, info = run_to_end(hinf, 1, np.zeros(2, dtype=np.float32))
    assert not term and finished > -bound > early
    # A penalty of one's own.
    mild = ag.TrackingEnv("car_path_3", fidelity="reduced", termination_penalty=10.0)
    assert mild.termination_penalty(3.0) == 10.0
    with pytest.raises(ValueError, match="action_mode"):
        ag.TrackingEnv("car_path_3", action_mode="delta")


def test_the_vector_env_declares_its_autoreset_and_threads():
    from gymnasium.vector import AutoresetMode
    venv = ag.TrackingVectorEnv(3, "car_path_3", fidelity="reduced", threads=2,
                                world__world__duration_s=0.2)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.threads == 2
    venv.reset(seed=0)
    for _ in range(25):
        obs, rew, term, trunc, info = venv.step(np.zeros((3, 2), dtype=np.float32))
    venv.close()


def test_the_cem_example_learns_a_residual_that_beats_the_feedforward(tmp_path):
    import importlib.util
    import pathlib
    path = pathlib.Path(__file__).resolve().parents[1] / "examples" / "train_cem.py"
    spec = importlib.util.spec_from_file_location("train_cem", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    result = example.main(["--iterations", "4", "--population", "16", "--out", str(tmp_path)])
    learned, ff = result["learned"], result["feed-forward only"]
    assert learned["outcomes"] == ["completed"] and ff["outcomes"] == ["completed"]
    # Held-out seeds: orders of magnitude below the feed-forward alone.
    assert learned["cost"] < 0.01 * ff["cost"]
    assert learned["position_rmse_m"] < 0.1 * ff["position_rmse_m"]
    assert (tmp_path / "learning_curve.csv").is_file()
    assert (tmp_path / "learning_curve.svg").read_text().startswith("<svg")


def test_an_environment_steps_from_another_thread_as_from_its_own():
    import threading
    actions = np.random.default_rng(3).uniform(-0.05, 0.05, size=(30, 2)).astype(np.float32)
    here = rollout(ag.TrackingEnv("car_path_3", world__world__duration_s=1.0), 4, actions)
    env = ag.TrackingEnv("car_path_3", world__world__duration_s=1.0)
    out = {}
    t = threading.Thread(target=lambda: out.setdefault("r", rollout(env, 4, actions)))
    t.start()
    t.join()
    np.testing.assert_array_equal(out["r"], here)
