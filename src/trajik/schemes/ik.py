"""Position-level inverse kinematics for a start configuration (damped Gauss–Newton / LM)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik.exceptions import InvalidInput, NoSolution
from trajik.kinematics.tasks import Task
from trajik.models import Chain

__all__ = ["IKSolution", "solve_ik"]

_LAMBDA_MIN = 1e-12  # the damping never falls below this: J^T J is singular on a redundant arm
_LAMBDA_MAX = 1e8


@dataclass(frozen=True)
class IKSolution:
    """Outcome of :func:`solve_ik` (honest: ``success`` is False when not converged)."""

    q: NDArray[np.float64]
    success: bool
    iterations: int
    residual: float
    reason: str


def _check_settings(tol: float, max_iterations: int, damping: float, seeds: int) -> None:
    validation.real(tol, "tol", positive=True)
    validation.real(damping, "damping", nonnegative=True)
    for name, count, least in (("max_iterations", max_iterations, 1), ("seeds", seeds, 0)):
        if validation.real(count, name, integer=True) < least:
            raise InvalidInput(name, f"must be at least {least}", got=count,
                               expected=f"an integer >= {least}")


def _descend(chain: Chain, task: Task, target: NDArray[np.float64], q: NDArray[np.float64],
             tol: float, max_iterations: int, damping: float,
             bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None) -> IKSolution:
    # Levenberg–Marquardt from q; with bounds every trial is clipped into them (projected LM)
    lam = damping
    st = task.evaluate(chain, q, x_ref=target)
    err = float(np.linalg.norm(st.e))
    eye = np.eye(chain.dof)
    for it in range(1, max_iterations + 1):
        if err < tol:
            return IKSolution(q, True, it - 1, err, "converged")
        J = st.J
        H = J.T @ J
        g = J.T @ st.e
        while True:
            try:
                step = np.linalg.solve(H + lam * eye, g)
            except np.linalg.LinAlgError:  # lam = 0 on a redundant arm: J^T J is singular
                step = None
            if step is not None:
                trial_q = q + step
                if bounds is not None:
                    trial_q = np.clip(trial_q, bounds[0], bounds[1])
                trial = task.evaluate(chain, trial_q, x_ref=target)
                new_err = float(np.linalg.norm(trial.e))
                if new_err < err:
                    q = trial_q
                    st, err = trial, new_err
                    lam = max(lam / 10.0, _LAMBDA_MIN)
                    break
            lam = max(lam * 10.0, _LAMBDA_MIN)
            if lam > _LAMBDA_MAX:
                return IKSolution(q, False, it, err, "no descent: target unreachable or a "
                                  "local minimum; try another q_guess")
    ok = err < tol
    return IKSolution(q, ok, max_iterations, err, "converged" if ok else "iteration limit")


def solve_ik(chain: Chain, task: Task, x_target: ArrayLike, q_guess: ArrayLike, *,
             tol: float = 1e-12, max_iterations: int = 200, damping: float = 1e-6,
             within_limits: bool = False, seeds: int = 16, seed: int = 0) -> IKSolution:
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
        Stop when the task error norm is below ``tol`` (> 0).
    max_iterations : int
        Per start.
    damping : float
        Initial Levenberg–Marquardt damping (>= 0); it adapts, never below 1e-12.
    within_limits : bool
        Find a configuration inside the chain's position limits (linear limits included): the
        iterates are kept inside the bounds, and besides ``q_guess`` (clipped into them)
        ``seeds`` configurations drawn uniformly inside the bounds (``±pi`` where a revolute
        coordinate is unbounded, ``±1`` m for a prismatic one) are tried; the converged solution
        closest to ``q_guess`` is returned.
    seeds : int
        Extra starts with ``within_limits`` (>= 0).
    seed : int
        Seed of those starts: the same call gives the same answer.

    Returns
    -------
    IKSolution
        Without ``within_limits``, whatever the descent from ``q_guess`` reached (``success``
        says whether it converged).

    Raises
    ------
    InvalidInput
        A malformed target, guess or setting, naming it.
    NoSolution
        With ``within_limits``, when no start converged inside the limits: the smallest residual
        reached and the limits binding there.

    Examples
    --------
    >>> import numpy as np
    >>> from trajik import presets
    >>> arm = presets.panda()
    >>> target = np.array([0.3, 0.2, 0.5])
    >>> sol = solve_ik(arm, Task(), target, np.zeros(7), within_limits=True)
    >>> sol.success, arm.limits.contains(sol.q), bool(np.allclose(arm.fk(sol.q)[:3, 3], target))
    (True, True, True)
    """
    _check_settings(tol, max_iterations, damping, seeds)
    target = validation.array(x_target, "x_target", shape=(task.nx,))
    guess = chain.check_q(q_guess, "q_guess")
    if not within_limits:
        return _descend(chain, task, target, guess, tol, max_iterations, damping, None)
    lim = chain.limits
    assert lim is not None
    rng = np.random.default_rng(seed)
    span = np.where(chain.is_prismatic, 1.0, np.pi)
    lo = np.where(np.isfinite(lim.lower), lim.lower, np.minimum(-span, lim.upper - 2 * span))
    hi = np.where(np.isfinite(lim.upper), lim.upper, np.maximum(span, lim.lower + 2 * span))
    starts = [np.clip(guess, lim.lower, lim.upper)]
    starts += [rng.uniform(lo, hi) for _ in range(seeds)]
    found: list[IKSolution] = []
    best: IKSolution | None = None
    for start in starts:
        sol = _descend(chain, task, target, start, tol, max_iterations, damping,
                       (lim.lower, lim.upper))
        if sol.success and lim.contains(sol.q):
            found.append(sol)
        elif best is None or sol.residual < best.residual:
            best = sol
    if found:
        return min(found, key=lambda s: float(np.linalg.norm(s.q - guess)))
    assert best is not None
    binding = [name for name, s in zip(lim.limit_names, lim.slack(best.q), strict=True)
               if s < 1e-9]
    raise NoSolution("x_target", f"no configuration inside the joint limits reaches it from "
                     f"{len(starts)} starts: the smallest task error reached is "
                     f"{best.residual:.3g}, with " + (", ".join(binding) or "no limit") +
                     " at its bound", got=target.tolist(),
                     expected="a target inside the reachable workspace within the limits "
                     "(or more seeds, or wider limits)")
