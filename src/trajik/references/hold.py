"""Extend a reference past its end: the end value, at rest, until a later time.

Useful to watch a tracking error decay once the motion is over (the CLIK paper keeps the end point
for a while after 0.5 s) and for formula references, which do not hold by themselves.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

from numpy.typing import ArrayLike

from trajik import validation
from trajik._kernels import references as _kr
from trajik.exceptions import InvalidReference
from trajik.references.base import (
    PoseReference,
    PoseSamples,
    Program,
    S,
    Samples,
    VectorReference,
    hold_outside,
    sample_program,
)

__all__ = ["Hold", "HoldPose"]


def _check_until(until: float, t_end: float, field_name: str) -> float:
    value = validation.real(until, field_name, error=InvalidReference)
    if value < t_end:
        raise InvalidReference(
            field_name,
            "is before the reference's end",
            got=value,
            expected=f">= the reference's end, {t_end!r} s",
        )
    return value


@dataclass(frozen=True, eq=False)
class Hold(VectorReference):
    """``reference`` up to its ``t_end``, then its end value with zero derivatives.

    Parameters
    ----------
    reference : VectorReference
        The reference to extend.
    until : float
        New end of the span, s, ``>= reference.t_end``. The hold goes on after it as well (as for
        every reference); ``until`` only sets ``t_end``.

    See Also
    --------
    HoldPose : the same for a :class:`~trajik.references.PoseReference`.
    """

    reference: VectorReference
    until: float
    dim: int = field(default=0, init=False, repr=False)
    t_start: float = field(default=0.0, init=False, repr=False)
    t_end: float = field(default=0.0, init=False, repr=False)
    duration: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self) -> None:
        ref = self.reference
        if isinstance(ref, PoseReference):
            raise InvalidReference(
                "reference", "is a PoseReference", expected="Hold for vectors, HoldPose for poses"
            )
        if not isinstance(ref, VectorReference):
            raise InvalidReference("reference", "must be a VectorReference", got=type(ref).__name__)
        until = _check_until(self.until, ref.t_end, "until")
        for name, value in (
            ("until", until),
            ("dim", ref.dim),
            ("t_start", ref.t_start),
            ("t_end", until),
            ("duration", until - ref.t_start),
        ):
            object.__setattr__(self, name, value)

    def sample(self, t: ArrayLike) -> Samples:
        """Value and derivatives at ``t``, each (N, dim); at rest after ``reference.t_end``.

        Parameters
        ----------
        t : array_like, shape (N,)
            Times, s.

        Returns
        -------
        Samples
        """
        times = validation.times(t, error=InvalidReference)
        if self._program is not None:
            return sample_program(self._program, times)
        return hold_outside(self.reference.sample, times, -math.inf, self.reference.t_end)

    @cached_property
    def _program(self) -> Program | None:
        inner = self.reference._program
        if inner is None or inner.position is None:
            return None
        return Program(_kr.held(inner.position, self.reference.t_end, rotation=False), None)

    def sample_adapted(self, t: ArrayLike, adapt: Callable[[Samples], S]) -> S:
        """``adapt(self.sample(t))``, the hold applied after ``adapt``: the same rows, cheaper.

        ``adapt`` maps samples to per-sample arrays (a named tuple whose field ``x`` is the
        held value, every other field a derivative), e.g. :meth:`trajik.Task.adapt`; it sees
        only the moving span and the end.
        """
        return hold_outside(lambda tt: adapt(self.reference.sample(tt)),
                            validation.times(t, error=InvalidReference),
                            -math.inf, self.reference.t_end, values=("x",))


@dataclass(frozen=True, eq=False)
class HoldPose(PoseReference):
    """A pose reference up to its ``t_end``, then its end pose at rest (``v = a = j = w = wd = 0``).

    Parameters
    ----------
    reference : PoseReference
        The reference to extend.
    until : float
        New end of the span, s, ``>= reference.t_end``.
    """

    reference: PoseReference
    until: float
    t_start: float = field(default=0.0, init=False, repr=False)
    t_end: float = field(default=0.0, init=False, repr=False)
    duration: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self) -> None:
        ref = self.reference
        if not isinstance(ref, PoseReference):
            raise InvalidReference("reference", "must be a PoseReference", got=type(ref).__name__)
        until = _check_until(self.until, ref.t_end, "until")
        for name, value in (
            ("until", until),
            ("t_start", ref.t_start),
            ("t_end", until),
            ("duration", until - ref.t_start),
        ):
            object.__setattr__(self, name, value)

    def sample(self, t: ArrayLike) -> PoseSamples:
        """Pose and derivatives at ``t`` (shape (N,), s); at rest after ``reference.t_end``.

        Parameters
        ----------
        t : array_like, shape (N,)
            Times, s.

        Returns
        -------
        PoseSamples
        """
        times = validation.times(t, error=InvalidReference)
        if self._program is not None:
            return sample_program(self._program, times)
        return hold_outside(self.reference.sample, times, -math.inf,
                            self.reference.t_end, values=("p", "R"))

    @cached_property
    def _program(self) -> Program | None:
        inner = self.reference._program
        if inner is None or inner.position is None or inner.rotation is None:
            return None
        t_end = self.reference.t_end
        return Program(_kr.held(inner.position, t_end, rotation=False),
                       _kr.held(inner.rotation, t_end, rotation=True))

    def sample_adapted(self, t: ArrayLike, adapt: Callable[[PoseSamples], S]) -> S:
        """``adapt(self.sample(t))``, the hold applied after ``adapt``.

        See :meth:`Hold.sample_adapted`.
        """
        return hold_outside(lambda tt: adapt(self.reference.sample(tt)),
                            validation.times(t, error=InvalidReference),
                            -math.inf, self.reference.t_end, values=("x",))
