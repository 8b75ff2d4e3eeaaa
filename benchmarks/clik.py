"""Per-step cost of the CLIK loop of scheme (11): trajik vs the same loop over Pinocchio and rtb.

Run from the repository root (see benchmarks/README.md)::

    PYTHONPATH=src python benchmarks/clik.py --json benchmarks/results/clik.json \
        --markdown benchmarks/results/clik.md

Cases: ``puma3_clik2`` — seed 001's example (PUMA 560 arm, wrist-centre position, the 0.5 m line
in 0.5 s, then held), and ``puma6_pose_clik2`` — the 6-joint PUMA 560 following a full pose (line
plus slerp). Both: scheme (11), ``Kp = 100``, ``Kd = 20``, forward Euler at 2 ms, held until 10 s
(5001 steps) so that per-call set-up is amortised the same way for everyone.

trajik is timed through its public API (``trajik.track``: reference sampling, the compiled loop,
diagnostics and events included). The peers run the same discrete law written from Python as a
competent user would: the model built once, their fastest documented calls (Pinocchio:
``forwardKinematics`` with zero acceleration, ``computeJointJacobians`` + ``getFrameJacobian``,
``getFrameClassicalAcceleration`` for ``Jdot qd``, ``log3``; roboticstoolbox: the C-accelerated
ETS ``fkine``/``jacob0``/``hessian0``), ``np.linalg.solve``. Every implementation's trajectory is
checked against trajik's before timing. Reported: the median over ``--repeats`` runs of the wall
time per step (µs).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import trajik
from trajik import Scheme, Task, presets
from trajik.references import (
    Hold,
    HoldPose,
    Line,
    PathReference,
    PoseFromParts,
    Sinusoidal,
    Slerp,
)

try:
    import pinocchio as pin
except ImportError:  # the peers extra is optional for a benchmark run
    pin = None
try:
    import roboticstoolbox as rtb
    from spatialmath import SE3
except ImportError:
    rtb = None

DT = 0.002
HOLD_UNTIL = 10.0
KP, KD = 100.0, 20.0
Loop = Callable[[], np.ndarray]


def _reference(case: str) -> tuple[trajik.Chain, Any, Task, np.ndarray]:
    if case == "puma3_clik2":
        chain = presets.puma560_arm()
        q0 = np.zeros(3)
        p0 = chain.fk(q0)[:3, 3]
        line = Line(p0, p0 + 0.5 * np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0))
        ref = Hold(PathReference(line, Sinusoidal(), 0.5), HOLD_UNTIL)
        return chain, ref, Task.position_only(), q0
    chain = presets.puma560()
    q0 = np.array([0.1, -0.6, 0.4, 0.2, 0.7, -0.3])
    T0 = chain.fk(q0)
    R1 = T0[:3, :3] @ _rot([0.3, -0.2, 0.25])
    line = Line(T0[:3, 3], T0[:3, 3] + np.array([0.15, -0.1, 0.1]))
    pose = PoseFromParts(PathReference(line, Sinusoidal(), 0.5),
                         Slerp(T0[:3, :3], R1, Sinusoidal(), 0.5))
    return chain, HoldPose(pose, HOLD_UNTIL), Task.pose(), q0


def _rot(w: list[float]) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(w).as_matrix()


def _samples(case: str, ref: Any, task: Task, N: int) -> tuple[np.ndarray, ...]:
    t = DT * np.arange(N)
    r = task.adapt(ref.sample(t))
    return r.x, r.xd, r.xdd


def trajik_run(case: str) -> Callable[[], np.ndarray]:
    chain, ref, task, q0 = _reference(case)
    scheme = Scheme("resolved-acceleration", Kp=KP, Kd=KD)

    def run() -> np.ndarray:
        return trajik.track(chain, ref, scheme, q0=q0, dt=DT, task=task).q

    return run


def pinocchio_run(case: str) -> Loop:
    chain, ref, task, q0 = _reference(case)
    model = pin.Model()
    parent = 0
    for i, joint in enumerate(chain.joints):
        origin = chain.base @ joint.origin if i == 0 else joint.origin
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(origin), joint.name)
    model.addFrame(pin.Frame("tool", parent, pin.SE3(chain.tool), pin.FrameType.OP_FRAME))
    fid = model.getFrameId("tool")
    data = model.createData()
    N = round(HOLD_UNTIL / DT) + 1
    x, xd, xdd = _samples(case, ref, task, N)
    lwa = pin.LOCAL_WORLD_ALIGNED
    pose = task.orientation == "matrix"
    zero = np.zeros(model.nv)

    def run() -> np.ndarray:
        q, qd = q0.copy(), np.zeros(model.nv)
        out = np.empty((N, model.nq))
        for k in range(N):
            pin.forwardKinematics(model, data, q, qd, zero)
            pin.computeJointJacobians(model, data)
            oMf = pin.updateFramePlacement(model, data, fid)
            J = pin.getFrameJacobian(model, data, fid, lwa)
            drift = pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector
            if pose:
                e = np.concatenate([x[k, :3] - oMf.translation,
                                    pin.log3(x[k, 3:].reshape(3, 3) @ oMf.rotation.T)])
            else:
                J, drift = J[:3], drift[:3]
                e = x[k] - oMf.translation
            edot = xd[k] - J @ qd
            qdd = np.linalg.solve(J, xdd[k] - drift + KD * edot + KP * e)
            out[k] = q
            q = q + DT * qd
            qd = qd + DT * qdd
        return out

    return run


def rtb_run(case: str) -> Loop:
    chain, ref, task, q0 = _reference(case)
    a = (0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0)
    d = (0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0)
    alpha = np.deg2rad((90.0, 0.0, -90.0, 90.0, -90.0, 0.0))
    n = chain.dof
    links = [rtb.RevoluteDH(d=d[i], a=a[i], alpha=alpha[i]) for i in range(n)]
    robot = rtb.DHRobot(links, tool=SE3.Tz(d[3]) if n == 3 else None)
    ets = robot.ets()
    N = round(HOLD_UNTIL / DT) + 1
    x, xd, xdd = _samples(case, ref, task, N)
    pose = task.orientation == "matrix"
    rows = slice(0, 6) if pose else slice(0, 3)

    def log3(R: np.ndarray) -> np.ndarray:
        angle = np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
        w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        return w * (0.5 if angle < 1e-9 else angle / (2.0 * np.sin(angle)))

    def run() -> np.ndarray:
        q, qd = q0.copy(), np.zeros(n)
        out = np.empty((N, n))
        for k in range(N):
            T = ets.fkine(q).A
            J = ets.jacob0(q)[rows]
            drift = (np.tensordot(ets.hessian0(q), qd, (0, 0)) @ qd)[rows]
            if pose:
                Rd = x[k, 3:].reshape(3, 3)
                e = np.concatenate([x[k, :3] - T[:3, 3], log3(Rd @ T[:3, :3].T)])
            else:
                e = x[k] - T[:3, 3]
            edot = xd[k] - J @ qd
            qdd = np.linalg.solve(J, xdd[k] - drift + KD * edot + KP * e)
            out[k] = q
            q = q + DT * qd
            qd = qd + DT * qdd
        return out

    return run


def measure(repeats: int) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, float]]]:
    """Median µs per step per case and implementation, and each peer's deviation from trajik."""
    results: dict[str, dict[str, float]] = {}
    deviation: dict[str, dict[str, float]] = {}
    N = round(HOLD_UNTIL / DT) + 1
    for case in ("puma3_clik2", "puma6_pose_clik2"):
        impls: dict[str, Loop] = {"trajik": trajik_run(case)}
        if pin is not None:
            impls["pinocchio"] = pinocchio_run(case)
        if rtb is not None:
            impls["rtb"] = rtb_run(case)
        reference = impls["trajik"]()  # also compiles / loads trajik's kernel
        deviation[case] = {}
        for name, fn in impls.items():
            deviation[case][name] = float(np.abs(fn() - reference).max())
        times: dict[str, list[float]] = {name: [] for name in impls}
        for _ in range(repeats):  # interleaved, so load from other processes hits all alike
            for name, fn in impls.items():
                tic = time.perf_counter_ns()
                fn()
                times[name].append((time.perf_counter_ns() - tic) / 1e3 / N)
        results[case] = {name: statistics.median(v) for name, v in times.items()}
    return results, deviation


