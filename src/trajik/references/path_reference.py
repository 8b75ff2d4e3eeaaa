r"""A geometric path run in time by a timing law: the position reference of a tool point.

.. math::

    x = p(s), \quad \dot x = p'\dot s, \quad \ddot x = p''\dot s^2 + p'\ddot s, \quad
    \dddot x = p'''\dot s^3 + 3p''\dot s\ddot s + p'\dddot s

with :math:`s = s(t)` from the profile. The CLIK paper's straight line with sinusoidal velocity,
:math:`\dot s\,L = (L/T)(1 - \cos 2\pi t/T)`, is ``PathReference(Line(a, b), Sinusoidal(), T)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from trajik import validation
from trajik._kernels import references as _kr
from trajik.exceptions import InvalidReference
from trajik.references.base import Program, Samples, VectorReference, sample_program
from trajik.references.paths import Line, Path
from trajik.references.profiles import Profile

__all__ = ["PathReference"]


@dataclass(frozen=True, eq=False)
class PathReference(VectorReference):
    """Position along ``path`` with timing ``profile`` over ``duration`` seconds.

    Parameters
    ----------
    path : Path
        The curve, e.g. :class:`~trajik.references.Line`.
    profile : Profile
        The timing law, e.g. :class:`~trajik.references.Sinusoidal` (see
        :func:`~trajik.references.profile_from_name`).
    duration : float
        Motion time ``T`` > 0, s.
    t_start : float, optional
        Start of the motion, s. Before it the reference rests at the path's start, after
        ``t_end = t_start + duration`` at its end, with zero derivatives.

    Notes
    -----
    ``xddd`` is exact wherever the profile's jerk is finite; at a trapezoid's corners it is the
    value of the adjacent piece (the true jerk is an impulse there).

    Examples
    --------
    >>> from trajik.references import Line, Sinusoidal
    >>> ref = PathReference(Line([0, 0, 0], [0.5, 0, 0]), Sinusoidal(), duration=0.5)
    >>> float(ref.sample([0.25]).xd[0, 0])  # peak speed 2 L / T
    2.0
    """

    path: Path
    profile: Profile
    duration: float
    t_start: float = 0.0
    dim: int = field(default=3, init=False, repr=False)
    t_end: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.path, Path):
            raise InvalidReference(
                "path",
                "must be a Path",
                got=type(self.path).__name__,
                expected="Line, Arc, Ellipse",
            )
        if not isinstance(self.profile, Profile):
            raise InvalidReference(
                "profile",
                "must be a Profile",
                got=self.profile,
                expected="e.g. Sinusoidal() or profile_from_name('sinusoidal')",
            )
        T = validation.time_step(self.duration, "duration", error=InvalidReference)
        t0 = validation.real(self.t_start, "t_start", error=InvalidReference)
        object.__setattr__(self, "duration", T)
        object.__setattr__(self, "t_start", t0)
        object.__setattr__(self, "t_end", t0 + T)

    def sample(self, t: ArrayLike) -> Samples:
        """Position, velocity, acceleration and jerk at ``t``, each shape (N, 3), SI.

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
        # a path or a profile of the user's own: its numpy evaluation, the compiled chain rule
        timing = self.profile.timing(times, self.duration, self.t_start)
        points = self.path._points(timing.s)  # s from the timing law: finite, 1-D
        out = np.empty((4, times.size, 3))
        _kr.chain_rule_into(isinstance(self.path, Line), np.stack(points), np.stack(timing),
                            out)
        return Samples(t=times, x=out[0], xd=out[1], xdd=out[2], xddd=out[3])

    @cached_property
    def _program(self) -> Program | None:
        profile = self.profile._block(self.t_start, self.duration)
        path = self.path._block
        if profile is None or path is None:
            return None
        return Program(_kr.vector_path_spec(profile, path), None)
