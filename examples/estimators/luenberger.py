#!/usr/bin/env python3
"""An estimator for agvlab in Python (standard library only): `--estimator exec:...`.

    agvlab run car_path_3 --estimator exec:"python3 examples/estimators/luenberger.py"

A Luenberger observer for the car, state [X, Y, V_x, V_y, psi, r]: predict with the
linear single-track model (the vehicle file's mass, yaw inertia, axle distances and
cornering stiffnesses; the applied torque and steering), correct with constant gains
(on the heading also the yaw rate, for worlds without a yaw-rate sensor); X, Y are
dead-reckoned, pulled by GNSS where a world has it. It speaks agvlab's JSON-lines
protocol (README, "Bring your own controller"): read the hello, answer ready, then
answer every step's predict-and-correct with x_hat.
"""
import json
import math
import sys


def send(obj):
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def main():
    hello = json.loads(sys.stdin.readline())
    if hello["vehicle_kind"] != "car":
        print("luenberger.py: the car only", file=sys.stderr)
        return 1
    v = hello["vehicle"]
    m, iz = v["chassis"]["mass_kg"], v["chassis"]["iz_kgm2"]
    lf, lr = v["chassis"]["lf_m"], v["chassis"]["lr_m"]
    cf = v["tires"]["front_cornering_stiffness_n_per_rad"]
    cr = v["tires"]["rear_cornering_stiffness_n_per_rad"]
    rw = v["wheels"]["radius_m"]
    dt_control = 1.0 / hello["control_hz"]
    x = [0.0] * 6
    send({"type": "ready", "name": "luenberger.py"})
    for line in sys.stdin:
        msg = json.loads(line)
        if msg.get("type") == "end":
            break
        if "x0" in msg:
            x = list(msg["x0"])  # the first step: the true initial state
        p = msg.get("predict")
        if p is not None:
            dt, (torque, steer) = p["dt_s"], p["u"]
            vx, vy, psi, r = x[2], x[3], x[4], x[5]
            g = max(vx, 1.0)
            s, c = math.sin(psi), math.cos(psi)
            x[0] += (vx * c - vy * s) * dt
            x[1] += (vx * s + vy * c) * dt
            x[2] += (torque / (m * rw) + r * vy) * dt
            x[3] += (-(cf + cr) / (m * g) * vy + ((lr * cr - lf * cf) / (m * g) - g) * r
                     + cf / m * steer) * dt
            x[4] += r * dt
            x[5] += ((lr * cr - lf * cf) / (iz * g) * vy
                     - (lf * lf * cf + lr * lr * cr) / (iz * g) * r + lf * cf / iz * steer) * dt
        for meas in msg["measurements"]:
            y, kind = meas["y"], meas["kind"]
            if kind == "velocity":
                x[2] += 0.2 * (y[0] - x[2])
                x[3] += 0.2 * (y[1] - x[3])
            elif kind == "heading":
                innovation = wrap(y[0] - x[4])
                x[4] += 0.2 * innovation
                x[5] += 0.5 * innovation
            elif kind == "yaw_rate":
                x[5] += 0.2 * (y[0] - x[5])
            elif kind == "gnss":
                x[0] += 0.1 * (y[0] - x[0])
                x[1] += 0.1 * (y[1] - x[1])
        send({"x_hat": x})
    return 0


if __name__ == "__main__":
    sys.exit(main())
