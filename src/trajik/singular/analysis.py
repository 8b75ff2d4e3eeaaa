"""Singular crossings of a reference, their type and admissibility (docs/theory.md §4.1).

:func:`analyze` predicts the joint path with a bounded solver (adaptive damped least squares),
finds where the task Jacobian becomes singular along it (sign changes of ``det J``, or minima of the
smallest singular value below a threshold), and then solves for the crossing point exactly. Both
types are located where the reference is tangent to the singular set's image: the foot point
``(I − u u^T) e = 0, sigma(q) = 0`` and ``u^T xd_d(t) = 0``, solved for ``(q, t)`` together. That
is a simple root in ``t`` (a fold's contact ``e = 0, sigma = 0`` is a double one: the distance to
the image is quadratic in ``t − t0``, and the contact time found from it is ill-conditioned).
There ``rho_p = u . e`` is the reference's distance to the image along ``u``:

* **kernel-tangent** singularities (``u . H(v, v) ≈ 0``: the IRb-6 at ``q2 = 90°``, a spherical
  wrist at ``q5 = 0``): ``rho_p`` must vanish (for the IRb-6 this is the second paper's
  condition (26) seen through ``u``). A velocity test is blind here: a constant offset of the
  reference leaves ``xd_d`` unchanged.
* **folds** (``u . H(v, v) != 0``: the elbow of a 2R or of the PUMA): the image lies on the side
  of ``u . H(v, v)``. ``rho_p ≈ 0`` is a contact (the reference passes); a reference inside the
  image has no contact and turns back smoothly (admissible); one outside it leaves the image,
  meeting the fold transversally with ``rho_v = u . xd_d != 0`` (inadmissible).

"≈ 0" is judged against what the reference and the analysis step resolve
(:attr:`Crossing.resolution_p`), not against a fixed number.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik.exceptions import InvalidInput
from trajik.integration import solve_grid
from trajik.kinematics.tasks import Task
from trajik.models import Chain
from trajik.schemes.scheme import Scheme

__all__ = ["Crossing", "SingularityReport", "analyze"]


@dataclass(frozen=True)
class Crossing:
    """One singular crossing (or near-contact) of a reference.

    Attributes
    ----------
    t : float
        Crossing time (s), from the exact solve (the predicted time when it did not converge).
    q : ndarray, shape (dof,)
        Configuration at the crossing.
    kind : {"kernel-tangent", "fold"}
    u, v : ndarray
        Left and right null vectors of the task Jacobian there (``J v ≈ 0``, ``u^T J ≈ 0``).
    corank : int
        Number of singular values below the tolerance (1 for the passages trajik performs).
    rho_p : float
        Position-level residual ``u . e`` (task units, e.g. m) where the reference is tangent
        to the singular set's image (``u . xd_d = 0``): the reference's distance to that image
        along ``u``. It must vanish at a kernel-tangent crossing and at a fold contact.
    rho_v : float
        Velocity-level residual ``u . xd_d`` (task units / s) at the crossing: zero at a
        contact, the speed at which the reference leaves the image at an inadmissible fold.
    admissible : bool
        Whether a bounded joint solution can pass: ``|rho_p| <= resolution_p``, or a fold
        reference inside the image.
    converged : bool
        Whether the reference reaches the singular set here: False when the crossing solve did
        not converge, or when a fold reference stays inside the image (it turns back).
    note : str
        The verdict and how close it was (the residual against its resolution).
    resolution_p, resolution_v : float
        The smallest ``|rho_p|`` (task units) and ``|rho_v|`` (per s) the analysis can tell
        from zero: a reference that leaves the image by less stays out of it for less than one
        analysis step (``d'' h^2 / 8`` and ``d'' h / 2``, ``d''`` its acceleration along
        ``u``), or the residuals' round-off.
    t_uncertainty : float
        Uncertainty of ``t`` (s) from the conditioning of the crossing solve (NaN when the
        tangency could not be solved).
    """

    t: float
    q: NDArray[np.float64]
    kind: str
    u: NDArray[np.float64]
    v: NDArray[np.float64]
    corank: int
    rho_p: float
    rho_v: float
    admissible: bool
    converged: bool
    note: str = ""
    resolution_p: float = float("nan")
    resolution_v: float = float("nan")
    t_uncertainty: float = float("nan")

    @property
    def margin(self) -> float:
        """``|rho_p| / resolution_p``: how close the decision was (at most 1: admissible)."""
        return abs(self.rho_p) / self.resolution_p

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        return {"t": self.t, "q": self.q.tolist(), "kind": self.kind, "u": self.u.tolist(),
                "v": self.v.tolist(), "corank": self.corank, "rho_p": self.rho_p,
                "rho_v": self.rho_v, "admissible": self.admissible, "converged": self.converged,
                "note": self.note, "resolution_p": self.resolution_p,
                "resolution_v": self.resolution_v, "t_uncertainty": self.t_uncertainty}

    def __str__(self) -> str:
        verdict = "admissible" if self.admissible else "INADMISSIBLE"
        res = f"rho_p = {self.rho_p:.3g}, rho_v = {self.rho_v:.3g}"
        return f"{self.kind} crossing at t = {self.t:.6g} s: {verdict} ({res}); {self.note}"


@dataclass(frozen=True)
class SingularityReport:
    """Every singular crossing found along a reference, with the predicted path used."""

    crossings: tuple[Crossing, ...]
    t: NDArray[np.float64] = field(repr=False)
    sigma: NDArray[np.float64] = field(repr=False)
    det: NDArray[np.float64] = field(repr=False)

    @property
    def admissible(self) -> bool:
        """True when every crossing admits a bounded solution."""
        return all(c.admissible for c in self.crossings)

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form (without the per-sample arrays)."""
        return {"admissible": self.admissible,
                "crossings": [c.as_dict() for c in self.crossings]}


