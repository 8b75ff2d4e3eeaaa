"""The explicit normal form of the ASEA IRb-6 on a track (Muszyński & Tchoń, 1998).

docs/theory.md §3. The kinematics ``y = k(q)`` in the robot's own chart (2)-(3) are carried by
explicit, globally invertible coordinate changes onto the hyperbolic normal form (24)
``η = h(ζ) = (ζ1 ζ2, ζ2, ζ3, ζ4, ζ5, ζ6)``, singular at ``ζ2 = 0`` (``q2 = 90°``). Inverting
``h`` is a division (25), so a task trajectory is solved through the singular instant in closed
form, provided it satisfies the admissibility condition (26).

Only the branch ``X1 = {-90° < x2 < 170°}`` of the paper is implemented. Every map takes
arrays of shape ``(..., 6)`` (SI: m, rad); the inverse maps also take :class:`~._jets.Jet`
series, which is how :func:`solve_normal_form` obtains exact ``qd`` and ``qdd``. Geometry and
joint limits are those of the chain :func:`trajik.presets.irb6_on_track`; its chart task
:func:`trajik.presets.irb6_chart` gives the Jacobian. The paper's whole inversion algorithm
(steps 1-7) is :func:`trajik.singular.inversion.invert_irb6`.

References
----------
.. [1] R. Muszyński, K. Tchoń, "A solution to the singular inverse kinematic problem for a planar
   manipulation robot mounted on a track", IFAC Space Robotics, St-Hubert, 1998, pp. 139-144.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Literal, NamedTuple, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import presets
from trajik.exceptions import (
    InadmissibleCrossing,
    InvalidInput,
    InvalidModel,
    InvalidReference,
    SingularityError,
)
from trajik.models import JointLimits, LimitViolation
from trajik.singular import _jets as jets
from trajik.singular._jets import Jet

__all__ = [
    "IRB6", "BranchReport", "IRb6Geometry", "LimitExcursion", "NormalFormSolution",
    "admissibility_residual", "chart", "crossings", "default_limits", "eta_from_ytilde",
    "example27_reference", "normal_form", "q_from_x", "r_of_xi", "solve_normal_form", "u_of_xi",
    "w", "x_from_q", "x_from_xi", "xi_from_x", "xi_from_zeta", "y_from_ytilde",
    "ytilde_from_eta", "ytilde_from_y", "zeta_from_eta", "zeta_from_xi",
]  # fmt: skip

FloatArray = NDArray[np.float64]
S = TypeVar("S", FloatArray, Jet)
_DEG = np.pi / 180.0
_HALF_PI = 0.5 * np.pi


@dataclass(frozen=True)
class IRb6Geometry:
    """Offsets of the IRb-6 structure [m]: Table 1 of [1], the numbers of :mod:`trajik.presets`.

    Parameters
    ----------
    d1 : float
        Offset of joint 2 along ``z1`` [m].
    a2, a3 : float
        Lengths of the parallelogram arm's two links [m].
    d6 : float
        Wrist-to-flange offset along ``z6`` [m].
    """

    d1: float = presets.IRB6_D1
    a2: float = presets.IRB6_A2
    a3: float = presets.IRB6_A3
    d6: float = presets.IRB6_D6

    def __post_init__(self) -> None:
        for name in ("d1", "a2", "a3", "d6"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidModel(f"geometry.{name}", "must be positive", value, "a float > 0 [m]")


IRB6 = IRb6Geometry()


@lru_cache(maxsize=1)
def default_limits() -> JointLimits:
    """The joint limits (1) of [1], as carried by :func:`trajik.presets.irb6_on_track`."""
    limits = presets.irb6_on_track().limits
    assert limits is not None
    return limits


def _arm(q: FloatArray, g: IRb6Geometry) -> tuple[FloatArray, ...]:
    s, c = np.sin(q), np.cos(q)
    reach = g.a2 * c[..., 2] + g.a3 * c[..., 3] + g.d6 * s[..., 4]  # radial distance in arm plane
    return s, c, reach


def chart(q: ArrayLike, geometry: IRb6Geometry = IRB6) -> FloatArray:
    """The kinematics ``y = k(q)`` (2)-(3): ``(p(q), -q2, π - q5, π - q6)``.

    Parameters
    ----------
    q : array_like, shape (..., 6)
        Joint coordinates (q1 in m, the rest in rad).
    geometry : IRb6Geometry

    Returns
    -------
    ndarray, shape (..., 6)
        Flange position ``p`` (2) [m]; YZY Euler angles, ``R = Ry(y4) Rz(y5) Ry(y6)`` [rad].
    """
    q = np.asarray(q, dtype=float)
    g = geometry
    s, c, reach = _arm(q, g)
    p2 = -g.d1 + g.d6 * c[..., 4] - g.a2 * s[..., 2] - g.a3 * s[..., 3]
    return np.stack(
        [c[..., 1] * reach, p2, q[..., 0] + s[..., 1] * reach,
         -q[..., 1], np.pi - q[..., 4], np.pi - q[..., 5]], axis=-1,
    )  # fmt: skip


# --- equivalence transformations (6)-(25) -----------------------------------------------------
def _cols(x: S) -> list[S]:
    return jets.columns(x if isinstance(x, Jet) else np.asarray(x, dtype=float))


def x_from_q(q: S) -> S:
    """Reorder (6): ``x = (q3, q2, q1, q4, q5, q6)``; arrays or jets of shape (..., 6)."""
    c = _cols(q)
    return jets.stack([c[2], c[1], c[0], c[3], c[4], c[5]])


q_from_x = x_from_q  # the reordering (6) swaps q1 and q3, so it is its own inverse


def ytilde_from_y(y: S) -> S:
    """Task shift (7): ``ỹ = (y1, y2, y3, y4 + π/2, y5, y6)``."""
    c = _cols(y)
    return jets.stack([c[0], c[1], c[2], c[3] + _HALF_PI, c[4], c[5]])


def y_from_ytilde(ytilde: S) -> S:
    """Inverse of (7)."""
    c = _cols(ytilde)
    return jets.stack([c[0], c[1], c[2], c[3] - _HALF_PI, c[4], c[5]])


def xi_from_x(x: S, geometry: IRb6Geometry = IRB6) -> S:
    """Joint-space change (12): ``ξ = (x1, k̃2(x), k̃3(x), π/2 - x2, π - x5, π - x6)``."""
    g = geometry
    x1, x2, x3, x4, x5, x6 = _cols(x)
    reach = g.a2 * jets.cos(x1) + g.a3 * jets.cos(x4) + g.d6 * jets.sin(x5)
    xi2 = g.d6 * jets.cos(x5) - g.d1 - g.a2 * jets.sin(x1) - g.a3 * jets.sin(x4)
    return jets.stack([x1, xi2, x3 + jets.sin(x2) * reach, _HALF_PI - x2, np.pi - x5, np.pi - x6])


def x_from_xi(xi: S, geometry: IRb6Geometry = IRB6) -> S:
    """Inverse (13) of (12); ``x4 = arcsin(·)`` is right because ``|x4| < 90°`` on X (10)."""
    g = geometry
    xi1, xi2, xi3, xi4, xi5, xi6 = _cols(xi)
    x4 = jets.arcsin((-g.d1 - g.d6 * jets.cos(xi5) - g.a2 * jets.sin(xi1) - xi2) / g.a3)
    reach = g.a2 * jets.cos(xi1) + g.a3 * jets.cos(x4) + g.d6 * jets.sin(xi5)
    return jets.stack(
        [xi1, _HALF_PI - xi4, xi3 - jets.cos(xi4) * reach, x4, np.pi - xi5, np.pi - xi6]
    )


def w(a: S, b: S, geometry: IRb6Geometry = IRB6) -> S:
    """``w(a, b) = d6 sin a sin b`` (17), the wrist's share of ``y1``."""
    return geometry.d6 * jets.sin(a) * jets.sin(b)


