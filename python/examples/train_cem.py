"""Residual learning with a plain method: the cross-entropy method (CEM) on a linear
policy over the feed-forward, numpy only.

The agent's action is a correction over the reference's feed-forward ``u_d``
(``action_mode="residual_feedforward"``) on car path 3 (the lane change at 15 m/s) on
the reduced-fidelity Rapier plant, with the world's sensors and the H∞ KF's estimate:
``a = clip(K e / s, −1, 1)``, ``e`` the estimated tracking error (the first six
observation entries), ``s`` fixed scales, ``K`` 2 × 6 gains. Each iteration draws
``--population`` gain matrices from a Gaussian, runs each for one episode on the
vector environment (the same seed for all: common random numbers), keeps the best
quarter and refits the Gaussian to them. The feed-forward alone (``K = 0``) is the
baseline the policy must beat; the built-in H∞ is shown for scale.

    python python/examples/train_cem.py [--iterations 12] [--population 32] [--out DIR]

Writes ``learning_curve.csv`` and ``learning_curve.svg`` (episode cost −return per
iteration, log scale) into ``--out`` and prints the held-out evaluation.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import time

import numpy as np

import agvlab.gym as ag

#: Scales of the estimated error [X m, Y m, V_x m/s, V_y m/s, ψ rad, r rad/s].
SCALES = np.array([0.5, 0.5, 1.0, 0.5, 0.1, 0.2])


def features(obs: np.ndarray) -> np.ndarray:
    """The estimated tracking error of each environment, scaled."""
    return obs[:, :6] / SCALES


def episodes(venv, gains: np.ndarray, seed: int) -> np.ndarray:
    """One episode per row of ``gains`` (``(n, 2, 6)``, ``n`` = the vector env's size),
    all from ``seed``: each episode's return (up to its first end)."""
    n = venv.num_envs
    obs, _ = venv.reset(seed=[seed] * n)
    total = np.zeros(n)
    done = np.zeros(n, dtype=bool)
    while not done.all():
        a = np.clip(np.einsum("nij,nj->ni", gains, features(obs)), -1.0, 1.0)
        obs, rew, term, trunc, _ = venv.step(a.astype(np.float32))
        total += np.where(done, 0.0, rew)
        done |= term | trunc
    return total


def evaluate(venv, gains_list, seed: int) -> np.ndarray:
    """Returns of many gain matrices, ``venv.num_envs`` at a time."""
    n = venv.num_envs
    out = []
    for i in range(0, len(gains_list), n):
        batch = np.zeros((n, 2, 6))
        chunk = gains_list[i:i + n]
        batch[:len(chunk)] = chunk
        out.extend(episodes(venv, batch, seed)[:len(chunk)])
    return np.array(out)


def svg_curve(path: str, rows: list[dict], baselines: dict[str, float]) -> None:
    """The learning curve as a small SVG: episode cost (−return) per iteration, log
    scale, with the baselines as dashed lines."""
    w, h, left, right, top, bottom = 640, 400, 70, 170, 30, 50
    series = {"population mean": [r["mean_cost"] for r in rows],
              "elite mean": [r["elite_cost"] for r in rows],
              "best": [r["best_cost"] for r in rows]}
    values = [v for s in series.values() for v in s] + list(baselines.values())
    lo = math.floor(math.log10(max(min(values), 1e-9)))
    hi = math.ceil(math.log10(max(values)))
    xs = len(rows) - 1 or 1

    def px(i):
        return left + (w - left - right) * i / xs

    def py(v):
        return top + (h - top - bottom) * (hi - math.log10(max(v, 10.0 ** lo))) / (hi - lo)

    colors = {"population mean": "#9ecae1", "elite mean": "#3182bd", "best": "#08519c"}
    dashes = {"feed-forward only": "#d62728", "built-in H∞": "#2ca02c"}
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="{(left + w - right) / 2:.0f}" y="18" font-size="14" '
           f'text-anchor="middle">CEM on the residual over u_d (held-out baselines dashed)</text>']
    for e in range(lo, hi + 1):
        y = py(10.0 ** e)
        out.append(f'<line x1="{left}" x2="{w - right}" y1="{y:.1f}" y2="{y:.1f}" '
                   f'stroke="#ddd"/><text x="{left - 8}" y="{y + 4:.1f}" '
                   f'text-anchor="end">1e{e}</text>')
    for i in range(len(rows)):
        out.append(f'<text x="{px(i):.1f}" y="{h - bottom + 18}" text-anchor="middle">{i}</text>')
    out.append(f'<text x="{(left + w - right) / 2:.0f}" y="{h - 12}" '
               f'text-anchor="middle">iteration</text>')
    out.append(f'<text x="16" y="{(top + h - bottom) / 2:.0f}" transform="rotate(-90 16 '
               f'{(top + h - bottom) / 2:.0f})" text-anchor="middle">episode cost (−return)</text>')
    out.append(f'<rect x="{left}" y="{top}" width="{w - left - right}" '
               f'height="{h - top - bottom}" fill="none" stroke="#333"/>')
    legend_y = top + 10
    for name, value in baselines.items():
        y = py(value)
        out.append(f'<line x1="{left}" x2="{w - right}" y1="{y:.1f}" y2="{y:.1f}" '
                   f'stroke="{dashes[name]}" stroke-dasharray="6 4" stroke-width="1.5"/>')
        out.append(f'<line x1="{w - right + 10}" x2="{w - right + 30}" y1="{legend_y}" '
                   f'y2="{legend_y}" stroke="{dashes[name]}" stroke-dasharray="6 4"/>'
                   f'<text x="{w - right + 35}" y="{legend_y + 4}">{name}</text>')
        legend_y += 18
    for name, vals in series.items():
        pts = " ".join(f"{px(i):.1f},{py(v):.1f}" for i, v in enumerate(vals))
        out.append(f'<polyline points="{pts}" fill="none" stroke="{colors[name]}" '
                   f'stroke-width="2"/>')
        out.append(f'<line x1="{w - right + 10}" x2="{w - right + 30}" y1="{legend_y}" '
                   f'y2="{legend_y}" stroke="{colors[name]}" stroke-width="2"/>'
                   f'<text x="{w - right + 35}" y="{legend_y + 4}">{name}</text>')
        legend_y += 18
    out.append("</svg>")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=12)
    p.add_argument("--population", type=int, default=32)
    p.add_argument("--elite", type=float, default=0.25, help="fraction kept")
    p.add_argument("--envs", type=int, default=8, help="episodes run side by side")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--world", default="car_path_3")
    p.add_argument("--fidelity", default="reduced")
    p.add_argument("--out", default="out/train_cem")
    a = p.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    rng = np.random.default_rng(a.seed)
    venv = ag.TrackingVectorEnv(a.envs, a.world, fidelity=a.fidelity,
                                action_mode="residual_feedforward")
    mean, std = np.zeros((2, 6)), np.full((2, 6), 0.3)
    n_elite = max(2, int(round(a.elite * a.population)))
    rows = []
    t0 = time.perf_counter()
    for it in range(a.iterations):
        draws = mean + std * rng.standard_normal((a.population, 2, 6))
        returns = evaluate(venv, list(draws), seed=1000 + it)
        elite = draws[np.argsort(returns)[-n_elite:]]
        mean = elite.mean(axis=0)
        std = elite.std(axis=0) + 0.02  # a little noise keeps the search open
        cost = -returns
        rows.append({"iteration": it, "mean_cost": float(np.mean(cost)),
                     "elite_cost": float(np.mean(np.sort(cost)[:n_elite])),
                     "best_cost": float(np.min(cost)),
                     "early_ends": int(np.sum(cost > venv.worst_episode_cost))})
        print(f"iteration {it:2d}: cost best {rows[-1]['best_cost']:.4g}, elite mean "
              f"{rows[-1]['elite_cost']:.4g}, population mean {rows[-1]['mean_cost']:.4g} "
              f"({rows[-1]['early_ends']} ended early)")
    train_s = time.perf_counter() - t0
    venv.close()

    # Held out: seeds never trained on; the learned mean gains, the feed-forward alone,
    # and the built-in H∞ (a zero residual over it) for scale.
    held_out = [7001, 7002, 7003, 7004]
    single = ag.TrackingEnv(a.world, fidelity=a.fidelity, action_mode="residual_feedforward")
    hinf = ag.TrackingEnv(a.world, fidelity=a.fidelity, action_mode="residual_controller")

    def run(env, gains, seed):
        obs, _ = env.reset(seed=seed)
        total = 0.0
        while True:
            act = np.clip(gains @ (obs[:6] / SCALES), -1.0, 1.0)
            obs, r, term, trunc, info = env.step(act.astype(np.float32))
            total += r
            if term or trunc:
                return total, info

    result = {}
    for name, env, gains in (("learned", single, mean), ("feed-forward only", single,
                                                          np.zeros((2, 6))),
                             ("built-in H∞", hinf, np.zeros((2, 6)))):
        outs = [run(env, gains, s) for s in held_out]
        rmse = [math.hypot(i["summary"]["rmse"]["x_m"], i["summary"]["rmse"]["y_m"])
                for _, i in outs]
        result[name] = {"cost": float(-np.mean([r for r, _ in outs])),
                        "position_rmse_m": float(np.mean(rmse)),
                        "outcomes": sorted({i["outcome"] for _, i in outs})}
        print(f"held out, {name:18s}: cost {result[name]['cost']:.4g}, position RMSE "
              f"{result[name]['position_rmse_m']:.4f} m, {result[name]['outcomes']}")
    with open(os.path.join(a.out, "learning_curve.csv"), "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    svg_curve(os.path.join(a.out, "learning_curve.svg"), rows,
              {"feed-forward only": result["feed-forward only"]["cost"],
               "built-in H∞": result["built-in H∞"]["cost"]})
    print(f"trained in {train_s:.1f} s ({a.iterations * a.population} episodes); "
          f"gains K = {np.array2string(mean, precision=3)}; outputs in {a.out}")
    result["train_s"] = train_s
    result["gains"] = mean.tolist()
    return result


if __name__ == "__main__":
    main()
