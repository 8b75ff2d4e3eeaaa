"""A demo's runs before anything is written, and its files as tasks.

See :func:`trajik.demos.puma.solve_puma` and :func:`trajik.demos.puma.puma_files`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

from trajik.results.plots import ERRORS_GRID, Grid, joints_grid
from trajik.results.report import write_report
from trajik.results.trajectory import JointTrajectory

__all__ = ["FIGURE_GRIDS", "Files", "Solved", "write_data", "write_summary_and_report"]

#: The layouts of each demo's figures (:func:`~trajik.demos.puma.puma_files`,
#: :func:`~trajik.demos.irb6.irb6_files`), which ``trajik demo``'s writer builds ahead
#: (:func:`trajik.results.plots.prepare`). Here, not beside the figures: the writer imports
#: no solver.
FIGURE_GRIDS: dict[str, tuple[Grid, ...]] = {
    "puma": (ERRORS_GRID, joints_grid(3)),  # the PUMA's 3 joints
    "irb6": (joints_grid(4),),  # the track and the first three arm joints
}


class Solved(NamedTuple):
    """A demo's runs, before anything is written: what ``run_puma`` or ``run_irb6`` writes.

    ``trajectory`` is the run written out, ``rows`` the comparison table (one dict per run),
    ``extra`` what the summary adds to the trajectory's own.
    """

    trajectory: JointTrajectory
    rows: list[dict[str, Any]]
    extra: dict[str, Any]


class Files(NamedTuple):
    """A demo's files as tasks: ``parts``, then ``last``.

    The parts need only the run written out, not the comparison: ``trajik demo`` starts them
    as soon as that run is solved, while it solves the others. Each writes some of the files
    and is picklable (a module-level function with its arguments), so that they can run side
    by side in forked processes (:class:`trajik._writer.Writer`), in any order. ``last(solved)``
    writes summary.json and the report that shows every file: a report there means every part
    was written.
    """

    parts: tuple[Callable[[], object], ...]
    last: Callable[[Solved], object]

    def write(self, solved: Solved) -> None:
        """Write every part, here and in order, then the last."""
        for part in self.parts:
            part()
        self.last(solved)


def write_data(traj: JointTrajectory, out: Path, overwrite: bool) -> None:
    """``traj``'s trajectory.csv and trajectory.npz in ``out``."""
    traj.to_csv(out / "trajectory.csv", overwrite)
    traj.to_npz(out / "trajectory.npz", overwrite)


def write_summary_and_report(out: Path, overwrite: bool, solved: Solved, *, title: str,
                             figures: dict[str, Path], description: str) -> None:
    """``solved``'s summary.json (with its ``extra``), then the report.html showing ``figures``.

    A demo's :attr:`Files.last`, with all but ``solved`` bound.
    """
    main, extra = solved.trajectory, solved.extra
    main.write_summary(out / "summary.json", overwrite, extra=extra)
    write_report(out / "report.html", main, title=title, figures=figures,
                 summary={**main.summary(), **extra}, overwrite=overwrite,
                 description=description)
