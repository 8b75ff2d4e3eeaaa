"""Truncated Taylor series ("jets") in time, for exact derivatives of explicit maps.

A :class:`Jet` of order ``K`` holds the normalised Taylor coefficients
``c[k] = f^(k)(t) / k!`` for ``k = 0..K`` of a vector of functions sampled at many instants.
Arithmetic, the elementary functions used by the IRb-6 equivalence transformations, and
:func:`quotient_through_zero` (the 0/0 quotient of the hyperbolic normal form (25)) propagate
those coefficients exactly, so the derivatives of a composed map are correct to round-off and
need no finite differences.

The functions :func:`sin`, :func:`cos`, :func:`sqrt`, :func:`arcsin`, :func:`arctan2` and
:func:`x_over_sin` accept plain arrays as well, so one formula serves values and derivatives.
:func:`extend_by_differences`, :func:`series_root`, :func:`sampled_roots` and
:func:`values_at_roots` work on functions sampled along a time grid.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from math import factorial
from typing import Any, TypeVar, Union, overload

import numpy as np
import numpy.polynomial.polynomial as P
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Jet",
    "arcsin",
    "arctan2",
    "columns",
    "cos",
    "extend_by_differences",
    "quotient_through_zero",
    "sampled_roots",
    "series_root",
    "sin",
    "sqrt",
    "stack",
    "values_at_roots",
    "x_over_sin",
]

FloatArray = NDArray[np.float64]
Operand = Union["Jet", float, FloatArray]
S = TypeVar("S", FloatArray, "Jet")

# Series of x / sin x = sum_k _XCSC[k] x^(2k) (coefficients from sympy); used for |x| < 0.7,
# where the closed-form derivatives cancel. The neglected terms are < 1e-19 there.
_XCSC = np.array(
    [
        1.0, 0.16666666666666666, 0.019444444444444445, 0.00205026455026455,
        0.0002099867724867725, 2.1336045641601196e-05, 2.1633474427786596e-06,
        2.192327134456764e-07, 2.2213930853920414e-08, 2.2507674795567867e-09,
        2.280510770721821e-10, 2.3106421580996967e-11, 2.3411704028931947e-12,
        2.3721016693292245e-13, 2.4034415154237358e-14, 2.435195398382432e-15,
        2.4673688033682493e-16, 2.4999672768310465e-17, 2.532996435666915e-18,
        2.566461970263955e-19,
    ]
)  # fmt: skip
_XCSC_SMALL = 0.7
_XCSC_POLY = np.zeros(2 * len(_XCSC) - 1)
_XCSC_POLY[::2] = _XCSC


class Jet:
    """Normalised Taylor coefficients of a (vector) function of time.

    Parameters
    ----------
    c : array_like, shape (K + 1, ...)
        ``c[k]`` is the k-th derivative divided by ``k!``; trailing axes are samples/components.
    """

    __slots__ = ("c",)
    __array_priority__ = 1000.0  # make ndarray (op) Jet defer to Jet's reflected operators

    def __init__(self, c: Any) -> None:
        self.c: FloatArray = np.asarray(c, dtype=np.float64)

    @classmethod
    def from_derivatives(cls, *derivatives: Any) -> Jet:
        """Build a jet from the value and its successive time derivatives (same shapes)."""
        return cls(
            np.stack([np.asarray(d, float) / factorial(k) for k, d in enumerate(derivatives)])
        )

    @property
    def order(self) -> int:
        """Highest derivative order carried."""
        return int(self.c.shape[0]) - 1

    @property
    def value(self) -> FloatArray:
        """The function's value, shape ``c.shape[1:]``."""
        return self.c[0]

    def derivative(self, k: int) -> FloatArray:
        """The k-th time derivative, ``k! c[k]``."""
        return self.c[k] * factorial(k)

    def truncate(self, order: int) -> Jet:
        """Drop the coefficients above ``order``."""
        return Jet(self.c[: order + 1])

    def __getitem__(self, key: Any) -> Jet:
        key = key if isinstance(key, tuple) else (key,)
        index: tuple[Any, ...] = (slice(None), *key)
        return Jet(self.c[index])

    # -- arithmetic ---------------------------------------------------------------------------
    def _coerce(self, other: Operand) -> Jet:
        if isinstance(other, Jet):
            return other
        shape = np.broadcast_shapes(np.shape(other), self.c.shape[1:])
        const = np.zeros((self.order + 1, *shape))
        const[0] = other
        return Jet(const)

    def __add__(self, other: Operand) -> Jet:
        o = self._coerce(other)
        k = min(self.order, o.order) + 1
        return Jet(self.c[:k] + o.c[:k])

    __radd__ = __add__

    def __neg__(self) -> Jet:
        return Jet(-self.c)

    def __sub__(self, other: Operand) -> Jet:
        return self + (-self._coerce(other))

    def __rsub__(self, other: Operand) -> Jet:
        return self._coerce(other) - self

    def __mul__(self, other: Operand) -> Jet:
        if not isinstance(other, Jet):
            return Jet(self.c * np.asarray(other, float))
        k = min(self.order, other.order) + 1
        out = np.zeros(np.broadcast_shapes(self.c[:k].shape, other.c[:k].shape))
        for n in range(k):  # Cauchy product, truncated
            out[n] = sum(self.c[j] * other.c[n - j] for j in range(n + 1))
        return Jet(out)

    __rmul__ = __mul__

    def __truediv__(self, other: Operand) -> Jet:
        if not isinstance(other, Jet):
            return Jet(self.c / np.asarray(other, float))
        return _divide(self, other)

    def __rtruediv__(self, other: Operand) -> Jet:
        return _divide(self._coerce(other), self)

    def __pow__(self, p: int) -> Jet:
        if p != 2:
            raise NotImplementedError("only squares are needed")
        return self * self


