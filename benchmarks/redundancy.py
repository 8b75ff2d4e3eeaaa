"""The Panda case of the redundancy issue: limits, objectives, SNS, and the per-step cost vs pink.

Run from the repository root (``pip install ".[bench]"`` for pink; see benchmarks/README.md)::

    PYTHONPATH=src python benchmarks/redundancy.py --markdown benchmarks/results/redundancy.md

The case: the Franka Emika Panda preset (``panda_link0`` to ``panda_hand_tcp``), q0 = (0, -0.3, 0,
-2.2, 0, 2.0, 0.785) rad, a 0.576 m straight line along (-0.96, 0, -0.28) in 2 s (sinusoidal
velocity), first-order CLIK (6) with K = 100, forward Euler at 2 ms (RK4 where said), position
task (3 of 7 joints' worth: redundant). For every setting: the largest limit violation over the
run (rad), the largest task error (m), the smallest task scale, the objective the scheme added
on its own, and the events. Then a pose version of the same move (the tool's start orientation
held): it cannot be tracked inside the limits, and the table says what is lost. Finally the
per-step cost of the compiled loop with SNS (``enforce_limits`` as a user writes it) against pink
(``pink.solve_ik`` with ``ConfigurationLimit`` and ``VelocityLimit``, solver daqp, a
``FrameTask`` on the TCP position) on the same move, interleaved rounds, median of
``--repeats``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np

from trajik import Scheme, presets, track
from trajik.kinematics import Task
from trajik.objectives import CustomGradient, JointLimitAvoidance, Manipulability, Posture
from trajik.references import ConstantOrientation, Line, PathReference, PoseFromParts, Sinusoidal

Q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
DIRECTION = np.array([-0.96, 0.0, -0.28]) / np.linalg.norm([-0.96, 0.0, -0.28])
LENGTH, DURATION, DT, K = 0.576, 2.0, 0.002, 100.0
URDF = Path(__file__).resolve().parents[1] / "src/trajik/data/robots/panda/panda.urdf"


@numba.njit
def _liegeois(q: Any, out: Any) -> None:
    # JointLimitAvoidance's gradient as a user would write it (the Panda preset's bounds)
    lo = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
    hi = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    for i in range(q.shape[0]):
        span = hi[i] - lo[i]
        out[i] = -(q[i] - 0.5 * (lo[i] + hi[i])) / (7.0 * span * span)


def _case() -> tuple[Any, Line]:
    arm = presets.panda()
    p0 = arm.fk(Q0)[:3, 3]
    return arm, Line(p0, p0 + LENGTH * DIRECTION)


def _row(label: str, traj: Any, pose: bool = False) -> dict[str, Any]:
    pos = np.linalg.norm(traj.e[:, :3], axis=1).max()
    row = {"setting": label, "violation_rad": max(0.0, -float(traj.limit_slack.min())),
           "position_error_m": float(pos),
           "min_scale": None if traj.task_scale is None else float(traj.task_scale.min()),
           "added": "; ".join(traj.info["scheme"].get("added_objectives", ())) or "-",
           "events": "; ".join(str(ev) for ev in traj.events if ev.kind != "velocity-limit")
           or "none"}
    if pose:
        row["orientation_error_rad"] = float(np.linalg.norm(traj.e[:, 3:], axis=1).max())
    return row


def settings_table() -> list[dict[str, Any]]:
    """The position move under each setting."""
    arm, line = _case()
    ref = PathReference(line, Sinusoidal(), duration=DURATION)
    mid = 0.5 * (arm.limits.lower + arm.limits.upper)
    cases: list[tuple[str, Scheme, str]] = [(label, s, "euler") for label, s in [
        ("pinv (min-norm)", Scheme("inverse", K=K, inverse="pinv")),
        ("JointLimitAvoidance(50)", Scheme("inverse", K=K, inverse="pinv",
                                           objectives=[JointLimitAvoidance(50.0)])),
        ("JointLimitAvoidance(500)", Scheme("inverse", K=K, inverse="pinv",
                                            objectives=[JointLimitAvoidance(500.0)])),
        ("Manipulability(5)", Scheme("inverse", K=K, inverse="pinv",
                                     objectives=[Manipulability(5.0)])),
        ("Posture(mid-range, 2)", Scheme("inverse", K=K, inverse="pinv",
                                         objectives=[Posture(mid, 2.0)])),
        ("CustomGradient(Liegeois, 500), compiled", Scheme(
            "inverse", K=K, inverse="pinv", objectives=[CustomGradient(_liegeois, 500.0)])),
        ("enforce_limits (as given: the scheme adds its limit avoidance)",
         Scheme("inverse", K=K, inverse="pinv", enforce_limits=True)),
        ("enforce_limits, objectives=[] (SNS alone)",
         Scheme("inverse", K=K, inverse="pinv", enforce_limits=True, objectives=[])),
        ("enforce_limits + JointLimitAvoidance(500)",
         Scheme("inverse", K=K, inverse="pinv", enforce_limits=True,
                objectives=[JointLimitAvoidance(500.0)])),
        ("enforce_limits + CustomGradient(Liegeois, 500)",
         Scheme("inverse", K=K, inverse="pinv", enforce_limits=True,
                objectives=[CustomGradient(_liegeois, 500.0)])),
        ("enforce_limits, resolved-acceleration (11)",
         Scheme("eq11", inverse="pinv", enforce_limits=True)),
        ("enforce_limits, resolved-acceleration (11) + JointLimitAvoidance(500)",
         Scheme("eq11", inverse="pinv", enforce_limits=True,
                objectives=[JointLimitAvoidance(500.0)])),
    ]]
    cases += [
        ("enforce_limits, RK4", Scheme("inverse", K=K, inverse="pinv", enforce_limits=True),
         "rk4"),
        ("enforce_limits, objectives=[] (SNS alone), RK4",
         Scheme("inverse", K=K, inverse="pinv", enforce_limits=True, objectives=[]), "rk4"),
        ("enforce_limits, resolved-acceleration (11), RK4 (qdd held)",
         Scheme("eq11", inverse="pinv", enforce_limits=True), "rk4"),
    ]
    return [_row(label, track(arm, ref, s, q0=Q0, dt=DT, task=Task.position_only(),
                              integrator=integrator))
            for label, s, integrator in cases]


def random_table(n_moves: int = 80, seed: int = 11) -> list[dict[str, Any]]:
    """Random straight lines (0.2-0.5 m in 2 s) from random starts in the middle 60 % of the
    Panda's ranges: how many each setting keeps inside the limits and tracks.

    "tracked": no sample outside and the largest position error <= 1e-4 m (law (6)), or
    <= max(5e-4 m, 3 times the error of law (11) without limits) for law (11).
    """
    arm = presets.panda()
    lim = arm.limits
    rng = np.random.default_rng(seed)
    span = lim.upper - lim.lower
    moves = []
    for _ in range(n_moves):
        q0 = rng.uniform(lim.lower + 0.2 * span, lim.upper - 0.2 * span)
        d = rng.normal(size=3)
        p0 = arm.fk(q0)[:3, 3]
        line = Line(p0, p0 + rng.uniform(0.2, 0.5) * d / np.linalg.norm(d))
        moves.append((q0, PathReference(line, Sinusoidal(), duration=DURATION)))

    def errors(s: Scheme) -> tuple[np.ndarray, np.ndarray]:
        err, inside = [], []
        for q0, ref in moves:
            traj = track(arm, ref, s, q0=q0, dt=DT, task=Task.position_only())
            whole = len(traj.t) == round(DURATION / DT) + 1
            err.append(float(traj.error_norm.max()) if whole else np.inf)
            inside.append(bool(traj.limit_slack.min() >= 0.0))
        return np.array(err), np.array(inside)

    lag, _ = errors(Scheme("eq11", inverse="pinv"))
    tol11 = np.maximum(3.0 * np.where(np.isfinite(lag), lag, 2e-4), 5e-4)
    rows = []
    for label, s, tol in (
            ("pinv (min-norm), law (6)", Scheme("inverse", K=K, inverse="pinv"), 1e-4),
            ("enforce_limits, objectives=[] (SNS alone), law (6)",
             Scheme("inverse", K=K, inverse="pinv", enforce_limits=True, objectives=[]), 1e-4),
            ("enforce_limits (with the added limit avoidance), law (6)",
             Scheme("inverse", K=K, inverse="pinv", enforce_limits=True), 1e-4),
            ("enforce_limits + JointLimitAvoidance(500) (whole range), law (6)",
             Scheme("inverse", K=K, inverse="pinv", enforce_limits=True,
                    objectives=[JointLimitAvoidance(500.0)]), 1e-4),
            ("enforce_limits, objectives=[] (SNS alone), law (11)",
             Scheme("eq11", inverse="pinv", enforce_limits=True, objectives=[]), tol11),
            ("enforce_limits (with the added limit avoidance), law (11)",
             Scheme("eq11", inverse="pinv", enforce_limits=True), tol11)):
        err, inside = errors(s)
        rows.append({"setting": label, "moves": n_moves, "inside": int(inside.sum()),
                     "tracked_inside": int((inside & (err <= tol)).sum())})
    return rows


def pose_table() -> list[dict[str, Any]]:
    """The same move with the start orientation held: infeasible inside the limits."""
    arm, line = _case()
    ref = PoseFromParts(PathReference(line, Sinusoidal(), duration=DURATION),
                        ConstantOrientation(arm.fk(Q0)[:3, :3], t_end=DURATION))
    rows = []
    for label, s in (("pinv (min-norm)", Scheme("inverse", K=K, inverse="pinv")),
                     ("enforce_limits", Scheme("inverse", K=K, inverse="pinv",
                                               enforce_limits=True)),
                     ("enforce_limits, position first (primary_rows=3)",
                      Scheme("inverse", K=K, inverse="pinv", enforce_limits=True,
                             primary_rows=3))):
        rows.append(_row(label, track(arm, ref, s, q0=Q0, dt=DT, task=Task.pose()), pose=True))
    return rows


def _pink_runner() -> Any:
    import pink
    import pinocchio as pin
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask

    full = pin.buildModelFromUrdf(str(URDF))
    # the shipped URDF has the two finger joints too: lock them (the TCP does not depend on them)
    fingers = [full.getJointId(n) for n in full.names if "finger" in n]
    model = pin.buildReducedModel(full, fingers, pin.neutral(full))
    _, line = _case()
    t = np.arange(0.0, DURATION + DT / 2, DT)
    points = np.asarray(PathReference(line, Sinusoidal(), duration=DURATION).sample(t).x)
    limits = [ConfigurationLimit(model), VelocityLimit(model)]

    def run() -> tuple[float, float, float]:
        data = model.createData()
        config = pink.Configuration(model, data, Q0.copy())
        task = FrameTask("panda_hand_tcp", position_cost=1.0, orientation_cost=0.0)
        target = config.get_transform_frame_to_world("panda_hand_tcp").copy()
        qs = np.empty((len(points), model.nq))
        tic = time.perf_counter()
        for k, p in enumerate(points):
            target.translation = p
            task.set_target(target)
            v = pink.solve_ik(config, [task], DT, solver="daqp", limits=limits,
                              safety_break=False)  # (it reaches its bound to 1e-9)
            config.integrate_inplace(v, DT)
            qs[k] = config.q
        elapsed = time.perf_counter() - tic
        tip = config.get_transform_frame_to_world("panda_hand_tcp").translation
        end_err = float(np.linalg.norm(tip - points[-1]))
        worst_out = float(max(0.0, np.max(model.lowerPositionLimit - qs),
                              np.max(qs - model.upperPositionLimit)))
        return elapsed / len(points), end_err, worst_out

    return run


def timing(repeats: int) -> dict[str, Any]:
    """Per-step cost of trajik's loop with SNS and of pink, interleaved."""
    arm, line = _case()
    ref = PathReference(line, Sinusoidal(), duration=DURATION)
    scheme = Scheme("inverse", K=K, inverse="pinv", enforce_limits=True)
    plain = Scheme("inverse", K=K, inverse="pinv")

    def ours(s: Scheme) -> float:
        traj = track(arm, ref, s, q0=Q0, dt=DT, task=Task.position_only())
        return float(traj.info["timings"]["us_per_step"]) * 1e-6

    ours(scheme)
    ours(plain)  # compiled or loaded from the cache before timing
    try:
        pink_run = _pink_runner()
        pink_run()
    except ImportError as exc:
        pink_run = None
        missing = str(exc)
    sns_t, plain_t, pink_t = [], [], []
    pink_end: tuple[float, float] = (float("nan"), float("nan"))
    for _ in range(repeats):
        sns_t.append(ours(scheme))
        plain_t.append(ours(plain))
        if pink_run is not None:
            step, err, out = pink_run()
            pink_t.append(step)
            pink_end = (err, out)
    out: dict[str, Any] = {"trajik_sns_us": 1e6 * statistics.median(sns_t),
                           "trajik_pinv_us": 1e6 * statistics.median(plain_t)}
    if pink_t:
        out["pink_us"] = 1e6 * statistics.median(pink_t)
        out["ratio"] = out["pink_us"] / out["trajik_sns_us"]
        out["pink_final_error_m"], out["pink_violation_rad"] = pink_end
    else:
        out["pink"] = f"not installed ({missing}): pip install 'trajik[bench]'"
    return out