def u_of_xi(xi: S, geometry: IRb6Geometry = IRB6) -> S:
    """``u(ξ) = (sin ξ4 / ξ4)(a2 cos ξ1 + sqrt(a3² - (d1 + d6 cos ξ5 + a2 sin ξ1 + ξ2)²))`` (16).

    The square root is ``a3 cos x4 > 0`` on X, which fixes its sign; at ``ξ4 = 0`` the factor
    ``sin ξ4 / ξ4`` is continued by 1.
    """
    g = geometry
    xi1, xi2, _, xi4, xi5, _ = _cols(xi)
    lever = g.d1 + g.d6 * jets.cos(xi5) + g.a2 * jets.sin(xi1) + xi2
    return (g.a2 * jets.cos(xi1) + jets.sqrt(g.a3**2 - lever * lever)) / jets.x_over_sin(xi4)


def r_of_xi(xi: S, geometry: IRb6Geometry = IRB6) -> S:
    """``r(ξ) = ξ4 u(ξ) + w(ξ4, ξ5)`` (16): the first task coordinate ``ỹ1`` in ξ."""
    c = _cols(xi)
    return c[3] * u_of_xi(xi, geometry) + w(c[3], c[4], geometry)


def zeta_from_xi(xi: S, geometry: IRb6Geometry = IRB6) -> S:
    """Joint-space change (19): ``ζ = (u(ξ), ξ4, ξ3, ξ2, ξ5, ξ6)``."""
    c = _cols(xi)
    return jets.stack([u_of_xi(xi, geometry), c[3], c[2], c[1], c[4], c[5]])


