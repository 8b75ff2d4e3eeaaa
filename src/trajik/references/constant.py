"""A reference that stays put: a constant vector with zero derivatives."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import references as _kr
from trajik.exceptions import InvalidReference
from trajik.references.base import Program, Samples, VectorReference, sample_program

__all__ = ["ConstantVector"]


@dataclass(frozen=True, eq=False, init=False)
class ConstantVector(VectorReference):
    """The constant ``value`` at every time, with zero derivatives.

    Parameters
    ----------
    value : array_like, shape (m,)
        The value, SI units.
    t_start, t_end : float, optional
        Nominal span, s (default: the instant ``[0, 0]``); a pose built from parts ignores the
        span of a part of zero duration.
    """

    value: NDArray[np.float64]
    t_start: float
    t_end: float
    dim: int = field(repr=False)
    duration: float = field(repr=False)

    def __init__(self, value: ArrayLike, t_start: float = 0.0, t_end: float | None = None) -> None:
        v = validation.array(value, "value", shape=(None,), copy=True, error=InvalidReference)
        if v.size == 0:
            raise InvalidReference("value", "must have at least one component", got=v.tolist())
        t0 = validation.real(t_start, "t_start", error=InvalidReference)
        t1 = t0 if t_end is None else validation.real(t_end, "t_end", error=InvalidReference)
        if t1 < t0:
            raise InvalidReference("t_end", "is before t_start", got=t1, expected=f">= {t0!r}")
        for name, item in (
            ("value", v),
            ("t_start", t0),
            ("t_end", t1),
            ("dim", v.size),
            ("duration", t1 - t0),
        ):
            object.__setattr__(self, name, item)

    def sample(self, t: ArrayLike) -> Samples:
        """Return ``value`` and zero derivatives at ``t`` (shape (N,), s), each (N, m)."""
        return sample_program(self._program, validation.times(t, error=InvalidReference))

    @cached_property
    def _program(self) -> Program:
        return Program(_kr.vector_constant_spec(self.value), None)
