"""A demo's runs before anything is written (see :func:`trajik.demos.puma.solve_puma`)."""

from __future__ import annotations

from typing import Any, NamedTuple

from trajik.results.trajectory import JointTrajectory

__all__ = ["Solved"]


class Solved(NamedTuple):
    """A demo's runs, before anything is written: what ``run_puma`` or ``run_irb6`` writes.

    ``trajectory`` is the run written out, ``rows`` the comparison table (one dict per run),
    ``extra`` what the summary adds to the trajectory's own.
    """

    trajectory: JointTrajectory
    rows: list[dict[str, Any]]
    extra: dict[str, Any]
