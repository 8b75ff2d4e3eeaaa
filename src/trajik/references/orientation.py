r"""Orientation references and the pose built from a position and an orientation reference.

:class:`Slerp` turns about one fixed axis at the pace of a timing law:

.. math::

    R(t) = R_0 \exp\!\big(s(t)[\varphi]_\times\big), \quad \varphi = \log(R_0^T R_1),
    \qquad \omega = R_0\varphi\,\dot s, \quad \dot\omega = R_0\varphi\,\ddot s

(world frame: ``exp(s φ)`` leaves ``φ`` fixed, so the body rate ``φ ṡ`` maps to the world by
``R_0`` alone, and the axis never moves).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import references as _kr
from trajik.exceptions import InvalidReference
from trajik.references.base import (
    OrientationReference,
    OrientationSamples,
    PoseReference,
    PoseSamples,
    Program,
    VectorReference,
    pose_samples,
    sample_program,
)
from trajik.references.profiles import Profile
from trajik.references.so3 import hat, log_so3

__all__ = ["ConstantOrientation", "PoseFromParts", "Slerp"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False, init=False)
class Slerp(OrientationReference):
    """Rotation from ``R0`` to ``R1`` about a fixed axis, timed by ``profile``.

    Parameters
    ----------
    R0, R1 : array_like, shape (3, 3)
        Start and end rotations (world frame), orthonormal with det +1 to 1e-9.
    profile : Profile
        Timing law of the turned angle.
    duration : float
        Motion time > 0, s.
    t_start : float, optional
        Start time, s; before it ``R = R0``, after ``t_end`` ``R = R1``, with ``w = wd = 0``.

    Attributes
    ----------
    phi : ndarray, shape (3,)
        ``log(R0^T R1)``, the turn in ``R0``'s frame, rad, ``|phi| <= π``. For a half-turn the
        axis is one of the two equivalent ones.
    """

    R0: Array
    R1: Array
    profile: Profile
    duration: float
    t_start: float
    t_end: float = field(repr=False)
    phi: Array = field(repr=False)

    def __init__(
        self,
        R0: ArrayLike,
        R1: ArrayLike,
        profile: Profile,
        duration: float,
        t_start: float = 0.0,
    ) -> None:
        A = validation.rotation(R0, "Slerp.R0", error=InvalidReference)
        B = validation.rotation(R1, "Slerp.R1", error=InvalidReference)
        if not isinstance(profile, Profile):
            raise InvalidReference(
                "Slerp.profile", "must be a Profile", got=profile, expected="e.g. Quintic()"
            )
        T = validation.time_step(duration, "Slerp.duration", error=InvalidReference)
        t0 = validation.real(t_start, "Slerp.t_start", error=InvalidReference)
        phi = log_so3(A.T @ B)
        phi.setflags(write=False)
        for name, value in (
            ("R0", A),
            ("R1", B),
            ("profile", profile),
            ("duration", T),
            ("t_start", t0),
            ("t_end", t0 + T),
            ("phi", phi),
        ):
            object.__setattr__(self, name, value)

    def sample(self, t: ArrayLike) -> OrientationSamples:
        """Rotation (N, 3, 3), angular velocity and acceleration (N, 3), world frame, at ``t``.

        Parameters
        ----------
        t : array_like, shape (N,)
            Times, s.

        Returns
        -------
        OrientationSamples
            After ``t_end`` ``R`` is exactly ``R1``.
        """
        times = validation.times(t, error=InvalidReference)
        if self._program is not None:
            return sample_program(self._program, times)
        # a profile of the user's own: its timing in numpy, the compiled turn
        timing = self.profile.timing(times, self.duration, self.t_start)
        R = np.empty((times.size, 3, 3))
        out = np.empty((2, times.size, 3))
        _kr.slerp_progress_into(self._spec(None), np.stack(timing), R.reshape(-1, 9), out[0],
                                out[1])
        return OrientationSamples(t=times, R=R, w=out[0], wd=out[1])

    def _spec(self, profile: Array | None) -> Array:
        th = float(np.linalg.norm(self.phi))
        K = hat(self.phi / th) if th > 0.0 else np.zeros((3, 3))
        return _kr.slerp_spec(profile, self.R0, self.R1, self.phi, K)

    @cached_property
    def _program(self) -> Program | None:
        profile = self.profile._block(self.t_start, self.duration)
        return None if profile is None else Program(None, self._spec(profile))


@dataclass(frozen=True, eq=False, init=False)
class ConstantOrientation(OrientationReference):
    """The fixed rotation ``R`` at every time (``w = wd = 0``).

    Parameters
    ----------
    R : array_like, shape (3, 3)
        Rotation, orthonormal with det +1 to 1e-9.
    t_start, t_end : float, optional
        Nominal span, s (default the instant ``[0, 0]``, which a :class:`PoseFromParts` ignores).
    """

    R: Array
    t_start: float
    t_end: float
    duration: float = field(repr=False)

    def __init__(self, R: ArrayLike, t_start: float = 0.0, t_end: float | None = None) -> None:
        rot = validation.rotation(R, "ConstantOrientation.R", error=InvalidReference)
        t0 = validation.real(t_start, "ConstantOrientation.t_start", error=InvalidReference)
        t1 = t0 if t_end is None else validation.real(t_end, "ConstantOrientation.t_end",
                                                      error=InvalidReference)
        if t1 < t0:
            raise InvalidReference(
                "ConstantOrientation.t_end", "is before t_start", got=t1, expected=f">= {t0!r}"
            )
        for name, value in (("R", rot), ("t_start", t0), ("t_end", t1), ("duration", t1 - t0)):
            object.__setattr__(self, name, value)

    def sample(self, t: ArrayLike) -> OrientationSamples:
        """Return ``R`` (N, 3, 3) and zero ``w``, ``wd`` (N, 3) at ``t`` (shape (N,), s)."""
        return sample_program(self._program, validation.times(t, error=InvalidReference))

    @cached_property
    def _program(self) -> Program:
        return Program(None, _kr.rotation_constant_spec(self.R))


@dataclass(frozen=True, eq=False)
class PoseFromParts(PoseReference):
    """A pose reference from a position reference and an orientation reference.

    Parameters
    ----------
    position : VectorReference
        Tool position, ``dim == 3``, m.
    orientation : OrientationReference
        Tool rotation, world frame.

    Notes
    -----
    The span is the union of the parts' spans, ignoring a part of zero duration (a constant)
    unless both are; each part keeps its own behaviour outside its own span.
    """

    position: VectorReference
    orientation: OrientationReference
    t_start: float = field(default=0.0, init=False, repr=False)
    t_end: float = field(default=0.0, init=False, repr=False)
    duration: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.position, VectorReference):
            raise InvalidReference(
                "position", "must be a VectorReference", got=type(self.position).__name__
            )
        if self.position.dim != 3:
            raise InvalidReference(
                "position.dim", "must be 3 (a point in space)", got=self.position.dim
            )
        if not isinstance(self.orientation, OrientationReference):
            raise InvalidReference(
                "orientation",
                "must be an OrientationReference",
                got=type(self.orientation).__name__,
                expected="Slerp or ConstantOrientation",
            )
        parts = [p for p in (self.position, self.orientation) if p.duration > 0.0]
        parts = parts or [self.position, self.orientation]
        t0 = min(p.t_start for p in parts)
        t1 = max(p.t_end for p in parts)
        if not (math.isfinite(t0) and math.isfinite(t1)):
            raise InvalidReference("PoseFromParts", "parts must have finite spans", got=(t0, t1))
        object.__setattr__(self, "t_start", t0)
        object.__setattr__(self, "t_end", t1)
        object.__setattr__(self, "duration", t1 - t0)

    def sample(self, t: ArrayLike) -> PoseSamples:
        """Position with derivatives and orientation with ``w``, ``wd`` at ``t`` (shape (N,), s).

        Parameters
        ----------
        t : array_like, shape (N,)
            Times, s.

        Returns
        -------
        PoseSamples
        """
        times = validation.times(t, error=InvalidReference)
        pos = self.position.sample(times)
        rot = self.orientation.sample(times)
        return pose_samples(pos, rot)

    @cached_property
    def _program(self) -> Program | None:
        pos, rot = self.position._program, self.orientation._program
        if pos is None or rot is None:
            return None
        return Program(pos.position, rot.rotation)
