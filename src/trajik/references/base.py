"""Sample containers and the abstract reference types every task reference implements.

A reference is defined, or meaningful, on ``[t_start, t_end]``; unless a class says otherwise it
holds its end value with zero derivatives for ``t > t_end``. Samples are batches: one call gives
all derivatives at all requested times, shape ``(N, ...)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, NamedTuple, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik._kernels import references as _kr

__all__ = [
    "OrientationReference",
    "OrientationSamples",
    "PoseReference",
    "PoseSamples",
    "Samples",
    "VectorReference",
]

Array = NDArray[np.float64]
S = TypeVar("S", bound=tuple[Any, ...])  # a samples named tuple


class Samples(NamedTuple):
    """A vector-valued reference sampled at ``N`` times.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Times, s.
    x : ndarray, shape (N, m)
        Value (SI: m, rad).
    xd : ndarray, shape (N, m)
        First time derivative (per s).
    xdd : ndarray, shape (N, m)
        Second time derivative (per s²).
    xddd : ndarray, shape (N, m) or None
        Third time derivative (per s³) when the reference gives it exactly, else ``None``.
    """

    t: Array
    x: Array
    xd: Array
    xdd: Array
    xddd: Array | None


class OrientationSamples(NamedTuple):
    """An orientation reference sampled at ``N`` times.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Times, s.
    R : ndarray, shape (N, 3, 3)
        Rotation of the tool in the world frame.
    w : ndarray, shape (N, 3)
        Angular velocity in the world frame, rad/s: ``hat(w) = Rdot R^T``.
    wd : ndarray, shape (N, 3)
        Angular acceleration in the world frame, rad/s².
    """

    t: Array
    R: Array
    w: Array
    wd: Array


class PoseSamples(NamedTuple):
    """A pose reference sampled at ``N`` times (world frame throughout).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Times, s.
    p, v, a : ndarray, shape (N, 3)
        Position (m), velocity (m/s), acceleration (m/s²).
    j : ndarray, shape (N, 3) or None
        Jerk (m/s³) when the position reference gives it exactly, else ``None``.
    R : ndarray, shape (N, 3, 3)
        Rotation.
    w, wd : ndarray, shape (N, 3)
        Angular velocity (rad/s) and acceleration (rad/s²).
    """

    t: Array
    p: Array
    v: Array
    a: Array
    j: Array | None
    R: Array
    w: Array
    wd: Array


class Program(NamedTuple):
    """A reference compiled for :mod:`trajik._kernels.references`.

    Attributes
    ----------
    position : ndarray or None
        The spec of its vector part (a position, or any vector), None for an orientation.
    rotation : ndarray or None
        The spec of its rotation part, None for a vector reference.
    """

    position: Array | None
    rotation: Array | None


class _Compiled:
    # what every reference answers when asked for its compiled program: none by default
    @property
    def _program(self) -> Program | None:
        """The reference compiled (:class:`Program`), or None when it does not compile."""
        return None


def sample_vector(spec: Array, t: Array) -> Samples:
    """Samples of a compiled vector part at the validated times ``t``."""
    dim = int(spec[1])
    out = np.empty((4, t.size, dim))
    _kr.vector_columns(spec, t, np.arange(dim), out[0], out[1], out[2], out[3])
    return Samples(t, out[0], out[1], out[2], out[3])


def sample_rotation(spec: Array, t: Array) -> OrientationSamples:
    """Samples of a compiled rotation part at the validated times ``t``."""
    R = np.empty((t.size, 3, 3))
    out = np.empty((2, t.size, 3))
    _kr.rotation_columns(spec, t, 0, R.reshape(t.size, 9), out[0], out[1])
    return OrientationSamples(t, R, out[0], out[1])


def pose_samples(position: Samples, orientation: OrientationSamples) -> PoseSamples:
    """The pose samples of a position's and an orientation's samples at the same times."""
    return PoseSamples(t=position.t, p=position.x, v=position.xd, a=position.xdd,
                       j=position.xddd, R=orientation.R, w=orientation.w, wd=orientation.wd)


def sample_program(program: Program, t: Array) -> Any:
    """Samples of a compiled reference at the validated times ``t``.

    :class:`Samples` for a vector part alone, :class:`OrientationSamples` for a rotation part
    alone, :class:`PoseSamples` for both.
    """
    if program.rotation is None:
        assert program.position is not None
        return sample_vector(program.position, t)
    rotation = sample_rotation(program.rotation, t)
    if program.position is None:
        return rotation
    return pose_samples(sample_vector(program.position, t), rotation)


class VectorReference(_Compiled, ABC):
    """A reference ``x(t) ∈ R^dim`` with exact time derivatives.

    Attributes
    ----------
    dim : int
        Number of components ``m``.
    t_start, t_end : float
        Span on which the reference is defined or meaningful, s.
    duration : float
        ``t_end - t_start``, s.
    """

    dim: int
    t_start: float
    t_end: float
    duration: float

    @abstractmethod
    def sample(self, t: ArrayLike) -> Samples:
        """Value and derivatives at the times ``t``.

        Parameters
        ----------
        t : array_like, shape (N,)
            Finite times, s, in any order (a scalar counts as one time).

        Returns
        -------
        Samples
            Arrays of shape ``(N, dim)``.

        Raises
        ------
        InvalidReference
            If ``t`` is not 1-D or holds NaN/inf.
        """


class OrientationReference(_Compiled, ABC):
    """A rotation reference ``R(t) ∈ SO(3)`` with world angular velocity and acceleration."""

    t_start: float
    t_end: float
    duration: float

    @abstractmethod
    def sample(self, t: ArrayLike) -> OrientationSamples:
        """Rotation, angular velocity and acceleration at the times ``t`` (shape (N,)), s."""


class PoseReference(_Compiled, ABC):
    """A tool pose reference: position with derivatives and orientation with ``w``, ``wd``."""

    t_start: float
    t_end: float
    duration: float

    @abstractmethod
    def sample(self, t: ArrayLike) -> PoseSamples:
        """Position, orientation and their derivatives at the times ``t`` (shape (N,)), s."""


def hold_outside(evaluate: Callable[[Array], S], t: Array, t_lo: float, t_hi: float,
                 values: tuple[str, ...] = ("x",)) -> S:
    """Evaluate at ``clip(t, t_lo, t_hi)`` and zero every derivative outside ``[t_lo, t_hi]``.

    The held value is the reference's own value at the bound, so the hold is continuous in
    position; pass ``t_lo = -inf`` to hold only after ``t_hi``. ``evaluate`` returns samples (a
    named tuple with a ``t`` field, e.g. :class:`Samples` or :class:`PoseSamples`): the fields
    named in ``values`` are held, every other array field is a derivative, zero outside.

    ``evaluate`` runs once on the times inside the span plus each bound that is held: a long hold
    costs no more than its end point.
    """
    below: Any
    above: Any
    inside: Any
    if t.size < 2 or bool(np.all(t[1:] >= t[:-1])):
        # sorted times (a time grid): before, inside and after are slices
        n_below = int(np.searchsorted(t, t_lo, side="left"))
        n_above = t.size - int(np.searchsorted(t, t_hi, side="right"))
        n_in = t.size - n_below - n_above
        below, inside, above = (slice(0, n_below), slice(n_below, n_below + n_in),
                                slice(n_below + n_in, t.size))
    else:
        below, above = t < t_lo, t > t_hi
        n_below, n_above = int(np.count_nonzero(below)), int(np.count_nonzero(above))
        n_in = t.size - n_below - n_above
        inside = ~(below | above)
    if n_below == 0 and n_above == 0:
        return evaluate(t)
    bounds = [t_lo] * (n_below > 0) + [t_hi] * (n_above > 0)
    raw = evaluate(np.concatenate([t[inside], np.asarray(bounds, dtype=np.float64)]))
    fields: dict[str, Any] = {}
    for name, arr in zip(raw._fields, raw, strict=True):  # type: ignore[attr-defined]
        if name == "t" or arr is None:
            fields[name] = t if name == "t" else None
            continue
        held = name in values
        out = (np.empty if held else np.zeros)((t.size, *arr.shape[1:]))
        out[inside] = arr[:n_in]
        if held and n_below:
            out[below] = arr[n_in]
        if held and n_above:
            out[above] = arr[-1]
        fields[name] = out
    return type(raw)(**fields)
