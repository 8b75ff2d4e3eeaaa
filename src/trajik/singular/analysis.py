"""Singular crossings of a reference, their type and admissibility (docs/theory.md §4.1).

:func:`analyze` predicts the joint path with a bounded solver (adaptive damped least squares),
finds where the task Jacobian becomes singular along it (sign changes of ``det J``, or minima of the
smallest singular value below a threshold), and then solves for the crossing point exactly:

* **kernel-tangent** singularities (``u . H(v, v) ≈ 0``: the IRb-6 at ``q2 = 90°``, a spherical
  wrist at ``q5 = 0``): solve ``(I − u u^T) e = 0, sigma(q) = 0, u^T xd_d(t) = 0`` for ``(q, t)``;
  admissibility is position-level, ``rho_p = u . e`` must vanish (for the IRb-6 this is the paper's
  condition (26) seen through ``u``). A velocity test is blind here: a constant offset of the
  reference leaves ``xd_d`` unchanged.
* **folds** (``u . H(v, v) != 0``: the elbow of a 2R or of the PUMA): solve the contact
  ``e = 0, sigma(q) = 0``; admissibility is velocity-level, ``rho_v = u . xd_d`` there. A fold
  reference slightly inside the image has no contact: it turns back smoothly (admissible).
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
        Position-level residual ``u . e`` (task units, e.g. m): must vanish at a kernel-tangent
        crossing.
    rho_v : float
        Velocity-level residual ``u . xd_d`` (task units / s): must vanish at a fold contact.
    admissible : bool
        Whether a bounded joint solution can pass (within ``tolerance``).
    converged : bool
        Whether the exact crossing solve converged (when False the fold reference does not reach
        the singular set: it turns back inside the image).
    note : str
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

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        return {"t": self.t, "q": self.q.tolist(), "kind": self.kind, "u": self.u.tolist(),
                "v": self.v.tolist(), "corank": self.corank, "rho_p": self.rho_p,
                "rho_v": self.rho_v, "admissible": self.admissible, "converged": self.converged,
                "note": self.note}

    def __str__(self) -> str:
        verdict = "admissible" if self.admissible else "INADMISSIBLE"
        res = (f"rho_p = {self.rho_p:.3g}" if self.kind == "kernel-tangent"
               else f"rho_v = {self.rho_v:.3g}")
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
        r = self.task.adapt(self.reference.sample(np.array([t])))
        return r.x[0], r.xd[0]

    def state(self, q: NDArray[np.float64], t: float) -> tuple[NDArray[np.float64], ...]:
        x, xd = self.ref(t)
        st = self.task.evaluate(self.chain, q, x_ref=x)
        return st.e, st.J, xd

    def drift(self, q: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.task.evaluate(self.chain, q, a).drift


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
        h = 1e-7
        Jz = np.empty((F.size, z.size))
        for i in range(z.size):
            dz = np.zeros_like(z)
            dz[i] = h
            Jz[:, i] = (residual(z + dz) - residual(z - dz)) / (2 * h)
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
    tolerance: float = 1e-6,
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
    tolerance : float
        Largest ``|rho_p|`` (task units) or ``|rho_v|`` (task units / s) deemed admissible.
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
    crossings = tuple(_examine(problem, predicted.t, predicted.q, k, tolerance) for k in picked)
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


def _examine(problem: _Problem, t: NDArray[np.float64], Q: NDArray[np.float64], k: int,
             tolerance: float) -> Crossing:
    q_guess, t_guess = Q[k].copy(), float(t[k])
    n = len(q_guess)
    kernel_tangent = _is_kernel_tangent(problem, _project_to_singular(problem, q_guess, t_guess),
                                        t_guess)

    def crossing_residual(z: NDArray[np.float64]) -> NDArray[np.float64]:
        e, Jz, xd = problem.state(z[:n], float(z[n]))
        s, uu, _, _ = _signed_sigma(Jz)
        return np.concatenate([e - uu * (uu @ e), [s, uu @ xd]])

    def contact_residual(z: NDArray[np.float64]) -> NDArray[np.float64]:
        e, Jz, _ = problem.state(z[:n], float(z[n]))
        return np.concatenate([e, [_signed_sigma(Jz)[0]]])

    z0 = np.concatenate([q_guess, [t_guess]])
    z, _res, ok = _lm(crossing_residual if kernel_tangent else contact_residual, z0)
    if not ok and kernel_tangent:
        # some kernel-tangent crossings are better conditioned through the contact system
        z, _res, ok = _lm(contact_residual, z0)
    if not ok and not kernel_tangent:
        # A reference that touches the fold's image tangentially (the admissible case) is a
        # double root of the contact system, where Newton crawls. The crossing system imposes
        # the tangency (u . xd = 0) instead: a simple root, a contact when u . e vanishes there.
        z2, _res, ok2 = _lm(crossing_residual, z0)
        e2, J2, _ = problem.state(z2[:n], float(z2[n]))
        if ok2 and abs(float(_signed_sigma(J2)[1] @ e2)) <= tolerance:
            z, ok = z2, True
    q_c, t_c = z[:n], float(z[n])
    e, Jc, xd = problem.state(q_c, t_c)
    _, u, v, S = _signed_sigma(Jc)
    corank = int(np.sum(S < 1e-8 * max(S[0], 1e-300)))
    rho_p = float(u @ e)
    rho_v = float(u @ xd)
    if kernel_tangent:
        admissible = ok and abs(rho_p) <= tolerance
        note = ("position-level test (26): the reference must meet the singular set's image"
                if admissible else
                f"the reference misses the singular set's image by {abs(rho_p):.3g}: no bounded "
                "joint solution passes; the passage will not be forced")
        if not ok:
            note = "the crossing solve did not converge; treated as inadmissible"
    else:
        if ok:
            admissible = abs(rho_v) <= tolerance
            note = ("fold contact with tangential reference velocity" if admissible else
                    f"the reference leaves the image at the fold (rho_v = {rho_v:.3g})")
        else:
            admissible = True
            note = "no contact: the reference turns back inside the image (no crossing)"
    return Crossing(t_c if ok else t_guess, q_c if ok else q_guess,
                    "kernel-tangent" if kernel_tangent else "fold", u, v, max(corank, 1),
                    rho_p, rho_v, admissible, ok, note)
