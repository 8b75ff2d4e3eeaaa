"""The online tracker: one control step from Python, against track() and against pink.

Run from the repository root::

    PYTHONPATH=src python benchmarks/online.py --markdown benchmarks/results/online.md

Cases, forward Euler at 2 ms:

* ``puma3`` — the PUMA example (``trajik demo puma``): the 3-joint arm's wrist centre along the
  0.5 m line, scheme (11), held to 10 s (5001 steps);
* ``puma6_pose`` — the 6-joint PUMA 560 along a 0.2 m line while its tool turns 0.6 rad, full
  pose, scheme (11).

Measured per case: the largest difference between :class:`trajik.Tracker` fed the reference's
samples and :func:`trajik.track` (the same compiled loop: 0 expected), and the median cost of
one ``Tracker.step`` called from Python over ``--repeats`` rounds. Beside them, in the same run,
pink's ``solve_ik`` (the QP-based differential IK on Pinocchio, solver daqp) for one frame task
(position and orientation) on the PUMA 560 URDF of the tests, per call.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from trajik import Tracker, presets, track
from trajik.integration import sample_reference
from trajik.kinematics import Task
from trajik.references import Hold, HoldPose, Line, PathReference, PoseFromParts, Sinusoidal, Slerp

URDF = Path(__file__).resolve().parents[1] / "tests" / "data" / "puma560.urdf"


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def cases(horizon: float):
    arm = presets.puma560_arm()
    p0 = arm.fk(np.zeros(3))[:3, 3]
    line = Line(p0, p0 + 0.5 * np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0))
    yield "puma3", arm, Task.position_only(), np.zeros(3), Hold(
        PathReference(line, Sinusoidal(), 0.5), until=horizon)
    robot = presets.puma560()
    q0 = np.array([0.1, -0.6, 0.4, 0.2, 0.5, -0.3])
    T0 = robot.fk(q0)
    pose = HoldPose(PoseFromParts(
        PathReference(Line(T0[:3, 3], T0[:3, 3] + [0.0, 0.2, 0.0]), Sinusoidal(), 0.5),
        Slerp(T0[:3, :3], T0[:3, :3] @ _rz(0.6), Sinusoidal(), 0.5)), until=horizon)
    yield "puma6_pose", robot, Task.pose(), q0, pose


def tracker_round(chain, task, q0, sampled) -> tuple[float, np.ndarray]:
    tracker = Tracker(chain, q0=q0, dt=sampled.dt, task=task)
    x, xd, xdd = sampled.ref
    last = x.shape[0] - 1
    rows = [(x[min(k, last)], xd[min(k, last)], xdd[min(k, last)])
            for k in range(len(sampled.t))]
    step = tracker.step
    tic = time.perf_counter()
    for row in rows:
        step(*row)
    per_step = (time.perf_counter() - tic) / len(rows)
    return per_step, tracker.trajectory().q


def pink_round(n: int) -> float:
    import pinocchio as pin
    from pink import Configuration, solve_ik
    from pink.tasks import FrameTask

    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    q = np.array([0.1, -0.6, 0.4, 0.2, 0.5, -0.3])
    configuration = Configuration(model, data, q)
    task = FrameTask("link6", position_cost=1.0, orientation_cost=1.0)
    target = configuration.get_transform_frame_to_world("link6").copy()
    task.set_target(target)
    dt = 0.002
    tic = time.perf_counter()
    for k in range(n):
        target.translation[1] += 1e-4 * np.sin(0.01 * k)  # a moving target, as a line is
        task.set_target(target)
        v = solve_ik(configuration, [task], dt, solver="daqp")
        configuration.integrate_inplace(v, dt)
    return (time.perf_counter() - tic) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--pink-steps", type=int, default=2000)
    parser.add_argument("--markdown", type=Path)
    args = parser.parse_args()
    rows = []
    pink_times: list[float] = []
    results: dict[str, dict] = {}
    prepared = []
    for name, chain, task, q0, ref in cases(args.horizon):
        offline = track(chain, ref, q0=q0, dt=0.002, task=task)
        sampled = sample_reference(ref, task, 0.002, None, None, "euler")
        prepared.append((name, chain, task, q0, sampled, offline))
        results[name] = {"times": [], "diff": None, "steps": len(offline.t)}
    tracker_round(*prepared[0][1:5])  # compile, or load from the cache
    for _ in range(args.repeats):  # interleaved rounds: the machine's drift hits all alike
        for name, chain, task, q0, sampled, offline in prepared:
            per_step, q = tracker_round(chain, task, q0, sampled)
            results[name]["times"].append(per_step)
            results[name]["diff"] = float(np.abs(q - offline.q).max())
        try:
            pink_times.append(pink_round(args.pink_steps))
        except ImportError:
            pass
    pink_us = 1e6 * statistics.median(pink_times) if pink_times else float("nan")
    for name, r in results.items():
        us = 1e6 * statistics.median(r["times"])
        rows.append((name, r["steps"], us, r["diff"], pink_us, pink_us / us))
        print(f"{name:12s} Tracker.step {us:7.2f} us  max |q - q_track| = {r['diff']:.1e}  "
              f"pink solve_ik {pink_us:7.1f} us  ({pink_us / us:.0f}x)")
    if args.markdown:
        lines = [
            "# Online tracker benchmark",
            "",
            "Median µs per `Tracker.step` called from Python (Euler, 2 ms, scheme (11)), and "
            "pink's `solve_ik` (daqp; one frame task, position and orientation, PUMA 560 URDF) "
            "per call in the same run. Produced by `benchmarks/online.py`.",
            "",
            "| case | steps | `Tracker.step` (µs) | max \\|q − q_track\\| (rad) | pink `solve_ik` "
            "(µs) | pink / Tracker |",
            "|---|---|---|---|---|---|",
            *[f"| {n} | {s} | {u:.2f} | {d:.1e} | {p:.1f} | {x:.0f}x |"
              for n, s, u, d, p, x in rows],
            "",
        ]
        args.markdown.write_text("\n".join(lines), encoding="utf-8")


if __name__ == "__main__":
    main()