def xi_from_zeta(zeta: S, branch: int = 1, geometry: IRb6Geometry = IRB6) -> S:
    """Inverse (20) of (19), on the elbow branch ``branch = ±1`` (the ± of (20)).

    ``sin ξ1 = (-u1 u3 ± u2 sqrt(4(u1² + u2²) - u3²)) / (2(u1² + u2²))``; ``cos ξ1`` follows from
    the linear relation ``2 u2 cos ξ1 - 2 u1 sin ξ1 = u3`` behind (20), and ``ξ1 = atan2``: an
    arcsin alone would fold ``ξ1 = q3 ∈ (50°, 130°)`` into ``(-90°, 90°]``. NaN where unreachable.
    """
    if branch not in (1, -1):
        raise InvalidInput("branch", "must be +1 or -1", branch, "+1 or -1")
    g = geometry
    z1, z2, z3, z4, z5, z6 = _cols(zeta)
    reach = z1 * jets.x_over_sin(z2)  # = a2 cos ξ1 + a3 cos x4, the arm's reach (16)
    lever = g.d1 + g.d6 * jets.cos(z5) + z4  # = -(a2 sin ξ1 + a3 sin x4)
    u1, u2 = g.a2 * lever, g.a2 * reach
    u3 = reach * reach + lever * lever + g.a2**2 - g.a3**2
    norm = u1 * u1 + u2 * u2
    sin1 = (branch * u2 * jets.sqrt(4.0 * norm - u3 * u3) - u1 * u3) / (2.0 * norm)
    cos1 = (u3 + 2.0 * u1 * sin1) / (2.0 * u2)
    return jets.stack([jets.arctan2(sin1, cos1), z4, z3, z2, z5, z6])


def eta_from_ytilde(ytilde: S, geometry: IRb6Geometry = IRB6) -> S:
    """Task-space change (23): ``η = (ỹ1 - w(ỹ4, ỹ5), ỹ4, ỹ3, ỹ2, ỹ5, ỹ6)``."""
    c = _cols(ytilde)
    return jets.stack([c[0] - w(c[3], c[4], geometry), c[3], c[2], c[1], c[4], c[5]])


def ytilde_from_eta(eta: S, geometry: IRb6Geometry = IRB6) -> S:
    """Inverse of (23)."""
    c = _cols(eta)
    return jets.stack([c[0] + w(c[1], c[4], geometry), c[3], c[2], c[1], c[4], c[5]])


def normal_form(zeta: S) -> S:
    """The hyperbolic normal form (24): ``η = h(ζ) = (ζ1 ζ2, ζ2, ζ3, ζ4, ζ5, ζ6)``."""
    z1, z2, z3, z4, z5, z6 = _cols(zeta)
    return jets.stack([z1 * z2, z2, z3, z4, z5, z6])


