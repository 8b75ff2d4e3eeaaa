r"""Timing laws: how a motion of normalised length 1 is spread over a duration.

A profile is a map :math:`s(\tau)` from normalised time :math:`\tau \in [0, 1]` to normalised
progress :math:`s \in [0, 1]` with :math:`s(0) = 0`, :math:`s(1) = 1`. Scaled to a duration
:math:`T` starting at :math:`t_0`, :math:`\tau = (t - t_0)/T` and

.. math::

    \dot s = s'(\tau)/T, \qquad \ddot s = s''(\tau)/T^2, \qquad \dddot s = s'''(\tau)/T^3 .

Before the start ``s = 0`` and after the end ``s = 1``, with zero derivatives (the motion holds).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import references as _kr
from trajik.exceptions import InvalidReference

__all__ = [
    "PROFILES",
    "HalfSine",
    "Linear",
    "Profile",
    "Quintic",
    "Sinusoidal",
    "Timing",
    "Trapezoidal",
    "profile_from_name",
]

Array = NDArray[np.float64]


class Timing(NamedTuple):
    """Progress and its derivatives, each of shape (N,).

    With :meth:`Profile.law` the derivatives are with respect to normalised time τ; with
    :meth:`Profile.timing` they are with respect to time, in 1/s, 1/s², 1/s³.
    """

    s: Array
    sd: Array
    sdd: Array
    sddd: Array


class Profile(ABC):
    """A normalised timing law ``s(τ)`` on ``τ ∈ [0, 1]``.

    Attributes
    ----------
    name : str
        Registry name, see :data:`PROFILES`.
    peak_rate : float
        ``max ds/dτ``: a path of length ``L`` run in ``T`` seconds peaks at ``peak_rate * L / T``.
    breakpoints : tuple of float
        Interior values of τ where a derivative up to the third jumps.
    """

    name: ClassVar[str]
    #: The compiled law of :mod:`trajik._kernels.references` (0: none, ``_inside`` in numpy).
    _code: ClassVar[int] = 0

    @property
    @abstractmethod
    def peak_rate(self) -> float:
        """``max ds/dτ`` (a path of length ``L`` run in ``T`` s peaks at ``peak_rate * L / T``)."""

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Interior τ where ``s'''`` (or a lower derivative) is discontinuous."""
        return ()

    @abstractmethod
    def _inside(self, tau: Array) -> tuple[Array, Array, Array, Array]:
        """``s, s', s'', s'''`` for ``tau`` already clipped to [0, 1]."""

    def law(self, tau: ArrayLike) -> Timing:
        """Evaluate the normalised law, holding ``s = 0`` before τ = 0 and ``s = 1`` after τ = 1.

        Parameters
        ----------
        tau : array_like, shape (N,)
            Normalised times (any finite values).

        Returns
        -------
        Timing
            ``s``, ``ds/dτ``, ``d²s/dτ²``, ``d³s/dτ³``, each shape (N,).
        """
        return self._law(validation.times(tau, "tau", error=InvalidReference))

    def _law(self, tau_arr: Array) -> Timing:
        # law() on a validated tau
        if self._code:
            return self._compiled(tau_arr, 0.0, 1.0)
        inside = (tau_arr >= 0.0) & (tau_arr <= 1.0)
        if inside.all():  # (a hold evaluates the motion only: the common case)
            return Timing(*self._inside(tau_arr))
        s, ds, dds, ddds = self._inside(np.clip(tau_arr, 0.0, 1.0))
        s = np.where(tau_arr > 1.0, 1.0, np.where(tau_arr < 0.0, 0.0, s))
        return Timing(
            s, np.where(inside, ds, 0.0), np.where(inside, dds, 0.0), np.where(inside, ddds, 0.0)
        )

    def timing(self, t: ArrayLike, duration: float, t_start: float = 0.0) -> Timing:
        """Evaluate the law scaled to ``duration`` seconds starting at ``t_start``.

        Parameters
        ----------
        t : array_like, shape (N,)
            Times, s.
        duration : float
            Motion time ``T`` > 0, s.
        t_start : float, optional
            Start time, s.

        Returns
        -------
        Timing
            ``s`` (dimensionless) and ``ṡ``, ``s̈``, ``s⃛`` in 1/s, 1/s², 1/s³, each shape (N,).
        """
        T = validation.time_step(duration, "duration", error=InvalidReference)
        t0 = validation.real(t_start, "t_start", error=InvalidReference)
        if self._code:
            return self._compiled(validation.times(t, error=InvalidReference), t0, T)
        g = self._law((validation.times(t, error=InvalidReference) - t0) / T)
        return Timing(g.s, g.sd / T, g.sdd / T**2, g.sddd / T**3)

    def _parameter(self) -> float:
        # the law's parameter in its compiled block
        return 0.0

    def _block(self, t_start: float, duration: float, hold_end: float = math.inf
               ) -> Array | None:
        """The compiled profile block over ``[t_start, t_start + duration]``, or None."""
        if not self._code:
            return None
        return _kr.profile_block(self._code, self._parameter(), t_start, duration, hold_end)

    def _compiled(self, t: Array, t_start: float, duration: float) -> Timing:
        block = self._block(t_start, duration)
        out = np.empty((4, t.size))
        _kr.timing_into(block, t, out)
        return Timing(out[0], out[1], out[2], out[3])


class _CompiledProfile(Profile):
    # a built-in law: evaluated by the kernel of its _code
    def _inside(self, tau: Array) -> tuple[Array, Array, Array, Array]:
        return tuple(self._compiled(tau, 0.0, 1.0))  # type: ignore[return-value]