def _divide(a: Jet, b: Jet) -> Jet:
    k = min(a.order, b.order) + 1
    out = np.zeros(np.broadcast_shapes(a.c[:k].shape, b.c[:k].shape))
    for n in range(k):
        acc = a.c[n] - sum(out[j] * b.c[n - j] for j in range(n))
        out[n] = acc / b.c[0]
    return Jet(out)


def _compose(f: Jet, g: Sequence[FloatArray]) -> Jet:
    """``g(f)`` from ``g[k]`` = k-th derivative of g at ``f.value`` (Faà di Bruno, K <= 3)."""
    if f.order > 3:
        raise NotImplementedError("jets above third order are not needed")
    c = f.c
    out = [g[0]]
    if f.order >= 1:
        out.append(g[1] * c[1])
    if f.order >= 2:
        out.append(g[1] * c[2] + 0.5 * g[2] * c[1] ** 2)
    if f.order >= 3:
        out.append(g[1] * c[3] + g[2] * c[1] * c[2] + g[3] * c[1] ** 3 / 6.0)
    return Jet(np.stack(out))


@overload
def sin(x: Jet) -> Jet: ...
@overload
def sin(x: FloatArray) -> FloatArray: ...
def sin(x: Jet | FloatArray) -> Jet | FloatArray:
    """Sine of an array or a jet."""
    if not isinstance(x, Jet):
        return np.sin(x)
    s, c = np.sin(x.value), np.cos(x.value)
    return _compose(x, (s, c, -s, -c))


@overload
def cos(x: Jet) -> Jet: ...
@overload
def cos(x: FloatArray) -> FloatArray: ...
def cos(x: Jet | FloatArray) -> Jet | FloatArray:
    """Cosine of an array or a jet."""
    if not isinstance(x, Jet):
        return np.cos(x)
    s, c = np.sin(x.value), np.cos(x.value)
    return _compose(x, (c, -s, -c, s))


