"""Muszyński & Tchoń's example (27): the IRb-6 on a track through ``q2 = 90°`` (demo ``irb6``).

The reference (27) is an ellipse segment in the ``y1 y3`` plane, ``t ∈ [0, 6]`` s, crossing the
singular set ``q2 = 90°`` at ``t0 = 3`` s where the admissibility condition (26) holds. Sampled at
1 ms and solved by one of four methods:

* ``normal-form`` (default) — the normal form through the global transformations (4)-(6): exact,
  with bounded velocities. The paper's glued algorithm (steps 1-7) is run as well and its seams
  are reported in the summary;
* ``generic`` — :func:`trajik.track` with the generic singular passage of docs/theory.md §4.1,
  first-order CLIK (6) with ``K = 50``, RK4;
* ``dls`` — CLIK (6) with adaptive damped least squares (damping 0.05 below ``sigma = 0.05``),
  RK4: bounded, not exact;
* ``resolved-rate`` — plain ``qd = J^-1 yd_d``, RK4: cannot cross ``t0``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from trajik import presets
from trajik._files import make_directory
from trajik.demos.solved import Files, Solved, write_data, write_summary_and_report
from trajik.exceptions import InvalidInput
from trajik.references import FormulaReference, Samples, VectorReference
from trajik.results.plots import plot_joints
from trajik.results.postures import draw_postures, posture_geometry
from trajik.results.trajectory import JointTrajectory, guard_path
from trajik.schemes.scheme import Scheme
from trajik.singular import irb6
from trajik.singular.inversion import invert_irb6, normal_form_trajectory
from trajik.tracking import time_grid, track

__all__ = ["IRB6_METHODS", "PAPER_FORMULAS", "Example27", "irb6_files", "paper_reference",
           "run_irb6", "solve_example27", "solve_irb6", "write_irb6"]

#: Method name -> (scheme, generic passage) of the CLIK runs; ``normal-form`` has no scheme.
IRB6_METHODS: dict[str, tuple[Scheme | None, bool]] = {
    "normal-form": (None, False),
    "generic": (Scheme("inverse", K=50.0), True),
    "dls": (Scheme("inverse", inverse="dls-adaptive", damping=0.05, threshold=0.05, K=50.0),
            False),
    "resolved-rate": (Scheme("resolved-rate"), False),
}
_FILES = ("trajectory.csv", "summary.json", "joints.png", "postures.png", "trajectory.npz",
          "report.html")


@dataclass(frozen=True, eq=False)
class Example27(VectorReference):
    """The reference (27) in the chart (3), exact to the third derivative.

    Parameters
    ----------
    t_start, t_end : float
        Span [s]; the formula holds at any time.
    shift_y1 : float
        Offset added to ``y1`` [m]: 0.01 gives the issue's inadmissible ellipse (its velocity
        unchanged, (26) violated by 1 cm).
    """

    t_start: float = 0.0
    t_end: float = 6.0
    shift_y1: float = 0.0

    @property
    def dim(self) -> int:  # type: ignore[override]
        """Six chart coordinates."""
        return 6

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Span length [s]."""
        return self.t_end - self.t_start

    def sample(self, t: ArrayLike) -> Samples:
        """``y_d``, ``yd_d``, ``ydd_d``, ``yddd_d`` at the times ``t`` (shape (N,))."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        y, yd, ydd, yddd = irb6.example27_reference(tt)
        y[:, 0] += self.shift_y1
        return Samples(tt, y, yd, ydd, yddd)


# (27) exactly as the paper (and examples/scenarios/irb6_ellipse.toml) states it: y4..y6 in degrees.
PAPER_FORMULAS = ("0.7*sin(0.5*t - 1.5)", "-0.8", "1.5 - 0.4*cos(0.5*t - 1.5)", "-165 + 25*t",
                  "180", "180")
PAPER_DEGREES = (False, False, False, True, True, True)


def paper_reference(t_start: float = 0.0, t_end: float = 6.0,
                    shift_y1: float = 0.0) -> FormulaReference:
    """The reference (27) parsed from the paper's formulas, as a user's scenario states it.

    The demo solves this one (not the closed form of :class:`Example27`), so that the scenario
    ``examples/scenarios/irb6_ellipse.toml`` reproduces ``trajik demo irb6`` to the byte.
    ``shift_y1`` (m) is added to ``y1``.
    """
    exprs = list(PAPER_FORMULAS)
    if shift_y1:
        exprs[0] = f"{exprs[0]} + {shift_y1!r}"
    return FormulaReference(exprs, t_end=t_end, t_start=t_start, degrees=PAPER_DEGREES)


def _check_method(method: str) -> None:
    if method not in IRB6_METHODS:
        raise InvalidInput("method", "unknown IRb-6 demo method", got=method,
                           expected="one of " + ", ".join(IRB6_METHODS))


def solve_example27(method: str = "normal-form", *, t_start: float = 0.0,
                    t_end: float | None = None, dt: float = 1e-3) -> JointTrajectory:
    """Solve the example (27) on the grid ``t_start + k dt`` by one of :data:`IRB6_METHODS`.

    Parameters
    ----------
    method : str
    t_start : float
        First sample [s]; e.g. ``dt / 2`` for a grid that straddles ``t0 = 3`` s.
    t_end : float, optional
        Last sample [s]; the last grid point up to 6 s by default.
    dt : float
        Sampling (and RK4 integration) step [s].

    Returns
    -------
    JointTrajectory
        ``info["demo_method"]`` names the method.
    """
    _check_method(method)
    if t_end is None:
        t_end = t_start + dt * np.floor((6.0 - t_start) / dt + 1e-9)
    t = time_grid(t_start, t_end, dt)
    chain = presets.irb6_on_track()
    ref = paper_reference(t_start, t_end)
    scheme, passage = IRB6_METHODS[method]
    tic = time.perf_counter()
    if scheme is None:
        traj = normal_form_trajectory(ref, t, chain=chain)
    else:
        s0 = ref.sample(t[:1])
        assert s0.xddd is not None  # formulas give the jerk exactly
        q0 = irb6.solve_normal_form(t[:1], s0.x, s0.xd, s0.xdd, s0.xddd).q[0]
        traj = track(chain, ref, scheme, q0=q0, dt=dt, task=presets.irb6_chart(),
                     integrator="rk4", t_start=t_start, t_end=t_end, passage=passage)
    traj.info["demo_method"] = method
    traj.info["runtime_s"] = time.perf_counter() - tic
    return traj


def _row(method: str, traj: JointTrajectory, exact: JointTrajectory) -> dict[str, Any]:
    n = len(traj.t)
    steps = np.abs(np.diff(traj.q, axis=0)) / np.diff(traj.t)[:, None] if n > 1 else np.zeros(1)
    return {
        "method": method,
        "status": traj.status,
        "t_end_reached_s": float(traj.t[-1]),
        "max_task_error": float(np.abs(traj.e).max()),  # m and rad mixed, per component
        "max_joint_speed": float(np.abs(traj.qd).max()),  # m/s for q1, rad/s otherwise
        # |q[k+1] - q[k]| / dt: shows a jump between samples that the sampled qd can miss
        "max_step_speed": float(steps.max()),
        "max_deviation_from_normal_form": float(np.abs(traj.q - exact.q[:n]).max()),
        "max_velocity_deviation_from_normal_form": float(np.abs(traj.qd - exact.qd[:n]).max()),
        "min_limit_slack": float(np.nanmin(traj.limit_slack)),
        "events": [f"{ev.kind} at t = {ev.t_start:.6g}..{ev.t_end:.6g} s" for ev in traj.events],
        "runtime_s": traj.info["runtime_s"],
    }


def _events(traj: JointTrajectory) -> list[dict[str, Any]]:
    kinds = ("singular-crossing", "near-singular", "singular", "diverged", "inadmissible-crossing")
    return [ev.as_dict() for ev in traj.events if ev.kind in kinds]


def solve_irb6(method: str = "normal-form",
               on_trajectory: Callable[[JointTrajectory], object] | None = None) -> Solved:
    """Solve the example (27) by all of :data:`IRB6_METHODS` and the glued algorithm (steps 1-7).

    ``method`` names the run written out (:class:`~trajik.demos.solved.Solved`); the rows compare
    all four: status, max task error, max joint speed, max step speed ``|Δq|/dt``, max deviation
    of ``q`` and ``qd`` from the normal-form solution, min limit slack, events.
    ``on_trajectory``, if given, is called with the run written out as soon as it is solved,
    before the others (``trajik demo`` starts writing its files then: :func:`irb6_files`).
    """
    _check_method(method)
    runs = {method: solve_example27(method)}
    if on_trajectory is not None:
        on_trajectory(runs[method])
    runs.update({m: solve_example27(m) for m in IRB6_METHODS if m != method})
    exact = runs["normal-form"]
    rows = [_row(m, runs[m], exact) for m in IRB6_METHODS]
    inv = invert_irb6(paper_reference(), exact.t)
    nf = exact.info["normal_form"]
    main = runs[method]
    y_t0 = paper_reference().sample([3.0]).x[0]
    extra = {
        "demo": "irb6",
        "method": method,
        "singular_events": _events(main),
        "admissibility": {
            "condition": "(26) eta_d1(t0) = y_d1(t0) - d6 sin(y_d4(t0) + 90 deg) sin(y_d5(t0))",
            "checked_in_advance_at_3s_m": float(irb6.admissibility_residual(y_t0)),
            "singular_times_s": nf["singular_times_s"],
            "residual_m": nf["admissibility_residual_m"],
        },
        "branch": nf["branch"],
        "rejected_branch": nf["rejected_branch"],
        "max_abs_task_error": float(np.abs(main.e).max()),
        "comparison": rows,
        "inversion_algorithm": {
            "steps": "1-7: resolved rate (RK4) while sigma >= "
                     f"{inv.trajectory.info['sigma_threshold']:g}, normal form inside",
            "pieces": [p._asdict() for p in inv.pieces],
            "seams": [s._asdict() for s in inv.seams],
            "max_deviation_from_global_normal_form": float(
                np.abs(inv.trajectory.q - exact.q).max()),
            "max_abs_task_error": float(np.abs(inv.trajectory.e).max()),
        },
    }
    return Solved(main, rows, extra)


def irb6_files(traj: JointTrajectory, out: Path, overwrite: bool = False,
               method: str = "normal-form") -> Files:
    """The files of :func:`solve_irb6`'s run ``traj`` (by ``method``) in ``out``, as tasks.

    The parts (:class:`~trajik.demos.solved.Files`): trajectory.csv/.npz, joints.png,
    postures.png; last summary.json (with the comparison) and the report.html that shows them.
    Creates ``out`` (the parts write into it).
    """
    _check_method(method)
    out = Path(out)
    make_directory(out, "out")
    label = f"IRb-6, example (27), {method}"
    geometry = posture_geometry(presets.irb6_on_track(), traj, every=250)
    return Files(
        parts=(partial(write_data, traj, out, overwrite),
               partial(plot_joints, traj, out / "joints.png", joints=[0, 1, 2, 3],
                       overwrite=overwrite,
                       title=f"{label}: joint a) positions, b) velocities, c) accelerations"),
               # (the postures' kinematics and the task path here, where the kernels are
               # loaded: the process that draws them has none)
               partial(draw_postures, geometry, out / "postures.png", plane=(0, 2),
                       target=paper_reference().sample(geometry.t).x[:, :3],
                       overwrite=overwrite,
                       title=f"{label}: postures every 0.25 s over the track (y1-y3 plane)")),
        last=partial(
            write_summary_and_report, out, overwrite, title=label,
            figures={"joints": out / "joints.png", "postures": out / "postures.png"},
            description="Muszyński & Tchoń's example (27): the IRb-6 on a track follows an "
            "ellipse through the singular configuration q2 = 90 deg at t0 = 3 s; solved by the "
            f"{method} method, compared with the other methods in the summary's comparison "
            "table."))


def write_irb6(solved: Solved, out: Path, overwrite: bool = False) -> None:
    """Write :func:`solve_irb6`'s run into ``out``: :func:`irb6_files`, here and in order."""
    irb6_files(solved.trajectory, out, overwrite, solved.extra["method"]).write(solved)


def run_irb6(out: Path, method: str = "normal-form",
             overwrite: bool = False) -> tuple[JointTrajectory, list[dict[str, Any]]]:
    """Run Muszyński & Tchoń's example into ``out``: trajectory, summary.json, joints, postures.

    All four methods are run and compared; the chosen one is written.

    Parameters
    ----------
    out : Path
        Output directory (created if needed).
    method : {"normal-form", "generic", "dls", "resolved-rate"}
    overwrite : bool
        Replace existing files; otherwise an existing one is refused before anything is solved.

    Returns
    -------
    trajectory : JointTrajectory
        The chosen method's run.
    comparison : list of dict
        One row per method: status, max task error, max joint speed, max step speed
        ``|Δq|/dt``, max deviation of ``q`` and ``qd`` from the normal-form solution, min limit
        slack, events.
    """
    _check_method(method)
    for name in _FILES:  # an existing file is refused before anything is solved
        guard_path(Path(out) / name, overwrite)
    solved = solve_irb6(method)
    write_irb6(solved, Path(out), overwrite)
    return solved.trajectory, solved.rows
