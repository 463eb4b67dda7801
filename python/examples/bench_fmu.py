"""What the FMU costs a Python master: the car's 20 s lane change (car_path_3) stepped
through FMPy's FMU2Slave by hand (setReal of the two inputs, fmi2DoStep of 10 ms,
getReal of the six truth outputs per step), FMPy's simulate_fmu of the same run, and
`agvlab run` of it (its H-infinity controller and filter inside), medians of repeats.

    python python/examples/bench_fmu.py [REPEATS]     # default 7; run from the checkout

Needs `agvlab` on PATH or AGVLAB_BIN, the FMU library built (cargo build --release -p
agvlab-fmu) and fmpy. The raw Rust cost of one doStep is in `cargo bench --bench core
-- fmu` (docs/src/fmu.md has both).
"""

from __future__ import annotations

import csv
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import fmpy
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parents[2]
H = 0.01


def agvlab_bin() -> str:
    return os.environ.get("AGVLAB_BIN") or shutil.which("agvlab") or str(
        ROOT / "target" / "release" / "agvlab")


def main(repeats: int = 7) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="agvlab-bench-fmu-"))
    fmu = tmp / "car.fmu"
    subprocess.run([agvlab_bin(), "fmu", "car", "--world", "car_path_3", "--out", str(fmu)],
                   cwd=ROOT, check=True, capture_output=True)
    run_walls = []
    for i in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([agvlab_bin(), "run", "car_path_3", "--out", str(tmp / f"run{i}")],
                       cwd=ROOT, check=True, capture_output=True)
        run_walls.append(time.perf_counter() - t0)
    with open(tmp / "run0" / "series.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    inputs = ["u_torque_nm", "u_steer_rad"]
    truth = [c for c in rows[0] if c.startswith("truth_")]
    u = np.array([[float(r[c]) for c in inputs] for r in rows])
    n = len(rows) - 1

    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = fmpy.extract(str(fmu))
    vin = [vr[c] for c in inputs]
    vout = [vr[c] for c in truth]
    loop_walls = []
    for _ in range(repeats):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="agvlab",
                      instanceName="bench")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        t0 = time.perf_counter()
        for k in range(n):
            s.setReal(vin, list(u[k]))
            s.doStep(k * H, H)
            s.getReal(vout)
        loop_walls.append(time.perf_counter() - t0)
        s.terminate()
        s.freeInstance()

    t = np.arange(n + 1) * H
    recs = [(t[0], *u[0])]
    for k in range(1, n):
        recs += [(t[k], *u[k - 1]), (t[k], *u[k])]
    recs.append((t[n], *u[n - 1]))
    signal = np.array(recs, dtype=[("time", float)] + [(c, float) for c in inputs])
    sim_walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fmpy.simulate_fmu(str(fmu), stop_time=n * H, output_interval=H, input=signal,
                          output=truth)
        sim_walls.append(time.perf_counter() - t0)

    med = statistics.median
    loop = med(loop_walls)
    print(f"car_path_3, 20 s ({n} communication steps of 10 ms), medians of {repeats}:")
    print(f"  FMU2Slave loop (setReal + doStep + getReal): {loop * 1e3:.1f} ms, "
          f"{loop / n * 1e6:.1f} us per step")
    print(f"  fmpy.simulate_fmu (input table, all truth outputs recorded): "
          f"{med(sim_walls) * 1e3:.1f} ms")
    print(f"  agvlab run (the process, H-inf + H-inf KF inside): {med(run_walls) * 1e3:.1f} ms")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
