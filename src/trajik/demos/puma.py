"""The CLIK paper's worked example: the PUMA 560 arm along a line (``trajik demo puma``).

* ``puma`` — the CLIK paper: the PUMA 560 arm's wrist centre along a 0.5 m line in 0.5 s with a
  sinusoidal velocity profile, scheme (11), ``Kp = 100``, ``Kd = 20``, forward Euler at 2 ms, the
  end point held until ``t = 1 s`` so that the null positional error shows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from trajik import presets
from trajik._files import make_directory
from trajik.demos.solved import Files, Solved, write_data, write_summary_and_report
from trajik.kinematics.tasks import Task
from trajik.models import Chain
from trajik.references import Hold, Line, PathReference, Sinusoidal
from trajik.results.plots import plot_errors, plot_joints
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.scheme import Scheme
from trajik.tracking import track

__all__ = ["DemoRun", "puma_files", "puma_line", "run_puma", "solve_puma", "write_puma"]

PUMA_LINE_DIRECTION = np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0)
PUMA_LINE_START = np.array([0.4521, -0.15005, 0.4318])


@dataclass(frozen=True)
class DemoRun:
    """Everything :func:`trajik.track` needs for one demo."""

    chain: Chain
    reference: Any
    task: Task
    scheme: Scheme
    q0: np.ndarray
    dt: float
    integrator: str


def puma_line(integrator: str = "euler", scheme: Scheme | None = None) -> DemoRun:
    """The CLIK paper's example: the set-up of the paper (scheme (11), Euler, 2 ms) by default."""
    arm = presets.puma560_arm()
    start = arm.fk(np.zeros(3))[:3, 3]
    line = Line(start, start + 0.5 * PUMA_LINE_DIRECTION)
    reference = Hold(PathReference(line, Sinusoidal(), duration=0.5), until=1.0)
    return DemoRun(arm, reference, Task.position_only(),
                   scheme or Scheme("resolved-acceleration", Kp=100.0, Kd=20.0),
                   np.zeros(3), 0.002, integrator)


def solve(run: DemoRun) -> JointTrajectory:
    """Track a demo run."""
    return track(run.chain, run.reference, run.scheme, q0=run.q0, dt=run.dt, task=run.task,
                 integrator=run.integrator)  # type: ignore[arg-type]


PUMA_COMPARISON = (
    # (label, integrator, scheme); labels short enough for an 80-100 column table
    ("(11) Euler (the paper)", "euler", Scheme("resolved-acceleration", Kp=100.0, Kd=20.0)),
    ("(11) RK4", "rk4", Scheme("resolved-acceleration", Kp=100.0, Kd=20.0)),
    ("(9) no feed-forward, Euler", "euler", Scheme("second-order", Kp=100.0, Kd=20.0)),
    ("(6) inverse K=100, Euler", "euler", Scheme("inverse", K=100.0)),
    ("(5) transpose K=1000, Euler", "euler", Scheme("transpose", K=1000.0)),
)
"""The comparison of ``trajik demo puma``: laws (11), (9), (6) and (5) of the CLIK paper."""


def solve_puma(on_trajectory: Callable[[JointTrajectory], object] | None = None) -> Solved:
    """The CLIK paper's example by every scheme of :data:`PUMA_COMPARISON`; the first is written.

    ``on_trajectory``, if given, is called with the run written out as soon as it is solved,
    before the others (``trajik demo`` starts writing its files then: :func:`puma_files`).
    """
    rows: list[dict[str, Any]] = []
    main: JointTrajectory | None = None
    solve(puma_line())  # load (or compile) the kernel first, so the timings below are the loop's
    for label, integrator, scheme in PUMA_COMPARISON:
        traj = solve(puma_line(integrator, scheme))
        if main is None and on_trajectory is not None:
            on_trajectory(traj)
        main = main or traj
        en = traj.error_norm
        moving = traj.t <= 0.5
        rows.append({
            "run": label,
            "status": traj.status,
            "max_e_m": float(en.max()),
            "max_e_during_motion_m": float(en[moving].max()),
            "final_e_m": float(en[-1]),
            "max_edot_m_s": float(traj.error_rate_norm.max()),
            "us_per_step": traj.info["timings"]["us_per_step"],
        })
    assert main is not None
    return Solved(main, rows, {"demo": "puma", "comparison": rows})


_TITLE = "PUMA 560 arm, scheme (11), Euler 2 ms"


def puma_files(traj: JointTrajectory, out: Path, overwrite: bool = False) -> Files:
    """The files of :func:`solve_puma`'s run ``traj`` in ``out``, as tasks (:class:`Files`).

    The parts: trajectory.csv/.npz, errors.png, joints.png; last summary.json (with the
    comparison) and the report.html that shows them. Creates ``out`` (the parts write into it).
    """
    out = Path(out)
    make_directory(out, "out")
    return Files(
        parts=(partial(write_data, traj, out, overwrite),
               partial(plot_errors, traj, out / "errors.png", overwrite,
                       title=f"{_TITLE}: a) ||e||, b) ||edot||"),
               partial(plot_joints, traj, out / "joints.png", overwrite=overwrite)),
        last=partial(
            write_summary_and_report, out, overwrite, title=_TITLE,
            figures={"errors": out / "errors.png", "joints": out / "joints.png"},
            description="The CLIK paper's worked example: the PUMA 560 arm's wrist centre "
            "along a 0.5 m line in 0.5 s (sinusoidal velocity profile), scheme (11) with "
            "Kp = 100, Kd = 20, forward Euler at 2 ms; the other schemes are in the "
            "summary's comparison table."))



def write_puma(solved: Solved, out: Path, overwrite: bool = False) -> None:
    """Write :func:`solve_puma`'s runs into ``out``: :func:`puma_files`, here and in order."""
    puma_files(solved.trajectory, out, overwrite).write(solved)


def run_puma(out: Path, overwrite: bool = False) -> tuple[JointTrajectory, list[dict[str, Any]]]:
    """Run the CLIK paper's example into ``out``: trajectory.csv/.npz, summary.json and figures.

    Returns the paper's run and a comparison table (one row per scheme/integrator).
    """
    solved = solve_puma()
    write_puma(solved, Path(out), overwrite)
    return solved.trajectory, solved.rows
