"""Joint trajectories with diagnostics, their export and figures."""

from __future__ import annotations

from trajik.results.events import Event
from trajik.results.trajectory import JointTrajectory

__all__ = ["Event", "JointTrajectory"]