def _signed_sigma(J: NDArray[np.float64]) -> tuple[float, NDArray[np.float64],
                                                     NDArray[np.float64], NDArray[np.float64]]:
    U, S, Vt = np.linalg.svd(J)
    sign = np.sign(np.linalg.det(U) * np.linalg.det(Vt)) or 1.0
    return float(sign * S[-1]), U[:, -1], Vt[-1], S


class _Problem:
    """Task error, Jacobian and reference rate at arbitrary ``(q, t)``."""

    def __init__(self, chain: Chain, task: Task, reference: Any) -> None:
        self.chain, self.task, self.reference = chain, task, reference

    def ref(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.ref3(t)[:2]

    def ref3(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                      NDArray[np.float64]]:
        r = self.task.adapt(self.reference.sample(np.array([t])))
        return r.x[0], r.xd[0], r.xdd[0]

    def state(self, q: NDArray[np.float64], t: float) -> tuple[NDArray[np.float64], ...]:
        x, xd = self.ref(t)
        st = self.task.evaluate(self.chain, q, x_ref=x)
        return st.e, st.J, xd

    def drift(self, q: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.task.evaluate(self.chain, q, a).drift


def _fd_jacobian(residual: Any, z: NDArray[np.float64], F: NDArray[np.float64] | None = None,
                 h: float = 1e-7) -> NDArray[np.float64]:
    """Central-difference Jacobian of ``residual`` at ``z``, shape (len(F), len(z))."""
    F = residual(z) if F is None else F
    Jz = np.empty((F.size, z.size))
    for i in range(z.size):
        dz = np.zeros_like(z)
        dz[i] = h
        Jz[:, i] = (residual(z + dz) - residual(z - dz)) / (2 * h)
    return Jz


def _lm(residual: Any, z0: NDArray[np.float64], iterations: int = 40,
        tol: float = 1e-13) -> tuple[NDArray[np.float64], float, bool]:
    """Levenberg–Marquardt with a central-difference Jacobian; returns (z, |F|, converged)."""
    z = z0.copy()
    F = residual(z)
    lam = 1e-6
    for _ in range(iterations):
        norm = float(np.linalg.norm(F))
        if norm < tol:
            return z, norm, True
        Jz = _fd_jacobian(residual, z, F)
        g = Jz.T @ F
        H = Jz.T @ Jz
        while True:
            step = -np.linalg.solve(H + lam * np.eye(z.size), g)
            Fn = residual(z + step)
            if np.linalg.norm(Fn) < norm:
                z, F = z + step, Fn
                lam = max(lam / 10, 1e-15)
                break
            lam *= 10
            if lam > 1e10:
                return z, norm, norm < 1e-9
    norm = float(np.linalg.norm(F))
    return z, norm, norm < 1e-9


def analyze(
    chain: Chain,
    reference: Any,
    task: Task,
    *,
    q0: ArrayLike,
    dt: float = 0.002,
    t_start: float | None = None,
    t_end: float | None = None,
    tolerance: float | None = None,
    sigma_threshold: float = 1e-2,
) -> SingularityReport:
    """Find, classify and check every singular crossing of ``reference`` from ``q0``.

    Parameters
    ----------
    chain, reference, task
        As for :func:`trajik.track`; the task Jacobian must be square (non-redundant).
    q0 : array_like, shape (dof,)
        Start configuration.
    dt : float
        Step of the predicting run (s).
    tolerance : float, optional
        Largest ``|rho_p|`` (task units) deemed admissible. By default each crossing's own
        resolution (:attr:`Crossing.resolution_p`): what the reference's acceleration along
        ``u`` and the step ``dt`` can resolve.
    sigma_threshold : float
        A minimum of the smallest singular value below this is examined even without a sign
        change of ``det J`` (a near-contact).

    Returns
    -------
    SingularityReport
    """
    if task.m != chain.dof:
        raise InvalidInput("task", "singularity analysis needs a square task Jacobian",
                           got=f"{task.m} task coordinates for {chain.dof} joints")
    t0 = float(getattr(reference, "t_start", 0.0) if t_start is None else t_start)
    t1 = float(getattr(reference, "t_end", np.nan) if t_end is None else t_end)
    if not (np.isfinite(t1) and t1 > t0 and np.isfinite(dt) and dt > 0):
        raise InvalidInput("analysis", "needs a finite span and a positive step",
                           got=(t0, t1, dt))
    steps = int(np.ceil((t1 - t0) / dt - 1e-9))  # dt is the largest step: fit the span exactly
    predicted = solve_grid(chain, reference, Scheme("inverse", inverse="dls-adaptive", K=20.0,
                                                    damping=0.02, threshold=sigma_threshold),
                           q0=q0, dt=(t1 - t0) / steps, task=task, t_start=t0, t_end=t1,
                           integrator="rk4")
    J = task.jacobian(chain, predicted.q)
    det = np.linalg.det(J)
    sigma = np.linalg.svd(J, compute_uv=False)[:, -1]
    candidates = set(np.flatnonzero(np.sign(det[:-1]) * np.sign(det[1:]) <= 0).tolist())
    interior = np.flatnonzero((sigma[1:-1] <= sigma[:-2]) & (sigma[1:-1] <= sigma[2:])) + 1
    candidates |= {int(k) for k in interior if sigma[k] < sigma_threshold}
    # merge neighbours: one crossing each
    picked: list[int] = []
    for k in sorted(candidates):
        if not picked or k - picked[-1] > 3:
            picked.append(k)
        elif sigma[k] < sigma[picked[-1]]:
            picked[-1] = k
    problem = _Problem(chain, task, reference)
    h = (t1 - t0) / steps
    found = [_examine(problem, predicted.t, predicted.q, k, h, tolerance) for k in picked]
    # The bounded predictor may turn back at a fold (the velocity-reversing branch) with sigma
    # hovering above the threshold: where it enters the near-singular region is a hint too,
    # kept when its solve converges on a crossing not found already.
    entries = np.flatnonzero((sigma[:-1] >= sigma_threshold) & (sigma[1:] < sigma_threshold)) + 1
    for k in entries:
        c = _examine(problem, predicted.t, predicted.q, int(k), h, tolerance)
        if c.converged and all(abs(c.t - o.t) > 1e-6 for o in found):
            found.append(c)
    crossings = tuple(sorted(found, key=lambda c: c.t))
    return SingularityReport(crossings, predicted.t, np.asarray(sigma, dtype=np.float64),
                             np.asarray(det, dtype=np.float64))


def _project_to_singular(problem: _Problem, q: NDArray[np.float64],
                         t: float) -> NDArray[np.float64]:
    """A nearby singular configuration: Newton steps on the signed sigma along its gradient."""
    q = q.copy()
    for _ in range(20):
        s = _signed_sigma(problem.state(q, t)[1])[0]
        if abs(s) < 1e-13:
            break
        g = np.empty_like(q)
        for i in range(len(q)):
            dq = np.zeros_like(q)
            dq[i] = 1e-7
            g[i] = (_signed_sigma(problem.state(q + dq, t)[1])[0]
                    - _signed_sigma(problem.state(q - dq, t)[1])[0]) / 2e-7
        q -= s * g / max(float(g @ g), 1e-300)
    return q


def _is_kernel_tangent(problem: _Problem, q: NDArray[np.float64], t: float) -> bool:
    """``u . H(v, v) ≈ 0`` at a singular configuration (relative to the size of ``H``)."""
    _, u, v, _ = _signed_sigma(problem.state(q, t)[1])
    h_scale = max(float(np.linalg.norm(problem.drift(q, row))) for row in np.eye(len(q)))
    return abs(float(u @ problem.drift(q, v))) <= 1e-6 * max(h_scale, 1e-12)


def _oriented(J: NDArray[np.float64], u_ref: NDArray[np.float64]
              ) -> tuple[float, NDArray[np.float64]]:
    """Signed smallest singular value and its left vector, turned to agree with ``u_ref``.

    The sign of an SVD's singular vectors is arbitrary: without a fixed orientation ``u . xd_d``
    would flip between the evaluations of a finite-difference Jacobian.
    """
    s, u, _, _ = _signed_sigma(J)
    return s, (u if u @ u_ref >= 0 else -u)


def _resolution(problem: _Problem, q: NDArray[np.float64], t: float, u: NDArray[np.float64],
                curvature: float, h: float) -> tuple[float, float]:
    """The smallest position and velocity residuals (task units, per s) the analysis resolves.

    Near a crossing the distance of the reference to the singular set's image along ``u`` is
    ``d(t) ≈ d0 + d1 tau + d2 tau^2 / 2`` with ``d2`` the reference's acceleration along ``u``
    seen from the singular set (``curvature``, or ``u . xdd_d`` where that is not known). A
    reference that leaves the image by less than ``d2 h^2 / 8`` is out of it for less than one
    analysis step ``h``, and its velocity along ``u`` there is below ``d2 h / 2``: a grid of
    step ``h`` cannot tell it from a contact. Round-off of the residuals sets the floor.
    """
    x, xd, xdd = problem.ref3(t)
    accel = max(abs(curvature), abs(float(u @ xdd)))
    size = 1.0 + float(np.linalg.norm(x)) + h * float(np.linalg.norm(xd))
    return (max(accel * h * h / 8.0, _ROUND_OFF * size),
            max(accel * h / 2.0, _ROUND_OFF * size / h))


# Relative round-off of the residuals u . e and u . xd_d: the solves converge to ~1e-13.
_ROUND_OFF = 1e-11


def _contact_curvature(residual: Any, z: NDArray[np.float64], F: NDArray[np.float64]
                       ) -> tuple[float, float]:
    """``d'' = d(u . xd_d)/dt`` along the singular set's foot points, and the time uncertainty.

    ``residual`` is the tangency system (foot-point rows, then ``u . xd_d``) and ``z = (q, t)``
    its solution. The foot-point rows define a curve ``(q_S(t), t)``: its tangent is the null
    vector of their Jacobian, and the last row's derivative along it is ``d''``. The uncertainty
    of ``t`` is the Gauss-Newton step the remaining residual (and its round-off) would still take.
    """
    Jz = _fd_jacobian(residual, z, F)
    _, S, Vt = np.linalg.svd(Jz[:-1])
    w = Vt[-1]
    well_posed = S[-2] > 1e-6 * S[0] and abs(w[-1]) > 1e-6 * np.linalg.norm(w)
    curvature = float(Jz[-1] @ w / w[-1]) if well_posed else 0.0
    step = np.linalg.lstsq(Jz, np.abs(F) + 1e-15, rcond=None)[0]
    return curvature, abs(float(step[-1]))


def _examine(problem: _Problem, t: NDArray[np.float64], Q: NDArray[np.float64], k: int,
             h: float, tolerance: float | None) -> Crossing:
    q_guess, t_guess = Q[k].copy(), float(t[k])
    n = len(q_guess)
    q_sing = _project_to_singular(problem, q_guess, t_guess)
    kernel_tangent = _is_kernel_tangent(problem, q_sing, t_guess)
    u_ref = _signed_sigma(problem.state(q_sing, t_guess)[1])[1]

    def tangency(z: NDArray[np.float64]) -> NDArray[np.float64]:
        # foot point on the singular set, and the reference tangent to its image there
        e, Jz, xd = problem.state(z[:n], float(z[n]))
        s, uu = _oriented(Jz, u_ref)
        return np.concatenate([e - uu * (uu @ e), [s, uu @ xd]])

    def contact(z: NDArray[np.float64]) -> NDArray[np.float64]:
        e, Jz, _ = problem.state(z[:n], float(z[n]))
        return np.concatenate([e, [_signed_sigma(Jz)[0]]])

    # The tangency u . xd_d = 0 is a simple root in t wherever the reference meets the image
    # (a fold's contact, from positions, is a double root: ill-conditioned in t).
    z0 = np.concatenate([q_guess, [t_guess]])
    z, _res, ok = _lm(tangency, z0)
    system = tangency
    if not ok:
        z, _res, ok = _lm(contact, z0)
        system = contact
    q_c, t_c = z[:n], float(z[n])
    e, Jc, xd = problem.state(q_c, t_c)
    _, u, v, S = _signed_sigma(Jc)
    u = u if u @ u_ref >= 0 else -u
    corank = int(np.sum(S < 1e-8 * max(S[0], 1e-300)))
    curvature, t_unc = (_contact_curvature(tangency, z, tangency(z)) if system is tangency
                        else (0.0, float("nan")))
    if kernel_tangent:  # the foot points form no curve there (v is tangent to the set)
        curvature = 0.0
    res_p, res_v = _resolution(problem, q_c, t_c, u, curvature, h)
    if tolerance is not None:
        res_p = res_v = tolerance
    rho_p = float(u @ e)
    rho_v = float(u @ xd)
    kind = "kernel-tangent" if kernel_tangent else "fold"

    def verdict(t_c: float, q_c: NDArray[np.float64], u: NDArray[np.float64],
                v: NDArray[np.float64], rho_v: float, admissible: bool, converged: bool,
                note: str) -> Crossing:
        return Crossing(t_c, q_c, kind, u, v, max(corank, 1), rho_p, rho_v, admissible,
                        converged, note, res_p, res_v, t_unc)

    if not ok:
        return verdict(t_guess, q_guess, u, v, rho_v, admissible=False,
                        converged=False, note="the crossing solve did not converge; treated as "
                        "inadmissible")
    ratio = f"|rho_p| = {abs(rho_p):.3g} against a resolvable {res_p:.3g}"
    if kernel_tangent:
        admissible = abs(rho_p) <= res_p
        note = (f"position-level test (26): the reference meets the singular set's image "
                f"({ratio})" if admissible else
                f"the reference misses the singular set's image by {abs(rho_p):.3g} ({ratio}, "
                f"{abs(rho_p) / res_p:.3g} times): no bounded joint solution passes; the passage "
                "will not be forced")
        return verdict(t_c, q_c, u, v, rho_v, admissible=admissible,
                        converged=True, note=note)
    # A fold's image lies on the side of u . H(v, v): d = u . e there is the reference's
    # distance inside it (> 0), outside it (< 0), or a contact (within the resolution).
    side = float(np.sign(u @ problem.drift(q_c, v))) or 1.0
    inside = side * rho_p
    if abs(rho_p) <= res_p:
        return verdict(t_c, q_c, u, v, rho_v, admissible=True,
                        converged=True, note=f"fold contact with tangential reference velocity "
                        f"({ratio}, t0 to {t_unc:.1g} s)")
    if inside > 0:
        return verdict(t_c, q_c, u, v, rho_v, admissible=True,
                        converged=False, note=f"no contact: the reference turns back "
                        f"{inside:.3g} inside the image ({ratio}; no crossing)")
    # The reference leaves the image: it meets the fold's image transversally at two simple
    # roots of the contact system, tau = -+ sqrt(2 |d0| / d''); the entry is the crossing.
    lead = np.sqrt(2.0 * abs(rho_p) / max(abs(curvature), 1e-12))
    z_in, _res, ok_in = _lm(contact, np.concatenate([q_c, [t_c - lead]]))
    if ok_in and float(z_in[n]) < t_c:
        q_c, t_c = z_in[:n], float(z_in[n])
        e, Jc, xd = problem.state(q_c, t_c)
        _, u_in, v, _ = _signed_sigma(Jc)
        u = u_in if u_in @ u_ref >= 0 else -u_in
        rho_v = float(u @ xd)
    note = (f"the reference leaves the image at the fold by {abs(rho_p):.3g} ({ratio}, "
            f"{abs(rho_p) / res_p:.3g} times; rho_v = {rho_v:.3g} at the entry, resolvable "
            f"{res_v:.3g})")
    return verdict(t_c, q_c, u, v, rho_v, admissible=False,
                    converged=True, note=note)
