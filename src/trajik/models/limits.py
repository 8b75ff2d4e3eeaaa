"""Joint limits: per-coordinate bounds and named linear inequalities, checked and measured.

A limit is satisfied when ``lower <= value <= upper``; its *slack* is the distance to the nearer
bound (negative when violated), in the coordinate's own unit (m or rad). Speed and acceleration
limits bound ``|qd|`` and ``|qdd|`` per coordinate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik.exceptions import InvalidModel, OutsideLimits

__all__ = ["JointLimits", "LimitViolation", "LinearLimit"]


@dataclass(frozen=True)
class LinearLimit:
    """A named inequality ``lower <= coefficients . q <= upper`` (e.g. ``65° < q3 − q4 < 130°``).

    Parameters
    ----------
    name : str
        Shown in reports, e.g. ``"q3-q4"``.
    coefficients : array_like, shape (dof,)
    lower, upper : float
        Bounds in SI units of ``coefficients . q`` (rad for angle combinations).
    """

    name: str
    coefficients: NDArray[np.float64]
    lower: float
    upper: float

    def __post_init__(self) -> None:
        c = validation.array(self.coefficients, f"limits.linear[{self.name}].coefficients",
                             shape=(None,), error=InvalidModel)
        object.__setattr__(self, "coefficients", c)
        where = f"limits.linear[{self.name}]"
        # a quoted or complex bound is named here, not a TypeError in the comparison below
        lower = validation.real(self.lower, f"{where}.lower", finite=False, error=InvalidModel)
        upper = validation.real(self.upper, f"{where}.upper", finite=False, error=InvalidModel)
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        _check_bounds(where, lower, upper)


class LimitViolation(NamedTuple):
    """One violated limit at one configuration."""

    name: str
    value: float
    lower: float
    upper: float

    @property
    def amount(self) -> float:
        """How far outside the interval the value lies (positive, SI units)."""
        return float(max(self.lower - self.value, self.value - self.upper))

    def __str__(self) -> str:
        return (
            f"{self.name} = {self.value:.6g} outside [{self.lower:.6g}, {self.upper:.6g}] "
            f"by {self.amount:.3g}"
        )


def _check_bounds(field_name: str, lower: float, upper: float) -> None:
    if np.isnan(lower) or np.isnan(upper):
        raise InvalidModel(field_name, "bounds must not be NaN", got=(lower, upper))
    if lower > upper:
        raise InvalidModel(
            field_name, "lower bound exceeds upper bound", got=(lower, upper),
            expected="lower <= upper",
        )
    if lower == np.inf or upper == -np.inf:
        # [inf, inf] passes the test above, yet no finite value is inside it
        raise InvalidModel(field_name, "an infinite bound must be -inf below or +inf above",
                           got=(lower, upper), expected="lower < inf and upper > -inf "
                           "(-inf, inf: no limit)")


def _rate_limit(value: ArrayLike, label: str, unit: str,
                names: tuple[str, ...]) -> NDArray[np.float64]:
    # a private read-only copy of positive bounds, one per coordinate (inf: none)
    n = len(names)
    v = validation.array(value, f"limits.{label}", shape=(n,), copy=True, finite=False,
                         error=InvalidModel)
    for i in range(n):
        if np.isnan(v[i]) or v[i] <= 0:
            raise InvalidModel(f"limits.{label}[{names[i]}]", "must be positive",
                               got=float(v[i]), expected=f"a bound > 0 ({unit}; inf: none)")
    return v


@dataclass(frozen=True)
class JointLimits:
    """Position, speed and acceleration limits of a chain's actuated coordinates.

    Parameters
    ----------
    lower, upper : array_like, shape (dof,)
        Bounds per coordinate (m or rad); ``±inf`` for unlimited.
    names : tuple of str
        Coordinate names used in reports.
    linear : tuple of LinearLimit
        Coupled limits.
    velocity : array_like, shape (dof,), optional
        Maximum ``|qd|`` per coordinate (m/s or rad/s); ``inf`` for unlimited.
    acceleration : array_like, shape (dof,), optional
        Maximum ``|qdd|`` per coordinate (m/s² or rad/s²); ``inf`` for unlimited.

    Examples
    --------
    >>> import numpy as np
    >>> lim = JointLimits([-1.0, -2.0], [1.0, 0.5], ("a", "b"), acceleration=[10.0, np.inf])
    >>> lim.rate_bounds()[1].tolist()
    [10.0, inf]
    >>> lim.check_inside([0.0, 0.7])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    trajik.exceptions.OutsideLimits: q0: outside the joint limits: b = 0.7 outside [-2, 0.5] ...
    """

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    names: tuple[str, ...]
    linear: tuple[LinearLimit, ...] = ()
    velocity: NDArray[np.float64] | None = field(default=None)
    acceleration: NDArray[np.float64] | None = field(default=None)

    def __post_init__(self) -> None:
        names = self.names
        if isinstance(names, str) or not all(isinstance(k, str) for k in names):
            # a bare string would be taken letter by letter as the names
            raise InvalidModel("limits.names", "must be a sequence of strings, one per "
                               "coordinate", got=names, expected='e.g. ("q1", "q2")')
        if len(set(names)) != len(names):
            twice = next(k for k in names if names.count(k) > 1)
            raise InvalidModel("limits.names", "are not distinct: reports could not tell "
                               "the coordinates apart", got=twice, expected="distinct names")
        object.__setattr__(self, "names", tuple(names))
        n = len(names)
        # private read-only copies (the limits are frozen, and their packing is kept); infinite
        # bounds allowed (none), NaN not
        lo, hi = (validation.array(value, f"limits.{label}", shape=(n,), copy=True, finite=False,
                                   error=InvalidModel)
                  for label, value in (("lower", self.lower), ("upper", self.upper)))
        for label, arr in (("lower", lo), ("upper", hi)):
            if np.any(np.isnan(arr)):
                raise InvalidModel(f"limits.{label}", "must not contain NaN", got=arr.tolist())
        for i in range(n):
            _check_bounds(f"limits[{names[i]}]", float(lo[i]), float(hi[i]))
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "linear", tuple(self.linear))
        for k, lim in enumerate(self.linear):
            if not isinstance(lim, LinearLimit):
                raise InvalidModel(f"limits.linear[{k}]", "must be a LinearLimit",
                                   got=lim, expected="LinearLimit(name, coefficients, lower, "
                                   "upper)")
            if lim.name in names or any(o.name == lim.name for o in self.linear[:k]):
                # the slack columns and events are named by limit_names: one name, two limits
                raise InvalidModel(f"limits.linear[{lim.name}]", "has the name of another "
                                   "limit", got=lim.name,
                                   expected="a name no coordinate or other limit has")
            if lim.coefficients.shape != (n,):
                raise InvalidModel(f"limits.linear[{lim.name}].coefficients",
                                   "has the wrong length", got=lim.coefficients.shape,
                                   expected=f"({n},)")
        for label, unit in (("velocity", "rad/s or m/s"), ("acceleration", "rad/s² or m/s²")):
            value = getattr(self, label)
            if value is not None:
                object.__setattr__(self, label, _rate_limit(value, label, unit, self.names))

    @classmethod
    def unlimited(cls, names: tuple[str, ...]) -> JointLimits:
        """No limits at all on ``len(names)`` coordinates."""
        n = len(names)
        return cls(np.full(n, -np.inf), np.full(n, np.inf), names)

    @property
    def dof(self) -> int:
        """Number of coordinates."""
        return len(self.names)

    @property
    def limit_names(self) -> tuple[str, ...]:
        """Names of every limit, bounds first, in the column order of :meth:`slack`."""
        return self.names + tuple(lim.name for lim in self.linear)

    def rate_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(vmax, amax)``, each shape (dof,): the speed and acceleration limits for the loop.

        ``inf`` where a coordinate (or the whole chain) has none; fresh arrays the loop may keep.
        """
        n = self.dof
        vmax = np.full(n, np.inf) if self.velocity is None else np.array(self.velocity)
        amax = np.full(n, np.inf) if self.acceleration is None else np.array(self.acceleration)
        return vmax, amax

    def check_inside(self, q: ArrayLike, name: str = "q0") -> None:
        """Raise unless configuration ``q`` (dof,) satisfies every position limit.

        Parameters
        ----------
        q : array_like, shape (dof,)
            Coordinates (rad, m).
        name : str
            The field the error names (``"q0"``, ``"run.q0"``).

        Raises
        ------
        OutsideLimits
            Listing every violated limit, its value, its interval and by how much (SI units),
            and pointing to :func:`trajik.solve_ik`; ``violations`` holds them.
        """
        Q = validation.array(q, name, shape=(self.dof,), error=InvalidModel)
        bad = self.check(Q)
        if bad:
            raise OutsideLimits(name, bad, Q.tolist())

    @cached_property
    def packed(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(lower, upper, C)`` for the integration loop.

        The bounds of every limit, shape (n_limits,), in the order of :attr:`limit_names`, and
        the coefficient rows of the linear ones, shape (n_limits - dof, dof).
        """
        C = np.array([lim.coefficients for lim in self.linear], dtype=np.float64).reshape(
            len(self.linear), self.dof)
        lo = np.concatenate([self.lower, [lim.lower for lim in self.linear]])
        hi = np.concatenate([self.upper, [lim.upper for lim in self.linear]])
        return lo, hi, C

    def _values(self, Q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                        NDArray[np.float64]]:
        if not self.linear:
            return Q, self.lower, self.upper
        vals = [Q]
        los = [self.lower]
        his = [self.upper]
        if self.linear:
            C = np.array([lim.coefficients for lim in self.linear])
            vals.append(Q @ C.T)
            los.append(np.array([lim.lower for lim in self.linear]))
            his.append(np.array([lim.upper for lim in self.linear]))
        return np.concatenate(vals, axis=-1), np.concatenate(los), np.concatenate(his)

    def slack(self, q: ArrayLike) -> NDArray[np.float64]:
        """Distance to the nearer bound of every limit, negative when violated.

        Parameters
        ----------
        q : array_like, shape (dof,) or (N, dof)

        Returns
        -------
        ndarray, shape (n_limits,) or (N, n_limits)
            Columns ordered as :attr:`limit_names`; ``inf`` for unbounded limits.
        """
        Q = validation.array(q, "q", shape=None, error=InvalidModel)
        if Q.shape[-1] != self.dof:
            raise InvalidModel("q", "has the wrong length", got=Q.shape[-1],
                               expected=f"{self.dof} coordinates")
        vals, lo, hi = self._values(Q)
        with np.errstate(invalid="ignore"):
            return np.minimum(vals - lo, hi - vals)

    def check(self, q: ArrayLike) -> list[LimitViolation]:
        """Every limit that configuration ``q`` (dof,) violates, with the amount."""
        Q = validation.array(q, "q", shape=(self.dof,), error=InvalidModel)
        vals, lo, hi = self._values(Q)
        names = self.limit_names
        return [
            LimitViolation(names[i], float(vals[i]), float(lo[i]), float(hi[i]))
            for i in range(len(names))
            if vals[i] < lo[i] or vals[i] > hi[i]
        ]

    def contains(self, q: ArrayLike) -> bool:
        """True when ``q`` satisfies every limit."""
        return not self.check(q)

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly description (SI units)."""
        d: dict[str, Any] = {
            name: [float(self.lower[i]), float(self.upper[i])] for i, name in enumerate(self.names)
        }
        for lim in self.linear:
            d[lim.name] = [lim.lower, lim.upper]
        return d