def zeta_from_eta(eta: ArrayLike, eta_rate: ArrayLike | None = None) -> FloatArray:
    """Inverse (25) of the normal form: ``ζ = (η1/η2, η2, ..., η6)``.

    Where ``η2 = 0`` exactly, ``ζ1`` is the limit ``η1'/η2'`` if ``eta_rate`` (the time
    derivative of ``eta``, same shape) is given, NaN otherwise. Derivatives through the zero:
    :func:`solve_normal_form`.
    """
    eta = np.asarray(eta, dtype=float)
    num, den = eta[..., 0], eta[..., 1]
    if eta_rate is not None:
        rate = np.asarray(eta_rate, dtype=float)
        num, den = np.where(den == 0, rate[..., 0], num), np.where(den == 0, rate[..., 1], den)
    with np.errstate(invalid="ignore", divide="ignore"):
        z1 = np.where(den == 0, np.nan, num / np.where(den == 0, 1.0, den))
    return np.concatenate([z1[..., None], eta[..., 1:]], axis=-1)


# --- admissibility (26) -------------------------------------------------------------------------
def admissibility_residual(y_d_at_t0: ArrayLike, geometry: IRb6Geometry = IRB6) -> FloatArray:
    """``η_d1(t0) = y_d1(t0) - d6 sin(y_d4(t0) + π/2) sin(y_d5(t0))`` (26), in metres.

    A bounded joint solution through a singular instant ``t0`` (``η_d2(t0) = 0``) exists only if
    this vanishes. ``y_d_at_t0`` has shape (..., 6); the result has shape (...,).
    """
    y = np.asarray(y_d_at_t0, dtype=float)
    return y[..., 0] - geometry.d6 * np.sin(y[..., 3] + _HALF_PI) * np.sin(y[..., 4])


# --- the solver -------------------------------------------------------------------------------
class LimitExcursion(NamedTuple):
    """The worst sample of one joint limit a branch leaves: ``violation`` there, at ``time`` [s].

    ``violation`` is the chain's :class:`trajik.models.LimitViolation` (name, value, bounds; m
    for limits involving the track ``q1``, rad otherwise); ``metres`` says which, for display.
    """

    violation: LimitViolation
    time: float
    metres: bool = False

    @property
    def side(self) -> Literal["lower", "upper"]:
        """The bound crossed."""
        return "lower" if self.violation.value < self.violation.lower else "upper"

    def __str__(self) -> str:
        unit, scale = ("m", 1.0) if self.metres else ("°", 1.0 / _DEG)
        v = self.violation
        bound = v.lower if self.side == "lower" else v.upper
        return (
            f"{v.name} = {v.value * scale:.6g}{unit} beyond its {self.side} limit "
            f"{bound * scale:.6g}{unit} by {v.amount * scale:.6g}{unit} at t = {self.time:.6g} s"
        )


@dataclass(frozen=True)
class BranchReport:
    """Why a branch of (20) was or was not kept.

    Attributes
    ----------
    branch : int
        The sign ``±1`` of (20).
    defined : bool
        False if the branch is not real (unreachable) or does not reproduce the reference.
    reason : str
        Human-readable summary; empty if the branch is feasible and unique.
    violations : tuple of LimitExcursion
        Joint limits it leaves, worst first.
    margin : float
        Smallest slack of any joint limit over the trajectory, negative when one is left
        (m for q1, rad otherwise); NaN if not defined.
    """

    branch: int
    defined: bool
    reason: str
    violations: tuple[LimitExcursion, ...]
    margin: float = np.nan

    @property
    def feasible(self) -> bool:
        """Defined and inside every joint limit throughout."""
        return self.defined and not self.violations


@dataclass(frozen=True, eq=False)
class NormalFormSolution:
    """Joint trajectory of :func:`solve_normal_form`.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    q, qd, qdd : ndarray, shape (N, 6)
        Joint positions, velocities, accelerations (m, m/s, m/s² for q1; rad, rad/s, rad/s²).
    branch : int
        The branch ``±1`` of (20) returned.
    violations : tuple of LimitExcursion
        Limits the returned branch leaves (empty unless a branch was forced).
    rejected : BranchReport
        The other branch and why it was not returned.
    singular_times : ndarray, shape (n,)
        Instants where ``η_d2 = 0`` (``q2 = 90°``) [s].
    admissibility : ndarray, shape (n,)
        Residual (26) at each singular instant [m].
    task_error : ndarray, shape (N, 6)
        ``k(q) - y`` by :func:`chart`.
    task_error_max : float
        ``max |k(q) - y|`` over samples and components (m and rad mixed).
    """

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    branch: int
    violations: tuple[LimitExcursion, ...]
    rejected: BranchReport
    singular_times: FloatArray
    admissibility: FloatArray
    task_error: FloatArray
    task_error_max: float