@overload
def sqrt(x: Jet) -> Jet: ...
@overload
def sqrt(x: FloatArray) -> FloatArray: ...
def sqrt(x: Jet | FloatArray) -> Jet | FloatArray:
    """Square root of an array or a jet (NaN where the argument is negative)."""
    if not isinstance(x, Jet):
        return np.sqrt(x)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.sqrt(x.value)
        return _compose(x, (r, 0.5 / r, -0.25 / (r * x.value), 0.375 / (r * x.value**2)))


@overload
def arcsin(x: Jet) -> Jet: ...
@overload
def arcsin(x: FloatArray) -> FloatArray: ...
def arcsin(x: Jet | FloatArray) -> Jet | FloatArray:
    """Arcsine of an array or a jet (NaN outside [-1, 1])."""
    if not isinstance(x, Jet):
        return np.arcsin(x)
    v = x.value
    with np.errstate(invalid="ignore", divide="ignore"):
        m = 1.0 - v**2
        d1 = 1.0 / np.sqrt(m)
        return _compose(x, (np.arcsin(v), d1, v * d1 / m, (1.0 + 2.0 * v**2) * d1 / m**2))


@overload
def arctan2(s: Jet, c: Jet) -> Jet: ...
@overload
def arctan2(s: FloatArray, c: FloatArray) -> FloatArray: ...
def arctan2(s: Jet | FloatArray, c: Jet | FloatArray) -> Jet | FloatArray:
    """Four-quadrant angle of ``(c, s)``: arrays, or two jets of the same order."""
    if not isinstance(s, Jet) and not isinstance(c, Jet):
        return np.arctan2(s, c)
    if not (isinstance(s, Jet) and isinstance(c, Jet)):
        raise TypeError("arctan2 takes two arrays or two jets")
    # theta' = (c s' - s c') / (s^2 + c^2): build the jet of theta', then integrate it.
    ds, dc = _differentiate(s), _differentiate(c)
    rate = (c.truncate(ds.order) * ds - s.truncate(dc.order) * dc) / (s * s + c * c)
    coeffs = [np.arctan2(s.value, c.value)]
    coeffs += [rate.c[k - 1] / k for k in range(1, s.order + 1)]
    return Jet(np.stack(coeffs))


def _differentiate(f: Jet) -> Jet:
    return Jet(np.stack([k * f.c[k] for k in range(1, f.order + 1)]))


@overload
def x_over_sin(x: Jet) -> Jet: ...
@overload
def x_over_sin(x: FloatArray) -> FloatArray: ...
def x_over_sin(x: Jet | FloatArray) -> Jet | FloatArray:
    """``x / sin x``, continued by 1 at ``x = 0`` (the factor ``ζ2 / sin ζ2`` of (20))."""
    v = x.value if isinstance(x, Jet) else np.asarray(x, float)
    small = np.abs(v) < _XCSC_SMALL
    z = np.where(small, 1.0, v)  # keeps the closed forms finite where the series is used
    s, c = np.sin(z), np.cos(z)
    series = [_XCSC_POLY, *(P.polyder(_XCSC_POLY, k) for k in (1, 2, 3))]
    closed = [
        z / s,
        (s - z * c) / s**2,
        (z * (c**2 + 1.0) - 2.0 * s * c) / s**3,
        (z * c / s - 6.0 * z * c / s**3 - 3.0 + 6.0 / s**2) / s,
    ]
    g = [np.where(small, P.polyval(v, p), f) for p, f in zip(series, closed, strict=True)]
    return _compose(x, g) if isinstance(x, Jet) else g[0]


def columns(x: S) -> list[S]:
    """The six components ``x[..., i]`` of an array or a jet of shape (..., 6)."""
    return [x[..., i] for i in range(6)]


