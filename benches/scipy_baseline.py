#!/usr/bin/env python3
"""Same-machine baseline: SciPy's solve_continuous_are on agvlab's benchmark problems.

The H-infinity equation  A'P + PA + Q - P (2 B R^-1 B' - rho^-2 L L') P = 0  is SciPy's
A'X + XA - X B_e R_e^-1 B_e' X + Q = 0  with  B_e = [B L],  R_e = diag(R/2, -rho^2 I)
(an indefinite but nonsingular R_e, which its extended-pencil QZ method accepts).
Prints the median solve time over 2001 calls, the ratio to agvlab's cold median
measured by the example in the same session, and the relative difference of the two P.

    cargo run --release --example export_care > /tmp/care.json
    python3 benches/scipy_baseline.py /tmp/care.json
"""
import json
import sys
import time

import numpy as np
from scipy.linalg import solve_continuous_are


def main(path):
    cases = json.load(open(path))
    print("| problem | SciPy median | agvlab cold median | SciPy / agvlab | rel. diff of P |")
    print("|---|---|---|---|---|")
    for c in cases:
        a, b, q, r, l, p = (np.array(c[k], dtype=float) for k in ("a", "b", "q", "r", "l", "p"))
        rho = c["rho"]
        be = np.hstack([b, l])
        re = np.block([[r / 2.0, np.zeros((r.shape[0], l.shape[1]))],
                       [np.zeros((l.shape[1], r.shape[0])), -rho**2 * np.eye(l.shape[1])]])
        x = solve_continuous_are(a, be, q, re)
        times = []
        for _ in range(2001):
            t0 = time.perf_counter()
            solve_continuous_are(a, be, q, re)
            times.append(time.perf_counter() - t0)
        med = float(np.median(times))
        ours = c["agvlab_cold_median_s"]
        diff = np.linalg.norm(x - p) / np.linalg.norm(p)
        print(f"| {c['name']} | {med*1e6:.1f} us | {ours*1e6:.1f} us | {med/ours:.1f} | {diff:.1e} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "/tmp/care.json")