def _limits(
    t: FloatArray, q: FloatArray, limits: JointLimits
) -> tuple[tuple[LimitExcursion, ...], float]:
    """Worst excursion of every violated limit, and the smallest slack (the branch's margin)."""
    slack = np.where(np.isfinite(limits.slack(q)), limits.slack(q), np.inf)
    rows = [*np.eye(limits.dof), *(lim.coefficients for lim in limits.linear)]
    found = []
    for j, i in enumerate(np.argmin(slack, axis=0)):
        if slack[i, j] < 0.0:
            (v,) = (v for v in limits.check(q[i]) if v.name == limits.limit_names[j])
            found.append(LimitExcursion(v, float(t[i]), bool(rows[j][0] != 0.0)))  # q1: track
    return tuple(sorted(found, key=lambda f: -f.violation.amount)), float(slack.min())


def _branch(
    t: FloatArray, y: FloatArray, zeta: Jet, sign: int, g: IRb6Geometry, limits: JointLimits
) -> tuple[Jet, BranchReport]:
    qj = q_from_x(x_from_xi(xi_from_zeta(zeta, sign, g), g))
    bad = ~np.all(np.isfinite(qj.c), axis=(0, 2))
    if bad.any():
        i = int(np.argmax(bad))
        why = f"not real at t = {t[i]:.6g} s: the arm cannot reach the reference on this branch"
        return qj, BranchReport(sign, False, why, ())
    err = np.abs(chart(qj.value, g) - y).max(axis=1)
    if err.max() > 1e-6:
        # the arcsin of (13) assumes a3 cos q4 > 0; its mirror is no solution of the chart
        i = int(np.argmax(err))
        why = f"does not reproduce the reference (task error {err[i]:.3g} at t = {t[i]:.6g} s)"
        return qj, BranchReport(sign, False, why, ())
    found, margin = _limits(t, qj.value, limits)
    why = "leaves the joint limits: " + "; ".join(map(str, found)) if found else ""
    return qj, BranchReport(sign, True, why, found, margin)


def crossings(
    t: ArrayLike, y: ArrayLike, yd: ArrayLike, ydd: ArrayLike, yddd: ArrayLike,
    geometry: IRb6Geometry = IRB6, tol: float = 1e-9,
) -> tuple[FloatArray, FloatArray]:
    """Instants where a sampled reference crosses ``q2 = 90°`` and their residuals (26) [s, m].

    Checkable before solving; the arguments are those of :func:`solve_normal_form`. Each
    residual comes from the series of the two samples nearest the crossing; their spread is the
    sampling uncertainty.

    Raises
    ------
    InadmissibleCrossing
        A residual beyond ``tol`` plus the sampling uncertainty: no bounded solution exists.
    """
    t = np.asarray(t, dtype=float)
    eta = eta_from_ytilde(ytilde_from_y(Jet.from_derivatives(y, yd, ydd, yddd)), geometry)
    eta1, eta2 = (jets.extend_by_differences(eta[..., k], t) for k in (0, 1))
    t0s, residuals, spreads = jets.values_at_roots(t, eta1, eta2)
    for t0, res, spread in zip(t0s, residuals, spreads, strict=True):
        if not abs(res) <= tol + spread:
            raise InadmissibleCrossing(
                f"reference crosses q2 = 90° at t = {t0:.6g} s with admissibility residual "
                f"η_d1(t0) = {res:.6g} m (26) (tolerance {tol:g} m, sampling "
                f"uncertainty {spread:.2g} m): no bounded joint trajectory exists through it"
            )
    return t0s, residuals


