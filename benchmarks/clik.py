"""Per-step cost of the CLIK loop, scheme (11): trajik vs the same loop over Pinocchio and rtb.

Run from the repository root (see benchmarks/README.md)::

    PYTHONPATH=src python benchmarks/clik.py --json benchmarks/results/clik.json \
        --markdown benchmarks/results/clik.md

Two cases, both scheme (11) ``qdd = J^-1 (xdd_d - Jdot qd + Kd (xd_d - J qd) + Kp (x_d - x))``,
Kp = 100, Kd = 20, exact inverse, forward Euler at 2 ms:

* ``puma3_clik2`` — the PUMA example of docs/theory.md §2 (``trajik demo puma``): the 3-joint arm's
  wrist centre along the 0.5 m line, position task;
* ``puma6_pose_clik2`` — the 6-joint PUMA 560 along a 0.2 m line while its tool turns 0.6 rad
  (a slerp), full-pose task (position and ``log(R_d R^T)``).

Implementations:

* ``trajik`` — the public API, ``trajik.track(...)``: the whole call (reference sampling, checks,
  the compiled loop, the result with its diagnostics) divided by the number of samples;
* ``trajik_loop`` — the compiled loop alone, as ``track`` reports it
  (``info["timings"]["us_per_step"]``);
* ``pinocchio`` — the same loop in Python over Pinocchio (model built once;
  ``computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)``, ``forwardKinematics(q, qd, 0)`` and
  ``getFrameClassicalAcceleration`` for ``Jdot qd``, ``log3`` for the orientation error,
  ``np.linalg.solve``);
* ``rtb`` — the same loop over roboticstoolbox-python's C-accelerated ETS (``ets.eval``,
  ``ets.jacob0``, ``ets.hessian0`` contracted twice with ``qd`` for ``Jdot qd``,
  ``rtb.angle_axis`` for the pose error).

Every run holds the reference until ``--horizon`` s (10 s: 5001 steps), so that per-call costs
amortise alike; the peers get the reference pre-sampled (their timing excludes the sampling,
trajik's includes it). Before timing, each peer's joint trajectory is compared with trajik's: the
largest difference is printed and stored (round-off, ~1e-15). Timing: the runs of all
implementations are interleaved, round by round, and the median per-step time over ``--repeats``
rounds is reported.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import trajik
from trajik import presets
from trajik.demos import puma_line
from trajik.kinematics import Task
from trajik.references import (
    Hold,
    HoldPose,
    Line,
    PathReference,
    PoseFromParts,
    Sinusoidal,
    Slerp,
)
from trajik.schemes import Scheme

try:
    import pinocchio as pin
except ImportError:  # the peers extra is optional for a benchmark run
    pin = None
try:
    import roboticstoolbox as rtb
    from spatialmath import SE3
except ImportError:
    rtb = None

KP, KD, DT = 100.0, 20.0, 0.002
CASES = {"puma3_clik2": "PUMA arm (3 joints), position, scheme (11)",
         "puma6_pose_clik2": "PUMA 560 (6 joints), full pose, scheme (11)"}
IMPLS = ("trajik", "trajik_loop", "pinocchio", "rtb")
# docs/theory.md §2, standard DH (for the rtb model).
PUMA_A = (0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0)
PUMA_D = (0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0)
PUMA_ALPHA = tuple(np.deg2rad((90.0, 0.0, -90.0, 90.0, -90.0, 0.0)))


@dataclass
class Case:
    """One benchmark case: the chain, its reference, and the reference pre-sampled for peers."""

    name: str
    chain: trajik.Chain
    task: Task
    q0: np.ndarray
    reference: Any  # held until the horizon
    t: np.ndarray  # the time grid
    x: np.ndarray  # (N, 3) desired position
    xd: np.ndarray  # (N, 3) or (N, 6) desired velocity (linear, angular)
    xdd: np.ndarray  # (N, 3) or (N, 6)
    R: np.ndarray | None  # (N, 3, 3) desired rotation (pose task)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


def make_cases(horizon: float) -> list[Case]:
    """The two cases, their references held until ``horizon`` s."""
    n = round(horizon / DT) + 1
    t = DT * np.arange(n)
    cases = []
    demo = puma_line()
    ref3 = Hold(demo.reference.reference, until=horizon)
    s = ref3.sample(t)
    cases.append(Case("puma3_clik2", demo.chain, Task.position_only(), np.zeros(3), ref3, t,
                      s.x, s.xd, s.xdd, None))
    arm = presets.puma560()
    q0 = np.array([0.3, -0.6, 0.4, 0.5, 0.8, -0.4])
    T0 = arm.fk(q0)
    line = Line(T0[:3, 3], T0[:3, 3] + np.array([0.1, 0.15, -0.1]))
    turn = Slerp(T0[:3, :3], T0[:3, :3] @ _rotation(np.array([1.0, 2.0, -1.0]), 0.6),
                 Sinusoidal(), duration=1.0)
    ref6 = HoldPose(PoseFromParts(PathReference(line, Sinusoidal(), duration=1.0), turn),
                    until=horizon)
    s6 = ref6.sample(t)
    cases.append(Case("puma6_pose_clik2", arm, Task.pose(), q0, ref6, t, s6.p,
                      np.hstack([s6.v, s6.w]), np.hstack([s6.a, s6.wd]), s6.R))
    return cases


# -- the implementations: each a run() of the whole loop ------------------------------------------
def trajik_run(case: Case) -> Callable[[], Any]:
    """``trajik.track`` of the case (returns the JointTrajectory)."""
    scheme = Scheme("resolved-acceleration", Kp=KP, Kd=KD)

    def run() -> Any:
        return trajik.track(case.chain, case.reference, scheme, q0=case.q0, dt=DT,
                            task=case.task, integrator="euler")

    return run


def pinocchio_loop(case: Case) -> Callable[[], np.ndarray]:
    """Scheme (11) in Python over Pinocchio, the model built once (returns q, (N, dof))."""
    chain = case.chain
    model = pin.Model()
    parent = 0
    for i, joint in enumerate(chain.joints):
        origin = chain.base @ joint.origin if i == 0 else joint.origin
        assert np.allclose(joint.axis, [0, 0, 1]) and joint.kind == "revolute"
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(origin), joint.name)
    model.addFrame(pin.Frame("tool", parent, pin.SE3(chain.tool), pin.FrameType.OP_FRAME))
    fid = model.getFrameId("tool")
    data = model.createData()
    lwa = pin.LOCAL_WORLD_ALIGNED
    zero = np.zeros(model.nv)
    pose = case.R is not None
    x_d, xd_d, xdd_d, R_d, n = case.x, case.xd, case.xdd, case.R, len(case.t)

    def run() -> np.ndarray:
        q, qd = case.q0.copy(), np.zeros(model.nv)
        Q = np.empty((n, model.nv))
        for k in range(n):
            J = pin.computeFrameJacobian(model, data, q, fid, lwa)
            pin.forwardKinematics(model, data, q, qd, zero)
            oMf = pin.updateFramePlacement(model, data, fid)
            drift = pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector
            if pose:
                e = np.concatenate([x_d[k] - oMf.translation,
                                    pin.log3(R_d[k] @ oMf.rotation.T)])
            else:
                J, drift = J[:3], drift[:3]
                e = x_d[k] - oMf.translation
            edot = xd_d[k] - J @ qd
            qdd = np.linalg.solve(J, xdd_d[k] - drift + KD * edot + KP * e)
            Q[k] = q
            q = q + DT * qd
            qd = qd + DT * qdd
        return Q

    return run


def rtb_loop(case: Case) -> Callable[[], np.ndarray]:
    """Scheme (11) in Python over roboticstoolbox-python's C-accelerated ETS (returns q)."""
    dof = case.chain.dof
    links = [rtb.RevoluteDH(d=PUMA_D[i], a=PUMA_A[i], alpha=PUMA_ALPHA[i]) for i in range(dof)]
    robot = rtb.DHRobot(links, tool=SE3.Tz(PUMA_D[3]) if dof == 3 else None)
    ets = robot.ets()
    pose = case.R is not None
    x_d, xd_d, xdd_d, n = case.x, case.xd, case.xdd, len(case.t)
    T_d = np.zeros((n, 4, 4))
    T_d[:, :3, 3] = x_d
    T_d[:, 3, 3] = 1.0
    if pose:
        T_d[:, :3, :3] = case.R

    def run() -> np.ndarray:
        q, qd = case.q0.copy(), np.zeros(dof)
        Q = np.empty((n, dof))
        for k in range(n):
            T = ets.eval(q)
            J = ets.jacob0(q)
            drift = np.tensordot(ets.hessian0(q, J0=J), qd, (0, 0)) @ qd
            if pose:
                e = rtb.angle_axis(T, T_d[k])
            else:
                J, drift = J[:3], drift[:3]
                e = x_d[k] - T[:3, 3]
            edot = xd_d[k] - J @ qd
            qdd = np.linalg.solve(J, xdd_d[k] - drift + KD * edot + KP * e)
            Q[k] = q
            q = q + DT * qd
            qd = qd + DT * qdd
        return Q

    return run


