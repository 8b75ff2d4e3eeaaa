"""Re-timing a Panda move too fast for its joint limits: limit ratios, path kept, durations.

Run from the repository root (needs the ``timing`` extra, and roboticstoolbox-python's data
with xacrodoc for the Panda's URDF, which the ``peers`` extra brings)::

    PYTHONPATH=src python benchmarks/retime.py --markdown benchmarks/results/retime.md

The Panda (URDF velocity limits; acceleration limits from Franka's datasheet) follows a
straight line at constant orientation (scheme (11), pseudo-inverse, RK4, 2 ms) faster than its
joints allow. Reported: the limit ratios ``max |qd| / vmax`` and ``max |qdd| / amax`` of that
run, of the same line with the velocity limits honoured by scaling (first-order law (6), the
only remedy before re-timing), and of :func:`trajik.timing.retime`; the tool path's deviation
from the original one (the distance from each re-timed tool point to the original tool
polyline, found here by brute force, independently of the re-timing's own figure); the
durations; the run time of the re-timing (first call in the process, which imports toppra, and
the median of warm calls), against toppra's own pipeline on the same samples (its
``SplineInterpolator`` through the joint samples and ``ParametrizeConstAccel``), whose result
is checked at the same samples.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import trajik
from trajik.references import (
    ConstantOrientation,
    Hold,
    Line,
    PathReference,
    PoseFromParts,
    Sinusoidal,
)
from trajik.timing import retime

#: Franka Emika Panda joint acceleration limits (rad/s²), datasheet.
PANDA_ACCELERATION = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
Q_READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, np.pi / 4])


def panda() -> trajik.Chain:
    """The Panda arm from roboticstoolbox-python's xacro (expanded by xacrodoc), hand flange."""
    import rtbdata
    from xacrodoc import XacroDoc, packages

    from trajik.models.urdf import chain_from_urdf

    root = Path(rtbdata.__file__).parent / "xacro"
    packages.update_package_cache({d.name: str(d) for d in root.iterdir() if d.is_dir()})
    xml = XacroDoc.from_file(root / "qut_frankie_description/robots/panda_arm.urdf.xacro")
    tool = np.eye(4)
    tool[2, 3] = 0.1034
    return chain_from_urdf(xml.to_urdf_string(), tool=tool)


