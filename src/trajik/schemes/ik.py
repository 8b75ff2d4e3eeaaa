"""Position-level inverse kinematics for a start configuration (damped Gauss–Newton / LM)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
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
        Stop when the task error norm is below ``tol`` (> 0, task units).
    max_iterations : int
        At least 1.
    damping : float
        Initial Levenberg–Marquardt damping (> 0): it keeps ``J^T J + damping I`` invertible
        for redundant chains and at singular configurations.

    Returns
    -------
    IKSolution

    Raises
    ------
    InvalidInput
        Naming the parameter (``x_target``, ``q_guess``, ``tol``, ``max_iterations``,
        ``damping``) that is malformed.
    """
    if not isinstance(chain, Chain):
        raise InvalidInput("chain", "must be a trajik Chain", got=type(chain).__name__,
                           expected="e.g. trajik.presets.get('puma560')")
    if not isinstance(task, Task):
        raise InvalidInput("task", "must be a trajik Task", got=type(task).__name__,
                           expected="e.g. Task.position()")
    target = validation.array(x_target, "x_target", shape=(task.nx,))
    q = validation.array(q_guess, "q_guess", shape=(chain.dof,)).copy()
    validation.real(tol, "tol", positive=True)
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)) \
            or max_iterations < 1:
        raise InvalidInput("max_iterations", "must be a whole number >= 1", got=max_iterations)
    lam = validation.real(damping, "damping", positive=True)
    st = task.evaluate(chain, q, x_ref=target)
    err = float(np.linalg.norm(st.e))
    for it in range(1, max_iterations + 1):
        if err < tol:
            return IKSolution(q, True, it - 1, err, "converged")
        J = st.J
        H = J.T @ J
        g = J.T @ st.e
        while True:
            try:
                step = np.linalg.solve(H + lam * np.eye(chain.dof), g)
                trial = task.evaluate(chain, q + step, x_ref=target)
                new_err = float(np.linalg.norm(trial.e))
            except (np.linalg.LinAlgError, InvalidInput):  # singular, or a non-finite step
                new_err = np.inf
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