# -- measurement ----------------------------------------------------------------------------------
def measure(cases: list[Case], repeats: int) -> tuple[dict[str, dict[str, float]],
                                                       dict[str, dict[str, float]]]:
    """Median µs per step of every implementation, and the peers' largest ``|q - q_trajik|``."""
    runs: list[tuple[str, str, Callable[[], Any], int]] = []
    check: dict[str, dict[str, float]] = {}
    for case in cases:
        run = trajik_run(case)
        traj = run()  # compiles or loads the kernels
        if traj.status != "ok":
            raise AssertionError(f"{case.name}: trajik status {traj.status}: {traj.events}")
        n = len(case.t)
        assert len(traj.t) == n
        runs.append((case.name, "trajik", run, n))
        peers = ([("pinocchio", pinocchio_loop(case))] if pin else []) + (
            [("rtb", rtb_loop(case))] if rtb else [])
        for impl, peer in peers:
            Q = peer()
            err = float(np.max(np.abs(Q - traj.q)))
            check.setdefault(case.name, {})[impl] = err
            print(f"{case.name:18s} {impl:10s} max |q - q_trajik| = {err:.3g} rad over {n} "
                  "steps", flush=True)
            if err > 1e-9:
                raise AssertionError(f"{case.name}: {impl} differs from trajik by {err:.3g}")
            runs.append((case.name, impl, peer, n))
    samples: dict[tuple[str, str], list[float]] = {}
    for _ in range(repeats):
        for name, impl, fn, steps in runs:
            t0 = time.perf_counter_ns()
            out = fn()
            elapsed = (time.perf_counter_ns() - t0) / 1000.0 / steps
            samples.setdefault((name, impl), []).append(elapsed)
            if impl == "trajik":
                samples.setdefault((name, "trajik_loop"), []).append(
                    out.info["timings"]["us_per_step"])
    results: dict[str, dict[str, float]] = {}
    for (name, impl), times in samples.items():
        results.setdefault(name, {})[impl] = statistics.median(times)
    return results, check


