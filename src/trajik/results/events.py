"""Events along a joint trajectory: limits violated, near-singular stretches, divergence."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["Event", "limit_events", "runs", "status_of"]


class Event(NamedTuple):
    """Something the user must see, over samples ``index_start..index_end`` (inclusive).

    ``kind`` is one of ``"limit"``, ``"velocity-limit"``, ``"near-singular"``, ``"singular"``,
    ``"gimbal-lock"``, ``"diverged"``, ``"singular-crossing"``, ``"inadmissible-crossing"``,
    ``"missed-crossing"``, ``"start-error"``, ``"task-error"``, ``"retimed"``; ``value`` is the
    worst value of the quantity the message names (SI).
    ``severity`` is ``"warning"`` (the user must look: limits, inexact or failed stretches) or
    ``"info"`` (a fact of an exact solution, e.g. a singular crossing passed exactly).
    """

    kind: str
    message: str
    t_start: float
    t_end: float
    index_start: int
    index_end: int
    value: float = float("nan")
    severity: str = "warning"

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        d = self._asdict()
        d["value"] = None if not np.isfinite(self.value) else float(self.value)
        return d

    def __str__(self) -> str:
        span = (f"t = {self.t_start:.4g} s" if self.index_start == self.index_end
                else f"t = {self.t_start:.4g}..{self.t_end:.4g} s")
        return f"{self.kind} at {span} (samples {self.index_start}..{self.index_end}): " \
               f"{self.message}"


def status_of(events: tuple[Event, ...] | list[Event], diverged: bool = False) -> str:
    """``"diverged"``, ``"events"`` (some warning) or ``"ok"`` (nothing, or information only)."""
    if diverged:
        return "diverged"
    return "events" if any(ev.severity != "info" for ev in events) else "ok"


# Runs of an event separated by fewer samples than this are reported as one event: a flickering
# condition is one thing for the user to look at, not a hundred.
EVENT_GAP = 25


def runs(mask: NDArray[np.bool_], gap: int = 0) -> list[tuple[int, int]]:
    """Inclusive index ranges of the True runs of a boolean array.

    Runs separated by at most ``gap`` False samples are merged into one.
    """
    m = np.asarray(mask, dtype=bool)
    if not m.any():
        return []
    d = np.diff(np.concatenate([[0], m.view(np.int8), [0]]))
    starts = np.flatnonzero(d == 1).tolist()
    ends = (np.flatnonzero(d == -1) - 1).tolist()
    merged: list[tuple[int, int]] = []
    for a, b in zip(starts, ends, strict=True):
        if merged and a - merged[-1][1] - 1 <= gap:
            merged[-1] = (merged[-1][0], b)
        else:
            merged.append((a, b))
    return merged


def limit_events(t: NDArray[np.float64], slack: NDArray[np.float64], names: tuple[str, ...],
                  qd: NDArray[np.float64], vmax: NDArray[np.float64] | None,
                  coords: tuple[str, ...]) -> list[Event]:
    """One ``limit`` event per run of samples outside a bound (and ``velocity-limit`` runs).

    ``slack`` (N, n_limits) as :meth:`JointLimits.slack` gives it; ``vmax`` (dof,) or None.
    """
    out: list[Event] = []
    # whole-run tests first: the per-limit scans only where some sample is out
    violated = np.flatnonzero((slack < 0).any(axis=0)) if slack.size else np.zeros(0, int)
    for i in violated.tolist():
        name = names[i]
        for a, b in runs(slack[:, i] < 0, EVENT_GAP):
            worst = float(-slack[a:b + 1, i].min())
            out.append(Event("limit", f"{name} outside its bounds by up to {worst:.4g}",
                             float(t[a]), float(t[b]), a, b, worst))
    if vmax is not None and qd.size and not (np.abs(qd) <= vmax).all():
        for i, c in enumerate(coords):
            for a, b in runs(np.abs(qd[:, i]) > vmax[i], EVENT_GAP):
                worst = float(np.abs(qd[a:b + 1, i]).max())
                out.append(Event("velocity-limit", f"|{c}'| reaches {worst:.4g} > {vmax[i]:g}",
                                 float(t[a]), float(t[b]), a, b, worst))
    return out
