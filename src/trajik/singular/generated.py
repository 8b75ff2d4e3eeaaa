"""References with a known joint-space answer: ``x_d = f(q*(t))`` for a chosen joint path.

The test generator of docs/theory.md §4.1: choose a smooth joint path ``q*(t)`` that crosses a
singular set transversally, set ``x_d = f(q*)``, ``xd_d = J q*'``, ``xdd_d = J q*'' + Jdot q*'``
(exact, through the task's own kernels), solve from ``q*(0)`` and compare with ``q*``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik.exceptions import InvalidReference
from trajik.kinematics.tasks import Task
from trajik.models import Chain
from trajik.references import Samples, VectorReference

__all__ = ["JointPathReference", "polynomial_path"]

JointPath = Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64],
                                                  NDArray[np.float64]]]


def polynomial_path(coefficients: ArrayLike) -> JointPath:
    """A joint path ``q*(t) = sum_k c_k t^k`` with exact derivatives.

    Parameters
    ----------
    coefficients : array_like, shape (order + 1, dof)
        Row ``k`` multiplies ``t**k``.
    """
    c = np.asarray(coefficients, dtype=float)
    if c.ndim != 2 or c.shape[0] < 1 or not np.all(np.isfinite(c)):
        raise InvalidReference("coefficients", "must be a finite (order + 1, dof) array",
                               got=np.shape(c))
    powers = np.arange(c.shape[0])

    def path(t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                              NDArray[np.float64]]:
        tt = np.asarray(t, dtype=float)[:, None]
        q = np.sum(c[None] * tt[..., None] ** powers[None, :, None], axis=1)
        d1 = powers[1:, None] * c[1:]
        qd = np.sum(d1[None] * tt[..., None] ** powers[None, :-1, None], axis=1) \
            if len(powers) > 1 else np.zeros_like(q)
        d2 = (powers[2:] * (powers[2:] - 1))[:, None] * c[2:]
        qdd = np.sum(d2[None] * tt[..., None] ** powers[None, :-2, None], axis=1) \
            if len(powers) > 2 else np.zeros_like(q)
        return q, qd, qdd

    return path


@dataclass(frozen=True, eq=False)
class JointPathReference(VectorReference):
    """The task trajectory that the joint path ``path`` produces (vector tasks only).

    Parameters
    ----------
    chain, task
        The robot and the task map; ``task.orientation`` must not be ``"matrix"``.
    path : callable
        ``t (N,) -> (q, qd, qdd)``, each (N, dof).
    t_end : float
        End of the span (s); it starts at 0.
    """

    chain: Chain
    task: Task
    path: JointPath
    t_end: float
    t_start: float = 0.0

    def __post_init__(self) -> None:
        if self.task.orientation == "matrix":
            raise InvalidReference("task", "a joint-path reference needs a vector task",
                                   got="pose", expected="position, euler or chart")
        if not np.isfinite(self.t_end) or self.t_end <= self.t_start:
            raise InvalidReference("t_end", "must be after t_start", got=self.t_end)

    @property
    def dim(self) -> int:  # type: ignore[override]
        """Task dimension."""
        return self.task.m

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Span length (s)."""
        return self.t_end - self.t_start

    def joints(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                             NDArray[np.float64]]:
        """The known answer ``q*(t), q*'(t), q*''(t)``."""
        return self.path(np.atleast_1d(np.asarray(t, dtype=float)))

    def sample(self, t: ArrayLike) -> Samples:
        """``x_d = f(q*)``, ``xd_d = J q*'``, ``xdd_d = J q*'' + Jdot q*'`` at times ``t``."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        q, qd, qdd = self.path(tt)
        st = self.task.evaluate(self.chain, q, qd)
        x = st.x
        xd = np.einsum("nij,nj->ni", st.J, qd)
        xdd = np.einsum("nij,nj->ni", st.J, qdd) + st.drift
        return Samples(tt, x, xd, xdd, None)
