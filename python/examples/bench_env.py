"""Environment steps per second on the Rapier plant (car path 3, H-infinity KF), for
the multibody and the reduced plant: the Rust engine alone (``bench_raw``: the same
steps with no Python between them), one ``TrackingEnv`` stepped directly and through
``gymnasium.make`` (its wrappers), and ``TrackingVectorEnv`` on 1 and 2 threads.
Medians of repeats; small random actions; ended runs reset.

    python python/examples/bench_env.py [STEPS] [REPEATS]

The Python layer's cost per step is the median over paired repeats of the time per
``TrackingEnv.step`` minus the raw engine's per step on the same actions from the same
seed (the same trajectory).
"""

from __future__ import annotations

import statistics
import sys
import time

import gymnasium
import numpy as np

import agvlab.gym as ag


def actions(n: int, shape) -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.uniform(-0.05, 0.05, (n, *shape)).astype(np.float32)


def rate_single(env, steps: int, seed: int = 0) -> float:
    """Steps per second of ``env`` (one run; an ended run is reset with ``seed + k``,
    as ``bench_raw`` does)."""
    a = actions(steps, (2,))
    t = time.perf_counter()
    env.reset(seed=seed)
    for k in range(steps):
        _, _, term, trunc, _ = env.step(a[k])
        if term or trunc:
            env.reset(seed=seed + k)
    return steps / (time.perf_counter() - t)


def rate_vector(fidelity: str, n: int, threads: int, steps: int) -> float:
    venv = ag.TrackingVectorEnv(n, "car_path_3", fidelity=fidelity, threads=threads)
    a = actions(steps, (n, 2))
    venv.reset(seed=0)
    t = time.perf_counter()
    for k in range(steps):
        venv.step(a[k])
    rate = n * steps / (time.perf_counter() - t)
    venv.close()
    return rate


def main(steps: int = 4000, repeats: int = 5) -> dict:
    figures = {}
    for fidelity in ("multibody", "reduced"):
        env = ag.TrackingEnv("car_path_3", fidelity=fidelity)
        made = gymnasium.make("agvlab/CarTracking-v0", fidelity=fidelity)
        med = statistics.median
        # The same actions from the same seed: the same trajectory, Python or not.
        a = actions(steps, (2,)).astype(np.float64)
        pairs = [(env.bench_raw(a, seed=0), 1.0 / rate_single(env, steps)) for _ in range(repeats)]
        raw = med(p[0] for p in pairs)
        overhead = med(p[1] - p[0] for p in pairs)
        direct = med(1.0 / p[1] for p in pairs)
        wrapped = med(rate_single(made, steps) for _ in range(repeats))
        v1 = med(rate_vector(fidelity, 2, 1, steps // 2) for _ in range(repeats))
        v2 = med(rate_vector(fidelity, 2, 2, steps // 2) for _ in range(repeats))
        v8 = med(rate_vector(fidelity, 8, 2, steps // 8) for _ in range(repeats))
        figures[fidelity] = {
            "raw_steps_per_s": 1.0 / raw,
            "env_steps_per_s": direct,
            "python_us_per_step": 1e6 * overhead,
            "gym_make_steps_per_s": wrapped,
            "vector_2_envs_1_thread": v1,
            "vector_2_envs_2_threads": v2,
            "vector_speedup_vs_single_env": v2 / direct,
            "vector_8_envs_2_threads": v8,
            "vector_8_speedup_vs_single_env": v8 / direct,
        }
        env.close()
        made.close()
    for fidelity, f in figures.items():
        print(f"{fidelity}:")
        for k, v in f.items():
            print(f"  {k:30s} {v:10.2f}")
    return figures


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
