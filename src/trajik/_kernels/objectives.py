"""Null-space objectives: the Jacobian's derivatives and the gradients the loop projects.

A redundant chain's null-space motion is ``qd_0 = sum_k gain_k grad H_k(q)`` (gradient ascent of
each objective ``H_k``; the loop projects it with ``I - J^# J``). The objectives are packed as

* ``kinds`` (K,) int64: one code per objective, :data:`POSTURE`, :data:`JOINT_LIMITS`,
  :data:`MANIPULABILITY` or :data:`CUSTOM`;
* ``params`` (P,) float64: each objective's parameters in turn, ``gain`` first, then
  ``q_rest`` (dof,) for a posture, ``lower, upper`` (dof,) each and the ``zone`` (the fraction
  of each range, from either bound, where it acts; 0.5: everywhere) for joint-limit avoidance,
  nothing more for manipulability and custom gradients;
* ``custom``: None, or the one user's gradient as a first-class function ``grad(q, out)``
  (:data:`CUSTOM_SIGNATURE`: it writes ``grad H(q)`` into ``out``, both (dof,) float64), called
  through its address (no Python in the loop; one compiled loop for every such function).

The task Jacobian of the manipulability ``w = sqrt(det(J_task J_task^T))`` is
``J_task = [J[rows]; A]``: rows of the geometric Jacobian (:mod:`trajik._kernels.chain`, linear
rows 0-2, angular 3-5) over constant rows ``A`` (r, dof) of task coordinates affine in the joints.

Its derivatives follow from the joint axes ``z_i`` and origins ``o_i`` (world frame) that
:func:`trajik._kernels.chain.frames_into` computes. Turning revolute joint ``i`` rotates every
distal axis, origin and the tool point about ``z_i``; so column ``j >= i`` of ``J_theta`` turns
with them, ``dJ_j/dtheta_i = z_i x J_j`` (both halves), while a proximal revolute column
``j < i`` only sees the tool point move, ``d(z_j x (p - o_j)) = z_j x (z_i x (p - o_i))``.
Moving prismatic joint ``i`` translates the distal part: only proximal revolute columns change,
``dJ_j/dtheta_i = (z_j x z_i; 0)``. With the coupling ``theta = C q + theta0``,
``dJ/dq_k = sum_i C[i, k] (dJ_theta/dtheta_i) C``.
"""

from __future__ import annotations

import numpy as np
from numba import types

from trajik._kernels import chain as _kc
from trajik._kernels import linalg as _la
from trajik._kernels.internal import internal
from trajik._kernels.jit import kernel

POSTURE = 0
JOINT_LIMITS = 1
MANIPULABILITY = 2
CUSTOM = 3

# grad(q, out): q (dof,) the coordinates, out (dof,) receives grad H(q)
CUSTOM_SIGNATURE = types.void(types.float64[::1], types.float64[::1])


@internal(fastmath={"contract"})
def _cross_into(a0, a1, a2, b0, b1, b2, out, r0, c):
    # out[r0:r0 + 3, c] = a x b
    out[r0, c] = a1 * b2 - a2 * b1
    out[r0 + 1, c] = a2 * b0 - a0 * b2
    out[r0 + 2, c] = a0 * b1 - a1 * b0


@internal(fastmath={"contract"})
def jacobian_theta_derivatives_into(kind, z, o, p, Jt, dJt):
    """``dJt[i] = dJ_theta / dtheta_i`` (6, nj) for every joint ``i``.

    Parameters
    ----------
    kind : (nj,) joint kinds; z, o : (nj, 3) world joint axes and origins; p : (3,) tool point.
    Jt : (6, nj) the geometric Jacobian w.r.t. the joint variables at ``p``.
    dJt : (nj, 6, nj) output.
    """
    nj = kind.shape[0]
    for i in range(nj):
        zi0, zi1, zi2 = z[i, 0], z[i, 1], z[i, 2]
        revolute = kind[i] != _kc.PRISMATIC
        # the tool point's velocity per unit rate of joint i: z_i x (p - o_i), or z_i
        if revolute:
            v0 = zi1 * (p[2] - o[i, 2]) - zi2 * (p[1] - o[i, 1])
            v1 = zi2 * (p[0] - o[i, 0]) - zi0 * (p[2] - o[i, 2])
            v2 = zi0 * (p[1] - o[i, 1]) - zi1 * (p[0] - o[i, 0])
        else:
            v0, v1, v2 = zi0, zi1, zi2
        for j in range(nj):
            if j < i:
                for r in range(6):
                    dJt[i, r, j] = 0.0
                if kind[j] != _kc.PRISMATIC:
                    _cross_into(z[j, 0], z[j, 1], z[j, 2], v0, v1, v2, dJt[i], 0, j)
            elif revolute:
                _cross_into(zi0, zi1, zi2, Jt[0, j], Jt[1, j], Jt[2, j], dJt[i], 0, j)
                _cross_into(zi0, zi1, zi2, Jt[3, j], Jt[4, j], Jt[5, j], dJt[i], 3, j)
            else:
                for r in range(6):
                    dJt[i, r, j] = 0.0


