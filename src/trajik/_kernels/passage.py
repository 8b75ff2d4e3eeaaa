"""Generic singular passage for a non-redundant chain at a corank-1 crossing (docs/theory.md §4.1).

Inside a band around the crossing the first-order CLIK velocity is split along the signed,
sign-continuous singular pair ``J v = sigma u``: the regular part
``qd_p = sum_{i<n} (u_i . r / s_i) v_i`` (``r = xd_d + K e``) and a null component ``alpha v``
fixed by the second-order solvability condition at the singular set,
``A alpha^2 + 2 B alpha + (C - u . xdd_d) = 0`` with ``A = u.H(v, v)``, ``B = u.H(v, qd_p)``,
``C = u.H(qd_p, qd_p)`` and ``H`` the symmetrised second derivative of the task map. ``H`` comes
exactly from the task drift by polarisation: ``H(a, b) = (d(a + b) − d(a) − d(b)) / 2`` where
``d(a) = Jdot(q, a) a`` is the drift at velocity ``a``. That root is exact on the singular
set; off it, by a step's worth of sigma, it is corrected to first order in sigma with the slope
the regular solution gives where the band is entered (:func:`entry_slope`).
"""

from __future__ import annotations

import numpy as np

from trajik._kernels.chain import evaluate_into
from trajik._kernels.internal import internal
from trajik._kernels.jit import kernel
from trajik._kernels.tasks import task_dims, task_eval

PASSAGE, REDUCED = 0, 1  # the band's modes (see passage_velocity)
INFO_SIZE = 5  # the length of passage_velocity's info: (alpha, other, sigma, flags, c1)
NO_REAL_ROOT = 1  # the quadratic had no real root: the vertex -B/A was taken
OTHER_ROOT_FINITE = 2  # a fold: the other root (the "bounce" branch) is finite


@internal(fastmath={"contract"})
def _task_drift(chain_fixed, chain_axis, chain_kind, coupling, offset,
                pos_rows, orient, iseq, rev, A, b, q, a, xref,
                W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift,
                x, e, Jt, dr, u):
    # u . d(a) with d(a) the task drift at velocity a
    drift = a.shape[0] > 0  # True, as a run-time value: a literal compiles the callees again
    evaluate_into(chain_fixed, chain_axis, chain_kind, coupling, offset, q, a, drift,
                  W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift)
    task_eval(pos_rows, orient, iseq, rev, A, b, W_R, W_p, W_J, W_drift, q, a, xref, drift,
              x, e, Jt, dr)
    s = 0.0
    for i in range(u.shape[0]):
        s += u[i] * dr[i]
    return s


@kernel(fastmath={"contract"})
def solve_null_quadratic(A, B, c, alpha_prev):
    """Roots of ``A a^2 + 2 B a + c = 0`` without cancellation; the one nearest ``alpha_prev``.

    Returns ``(alpha, other, flags)``. With ``A ≈ 0`` (kernel-tangent singularities) the finite
    root is ``c / qq``; the textbook formula would divide by ``A``.
    """
    disc = B * B - A * c
    flags = 0
    if disc < 0.0:
        if A != 0.0:
            return -B / A, np.nan, NO_REAL_ROOT
        return np.nan, np.nan, NO_REAL_ROOT
    sq = np.sqrt(disc)
    qq = -(B + (sq if B >= 0.0 else -sq))
    r1 = c / qq if qq != 0.0 else (0.0 if c == 0.0 else np.nan)
    r2 = qq / A if A != 0.0 else np.inf
    if not np.isfinite(r1):
        return r2, np.nan, flags
    if np.isfinite(r2):
        flags |= OTHER_ROOT_FINITE
        if abs(r2 - alpha_prev) < abs(r1 - alpha_prev):
            return r2, r1, flags
    return r1, r2, flags


# Largest first-order correction at the band's entry, relative to the joint speed: beyond it the
# regular solution there is not the smooth one (a state that lags the reference, as forward Euler
# with a second-order law does near a fold) and the plain root is kept.
_ENTRY_CORRECTION_MAX = 0.1


@kernel(fastmath={"contract"})
def entry_null_acceleration(ur, sigma, alpha_sing, qd_p, qa, qb, c):
    """``v . qdd`` (per unit sigma's ``u``), measured where the band is entered; 0 if unknown.

    The solvability quadratic ``A alpha^2 + 2 B alpha + c = 0`` is the task equation
    differentiated once and projected on ``u`` *at the singular set*: off it, by ``sigma``, the
    projection keeps a term ``sigma v . qdd`` (``u . J = sigma v``) that the quadratic drops,
    an ``O(sigma)`` error of its root ``alpha_sing``. Where the band is entered sigma is a
    step's worth away from zero and the regular null component ``alpha = u . r / sigma`` is
    still well conditioned: the quadratic with the term restored,
    ``A alpha^2 + 2 B alpha + c + sigma beta = 0``, gives ``beta = v . qdd`` there. The null
    acceleration varies over times much longer than the band, so the band keeps it. Zero (the
    plain root) when sigma vanishes there or when the two components differ by more than
    ``_ENTRY_CORRECTION_MAX`` of the joint speed (the state is not on the smooth solution).
    """
    if sigma == 0.0:
        return 0.0
    alpha = ur / sigma
    speed2 = alpha_sing * alpha_sing
    for j in range(qd_p.shape[0]):
        speed2 += qd_p[j] * qd_p[j]
    if not abs(alpha - alpha_sing) <= _ENTRY_CORRECTION_MAX * np.sqrt(speed2):  # NaN included
        return 0.0
    return -((qa * alpha + 2.0 * qb) * alpha + c) / sigma