def _table(rows: list[dict[str, Any]]) -> str:
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        cells = []
        for k in keys:
            v = r[k]
            cells.append(f"{v:.3g}" if isinstance(v, float) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    """Measure and write the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", type=Path)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    t = timing(args.repeats)
    text = ["# Redundancy: the Panda line of the issue", "",
            "`PYTHONPATH=src python benchmarks/redundancy.py --markdown "
            "benchmarks/results/redundancy.md`", "",
            f"Panda preset, q0 = {Q0.tolist()}, {LENGTH} m line along (-0.96, 0, -0.28) in "
            f"{DURATION} s, law (6) K = {K:g}, Euler at {DT * 1e3:g} ms.", "",
            "## Position task (3 coordinates, 7 joints)", "", _table(settings_table()), "",
            "## 80 random lines (position task): inside the limits and tracked", "",
            _table(random_table()), "",
            "## Pose task, start orientation held (infeasible inside the limits)", "",
            _table(pose_table()), "",
            "## Per-step cost (median of interleaved rounds)", ""]
    for k, v in t.items():
        text.append(f"* {k}: {v:.4g}" if isinstance(v, float) else f"* {k}: {v}")
    text.append("")
    out = "\n".join(text)
    if args.markdown:
        args.markdown.write_text(out)
    print(out)


if __name__ == "__main__":
    main()