@kernel(fastmath={"contract"})
def workspace(nj, dof, m):
    """Scratch for :func:`objective_gradient_into`: ``(dJt, J, dJ, M, P, b, g, piv)``.

    Allocated once, before the loop, for ``nj`` joints, ``dof`` coordinates and ``m`` task rows.
    """
    return (np.empty((nj, 6, nj)), np.empty((m, dof)), np.empty((dof, m, dof)),
            np.empty((m, m)), np.empty((m, dof)), np.empty(m), np.empty(dof),
            np.empty(m, dtype=np.int64))


@kernel(fastmath={"contract"})
def task_jacobian_derivatives_into(kind, z, o, p, Jt, coupling, rows, A, dJt, J, dJ):
    """The task Jacobian ``J_task = [J[rows]; A]`` (m, dof) and ``dJ[k] = dJ_task/dq_k``.

    From the frames the loop has already computed (``z, o`` (nj, 3), ``p`` (3,), ``Jt`` (6, nj):
    :func:`trajik._kernels.chain.jacobian_into` leaves them); ``dJt`` (nj, 6, nj) is scratch,
    ``J`` (m, dof) and ``dJ`` (dof, m, dof) the outputs, ``m = len(rows) + A.shape[0]``.
    """
    nj, dof = coupling.shape
    nr = rows.shape[0]
    jacobian_theta_derivatives_into(kind, z, o, p, Jt, dJt)
    for k in range(dof):
        for a in range(J.shape[0]):
            for c in range(dof):
                dJ[k, a, c] = 0.0
    for a in range(nr):
        r = rows[a]
        for c in range(dof):
            s = 0.0
            for i in range(nj):
                s += Jt[r, i] * coupling[i, c]
            J[a, c] = s
        # dJ[k][a, c] = sum_i sum_l C[i, k] dJt[i, r, l] C[l, c]
        for i in range(nj):
            for c in range(dof):
                s = 0.0
                for ll in range(nj):
                    s += dJt[i, r, ll] * coupling[ll, c]
                if s != 0.0:
                    for k in range(dof):
                        dJ[k, a, c] += coupling[i, k] * s
    for a in range(A.shape[0]):
        for c in range(dof):
            J[nr + a, c] = A[a, c]


@internal(fastmath={"contract"})
def manipulability_gradient_into(kind, z, o, p, Jt, coupling, rows, A, out, work):
    """``out = grad w(q)`` (dof,) of ``w = sqrt(det(J_task J_task^T))``; return ``w``.

    ``dw/dq_k = w tr(M^-1 J_task dJ_k^T)`` with ``M = J_task J_task^T`` (Jacobi's formula).
    Where ``M`` is singular (``w = 0``, or more task rows than joints) ``w`` is not
    differentiable: ``out`` is set to zero and ``0.0`` returned. ``work`` from :func:`workspace`.
    """
    dJt, J, dJ, M, P, b, _, piv = work
    task_jacobian_derivatives_into(kind, z, o, p, Jt, coupling, rows, A, dJt, J, dJ)
    m, dof = J.shape
    for k in range(dof):
        out[k] = 0.0
    if m > dof:
        return 0.0
    _la.gram_into(J, m, dof, M)
    det = _la.lu_factor(M, m, piv)
    if det <= 0.0:
        return 0.0
    w = np.sqrt(det)
    # P = M^-1 J, column by column
    for c in range(dof):
        for r in range(m):
            b[r] = J[r, c]
        _la.lu_solve(M, m, piv, b)
        for r in range(m):
            P[r, c] = b[r]
    for k in range(dof):
        s = 0.0
        for r in range(m):
            for c in range(dof):
                s += P[r, c] * dJ[k, r, c]
        out[k] = w * s
    return w