@internal(fastmath={"contract"})
def passage_velocity(chain_fixed, chain_axis, chain_kind, coupling, offset,
                     pos_rows, orient, iseq, rev, A, b, K, q, xref, vref, aref,
                     u_prev, v_prev, have_prev, mode, qd_prev, out, info,
                     W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift,
                     x, e, Jt, dr):
    """Joint velocity ``out = qd_p + alpha v`` inside a singular band.

    ``u_prev, v_prev`` (n,) and ``have_prev[0]`` carry the singular pair between calls for sign
    continuity; ``qd_prev`` is the previous joint velocity (its null component picks the root).
    ``mode[0]`` is the mode: :data:`PASSAGE` takes the quadratic's root corrected to first
    order in sigma (``alpha_sing + c1 sigma``, ``c1`` measured by :func:`entry_slope` at the
    call that enters the band, ``have_prev[0] == 0``, and kept in ``info[4]`` until the band
    ends); :data:`REDUCED` makes the null component zero: ``out = qd_p`` is the pseudo-inverse
    solution of the reduced task ``P J qd = P r`` that drops the row along ``u`` (``P`` a row
    basis of its complement; for the current ``u``, ``(P J)^+ P r = qd_p``).
    ``info`` (:data:`INFO_SIZE`,) receives ``(alpha, other root, signed sigma, flags, c1)``;
    the other root is the singular set's.
    """
    n = q.shape[0]
    m = task_dims(pos_rows, orient, A)[0]
    entering = not have_prev[0]
    zero = np.zeros(n)
    no_drift = n < 0  # False, as a run-time value (see _task_drift)
    evaluate_into(chain_fixed, chain_axis, chain_kind, coupling, offset, q, zero, no_drift,
                  W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift)
    task_eval(pos_rows, orient, iseq, rev, A, b, W_R, W_p, W_J, W_drift, q, zero, xref, no_drift,
              x, e, Jt, dr)
    r = np.empty(m)
    for i in range(m):
        r[i] = vref[i] + K[i] * e[i]
    U, S, Vt = np.linalg.svd(Jt.copy())
    u = U[:, m - 1].copy()
    v = Vt[n - 1, :].copy()
    sigma = S[n - 1]
    if have_prev[0]:
        if np.dot(v, v_prev) < 0.0:
            v = -v
            u = -u
        if np.dot(u, u_prev) < 0.0:
            u = -u
            sigma = -sigma
    elif np.dot(v, qd_prev) < 0.0:
        v = -v
        u = -u
    qd_p = np.zeros(n)
    for i in range(n - 1):
        coef = 0.0
        for k in range(m):
            coef += U[k, i] * r[k]
        coef /= S[i]
        for j in range(n):
            qd_p[j] += coef * Vt[i, j]
    args_a = _task_drift(chain_fixed, chain_axis, chain_kind, coupling, offset,
                         pos_rows, orient, iseq, rev, A, b, q, v, xref,
                         W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift,
                         x, e, Jt, dr, u)
    args_c = _task_drift(chain_fixed, chain_axis, chain_kind, coupling, offset,
                         pos_rows, orient, iseq, rev, A, b, q, qd_p, xref,
                         W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift,
                         x, e, Jt, dr, u)
    both = v + qd_p
    args_s = _task_drift(chain_fixed, chain_axis, chain_kind, coupling, offset,
                         pos_rows, orient, iseq, rev, A, b, q, both, xref,
                         W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift,
                         x, e, Jt, dr, u)
    qa = args_a
    qb = 0.5 * (args_s - args_a - args_c)
    uxdd = 0.0
    for i in range(m):
        uxdd += u[i] * aref[i]
    c = args_c - uxdd
    alpha_prev = np.dot(v, qd_prev)
    alpha, other, flags = solve_null_quadratic(qa, qb, c, alpha_prev)
    if mode[0] == REDUCED:
        alpha, other, flags = 0.0, np.nan, 0
    elif not np.isfinite(alpha):
        alpha = alpha_prev
        flags |= NO_REAL_ROOT
    else:
        if entering:
            ur = 0.0
            for i in range(m):
                ur += u[i] * r[i]
            info[4] = entry_null_acceleration(ur, sigma, alpha, qd_p, qa, qb, c)
        if info[4] != 0.0:
            corrected = solve_null_quadratic(qa, qb, c + sigma * info[4], alpha_prev)[0]
            if np.isfinite(corrected):
                alpha = corrected
    for j in range(n):
        out[j] = qd_p[j] + alpha * v[j]
        u_prev[j] = u[j]
        v_prev[j] = v[j]
    have_prev[0] = 1
    info[0] = alpha
    info[1] = other
    info[2] = sigma
    info[3] = flags
    # leave e and Jt describing the state (the drift calls overwrote them)
    evaluate_into(chain_fixed, chain_axis, chain_kind, coupling, offset, q, zero, no_drift,
                  W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift)
    task_eval(pos_rows, orient, iseq, rev, A, b, W_R, W_p, W_J, W_drift, q, zero, xref, no_drift,
              x, e, Jt, dr)