@dataclass(frozen=True)
class Sinusoidal(_CompiledProfile):
    r"""Sinusoidal (cycloidal) velocity: :math:`s = \tau - \sin(2\pi\tau)/(2\pi)`.

    Velocity :math:`\dot s = (1 - \cos 2\pi t/T)/T`: zero velocity and acceleration at both ends,
    peak ``2/T`` at ``T/2``. This is the profile of the CLIK paper's straight line. The jerk is
    ``4π²/T³`` at the ends inside the motion and 0 outside it (a jump).
    """

    name: ClassVar[str] = "sinusoidal"
    _code: ClassVar[int] = _kr.SINUSOIDAL

    @property
    def peak_rate(self) -> float:
        """Peak ``ds/dτ = 2`` at ``τ = 1/2``."""
        return 2.0


@dataclass(frozen=True)
class HalfSine(_CompiledProfile):
    r"""Velocity proportional to :math:`\sin \pi\tau`: :math:`s = (1 - \cos \pi\tau)/2`.

    Zero velocity at both ends but an acceleration step (``±π²/(2T²)``) there.
    """

    name: ClassVar[str] = "half-sine"
    _code: ClassVar[int] = _kr.HALF_SINE

    @property
    def peak_rate(self) -> float:
        """Peak ``ds/dτ = π/2`` at ``τ = 1/2``."""
        return math.pi / 2.0


@dataclass(frozen=True)
class Quintic(_CompiledProfile):
    r"""Minimum-jerk quintic :math:`s = 10\tau^3 - 15\tau^4 + 6\tau^5`.

    Zero velocity and acceleration at both ends; jerk ``60/T³`` at the ends inside the motion.
    """

    name: ClassVar[str] = "quintic"
    _code: ClassVar[int] = _kr.QUINTIC

    @property
    def peak_rate(self) -> float:
        """Peak ``ds/dτ = 15/8`` at ``τ = 1/2``."""
        return 15.0 / 8.0


@dataclass(frozen=True)
class Linear(_CompiledProfile):
    """Constant speed ``1/T``: velocity steps at both ends (infinite acceleration there).

    Suited to sampled or formula-driven references that do not need rest-to-rest motion.
    """

    name: ClassVar[str] = "linear"
    _code: ClassVar[int] = _kr.LINEAR

    @property
    def peak_rate(self) -> float:
        """Constant ``ds/dτ = 1``."""
        return 1.0


@dataclass(frozen=True)
class Trapezoidal(_CompiledProfile):
    """Trapezoidal velocity: constant acceleration, cruise, constant deceleration.

    Parameters
    ----------
    accel_fraction : float, optional
        Fraction ``f ∈ (0, 0.5]`` of the duration spent accelerating (and as much decelerating);
        ``0.5`` gives a triangular velocity. Peak rate ``1/(1 - f)``, acceleration
        ``1/(f (1 - f))`` in normalised units.

    Notes
    -----
    The jerk is a Dirac impulse at the four corners ``τ = 0, f, 1 - f, 1``; between corners it is
    exactly 0 and that is what is returned (at a corner, the value of the adjacent piece).
    """

    accel_fraction: float = 0.25

    name: ClassVar[str] = "trapezoidal"
    _code: ClassVar[int] = _kr.TRAPEZOIDAL

    def __post_init__(self) -> None:
        f = validation.real(self.accel_fraction, "accel_fraction", error=InvalidReference)
        if not 0.0 < f <= 0.5:
            raise InvalidReference(
                "accel_fraction", "out of range", got=self.accel_fraction, expected="0 < f <= 0.5"
            )
        object.__setattr__(self, "accel_fraction", f)

    def _parameter(self) -> float:
        return self.accel_fraction

    @property
    def peak_rate(self) -> float:
        """Cruise value of ``ds/dτ``, ``1/(1 - f)``."""
        return 1.0 / (1.0 - self.accel_fraction)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """The inner corners ``f`` and ``1 - f``."""
        f = self.accel_fraction
        return (f,) if f == 0.5 else (f, 1.0 - f)


#: Profile classes by registry name.
PROFILES: dict[str, type[Profile]] = {
    cls.name: cls for cls in (Sinusoidal, HalfSine, Trapezoidal, Quintic, Linear)
}


def profile_from_name(name: str, **kwargs: Any) -> Profile:
    """Build a profile from its registry name.

    Parameters
    ----------
    name : str
        One of ``"sinusoidal"``, ``"half-sine"``, ``"trapezoidal"``, ``"quintic"``, ``"linear"``
        (case-insensitive; ``_`` is accepted for ``-``).
    **kwargs
        Parameters of the profile, e.g. ``accel_fraction=0.2`` for ``"trapezoidal"``.

    Returns
    -------
    Profile

    Raises
    ------
    InvalidReference
        For an unknown name (the message lists the valid ones) or parameters the profile lacks.

    Examples
    --------
    >>> profile_from_name("trapezoidal", accel_fraction=0.2)
    Trapezoidal(accel_fraction=0.2)
    """
    key = name.strip().lower().replace("_", "-") if isinstance(name, str) else name
    cls = PROFILES.get(key) if isinstance(key, str) else None
    if cls is None:
        raise InvalidReference(
            "profile", "unknown profile name", got=name, expected=f"one of {sorted(PROFILES)}"
        )
    try:
        return cls(**kwargs)
    except TypeError:
        raise InvalidReference(
            f"profile.{cls.name}",
            "unexpected parameters",
            got=sorted(kwargs),
            expected="accel_fraction" if cls is Trapezoidal else "no parameters",
        ) from None
