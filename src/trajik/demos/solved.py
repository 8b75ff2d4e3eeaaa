"""A demo's runs before anything is written, and its files as tasks.

See :func:`trajik.demos.puma.solve_puma` and :func:`trajik.demos.puma.puma_files`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

from trajik.results.trajectory import JointTrajectory

__all__ = ["Files", "Solved", "write_data"]


class Solved(NamedTuple):
    """A demo's runs, before anything is written: what ``run_puma`` or ``run_irb6`` writes.

    ``trajectory`` is the run written out, ``rows`` the comparison table (one dict per run),
    ``extra`` what the summary adds to the trajectory's own.
    """

    trajectory: JointTrajectory
    rows: list[dict[str, Any]]
    extra: dict[str, Any]


class Files(NamedTuple):
    """A demo's files as tasks: ``parts`` in any order, in any process, then ``last``.

    Each part writes some of the files and is picklable (a module-level function with its
    arguments), so that ``trajik demo`` can write the parts side by side in forked processes
    (:class:`trajik._writer.Writer`). ``last`` writes the report that shows them: a report
    there means every part was written.
    """

    parts: tuple[Callable[[], object], ...]
    last: Callable[[], object]

    def write(self) -> None:
        """Write every part, here and in order, then the last."""
        for part in self.parts:
            part()
        self.last()


def write_data(traj: JointTrajectory, out: Path, overwrite: bool, extra: dict[str, Any]) -> None:
    """``traj``'s trajectory.csv, trajectory.npz and summary.json (with ``extra``) in ``out``."""
    traj.to_csv(out / "trajectory.csv", overwrite)
    traj.to_npz(out / "trajectory.npz", overwrite)
    traj.write_summary(out / "summary.json", overwrite, extra=extra)