def polyline_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Smallest distance from each point to the polyline through ``vertices`` (brute force)."""
    p0, d = vertices[:-1], np.diff(vertices, axis=0)
    dd = np.einsum("kj,kj->k", d, d).clip(1e-300)
    out = np.empty(len(points))
    for start in range(0, len(points), 64):
        rel = points[start:start + 64, None, :] - p0[None]
        lam = np.clip(np.einsum("nkj,kj->nk", rel, d) / dd, 0.0, 1.0)
        out[start:start + 64] = np.linalg.norm(rel - lam[..., None] * d[None], axis=2).min(1)
    return out


def ratios(traj: trajik.JointTrajectory, vmax: np.ndarray, amax: np.ndarray) -> tuple:
    return (np.abs(traj.qd).max(axis=0) / vmax, np.abs(traj.qdd).max(axis=0) / amax)


def toppra_alone(traj: trajik.JointTrajectory, vmax: np.ndarray, amax: np.ndarray, dt: float,
                 t_end: float) -> tuple[float, float, float, float]:
    """toppra's usual pipeline on the samples up to ``t_end`` (the motion; it fails on the
    hold): (seconds, duration, v ratio, a ratio), NaN where it finds no timing."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    tic = time.perf_counter()
    keep = traj.t <= t_end + 1e-9
    path = toppra.SplineInterpolator(traj.t[keep], traj.q[keep])
    inst = algo.TOPPRA([constraint.JointVelocityConstraint(np.column_stack([-vmax, vmax])),
                        constraint.JointAccelerationConstraint(np.column_stack([-amax, amax]))],
                       path, parametrizer="ParametrizeConstAccel")
    out = inst.compute_trajectory(0.0, 0.0)
    seconds = time.perf_counter() - tic
    if out is None:
        return seconds, float("nan"), float("nan"), float("nan")
    t = np.arange(0.0, out.duration, dt)
    return (seconds, float(out.duration), float((np.abs(out(t, 1)) / vmax).max()),
            float((np.abs(out(t, 2)) / amax).max()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="write the table here")
    parser.add_argument("--length", type=float, default=0.4, help="line length, m")
    parser.add_argument("--duration", type=float, default=0.25, help="motion time, s")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    arm = panda()
    vmax = np.asarray(arm.limits.velocity)
    amax = PANDA_ACCELERATION
    T0 = arm.fk(Q_READY)
    p0 = T0[:3, 3]
    line = Line(p0, p0 + args.length * np.array([0.0, 1.0, 0.0]))
    ref = PoseFromParts(Hold(PathReference(line, Sinusoidal(), duration=args.duration),
                             until=args.duration + 0.25), ConstantOrientation(T0[:3, :3]))
    dt = 0.002
    fast = trajik.track(arm, ref, trajik.Scheme("resolved-acceleration", inverse="pinv"),
                        q0=Q_READY, dt=dt, integrator="rk4", task=trajik.Task.pose())
    scaled = trajik.track(arm, ref, trajik.Scheme("inverse", inverse="pinv", K=100),
                          q0=Q_READY, dt=dt, integrator="rk4", task=trajik.Task.pose())

    tic = time.perf_counter()
    slow = retime(fast, arm, ref, velocity="robot", acceleration=amax)
    first_s = time.perf_counter() - tic
    warm = []
    for _ in range(args.repeats):
        tic = time.perf_counter()
        retime(fast, arm, ref, velocity="robot", acceleration=amax)
        warm.append(time.perf_counter() - tic)
    warm_s = statistics.median(warm)
    peer_s, peer_T, peer_v, peer_a = toppra_alone(fast, vmax, amax, dt, args.duration)

    tool_old = arm.fk(fast.q)[:, :3, 3]
    tool_new = arm.fk(slow.q)[:, :3, 3]
    deviation = float(polyline_distance(tool_new, tool_old).max())
    joint_dev = float(polyline_distance(slow.q, fast.q).max())
    rows = []
    for label, traj in (("original run, scheme (11)", fast),
                        ("velocity scaling, scheme (6)", scaled), ("re-timed", slow)):
        rv, ra = ratios(traj, vmax, amax)
        pos_err = float(np.linalg.norm(traj.e[:, :3], axis=1).max())
        rows.append(f"| {label} | {traj.t[-1] - traj.t[0]:.3f} | {rv.max():.4f} | "
                    f"{ra.max():.4f} | {pos_err:.3g} |")
    rt = slow.info["retime"]
    rv, ra = ratios(slow, vmax, amax)
    binding = np.maximum(rv, ra)
    lines = [
        "# Re-timing under joint limits: Panda line",
        "",
        f"Panda (URDF velocity limits, datasheet acceleration limits), a {args.length} m line "
        f"at constant orientation in {args.duration} s (sinusoidal), held to "
        f"{args.duration + 0.25:g} s; scheme (11) with the pseudo-inverse, RK4, dt = {dt} s.",
        "Command: `PYTHONPATH=src python benchmarks/retime.py --markdown "
        "benchmarks/results/retime.md`",
        "",
        "| run | duration (s) | max \\|qd\\|/vmax | max \\|qdd\\|/amax | max position error (m) |",
        "|---|---|---|---|---|",
        *rows,
        "",
        "Re-timed, per joint (max over every sample of the larger of the two ratios): "
        + ", ".join(f"{b:.4f}" for b in binding) + f"; attempts {rt['attempts']}.",
        f"Tool path deviation from the original tool polyline (brute force): {deviation:.3g} m "
        f"(the re-timing's own figure {rt['path_deviation_m']:.3g} m); joint path deviation "
        f"{joint_dev:.3g} rad.",
        f"Run time of `retime`: first call {first_s:.3f} s (imports toppra), warm median "
        f"{warm_s * 1e3:.1f} ms over {args.repeats}.",
        "toppra's own pipeline on the same samples of the motion (its SplineInterpolator "
        "through the joint samples by time, ParametrizeConstAccel, the hold left out): "
        + (f"no parameterisation found ({peer_s * 1e3:.1f} ms; the path starts at rest, "
           "dq/ds = 0)" if not np.isfinite(peer_T) else
           f"{peer_s * 1e3:.1f} ms (trajik / toppra {warm_s / peer_s:.2f}), duration "
           f"{peer_T:.3f} s plus the hold, max |qd|/vmax {peer_v:.4f}, max |qdd|/amax "
           f"{peer_a:.4f} at the {dt} s samples") + ".",
        "The joint path deviation is measured against the chords between the 2 ms samples, "
        "so it is their own error (|qdd| h²/8), not the re-timing's.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.markdown:
        args.markdown.write_text(text)


if __name__ == "__main__":
    main()
