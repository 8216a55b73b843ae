"""A GTC controller in a fixed-rate 1 kHz loop (mirrors examples/cpp/tracking_loop.cpp).

    python examples/tracking_loop.py [--seconds T] [--no-sleep]

The "robot" is the rigid-body model itself (semi-implicit Euler at 10 kHz); on
a real arm, replace plant_step() by the robot's interface.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import gtc


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--no-sleep", action="store_true")
    args = parser.parse_args(argv)

    # setup: the model (Panda, fingers locked) and the controller
    robot = gtc.Robot.example("panda")
    n = robot.nv
    H = np.full(n, 10.0)  # [Nms/rad]
    ctrl = gtc.GTC(robot, K=100 * H, Omega=20.0, H=H)  # K_eff = K + H Omega = 1200 Nm/rad
    print(f"{robot.name}: {n} joints, certificate {ctrl.certificate}")

    # desired: q_des = q0 + A sin(w t) on every joint; the arm starts 0.05 rad off
    dt, A, w = 1e-3, 0.3, 2 * np.pi * 0.5
    q0 = 0.5 * (robot.position_lower + robot.position_upper)
    q0[~np.isfinite(q0)] = 0.0
    q, qd = q0 + 0.05, np.zeros(n)
    tau = np.empty(n)

    def plant_step(q, qd, tau):
        for _ in range(10):
            qd = qd + 0.1 * dt * robot.forward_dynamics(q, qd, tau)
            q = q + 0.1 * dt * qd
        return q, qd

    # the 1 kHz loop
    ticks = int(round(args.seconds / dt))
    err_first = err_last = tick_max = tick_sum = 0.0
    next_tick = time.perf_counter()
    for k in range(ticks):
        t = k * dt
        q_des = q0 + A * np.sin(w * t)
        qd_des = np.full(n, A * w * np.cos(w * t))
        qdd_des = np.full(n, -A * w * w * np.sin(w * t))

        t0 = time.perf_counter()
        ctrl.torque(q, qd, q_des, qd_des, qdd_des, out=tau)
        us = (time.perf_counter() - t0) * 1e6
        tick_max, tick_sum = max(tick_max, us), tick_sum + us

        q, qd = plant_step(q, qd, tau)
        e = np.linalg.norm(q - q_des)
        if k < ticks // 10:
            err_first = max(err_first, e)
        if k >= ticks - ticks // 10:
            err_last = max(err_last, e)
        if not args.no_sleep:
            next_tick += dt
            time.sleep(max(0.0, next_tick - time.perf_counter()))
    print(f"max |q_err| [rad]: first 10% {err_first:.3e}, last 10% {err_last:.3e}")
    print(f"controller tick [us]: mean {tick_sum / ticks:.2f}, max {tick_max:.2f}")
    return 0 if err_last < err_first else 1


if __name__ == "__main__":
    raise SystemExit(main())
