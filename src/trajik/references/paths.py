r"""Geometric paths :math:`p(\sigma)`, :math:`\sigma \in [0, 1]`, with three exact derivatives.

A path carries only geometry; a :class:`~trajik.references.PathReference` puts it in time with a
timing law. Derivatives are with respect to :math:`\sigma` (units m), so for
:math:`\sigma = s(t)`: :math:`\dot p = p'\dot s`, and so on.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import references as _kr
from trajik.exceptions import InvalidReference

__all__ = ["Arc", "Ellipse", "Line", "Path", "PathPoints"]

Array = NDArray[np.float64]

# Relative tolerance for geometric degeneracy (zero length, collinear points, off-plane start).
_GEOM_TOL = 1e-9


class PathPoints(NamedTuple):
    """A path and its σ-derivatives at ``N`` parameter values, each of shape (N, 3), m."""

    p: Array
    dp: Array
    ddp: Array
    dddp: Array


class Path(ABC):
    """A curve ``p(σ)`` in R³ parametrised on ``σ ∈ [0, 1]`` (evaluable outside it too)."""

    @property
    @abstractmethod
    def length(self) -> float:
        """Arc length between ``σ = 0`` and ``σ = 1``, m."""

    @abstractmethod
    def _points(self, sigma: Array) -> PathPoints:
        """Evaluate on a validated 1-D ``sigma``."""

    @property
    def _block(self) -> Array | None:
        """The compiled path block (:mod:`trajik._kernels.references`), or None."""
        return None

    def _compiled_points(self, sigma: Array) -> PathPoints:
        # _points of a built-in path, by its compiled block
        out = np.empty((4, sigma.size, 3))
        _kr.path_into(self._block, sigma, out)
        return PathPoints(out[0], out[1], out[2], out[3])

    def evaluate(self, sigma: ArrayLike) -> PathPoints:
        """Evaluate the path and its first three σ-derivatives.

        Parameters
        ----------
        sigma : array_like, shape (N,)
            Path parameter (finite; ``[0, 1]`` spans the path).

        Returns
        -------
        PathPoints
            ``p, p', p'', p'''``, each shape (N, 3), m.
        """
        return self._points(validation.times(sigma, "sigma", error=InvalidReference))

    @property
    def start_point(self) -> Array:
        """Point at ``σ = 0``, shape (3,), m."""
        return self._points(np.zeros(1)).p[0]

    @property
    def end_point(self) -> Array:
        """Point at ``σ = 1``, shape (3,), m."""
        return self._points(np.ones(1)).p[0]


@dataclass(frozen=True, eq=False, init=False)
class Line(Path):
    """Straight segment ``p(σ) = start + σ (end - start)``.

    Parameters
    ----------
    start, end : array_like, shape (3,)
        End points, m; they must differ (a zero-length line has no direction).
    """

    start: Array
    end: Array

    def __init__(self, start: ArrayLike, end: ArrayLike) -> None:
        p0 = validation.array(start, "Line.start", shape=(3,), copy=True, error=InvalidReference)
        p1 = validation.array(end, "Line.end", shape=(3,), copy=True, error=InvalidReference)
        with np.errstate(over="ignore"):  # huge coordinates: say so, not a numpy warning
            span = p1 - p0
            if not np.all(np.isfinite(span)):
                raise InvalidReference("Line.end", "is so far from Line.start that the "
                                       "direction overflows", got=p1.tolist(),
                                       expected="coordinates in m")
            if np.linalg.norm(span) <= _GEOM_TOL * max(1.0, float(np.linalg.norm(p0))):
                raise InvalidReference(
                    "Line.end", "coincides with Line.start (zero-length line)", got=p1.tolist()
                )
        object.__setattr__(self, "start", p0)
        object.__setattr__(self, "end", p1)

    @property
    def length(self) -> float:
        """``|end - start|``, m."""
        return float(np.linalg.norm(self.end - self.start))

    @cached_property
    def _block(self) -> Array:
        return _kr.line_block(self.start, self.end)

    def _points(self, sigma: Array) -> PathPoints:
        return self._compiled_points(sigma)


@dataclass(frozen=True, eq=False, init=False)
class Arc(Path):
    r"""Circular arc about ``axis`` through ``start``, sweeping ``angle`` rad.

    .. math:: p(\sigma) = c + \cos(\sigma\alpha)\, r + \sin(\sigma\alpha)\, (n \times r),
              \quad r = \text{start} - c

    Parameters
    ----------
    center : array_like, shape (3,)
        Centre ``c``, m.
    start : array_like, shape (3,)
        First point, m; ``start - center`` must be perpendicular to ``axis``.
    axis : array_like, shape (3,)
        Normal of the arc's plane (normalised here); the arc turns positively about it.
    angle : float
        Swept angle ``α``, rad, non-zero (negative turns the other way; ``|α| > 2π`` wraps).

    See Also
    --------
    Arc.through : the arc through three points.
    """

    center: Array
    start: Array
    axis: Array
    angle: float
    radius: float = field(repr=False)

    def __init__(self, center: ArrayLike, start: ArrayLike, axis: ArrayLike, angle: float) -> None:
        c = validation.array(center, "Arc.center", shape=(3,), copy=True, error=InvalidReference)
        p0 = validation.array(start, "Arc.start", shape=(3,), copy=True, error=InvalidReference)
        n = validation.array(axis, "Arc.axis", shape=(3,), copy=True, error=InvalidReference)
        alpha = validation.real(angle, "Arc.angle", error=InvalidReference)
        n_norm = float(np.linalg.norm(n))
        if n_norm == 0.0:
            raise InvalidReference("Arc.axis", "must be non-zero", got=n.tolist())
        n = n / n_norm
        n.setflags(write=False)
        r = p0 - c
        radius = float(np.linalg.norm(r))
        if radius <= _GEOM_TOL * max(1.0, float(np.linalg.norm(c))):
            raise InvalidReference("Arc.start", "coincides with Arc.center (zero radius)")
        off_plane = abs(float(r @ n))
        if off_plane > _GEOM_TOL * radius:
            raise InvalidReference(
                "Arc.start",
                "start - center must be perpendicular to Arc.axis",
                got=f"out-of-plane component {off_plane:.3g} m",
                expected=f"<= {_GEOM_TOL * radius:.3g} m",
            )
        if alpha == 0.0:
            raise InvalidReference("Arc.angle", "must be non-zero", got=angle)
        for name, value in (("center", c), ("start", p0), ("axis", n)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "angle", alpha)
        object.__setattr__(self, "radius", radius)

    @classmethod
    def through(cls, p0: ArrayLike, p_mid: ArrayLike, p1: ArrayLike) -> Arc:
        """Build the arc that starts at ``p0``, passes through ``p_mid`` and ends at ``p1``.

        Parameters
        ----------
        p0, p_mid, p1 : array_like, shape (3,)
            Three distinct, non-collinear points, m.

        Returns
        -------
        Arc
            Swept angle in ``(0, 2π)`` about the normal of the plane ``p0, p_mid, p1``.

        Raises
        ------
        InvalidReference
            If the points are not finite 3-vectors, coincide or are collinear.
        """
        a = validation.array(p0, "Arc.through.p0", shape=(3,), copy=True, error=InvalidReference)
        b = validation.array(p_mid, "Arc.through.p_mid", shape=(3,), copy=True,
                             error=InvalidReference)
        c = validation.array(p1, "Arc.through.p1", shape=(3,), copy=True, error=InvalidReference)
        normal = np.cross(b - a, c - b)
        scale = max(np.linalg.norm(b - a), np.linalg.norm(c - b), np.linalg.norm(c - a))
        if np.linalg.norm(normal) <= _GEOM_TOL * scale**2:
            raise InvalidReference(
                "Arc.through",
                "points are collinear or coincide",
                got=[a.tolist(), b.tolist(), c.tolist()],
            )
        # Circumcentre from c: ((|u|² w - |w|² u) × (u × w)) / (2 |u × w|²), u = a - c, w = b - c.
        u, w = a - c, b - c
        uxw = np.cross(u, w)
        center = c + np.cross(u @ u * w - w @ w * u, uxw) / (2.0 * (uxw @ uxw))
        n = normal / np.linalg.norm(normal)
        r = a - center
        # Angles measured positively about n, which orders a → b → c counter-clockwise.
        e2 = np.cross(n, r)
        angle = float(np.arctan2((c - center) @ e2, (c - center) @ r) % (2.0 * np.pi))
        return cls(center, a, n, angle)

    @property
    def length(self) -> float:
        """``radius * |angle|``, m."""
        return self.radius * abs(self.angle)

    @cached_property
    def _block(self) -> Array:
        # p = c + cos(al s) r + sin(al s) (n x r), r = start - c
        r = self.start - self.center
        return _kr.trig_block(self.center, r, np.cross(self.axis, r), 0.0, self.angle)

    def _points(self, sigma: Array) -> PathPoints:
        return self._compiled_points(sigma)


@dataclass(frozen=True, eq=False, init=False)
class Ellipse(Path):
    r"""Elliptic arc ``p = c + cos θ u + sin θ v`` with θ linear in σ.

    .. math:: \theta(\sigma) = \theta_0 + \sigma(\theta_1 - \theta_0)

    Parameters
    ----------
    center : array_like, shape (3,)
        Centre ``c``, m.
    axis_u, axis_v : array_like, shape (3,)
        Semi-axis vectors, m (conjugate semi-diameters are accepted too: they need only be linearly
        independent).
    angle_start, angle_end : float
        ``θ0`` and ``θ1``, rad; they must differ.

    Notes
    -----
    ``length`` is computed by composite Gauss–Legendre quadrature (64 panels × 16 nodes), exact to
    round-off for any arc of at most a few turns.
    """

    center: Array
    axis_u: Array
    axis_v: Array
    angle_start: float
    angle_end: float

    def __init__(
        self,
        center: ArrayLike,
        axis_u: ArrayLike,
        axis_v: ArrayLike,
        angle_start: float,
        angle_end: float,
    ) -> None:
        c = validation.array(center, "Ellipse.center", shape=(3,), copy=True,
                             error=InvalidReference)
        u = validation.array(axis_u, "Ellipse.axis_u", shape=(3,), copy=True,
                             error=InvalidReference)
        v = validation.array(axis_v, "Ellipse.axis_v", shape=(3,), copy=True,
                             error=InvalidReference)
        th0 = validation.real(angle_start, "Ellipse.angle_start", error=InvalidReference)
        th1 = validation.real(angle_end, "Ellipse.angle_end", error=InvalidReference)
        nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
        for name, norm in (("axis_u", nu), ("axis_v", nv)):
            if norm == 0.0:
                raise InvalidReference(f"Ellipse.{name}", "must be non-zero")
        if np.linalg.norm(np.cross(u, v)) <= _GEOM_TOL * nu * nv:
            raise InvalidReference(
                "Ellipse.axis_v",
                "is parallel to Ellipse.axis_u (degenerate ellipse)",
                got=v.tolist(),
            )
        if th1 == th0:
            raise InvalidReference("Ellipse.angle_end", "must differ from angle_start", got=th1)
        for name, value in (("center", c), ("axis_u", u), ("axis_v", v)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "angle_start", th0)
        object.__setattr__(self, "angle_end", th1)

    @cached_property
    def length(self) -> float:
        """Arc length by composite Gauss–Legendre quadrature, m."""
        nodes, weights = np.polynomial.legendre.leggauss(16)
        panels = 64
        edges = np.linspace(0.0, 1.0, panels + 1)
        half = 0.5 * np.diff(edges)
        sigma = ((edges[:-1] + half)[:, None] + half[:, None] * nodes).ravel()
        speed = np.linalg.norm(self._points(sigma).dp, axis=1)
        return float(np.sum((half[:, None] * weights).ravel() * speed))

    @cached_property
    def _block(self) -> Array:
        return _kr.trig_block(self.center, self.axis_u, self.axis_v, self.angle_start,
                              self.angle_end - self.angle_start)

    def _points(self, sigma: Array) -> PathPoints:
        return self._compiled_points(sigma)