def time_startup() -> dict[str, float]:
    """``import trajik`` and the first ``track`` of the PUMA demo in fresh processes (s)."""
    import subprocess
    import tempfile

    code = ("import time; t0 = time.perf_counter(); import trajik; "
            "from trajik.demos import puma_line, solve; t1 = time.perf_counter(); "
            "solve(puma_line()); t2 = time.perf_counter(); print(t1 - t0, t2 - t1)")
    env = dict(os.environ)
    src = str(Path(trajik.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="trajik-numba-") as cache:
        env["NUMBA_CACHE_DIR"] = cache
        for label in ("cold", "cached"):
            res = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                 capture_output=True, text=True)
            t_import, t_first = (float(v) for v in res.stdout.split())
            out[f"import trajik ({label})"] = t_import
            out[f"first track, PUMA demo ({label})"] = t_first
            print(f"startup {label:7s} import {t_import:.2f} s, first track {t_first:.2f} s",
                  flush=True)
    return out


# -- output ---------------------------------------------------------------------------------------
def _versions() -> str:
    import numba

    parts = [f"Python {platform.python_version()}", f"numpy {np.__version__}",
             f"numba {numba.__version__}"]
    if pin:
        parts.append(f"pinocchio {pin.__version__}")
    if rtb:
        parts.append(f"roboticstoolbox {rtb.__version__}")
    cpu = f"{os.cpu_count()} CPUs, {platform.machine()}, {platform.system()}"
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return ", ".join(parts) + f"; {cpu}; load average at the end {load}"


