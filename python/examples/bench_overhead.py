"""The cost of a Python controller in the Rust loop, measured two ways (medians of
repeats, in one process):

1. per call: `controller.step` called from Rust N times with a car-sized state (the GIL
   taken for each call, numpy arrays in, a list out: what the loop does), for a trivial
   controller that returns the feed-forward;
2. per run: the 20 s car run on the Rapier plant with that trivial controller against
   the built-in H-infinity controller, and the H-infinity step's own cost from
   timing.json (linearize + Riccati + gain), so that the loop's overhead per step is
   (wall_python - (wall_hinf - hinf_steps)) / steps.

    python python/examples/bench_overhead.py [REPEATS]
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import agvlab
from agvlab import _agvlab


class FeedForward:
    """The trivial controller: u = u_d."""

    def step(self, t, x_hat, x_d, u_d):
        return u_d


def main(repeats: int = 5) -> dict:
    per_call = [_agvlab.bench_controller_calls(FeedForward(), 20000) for _ in range(repeats)]
    scenario = agvlab.load("car_path_3")
    steps = int(round(scenario.duration_s * scenario.control_hz)) + 1
    walls_py, walls_hinf, hinf_steps = [], [], []
    for _ in range(repeats):
        t = time.perf_counter()
        r = agvlab.run(scenario, controller=FeedForward(), estimator="truth")
        walls_py.append(time.perf_counter() - t)
        assert r.summary["controller"] == "FeedForward", r.summary["controller"]
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            agvlab.run(scenario, estimator="truth", out=d)
            walls_hinf.append(time.perf_counter() - t)
            timing = json.loads((Path(d) / "timing.json").read_text())
            hinf_steps.append(timing["riccati_solve_total_s"])
    med = statistics.median
    loop_hinf_free = med(walls_hinf) - med(hinf_steps)
    figures = {
        "per_call_us": 1e6 * med(per_call),
        "per_call_us_min": 1e6 * min(per_call),
        "run_python_s": med(walls_py),
        "run_hinf_s": med(walls_hinf),
        "hinf_steps_s": med(hinf_steps),
        "overhead_per_step_us": 1e6 * (med(walls_py) - loop_hinf_free) / steps,
        "steps": steps,
    }
    print(f"per call (Rust -> Python step -> Rust), median of {repeats}: "
          f"{figures['per_call_us']:.2f} us (min {figures['per_call_us_min']:.2f})")
    print(f"20 s car run on Rapier, perfect feedback: trivial Python controller "
          f"{figures['run_python_s']:.3f} s, built-in H-inf {figures['run_hinf_s']:.3f} s "
          f"(its steps {figures['hinf_steps_s']:.3f} s); loop overhead of the Python "
          f"controller {figures['overhead_per_step_us']:.1f} us per step over {steps} steps")
    return figures


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
