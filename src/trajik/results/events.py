"""Events along a joint trajectory: limits violated, near-singular stretches, divergence."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["Event", "runs"]


class Event(NamedTuple):
    """Something the user must see, over samples ``index_start..index_end`` (inclusive).

    ``kind`` is one of ``"limit"``, ``"velocity-limit"``, ``"near-singular"``, ``"singular"``,
    ``"gimbal-lock"``, ``"diverged"``, ``"singular-crossing"``, ``"inadmissible-crossing"``,
    ``"start-error"``; ``value`` is the worst value of the quantity the message names (SI).
    """

    kind: str
    message: str
    t_start: float
    t_end: float
    index_start: int
    index_end: int
    value: float = float("nan")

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


def runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Inclusive index ranges of the True runs of a boolean array."""
    m = np.asarray(mask, dtype=bool)
    if not m.any():
        return []
    d = np.diff(np.concatenate([[0], m.view(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))
