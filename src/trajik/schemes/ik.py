"""Position-level inverse kinematics for a start configuration (damped Gauss–Newton / LM)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik.exceptions import InvalidInput
from trajik.kinematics.tasks import Task
from trajik.models import Chain

__all__ = ["IKSolution", "solve_ik"]


@dataclass(frozen=True)
class IKSolution:
    """Outcome of :func:`solve_ik` (honest: ``success`` is False when not converged)."""

    q: NDArray[np.float64]
    success: bool
    iterations: int
    residual: float
    reason: str


def solve_ik(chain: Chain, task: Task, x_target: ArrayLike, q_guess: ArrayLike, *,
             tol: float = 1e-12, max_iterations: int = 200, damping: float = 1e-6) -> IKSolution:
    """Find ``q`` with ``task.value(chain, q) ≈ x_target`` from ``q_guess``.

    Levenberg–Marquardt on the task error, with the damping adapted each step: robust near
    singular configurations, quadratic convergence away from them.

    Parameters
    ----------
    chain, task
    x_target : array_like, shape (nx,)
        Target in the task's value layout.
    q_guess : array_like, shape (dof,)
    tol : float
        Stop when the task error norm is below ``tol``.

    Returns
    -------
    IKSolution
    """
    target = np.asarray(x_target, dtype=float)
    if target.shape != (task.nx,) or not np.all(np.isfinite(target)):
        raise InvalidInput("x_target", "must be a finite task value", got=target.shape,
                           expected=f"({task.nx},)")
    q = chain.check_q(q_guess, "q_guess")
    lam = damping
    st = task.evaluate(chain, q, x_ref=target)
    err = float(np.linalg.norm(st.e))
    for it in range(1, max_iterations + 1):
        if err < tol:
            return IKSolution(q, True, it - 1, err, "converged")
        J = st.J
        H = J.T @ J
        g = J.T @ st.e
        while True:
            step = np.linalg.solve(H + lam * np.eye(chain.dof), g)
            trial = task.evaluate(chain, q + step, x_ref=target)
            new_err = float(np.linalg.norm(trial.e))
            if new_err < err:
                q = q + step
                st, err = trial, new_err
                lam = max(lam / 10.0, 1e-12)
                break
            lam *= 10.0
            if lam > 1e8:
                return IKSolution(q, False, it, err, "no descent: target unreachable or a "
                                  "local minimum; try another q_guess")
    ok = err < tol
    return IKSolution(q, ok, max_iterations, err, "converged" if ok else "iteration limit")
