"""The online tracker inside a fixed-rate control loop (500 Hz): the PUMA line, step by step.

Each period the loop samples the reference at the current time, asks the tracker for the joint
command, would send it to the servos (here: stores it), and sleeps until the next tick. It
reports the compute time per step and any overrun of the period.

    PYTHONPATH=src python examples/online_loop.py
"""

from __future__ import annotations

import time

import numpy as np

from trajik import Tracker, presets
from trajik.references import Hold, Line, PathReference, Sinusoidal

PERIOD = 0.002  # s (500 Hz)


def main() -> None:
    arm = presets.puma560_arm()
    p0 = arm.fk(np.zeros(3))[:3, 3]
    line = Line(p0, p0 + 0.5 * np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0))
    reference = Hold(PathReference(line, Sinusoidal(), duration=0.5), until=1.0)
    tracker = Tracker(arm, q0=np.zeros(3), dt=PERIOD)
    tracker.step(p0, np.zeros(3))  # the first step compiles the loop or loads it from the cache
    tracker.reset(np.zeros(3))
    n = round(1.0 / PERIOD) + 1
    compute, overruns = [], 0
    commands = np.empty((n, 3, 3))  # q, qd, qdd per step
    start = time.perf_counter()
    for k in range(n):
        tic = time.perf_counter()
        s = reference.sample([tracker.t])  # in a real cell: the planner's or the teach pendant's
        commands[k] = tracker.step(s.x[0], s.xd[0], s.xdd[0])  # -> the joint servos
        compute.append(time.perf_counter() - tic)
        next_tick = start + (k + 1) * PERIOD
        slack = next_tick - time.perf_counter()
        if slack > 0:
            time.sleep(slack)
        else:
            overruns += 1
    traj = tracker.trajectory()
    print(f"{n} steps at {1 / PERIOD:.0f} Hz: compute per step median "
          f"{1e6 * np.median(compute):.1f} us, max {1e6 * np.max(compute):.1f} us, "
          f"{overruns} overruns")
    print(f"status {traj.status}, max task error {traj.error_norm.max():.3g} m, "
          f"final error {traj.error_norm[-1]:.3g} m")


if __name__ == "__main__":
    main()