def markdown(results: dict[str, dict[str, float]], check: dict[str, dict[str, float]],
             startup: dict[str, float] | None, args: argparse.Namespace) -> str:
    """The results as GitHub markdown."""
    lines = ["# CLIK loop benchmark", "",
             "Median µs per step of scheme (11), Kp = 100, Kd = 20, exact inverse, Euler at 2 ms "
             "(lower is better). Produced by `benchmarks/clik.py`; the runs of all columns are "
             "interleaved, so the columns of one run are comparable.", "",
             f"Every run holds the reference until {args.horizon:g} s "
             f"({round(args.horizon / DT) + 1} samples).", "",
             "* `trajik`: the public API, `trajik.track(...)`, the whole call / samples;",
             "* `trajik loop`: the compiled loop alone (`info['timings']['us_per_step']`);",
             "* `pinocchio`, `rtb`: the same loop in Python over the peer (reference "
             "pre-sampled);",
             "* `a / b` columns: how many times slower `a` is than `b`; `max dq`: the largest "
             "difference of the peer's joint trajectory from trajik's (rad).", "",
             "| case | trajik | trajik loop | pinocchio | rtb | pinocchio / trajik | "
             "pinocchio / trajik loop | rtb / trajik | max dq pinocchio | max dq rtb |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, label in CASES.items():
        row = results.get(name, {})

        def cell(impl: str, row: dict[str, float] = row) -> str:
            return f"{row[impl]:.3g}" if impl in row else "n/a"

        def ratio(impl: str, ref: str = "trajik", row: dict[str, float] = row) -> str:
            return f"{row[impl] / row[ref]:.0f}x" if impl in row and ref in row else "n/a"

        def err(impl: str, name: str = name) -> str:
            return f"{check[name][impl]:.1e}" if impl in check.get(name, {}) else "n/a"

        lines.append(f"| {label} | {cell('trajik')} | {cell('trajik_loop')} | "
                     f"{cell('pinocchio')} | {cell('rtb')} | {ratio('pinocchio')} | "
                     f"{ratio('pinocchio', 'trajik_loop')} | {ratio('rtb')} | "
                     f"{err('pinocchio')} | {err('rtb')} |")
    if startup:
        lines += ["", "## Numba start-up (fresh process, empty `NUMBA_CACHE_DIR`, then reused)",
                  "", "| step | s |", "|---|---|"]
        lines += [f"| {k} | {v:.3g} |" for k, v in startup.items()]
    lines += ["", f"Machine: {_versions()}.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the cases and write the requested files."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help='write {"<case>": {"<impl>": us}} here')
    parser.add_argument("--markdown", type=Path, help="write the table here")
    parser.add_argument("--repeats", type=int, default=15, help="interleaved rounds")
    parser.add_argument("--horizon", type=float, default=10.0,
                        help="hold the references until this time (s)")
    parser.add_argument("--startup", action="store_true",
                        help="also time the cold and cached start-up in fresh processes")
    args = parser.parse_args(argv)
    if not (pin and rtb):
        print("note: peers missing (pip install '.[peers]'); their columns are n/a",
              file=sys.stderr)
    cases = make_cases(args.horizon)
    results, check = measure(cases, args.repeats)
    for name, row in results.items():
        for impl in IMPLS:
            if impl in row:
                print(f"{name:18s} {impl:12s} {row[impl]:9.3f} us/step", flush=True)
    startup = time_startup() if args.startup else None
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(
            {name: {impl: results[name][impl] for impl in IMPLS if impl in results[name]}
             for name in CASES if name in results}, indent=2) + "\n")
    text = markdown(results, check, startup, args)
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