def markdown(results: dict[str, dict[str, float]], deviation: dict[str, dict[str, float]],
             repeats: int) -> str:
    """The results as a Markdown table with ratios to trajik."""
    lines = ["# CLIK loop benchmark", "",
             f"Scheme (11), Kp = {KP:g}, Kd = {KD:g}, forward Euler, dt = {DT * 1e3:g} ms, "
             f"{round(HOLD_UNTIL / DT) + 1} steps; median of {repeats} interleaved runs; µs per "
             "step (lower is better). Produced by `benchmarks/clik.py`.", "",
             "| case | implementation | µs / step | × trajik | max |q − q_trajik| |",
             "|---|---|---|---|---|"]
    for case, row in results.items():
        base = row["trajik"]
        for name, us in row.items():
            lines.append(f"| {case} | {name} | {us:.3g} | {us / base:.1f} | "
                         f"{deviation[case][name]:.1e} |")
    import platform

    lines += ["", f"Python {platform.python_version()}, numpy {np.__version__}, trajik "
              f"{trajik.__version__}" + (f", pinocchio {pin.__version__}" if pin else "")
              + (f", roboticstoolbox {rtb.__version__}" if rtb else "") + "."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write {case: {impl: us}} here")
    parser.add_argument("--markdown", type=Path, help="write the table here")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    results, deviation = measure(args.repeats)
    table = markdown(results, deviation, args.repeats)
    print(table)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    if args.markdown:
        args.markdown.write_text(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
