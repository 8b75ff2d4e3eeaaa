"""Joint samples between the samples: the quintic Hermite interpolant of ``q, qd, qdd``.

A joint trajectory carries position, velocity and acceleration at every sample; the quintic
that matches all three at both ends of each interval is the unique C2 interpolant that keeps
them, and the one ROS 2's ``joint_trajectory_controller`` plays between the points of a
``JointTrajectory`` message that has accelerations. It serves the controller-rate resampling
of the ROS 2 export and the path of the re-timing (:mod:`trajik.timing`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik.exceptions import InvalidInput

__all__ = ["coarse_times", "hermite5"]


def hermite5(t: ArrayLike, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, t_new: ArrayLike
             ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Quintic Hermite interpolation of samples with their first two derivatives.

    On each interval ``[t_k, t_k+1]`` of length ``h``, with ``tau = (t − t_k) / h``,
    ``q(t) = sum_i c_i tau^i`` where ``c_0 = q_k``, ``c_1 = h qd_k``, ``c_2 = h² qdd_k / 2``
    and ``c_3, c_4, c_5`` match ``q, qd, qdd`` at ``t_k+1``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing sample times (s), N >= 2.
    q, qd, qdd : array_like, shape (N, dof)
        Values and their first and second time derivatives at ``t``.
    t_new : array_like, shape (M,)
        Where to evaluate, inside ``[t[0], t[-1]]`` (s).

    Returns
    -------
    q, qd, qdd : ndarray, shape (M, dof)
        The interpolant and its derivatives at ``t_new``; the samples themselves where
        ``t_new`` is a sample time.

    Raises
    ------
    InvalidInput
        Times not strictly increasing, shapes that disagree, a non-finite or non-numeric entry,
        or ``t_new`` outside the span.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.array([0.0, 1.0])
    >>> q, qd, qdd = (np.array([[0.0], [1.0]]), np.array([[0.0], [3.0]]),
    ...               np.array([[0.0], [6.0]]))          # q = t³ and its derivatives
    >>> [float(v[0, 0]) for v in hermite5(t, q, qd, qdd, [0.5])]
    [0.125, 0.75, 3.0]
    """
    T = validation.array(t, "t")
    Q, QD, QDD = (validation.array(a, name) for a, name in ((q, "q"), (qd, "qd"), (qdd, "qdd")))
    S = np.atleast_1d(validation.array(t_new, "t_new"))
    if T.ndim != 1 or T.size < 2 or not np.all(np.diff(T) > 0):
        raise InvalidInput("t", "must be at least two strictly increasing times", got=T.shape)
    for name, arr in (("q", Q), ("qd", QD), ("qdd", QDD)):
        if arr.ndim != 2 or arr.shape[0] != T.size:
            raise InvalidInput(name, "must have one row per sample time", got=arr.shape,
                               expected=f"({T.size}, dof)")
        if arr.shape != Q.shape:  # numpy would broadcast a (N, 1) q against a (N, 2) qd
            raise InvalidInput(name, "must have the shape of q", got=arr.shape,
                               expected=f"{Q.shape}")
    if S.ndim != 1:  # (a (1, 1) t_new gave (1, 1, dof) results)
        raise InvalidInput("t_new", "must be a time or a 1-D array of times", got=S.shape,
                           expected="shape (M,)")
    span = 1e-12 * max(1.0, abs(T[-1]))
    if S.size and (S.min() < T[0] - span or S.max() > T[-1] + span):
        raise InvalidInput("t_new", "must lie inside the sampled span",
                           got=(float(S.min()), float(S.max())),
                           expected=f"[{T[0]:g}, {T[-1]:g}] s")
    k = np.clip(np.searchsorted(T, S, side="right") - 1, 0, T.size - 2)
    h = (T[k + 1] - T[k])[:, None]
    tau = ((S - T[k])[:, None] / h).clip(0.0, 1.0)
    y0, y1 = Q[k], Q[k + 1]
    v0, v1 = h * QD[k], h * QD[k + 1]
    a0, a1 = h * h * QDD[k], h * h * QDD[k + 1]
    dy = y1 - y0
    c3 = 10.0 * dy - 6.0 * v0 - 4.0 * v1 - 0.5 * (3.0 * a0 - a1)
    c4 = -15.0 * dy + 8.0 * v0 + 7.0 * v1 + 0.5 * (3.0 * a0 - 2.0 * a1)
    c5 = 6.0 * dy - 3.0 * (v0 + v1) - 0.5 * (a0 - a1)
    c2 = 0.5 * a0
    pos = y0 + tau * (v0 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5))))
    vel = v0 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)))
    acc = 2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5))
    vel /= h
    acc /= h * h
    # at a sample time, the sample itself (the polynomial would round it off)
    j = np.clip(np.searchsorted(T, S, side="right") - 1, 0, T.size - 1)
    hit = T[j] == S
    if hit.any():
        pos[hit], vel[hit], acc[hit] = Q[j[hit]], QD[j[hit]], QDD[j[hit]]
    return pos, vel, acc


def coarse_times(t: NDArray[np.float64], dt: float, field: str = "dt", *,
                 dof: int = 1) -> NDArray[np.float64]:
    """``t[0] + k dt`` up to the last sample, which is always kept (s).

    ``dof`` sizes the memory check: each new sample will carry ``q, qd, qdd`` of ``dof``
    joints.

    Raises
    ------
    InvalidInput
        Naming ``field`` when ``dt`` is not a positive number (a quoted one included), or
        gives more samples than memory holds (``dt = 1e-12`` on a 1 s trajectory).
    """
    t0, t1 = float(t[0]), float(t[-1])
    step = validation.time_step(dt, field, largest_time=max(abs(t0), abs(t1)))
    n = int(np.floor((t1 - t0) / step + 1e-9))
    # refuse before np.arange allocates (dt = 1e-12 over 1 s was a MemoryError)
    validation.guard_samples(n + 1, 8 * (1 + 3 * dof), field)
    grid = t0 + step * np.arange(n + 1, dtype=float)
    if t1 - grid[-1] > 1e-9 * max(1.0, step):
        grid = np.append(grid, t1)
    else:
        grid[-1] = t1
    return grid