@overload
def stack(parts: Sequence[Jet]) -> Jet: ...
@overload
def stack(parts: Sequence[FloatArray]) -> FloatArray: ...
def stack(parts: Sequence[Jet] | Sequence[FloatArray]) -> Jet | FloatArray:
    """Stack components along a new last axis; jets are brought to their lowest common order."""
    ref = next((p for p in parts if isinstance(p, Jet)), None)
    if ref is None:
        return np.stack(np.broadcast_arrays(*parts), axis=-1)
    jets = [p if isinstance(p, Jet) else ref._coerce(p) for p in parts]
    k = min(j.order for j in jets) + 1
    return Jet(np.stack(np.broadcast_arrays(*(j.c[:k] for j in jets)), axis=-1))


def quotient_through_zero(a: Jet, b: Jet, window: float) -> tuple[Jet, FloatArray]:
    """Jet of ``a / b`` of order 2, valid through a common zero of ``a`` and ``b``.

    Where ``|b| >= window`` this is the ordinary jet quotient. Where ``|b| < window`` the local
    root ``τ*`` of the polynomial ``b(τ)`` is found by Newton's method, both polynomials are
    divided by ``(τ - τ*)`` (synthetic division; the remainder ``a(τ*)``, zero for an admissible
    reference, is dropped) and the reduced ones are divided: the limit ``η1'/η2'`` of (25) and
    its first two derivatives. Near the zero the ordinary quotient divides the rounding noise of
    ``a`` by ``b``; the shifted one instead misses the first coefficient not supplied, an error
    ``~ |a_(K+1)| |τ*| / |b'|`` in the second Taylor coefficient for jets of order ``K``.

    Parameters
    ----------
    a, b : Jet
        Jets of order ``K >= 3`` (the same for both), shape (...,).
    window : float
        ``|b|`` below which the shifted quotient is used (units of ``b``).

    Returns
    -------
    quotient : Jet
        Order 2.
    remainder : ndarray, shape (...,)
        ``a(τ*)`` where the shifted quotient was used, NaN elsewhere.
    """
    order = min(a.order, b.order)
    if order < 3:
        raise ValueError("quotient_through_zero needs jets of order 3 or more")
    pa, pb = a.c[: order + 1], b.c[: order + 1]
    near = np.abs(pb[0]) < window
    den = np.concatenate([np.where(near, 1.0, pb[0])[None], pb[1:3]])
    regular = _divide(Jet(pa[:3]), Jet(den))
    with np.errstate(invalid="ignore", divide="ignore"):
        tau = np.where(near, -pb[0] / np.where(near, pb[1], 1.0), 0.0)
        for _ in range(4):
            reduced, value = _deflate(pb, tau)
            tau = tau - value / P.polyval(tau, reduced, tensor=False)  # b(τ) / b'(τ)
        a_red, remainder = _deflate(pa, tau)
        b_red, _ = _deflate(pb, tau)
        shifted = _divide(Jet(a_red[:3]), Jet(np.where(near, b_red[:3], 1.0)))
    return Jet(np.where(near, shifted.c, regular.c)), np.where(near, remainder, np.nan)


def extend_by_differences(f: Jet, t: FloatArray) -> Jet:
    """Append the next Taylor coefficient, from central differences of the last one along ``t``.

    For jets of order ``K`` sampled at times ``t`` (first trailing axis, at least 3 samples;
    otherwise ``f`` is returned unchanged). Second-order accurate in the spacing.
    """
    if t.size < 3:
        return f
    nxt = np.gradient(f.c[-1], t, axis=0, edge_order=2) / (f.order + 1)
    return Jet(np.concatenate([f.c, nxt[None]]))


