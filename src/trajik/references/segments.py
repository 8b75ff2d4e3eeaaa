"""References played one after another, and waypoint moves built from them.

A pick-and-place move or a weld seam of several straight pieces is a succession of simple
references: :class:`Segments` (vectors) and :class:`PoseSegments` (poses) play each for its own
duration, starting where the previous one ended; :func:`waypoints` builds the common case, rest
to rest along straight lines through given points (and rotations), with dwells where a point
repeats.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik.exceptions import InvalidReference
from trajik.references.base import PoseReference, PoseSamples, Samples, VectorReference
from trajik.references.constant import ConstantVector
from trajik.references.orientation import ConstantOrientation, PoseFromParts, Slerp
from trajik.references.path_reference import PathReference
from trajik.references.paths import Line
from trajik.references.profiles import Profile, Sinusoidal

__all__ = ["PoseSegments", "Segments", "waypoints"]

Array = NDArray[np.float64]

# Largest gap between the end of one segment and the start of the next (m, rad): beyond
# round-off, a gap is a jump the loop would have to close with an error transient.
CONTINUITY_TOL = 1e-9


def _starts(pieces: Sequence[Any], t_start: float, kind: type[Any],
            name: str) -> tuple[float, ...]:
    if isinstance(pieces, (str, bytes)) or not isinstance(pieces, Sequence) or not pieces:
        raise InvalidReference(name, "must be a non-empty list of references", got=pieces)
    for i, ref in enumerate(pieces):
        if not isinstance(ref, kind):
            raise InvalidReference(f"{name}[{i}]", f"must be a {kind.__name__}",
                                   got=type(ref).__name__)
        if not (math.isfinite(ref.duration) and ref.duration > 0.0):
            raise InvalidReference(f"{name}[{i}]", "must last a positive, finite time",
                                   got=ref.duration)
    starts = [t_start]
    for ref in pieces[:-1]:
        starts.append(starts[-1] + ref.duration)
    return tuple(starts)


def _play(pieces: Sequence[Any], starts: tuple[float, ...], t: Array) -> Any:
    """Sample the segment that owns each time (the first before the span, the last after)."""
    which = np.clip(np.searchsorted(np.asarray(starts), t, side="right") - 1, 0, len(pieces) - 1)
    parts = []
    for i, ref in enumerate(pieces):
        idx = np.flatnonzero(which == i)
        if idx.size:
            parts.append((idx, ref.sample(t[idx] - starts[i] + ref.t_start)))
    first = parts[0][1]
    fields: dict[str, Any] = {"t": t}
    for k, name in enumerate(first._fields):
        if name == "t":
            continue
        if any(samples[k] is None for _, samples in parts):
            fields[name] = None  # a derivative some segment does not give exactly
            continue
        out = np.empty((t.size, *first[k].shape[1:]))
        for idx, samples in parts:
            out[idx] = samples[k]
        fields[name] = out
    return type(first)(**fields)


def _lay_out(obj: Any, segments: Sequence[Any], t_start: float, kind: type[Any],
             values: tuple[str, ...]) -> tuple[Any, ...]:
    """Validate ``segments`` and set the fields of the (frozen) ``obj`` they determine.

    ``segments``, ``t_start``, ``t_end``, ``duration`` and ``starts``; vector segments must
    share their dimension, and each must start at the previous one's end (``values``).
    """
    t0 = validation.real(t_start, "t_start", error=InvalidReference)
    starts = _starts(segments, t0, kind, "segments")
    pieces = tuple(segments)
    dims = {getattr(ref, "dim", None) for ref in pieces}
    if len(dims) != 1:
        raise InvalidReference("segments", "must all have the same dimension", got=sorted(dims))
    _check_joins(pieces, values, "segments")
    t1 = starts[-1] + pieces[-1].duration
    for name, value in (("segments", pieces), ("t_start", t0), ("t_end", t1),
                        ("duration", t1 - t0), ("starts", starts)):
        object.__setattr__(obj, name, value)
    return pieces


def _check_joins(pieces: Sequence[Any], values: Sequence[str], name: str) -> None:
    for i in range(len(pieces) - 1):
        end = pieces[i].sample(np.array([pieces[i].t_end]))
        start = pieces[i + 1].sample(np.array([pieces[i + 1].t_start]))
        for field_name in values:
            gap = float(np.max(np.abs(getattr(end, field_name) - getattr(start, field_name))))
            if gap > CONTINUITY_TOL:
                raise InvalidReference(
                    f"{name}[{i + 1}]", f"does not start where {name}[{i}] ends "
                    f"({field_name} differs by {gap:.3g})",
                    expected="each segment starting at the previous one's end")


@dataclass(frozen=True, eq=False, init=False)
class Segments(VectorReference):
    """Vector references played one after another, each for its own duration.

    Segment ``i`` runs from ``t_start + sum(durations[:i])``, evaluated at its own times
    (``ref.t_start`` onwards), so segments are written without caring when they are played.
    Each must start at the value the previous one ends with (to 1e-9); velocities may jump at
    a join (rest-to-rest profiles, such as :class:`Sinusoidal`, avoid it). After the last
    segment the reference holds its end (as every reference does).

    Parameters
    ----------
    segments : sequence of VectorReference
        All of the same dimension, each of positive duration.
    t_start : float, optional
        When the first segment starts, s.

    Examples
    --------
    >>> import numpy as np
    >>> from trajik.references import Line, PathReference, Sinusoidal
    >>> up = PathReference(Line([0, 0, 0], [0, 0, 0.1]), Sinusoidal(), duration=0.5)
    >>> over = PathReference(Line([0, 0, 0.1], [0.2, 0, 0.1]), Sinusoidal(), duration=1.0)
    >>> move = Segments([up, over])
    >>> move.t_end, move.sample([0.5, 1.0]).x[:, 0].round(3).tolist()
    (1.5, [0.0, 0.1])
    """

    segments: tuple[VectorReference, ...]
    t_start: float
    t_end: float
    dim: int = field(repr=False)
    duration: float = field(repr=False)
    starts: tuple[float, ...] = field(repr=False)

    def __init__(self, segments: Sequence[VectorReference], t_start: float = 0.0) -> None:
        pieces = _lay_out(self, segments, t_start, VectorReference, ("x",))
        object.__setattr__(self, "dim", pieces[0].dim)

    def sample(self, t: ArrayLike) -> Samples:
        """Value and derivatives at ``t`` (shape (N,), s), each (N, dim), from the owning segment.

        At a join the later segment owns the instant. ``xddd`` is None when a segment does not
        give its jerk exactly.
        """
        result: Samples = _play(self.segments, self.starts,
                                    validation.times(t, error=InvalidReference))
        return result


@dataclass(frozen=True, eq=False, init=False)
class PoseSegments(PoseReference):
    """Pose references played one after another: :class:`Segments` for poses.

    Each segment must start at the previous one's end pose (position and rotation to 1e-9).

    Parameters
    ----------
    segments : sequence of PoseReference
        Each of positive duration.
    t_start : float, optional
        When the first segment starts, s.
    """

    segments: tuple[PoseReference, ...]
    t_start: float
    t_end: float
    duration: float = field(repr=False)
    starts: tuple[float, ...] = field(repr=False)

    def __init__(self, segments: Sequence[PoseReference], t_start: float = 0.0) -> None:
        _lay_out(self, segments, t_start, PoseReference, ("p", "R"))

    def sample(self, t: ArrayLike) -> PoseSamples:
        """Pose and derivatives at ``t`` (shape (N,), s) from the owning segment."""
        result: PoseSamples = _play(self.segments, self.starts,
                                        validation.times(t, error=InvalidReference))
        return result


def waypoints(
    points: ArrayLike,
    durations: float | ArrayLike,
    profile: Profile | None = None,
    rotations: ArrayLike | None = None,
    t_start: float = 0.0,
) -> Segments | PoseSegments:
    """A rest-to-rest move along straight lines through ``points``.

    Segment ``i`` goes from ``points[i]`` to ``points[i + 1]`` in ``durations[i]`` seconds with
    the timing ``profile`` (velocity zero at every waypoint). With ``rotations`` the tool also
    turns from ``rotations[i]`` to ``rotations[i + 1]`` (a slerp with the same timing) and the
    result is a pose reference. A repeated waypoint is a dwell: the tool waits there for that
    segment's duration.

    Parameters
    ----------
    points : array_like, shape (K, 3)
        Waypoints, m; ``K >= 2``.
    durations : float or array_like, shape (K - 1,)
        Time of each segment, s (one value: every segment).
    profile : Profile, optional
        Timing of each segment; :class:`Sinusoidal` when omitted.
    rotations : array_like, shape (K, 3, 3), optional
        Tool rotation at each waypoint.
    t_start : float, optional
        Start time, s.

    Returns
    -------
    Segments or PoseSegments

    Examples
    --------
    A pick-and-place move: up, over, down, with a 0.2 s dwell at the top.

    >>> move = waypoints([[0.5, 0, 0.1], [0.5, 0, 0.3], [0.5, 0, 0.3], [0.3, 0.3, 0.3],
    ...                   [0.3, 0.3, 0.1]], [0.6, 0.2, 1.0, 0.6])
    >>> move.t_end
    2.4
    """
    P = validation.array(points, "points", shape=(None, 3), copy=True, error=InvalidReference)
    if P.shape[0] < 2:
        raise InvalidReference("points", "needs at least two waypoints", got=P.shape[0])
    n = P.shape[0] - 1
    T = (validation.array(durations, "durations", shape=(n,), copy=True,
                          error=InvalidReference) if np.ndim(durations)
         else np.full(n, validation.real(durations, "durations", error=InvalidReference)))
    bad = np.flatnonzero(~(T > 0.0))
    if bad.size:
        raise InvalidReference(f"durations[{int(bad[0])}]", "must be a positive time (s)",
                               got=float(T[bad[0]]))
    timing = Sinusoidal() if profile is None else profile
    R = None if rotations is None else validation.array(
        rotations, "rotations", shape=(n + 1, 3, 3), copy=True, error=InvalidReference)
    positions: list[VectorReference] = []
    for i in range(n):
        d = float(T[i])
        if np.array_equal(P[i], P[i + 1]):
            positions.append(ConstantVector(P[i], 0.0, d))
        else:
            positions.append(PathReference(Line(P[i], P[i + 1]), timing, duration=d))
    if R is None:
        return Segments(positions, t_start)
    poses: list[PoseReference] = []
    for i in range(n):
        d = float(T[i])
        turn: Any = (ConstantOrientation(R[i], 0.0, d) if np.array_equal(R[i], R[i + 1])
                     else Slerp(R[i], R[i + 1], timing, duration=d))
        poses.append(PoseFromParts(positions[i], turn))
    return PoseSegments(poses, t_start)
