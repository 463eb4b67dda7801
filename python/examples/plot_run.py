"""Notebook-style: run the python-control LQR and the built-in H-infinity controller
on a car world and plot them with matplotlib (paths, lateral error, steering).

    python python/examples/plot_run.py [WORLD] [OUT.png]     # car_path_3, lqr_vs_hinf.png
"""

# %% Imports and runs
from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")  # files, no window
import matplotlib.pyplot as plt

import agvlab
from lqr_python_control import PythonControlLqr

world = sys.argv[1] if len(sys.argv) > 1 else "car_path_3"
png = sys.argv[2] if len(sys.argv) > 2 else "lqr_vs_hinf.png"
scenario = agvlab.load(world)
runs = {
    "python-control LQR": agvlab.run(scenario, controller=PythonControlLqr(scenario)),
    "H∞ (built-in)": agvlab.run(scenario),
}

# %% Figure: path, lateral error and steering against time
fig, (ax_path, ax_err, ax_steer) = plt.subplots(3, 1, figsize=(8, 9), constrained_layout=True)
first = next(iter(runs.values())).series
ax_path.plot(first["ref_x_m"], first["ref_y_m"], "k--", lw=1, label="reference")
for label, r in runs.items():
    s = r.series
    ax_path.plot(s["truth_x_m"], s["truth_y_m"], lw=1.2, label=label)
    ax_err.plot(s["t_s"], 1e3 * (s["truth_y_m"] - s["ref_y_m"]), lw=1, label=label)
    ax_steer.plot(s["t_s"], s["u_steer_rad"], lw=1, label=label)
ax_path.set(xlabel="X (m)", ylabel="Y (m)", title=f"{world} on the Rapier plant")
ax_err.set(xlabel="t (s)", ylabel="Y − Y_d (mm)")
ax_steer.set(xlabel="t (s)", ylabel="steering δ (rad)")
for ax in (ax_path, ax_err, ax_steer):
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
fig.savefig(png, dpi=110)
for label, r in runs.items():
    e = r.summary["rmse"]
    print(f"{label}: RMSE X {1e3 * e['x_m']:.1f} mm, Y {1e3 * e['y_m']:.1f} mm")
print(f"wrote {png}")
