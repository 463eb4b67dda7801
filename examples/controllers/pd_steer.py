#!/usr/bin/env python3
"""A controller for agvlab in Python (standard library only): `--controller exec:...`.

    agvlab run car_path_3 --controller exec:"python3 examples/controllers/pd_steer.py"

It speaks agvlab's JSON-lines protocol on stdin/stdout (README, "Bring your own
controller"): read the hello, answer ready, then answer every step with the command.
The law: on the reference's feed-forward, a steering correction that gives the lateral
error e_y of a kinematic single-track model the closed loop  ë + 1.6 ė + e = 0
(delta = -(L/V^2) (e_y + 1.6 V e_psi)), and a longitudinal PD on the speed and the
along-track error. Car and 4WS (front steer; the 4WS rear steer keeps its feed-forward).
Diagnostics: the lateral and along-track errors.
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
    kind = hello["vehicle_kind"]
    if kind not in ("car", "ws4"):
        print(f"pd_steer.py: a {kind} is not a car or a 4WS vehicle", file=sys.stderr)
        return 1
    chassis = hello["vehicle"]["chassis"]
    wheelbase = chassis["lf_m"] + chassis["lr_m"]
    mass = chassis["mass_kg"]
    radius = hello["vehicle"]["wheels"]["radius_m"]
    send({"type": "ready", "name": "pd-steer.py",
          "diagnostics": ["lateral_error_m", "along_error_m"]})
    for line in sys.stdin:
        msg = json.loads(line)
        if msg.get("type") == "end":
            break
        x, xd, ud = msg["x_hat"], msg["x_d"], msg["u_d"]
        s, c = math.sin(xd[4]), math.cos(xd[4])
        dx, dy = x[0] - xd[0], x[1] - xd[1]
        e_y = -s * dx + c * dy
        e_x = c * dx + s * dy
        e_psi = wrap(x[4] - xd[4])
        v = max(x[2], 1.0)
        steer = ud[1] - wheelbase / (v * v) * (e_y + 1.6 * v * e_psi)
        accel = 1.0 * (xd[2] - x[2]) - 0.4 * e_x
        u = list(ud)
        u[1] = steer
        # Car: drive torque (accel * m * R); 4WS: traction force per axle (accel * m / 2).
        u[0] = ud[0] + (mass * radius * accel if kind == "car" else 0.5 * mass * accel)
        send({"u": u, "diagnostics": [e_y, e_x]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