@internal(fastmath={"contract"})
def _custom_into(custom, q, gain, out, g):
    # out += gain grad(q) from the user's compiled function (None: pruned at compile time)
    if custom is not None:
        for c in range(q.shape[0]):
            g[c] = 0.0
        custom(q, g)
        for c in range(q.shape[0]):
            out[c] += gain * g[c]


@internal(fastmath={"contract"})
def objective_gradient_into(kind, z, o, p, Jt, coupling, q, rows, A, kinds, params, custom, out,
                            work):
    """``out = sum_k gain_k grad H_k(q)`` (dof,) over the packed objectives.

    Posture ``H = -|q - q_rest|^2 / 2``; joint-limit avoidance
    ``H = -(1/2n) sum_i (d_i/(upper_i - lower_i))^2`` over the ``n`` coordinates with finite
    bounds, ``d_i`` the depth of ``q_i`` into the zone within ``zone (upper_i - lower_i)`` of
    either bound (``zone = 0.5``: ``d_i = q_i - mid_i``, Liégeois' criterion);
    manipulability ``w`` (:func:`manipulability_gradient_into`); a custom gradient from the
    compiled function ``custom`` (:data:`CUSTOM_SIGNATURE`). The frames
    ``z, o, p`` and the joint-variable Jacobian ``Jt`` (6, nj) are those at ``q``: the loop's,
    from ``jacobian_into`` (which, for an identity coupling, writes ``Jt`` into its ``J``
    output and leaves its ``Jt`` scratch alone: pass that ``J`` then); ``work`` from
    :func:`workspace`; allocates nothing. Returns False when a manipulability gradient was asked
    for at a singular task Jacobian (its term is then zero).
    """
    dof = q.shape[0]
    for c in range(dof):
        out[c] = 0.0
    g = work[6]
    ok = True
    at = 0
    for k in range(kinds.shape[0]):
        gain = params[at]
        at += 1
        code = kinds[k]
        if code == POSTURE:
            for c in range(dof):
                out[c] += gain * (params[at + c] - q[c])
            at += dof
        elif code == JOINT_LIMITS:
            n = 0
            for c in range(dof):
                if np.isfinite(params[at + c]) and np.isfinite(params[at + dof + c]):
                    n += 1
            zone = params[at + 2 * dof]
            for c in range(dof):
                lo = params[at + c]
                hi = params[at + dof + c]
                if n > 0 and np.isfinite(lo) and np.isfinite(hi) and hi > lo:
                    span = hi - lo
                    edge_lo = lo + zone * span
                    edge_hi = hi - zone * span
                    d = 0.0
                    if q[c] < edge_lo:
                        d = q[c] - edge_lo
                    elif q[c] > edge_hi:
                        d = q[c] - edge_hi
                    out[c] -= gain * d / (n * span * span)
            at += 2 * dof + 1
        elif code == MANIPULABILITY:
            w = manipulability_gradient_into(kind, z, o, p, Jt, coupling, rows, A, g, work)
            if w <= 0.0:
                ok = False
            for c in range(dof):
                out[c] += gain * g[c]
        elif code == CUSTOM:
            _custom_into(custom, q, gain, out, g)
    return ok


@kernel(fastmath={"contract"})
def objective_gradient(fixed, axis, kind, coupling, offset, q, rows, A, kinds, params, out):
    """:func:`objective_gradient_into` from the packed chain at ``q``, allocating its scratch.

    The entry point from Python (one sample; custom gradients are not included); returns
    ``(ok, w)`` with ``w`` the task's manipulability at ``q``.
    """
    nj, dof = coupling.shape
    work = workspace(nj, dof, rows.shape[0] + A.shape[0])
    theta = np.empty(nj)
    z = np.empty((nj, 3))
    o = np.empty((nj, 3))
    R = np.empty((3, 3))
    p = np.empty(3)
    Jt = np.empty((6, nj))
    _kc.joint_values(coupling, offset, q, theta)
    _kc.frames_into(fixed, axis, kind, theta, z, o, R, p)
    _kc.jacobian_theta_into(kind, z, o, p, Jt)
    ok = objective_gradient_into(kind, z, o, p, Jt, coupling, q, rows, A, kinds, params, None,
                                 out, work)
    w = manipulability_gradient_into(kind, z, o, p, Jt, coupling, rows, A, work[6], work)
    return ok, w
