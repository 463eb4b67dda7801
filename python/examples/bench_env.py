"""Environment steps per second on the Rapier plant (car path 3, H-infinity KF): one
TrackingEnv, and TrackingVectorEnv with N runs on N Rust threads (medians of repeats,
small random actions; ended runs reset on the next step).

    python python/examples/bench_env.py [STEPS] [REPEATS]
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

import agvlab.gym as ag


def rate_single(steps: int) -> float:
    env = ag.TrackingEnv("car_path_3")
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    t = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(rng.uniform(-0.05, 0.05, 2).astype(np.float32))
        if term or trunc:
            env.reset()
    rate = steps / (time.perf_counter() - t)
    env.close()
    return rate


def rate_vector(n: int, steps: int) -> float:
    venv = ag.TrackingVectorEnv(n, "car_path_3")
    rng = np.random.default_rng(0)
    venv.reset(seed=0)
    t = time.perf_counter()
    for _ in range(steps):
        venv.step(rng.uniform(-0.05, 0.05, (n, 2)).astype(np.float32))
    rate = n * steps / (time.perf_counter() - t)
    venv.close()
    return rate


def main(steps: int = 2000, repeats: int = 3) -> dict:
    figures = {"1 env": statistics.median(rate_single(steps) for _ in range(repeats))}
    for n in (1, 2, 4):
        figures[f"vector {n}"] = statistics.median(rate_vector(n, steps // n)
                                                   for _ in range(repeats))
    for k, v in figures.items():
        print(f"{k:10s} {v:8.0f} env steps/s")
    return figures


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