def solve_normal_form(
    t: ArrayLike,
    y: ArrayLike,
    yd: ArrayLike,
    ydd: ArrayLike,
    yddd: ArrayLike,
    geometry: IRb6Geometry = IRB6,
    limits: JointLimits | None = None,
    branch: Literal["auto"] | int = "auto",
    admissibility_tol: float = 1e-9,
    quotient_window: float = 1e-3,
) -> NormalFormSolution:
    """Solve the IRb-6 inverse problem through ``q2 = 90°`` by the normal form (steps 3-6).

    The reference is mapped by (7) and (23) to ``η_d``, inverted by (25), and mapped back by
    (20), (13) and (6). Taylor jets of order 3 carry ``(y, yd, ydd, yddd)`` through every map,
    so ``qd`` and ``qdd`` are exact to round-off. ``ζ1 = η1/η2`` loses one order where
    ``η2 = 0``: within ``|η2| < quotient_window`` both series are divided by ``(τ - τ*)`` at the
    local root ``τ*`` of ``η2`` (the limit ``η1'/η2'`` of (25) and its derivatives, which need
    the jerk, and near ``t0`` a fourth derivative estimated by differences of the jerk).

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing sample times [s].
    y, yd, ydd, yddd : array_like, shape (N, 6)
        Task reference in the chart (3) and its first three time derivatives (SI).
    geometry : IRb6Geometry
    limits : trajik.models.JointLimits, optional
        Joint limits deciding the branch; those of the chain :func:`trajik.presets.irb6_on_track`
        (the limits (1) of [1], including ``65° < q3 - q4 < 130°``) by default.
    branch : {"auto", 1, -1}
        Branch of (20). ``"auto"`` keeps the one inside the joint limits throughout.
    admissibility_tol : float
        Largest acceptable ``|η_d1(t0)|`` (26) at a singular instant [m], beyond the sampling
        uncertainty (spread of the estimates from the two samples nearest ``t0``).
    quotient_window : float
        ``|η2|`` [rad] below which the shifted quotient is used. Outside it the plain quotient
        divides the reference's rounding noise by ``η2``; inside it, the derivatives beyond the
        fourth (itself estimated by differences of the jerk) cost ``~|η2|²`` in ``ζ1''``.

    Returns
    -------
    NormalFormSolution

    Raises
    ------
    InvalidReference, InvalidInput
        Malformed samples or options.
    InadmissibleCrossing
        ``|η_d1(t0)| > admissibility_tol`` at a singular instant: no bounded solution exists.
    SingularityError
        The reference leaves ``X1``, is unreachable, or no branch (or both) respects the limits
        in ``"auto"`` mode, or a forced branch is not real.

    Examples
    --------
    >>> t = np.linspace(0.0, 6.0, 601)
    >>> sol = solve_normal_form(t, *example27_reference(t))
    >>> sol.branch, bool(sol.task_error_max < 1e-12), sol.singular_times.round(9).tolist()
    (1, True, [3.0])
    >>> print(sol.rejected.violations[0])
    q3-q4 = -98.6627° beyond its lower limit 65° by 163.663° at t = 0 s
    """
    t = np.array(t, dtype=float)  # a copy: it is frozen into the result
    if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InvalidReference("t", "must be finite and strictly increasing", t.shape, "shape (N,)")
    n = (t.size, 6)
    samples = [np.asarray(a, dtype=float) for a in (y, yd, ydd, yddd)]
    for name, arr in zip(("y", "yd", "ydd", "yddd"), samples, strict=True):
        if arr.shape != n or not np.all(np.isfinite(arr)):
            raise InvalidReference(name, "must be a finite array", arr.shape, f"shape {n}")
    if branch not in ("auto", 1, -1):
        raise InvalidInput("branch", "unknown branch", branch, "'auto', +1 or -1")
    for name, val in (
        ("admissibility_tol", admissibility_tol),
        ("quotient_window", quotient_window),
    ):
        if not (np.isfinite(val) and val >= 0):
            raise InvalidInput(name, "must be finite and >= 0", val, "a float")
    g = geometry
    eta = eta_from_ytilde(ytilde_from_y(Jet.from_derivatives(*samples)), g)
    eta1, eta2 = eta[..., 0], eta[..., 1]
    # X1 = {-90° < x2 < 170°} with x2 = π/2 - η2
    outside = (eta2.value <= -80 * _DEG) | (eta2.value >= np.pi)
    if outside.any():
        i = int(np.argmax(outside))
        raise SingularityError(
            f"the reference leaves the chart X1 = {{-90° < q2 < 170°}} at t = {t[i]:.6g} s "
            f"(q2 = {(_HALF_PI - eta2.value[i]) / _DEG:.6g}°); only X1 is implemented"
        )
    # the jerk gives ζ1'' only at t0 itself; a 4th coefficient from its differences makes the
    # shifted quotient accurate across the window, 1e-4 -> 1e-7 in qdd (measured)
    eta1x, eta2x = jets.extend_by_differences(eta1, t), jets.extend_by_differences(eta2, t)
    y_, yd_, ydd_, yddd_ = samples
    t0s, residuals = crossings(t, y_, yd_, ydd_, yddd_, geometry=g, tol=admissibility_tol)
    zeta1, _ = jets.quotient_through_zero(eta1x, eta2x, quotient_window)
    zeta = jets.stack([zeta1, *jets.columns(eta)[1:]])
    lims = default_limits() if limits is None else limits
    if lims.dof != 6:
        raise InvalidInput("limits", "must cover the six IRb-6 coordinates", lims.dof, "6")
    reports = {s: _branch(t, samples[0], zeta, s, g, lims) for s in (1, -1)}
    if branch == "auto":
        ok = [s for s in (1, -1) if reports[s][1].feasible]
        if not ok:
            raise SingularityError(
                "no branch of (20) stays inside the joint limits: "
                + "; ".join(f"branch {s:+d} {reports[s][1].reason}" for s in (1, -1))
            )
        # both feasible: keep the larger limit margin and say the other was feasible too
        chosen = max(ok, key=lambda s: reports[s][1].margin)
        if len(ok) == 2:
            other = reports[-chosen][1]
            reports[-chosen] = (reports[-chosen][0], replace(other, reason=_BOTH))
    else:
        chosen = int(branch)
        if not reports[chosen][1].defined:
            raise SingularityError(f"branch {chosen:+d} of (20) {reports[chosen][1].reason}")
    qj, rep = reports[chosen]
    q, qd, qdd = (np.ascontiguousarray(qj.derivative(k)) for k in range(3))
    err = chart(q, g) - samples[0]
    for a in (t, q, qd, qdd, err):
        a.setflags(write=False)
    return NormalFormSolution(
        t=t, q=q, qd=qd, qdd=qdd, branch=chosen, violations=rep.violations,
        rejected=reports[-chosen][1], singular_times=t0s, admissibility=residuals,
        task_error=err, task_error_max=float(np.abs(err).max()),
    )  # fmt: skip