def sampled_roots(
    t: ArrayLike,
    f: ArrayLike,
    f_dot: ArrayLike | None = None,
    f_fn: Callable[[float], float] | None = None,
) -> FloatArray:
    """Instants where a function sampled at times ``t`` vanishes (e.g. ``η_d2`` of the IRb-6).

    Zeros are the samples where ``f == 0`` and one root per sign change between samples,
    refined by bisection (to adjacent floating-point numbers) on ``f_fn`` if given, else on the
    cubic Hermite interpolant of ``(f, f_dot)`` if rates are given, else linearly. Touching
    zeros between samples (no sign change) are not seen.

    Returns
    -------
    ndarray, shape (n_roots,)
        Sorted roots [s].
    """
    t, e = np.asarray(t, dtype=float), np.asarray(f, dtype=float)
    rate = None if f_dot is None else np.asarray(f_dot, dtype=float)
    roots = list(t[e == 0.0])
    for i in np.flatnonzero(e[:-1] * e[1:] < 0.0):
        ta, tb = float(t[i]), float(t[i + 1])
        if f_fn is not None:
            roots.append(_bisect(f_fn, ta, tb))
        elif rate is not None:
            roots.append(_bisect(_hermite(ta, tb, e[i], e[i + 1], rate[i], rate[i + 1]), ta, tb))
        else:
            roots.append(ta - e[i] * (tb - ta) / (e[i + 1] - e[i]))
    return np.sort(np.asarray(roots, dtype=float))


def _hermite(ta: float, tb: float, fa: float, fb: float, da: float,
             db: float) -> Callable[[float], float]:
    """The cubic through ``(ta, fa)``, ``(tb, fb)`` with slopes ``da``, ``db`` there."""
    h = tb - ta
    slope = (fb - fa) / h
    c2 = (3.0 * slope - 2.0 * da - db) / h
    c3 = (da + db - 2.0 * slope) / h**2
    return lambda x: float(fa + (x - ta) * (da + (x - ta) * (c2 + (x - ta) * c3)))


def _bisect(fn: Callable[[float], float], ta: float, tb: float) -> float:
    """A root of ``fn`` between ``ta`` and ``tb``, where it changes sign, to the last bit.

    (Plain bisection, ~40 halvings for a millisecond: exact to the float spacing, and no
    SciPy import, 0.4 s here, for the few roots a trajectory has.)
    """
    negative = fn(ta) < 0.0
    while ta < (mid := 0.5 * (ta + tb)) < tb:
        value = fn(mid)
        if value == 0.0:
            return mid
        if (value < 0.0) == negative:
            ta = mid
        else:
            tb = mid
    return ta


def values_at_roots(t: FloatArray, a: Jet, b: Jet) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Roots ``t0`` of the jet ``b`` sampled along ``t``, and the value of ``a`` there.

    Each root of :func:`sampled_roots` is refined on the series of ``b`` at the two samples
    nearest to it, and ``a`` is evaluated there on their own series; the spread of the two
    estimates of ``a(t0)`` is the sampling uncertainty (for the IRb-6: ``a = η_d1``, ``b = η_d2``
    and ``a(t0)`` is the residual (26)).

    Returns
    -------
    t0, value, spread : ndarray, shape (n_roots,)
    """
    t0s = sampled_roots(t, b.value, b.derivative(1))
    values, spreads = np.zeros_like(t0s), np.zeros_like(t0s)
    for k, t0 in enumerate(t0s):
        est = []
        for i in np.argsort(np.abs(t - t0))[:2]:
            tau = series_root(b.c[:, i], t0 - t[i])
            est.append((t[i] + tau, float(P.polyval(tau, a.c[:, i]))))
        (t0s[k], values[k]), spreads[k] = est[0], abs(est[0][1] - est[-1][1])
    return t0s, values, spreads


def series_root(p: FloatArray, tau: float, steps: int = 4) -> float:
    """A root of the polynomial ``sum_k p[k] x^k`` near ``tau``, by Newton's method."""
    for _ in range(steps):
        reduced, value = _deflate(p, np.asarray(tau))
        tau = float(tau - value / P.polyval(tau, reduced))
    return tau


def _deflate(p: FloatArray, tau: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``p(x) = (x - tau) r(x) + p(tau)`` by Horner's scheme; returns ``(r, p(tau))``."""
    out = [p[-1]]
    for k in range(p.shape[0] - 2, 0, -1):
        out.append(p[k] + tau * out[-1])
    return np.stack(out[::-1]), p[0] + tau * out[-1]
