"""An LQR designed with python-control on agvlab's linearization, tracking a shipped
car world on the Rapier truth plant (with the shipped H-infinity Kalman filter), beside
the built-in H-infinity controller on the same world.

    python python/examples/lqr_python_control.py [WORLD]      # default car_path_3

The design: agvlab.linearize gives A, B of the car's design model at the reference's
first sample (straight ahead at the world's speed); control.lqr gives K for the
vehicle file's weights Q, R; the controller is u = u_d - K (x_hat - x_d) with the
heading error wrapped. One fixed gain: fine for the lane change and the slalom, where
the heading stays small (X and Y errors are in the world frame).
"""

from __future__ import annotations

import math
import sys

import control
import numpy as np

import agvlab


class PythonControlLqr:
    """u = u_d - K (x_hat - x_d), K from control.lqr."""

    name = "python-control-lqr"
    diagnostic_names = ["lateral_error_m"]

    def __init__(self, scenario: agvlab.Scenario):
        a, b = agvlab.linearize(scenario)
        q = np.diag([400.0, 400.0, 25.0, 4.0, 1000.0, 25.0])  # vehicles/car.toml, fixed weights
        r = np.diag([1e-6, 100.0])
        self.k, _, _ = control.lqr(a, b, q, r)
        self.heading = scenario.state_names.index("psi_rad")

    def step(self, t, x_hat, x_d, u_d):
        e = x_hat - x_d
        e[self.heading] = math.remainder(e[self.heading], 2.0 * math.pi)
        u = u_d - self.k @ e
        return u, {"lateral_error_m": float(e[1])}


def main(world: str = "car_path_3") -> dict:
    scenario = agvlab.load(world)
    ours = agvlab.run(scenario, controller=PythonControlLqr(scenario))
    hinf = agvlab.run(scenario)
    rows = {}
    for label, r in (("python-control LQR", ours), ("H-inf (built-in)", hinf)):
        e = r.summary["rmse"]
        rows[label] = (r.outcome, e["x_m"], e["y_m"])
        print(f"{label:20s} {r.outcome:10s} RMSE X {1e3 * e['x_m']:6.1f} mm  "
              f"Y {1e3 * e['y_m']:6.1f} mm")
    return rows


if __name__ == "__main__":
    main(*sys.argv[1:])