_BOTH = "also inside the joint limits, with a smaller margin"


def example27_reference(t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The worked example (27) and its exact derivatives, in SI units.

    ``y_d(t) = (0.7 sin(0.5t - 1.5), -0.8, 1.5 - 0.4 cos(0.5t - 1.5), -165° + 25°t, 180°, 180°)``
    for ``t ∈ [0, 6]`` s: an ellipse in the ``y1 y3`` plane crossing the track at ``t0 = 3`` s,
    where ``q2 = 90°`` and (26) holds.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times [s].

    Returns
    -------
    y, yd, ydd, yddd : ndarray, shape (N, 6)
        Position [m, rad] and its first three derivatives.

    Examples
    --------
    >>> y, yd, ydd, yddd = example27_reference([3.0])
    >>> float(y[0, 3] + np.pi / 2), float(admissibility_residual(y[0]))
    (0.0, 0.0)
    """
    t = np.asarray(t, dtype=float)
    # written around t0 = 3 s, (0.5t - 1.5) = 0.5(t - 3), (-165 + 25t)° = 25(t - 3)° - 90°, so that
    # η1 and η2 = y4 + π/2 vanish exactly at t0 and keep full relative precision near it
    phi, rate = 0.5 * (t - 3.0), 25.0 * _DEG
    s, c, zero = np.sin(phi), np.cos(phi), np.zeros_like(t)
    y = np.stack([0.7 * s, zero - 0.8, 1.5 - 0.4 * c, rate * (t - 3.0) - _HALF_PI, zero + np.pi,
                  zero + np.pi], axis=-1)  # fmt: skip
    yd = np.stack([0.35 * c, zero, 0.2 * s, zero + rate, zero, zero], axis=-1)
    ydd = np.stack([-0.175 * s, zero, 0.1 * c, zero, zero, zero], axis=-1)
    yddd = np.stack([-0.0875 * c, zero, -0.05 * s, zero, zero, zero], axis=-1)
    return y, yd, ydd, yddd
