"""Task maps: tool pose, geometric Jacobian and drift to task value, error, Jacobian and drift.

A task is packed as

* ``pos_rows`` (k,): which tool position components are task coordinates (e.g. ``[0, 1, 2]``);
* ``orient``: 0 none, 1 rotation matrix (error = ``log(R_d R^T)``, velocity = angular velocity),
  2 Euler angles through the analytical Jacobian;
* ``iseq`` (3,), ``rev``: the Euler sequence as intrinsic axes (0=x, 1=y, 2=z) and whether the
  user's angles are in reversed order (an extrinsic sequence ``abc`` is intrinsic ``CBA``);
  ``iseq`` is None for a task without Euler rows, so that those are not compiled for it;
* ``A`` (r, dof), ``b`` (r,): task coordinates affine in the joint coordinates, ``x = A q + b``
  (charts such as the IRb-6's ``(p, −q2, π − q5, π − q6)``).

Task coordinates are ordered position rows, orientation (3), affine rows. The reference value row
uses the same order but holds the 9 entries of ``R_d`` (row-major) for ``orient == 1``.
"""

from __future__ import annotations

import numpy as np

from trajik._kernels.borrow import borrowed
from trajik._kernels.internal import internal
from trajik._kernels.jit import kernel
from trajik._kernels.linalg import lu_factor, lu_solve

NONE = 0
MATRIX = 1
EULER = 2


@internal(fastmath={"contract"})
def _quat_scaled(r00, r01, r02, r10, r11, r12, r20, r21, r22):
    # Shepperd's method without its square root and divisions: each branch's quaternion times
    # 4 times its largest component (the branch's s = 2 sqrt(...)), a positive multiple of the
    # unit quaternion (w, x, y, z), w >= 0. Stable as Shepperd's (the same branches).
    tr = r00 + r11 + r22
    if tr > 0.0:
        w = 1.0 + tr
        x = r21 - r12
        y = r02 - r20
        z = r10 - r01
    elif r00 > r11 and r00 > r22:
        w = r21 - r12
        x = 1.0 + r00 - r11 - r22
        y = r01 + r10
        z = r02 + r20
    elif r11 > r22:
        w = r02 - r20
        x = r01 + r10
        y = 1.0 + r11 - r00 - r22
        z = r12 + r21
    else:
        w = r10 - r01
        x = r02 + r20
        y = r12 + r21
        z = 1.0 + r22 - r00 - r11
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    return w, x, y, z


@internal(fastmath={"contract"})
def quat_from_entries(r00, r01, r02, r10, r11, r12, r20, r21, r22):
    """Unit quaternion ``(w, x, y, z)`` of the rotation matrix with these entries, ``w >= 0``.

    Shepperd's method, on scalars so that the integration loop needs no array for it.
    """
    w, x, y, z = _quat_scaled(r00, r01, r02, r10, r11, r12, r20, r21, r22)
    n = np.sqrt(w * w + x * x + y * y + z * z)
    return w / n, x / n, y / n, z / n


@internal(fastmath={"contract"})
def quat_from_matrix(R):
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (Shepperd's method), ``w >= 0``."""
    return quat_from_entries(R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2],
                             R[2, 0], R[2, 1], R[2, 2])


@internal(fastmath={"contract"})
def rotation_log_entries(r00, r01, r02, r10, r11, r12, r20, r21, r22):
    """Rotation vector (axis · angle, rad) of the rotation with these entries, robust near 0, pi.

    From a positive multiple of the quaternion (the angle and axis do not depend on its
    scale): no normalisation, whose square roots and divisions would sit on the integration
    loop's critical path.
    """
    w, x, y, z = _quat_scaled(r00, r01, r02, r10, r11, r12, r20, r21, r22)
    ss = x * x + y * y + z * z
    if ss < 1e-24 * (w * w + ss):
        # sin(angle/2) < 1e-12: angle/sin(angle/2) -> 2, on the unit quaternion
        f = 2.0 / np.sqrt(w * w + ss)
    else:
        s = np.sqrt(ss)
        f = 2.0 * np.arctan2(s, w) * (1.0 / s)  # the reciprocal does not wait for arctan2
    return f * x, f * y, f * z


@internal(fastmath={"contract"})
def rotation_log(R, out):
    """Rotation vector (axis · angle, rad) of ``R`` into ``out`` (3,), robust near 0 and pi."""
    out[0], out[1], out[2] = rotation_log_entries(R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1],
                                                  R[1, 2], R[2, 0], R[2, 1], R[2, 2])


@internal(fastmath={"contract"})
def wrap_angle(a):
    """``a`` wrapped to ``(-pi, pi]``."""
    return a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi)) if (a <= -np.pi or a > np.pi) \
        else a


@internal(fastmath={"contract"})
def _component(i, x, y, z):
    # the i-th of (x, y, z)
    return x if i == 0 else (y if i == 1 else z)


@internal(fastmath={"contract"})
def euler_intrinsic(R, iseq, ang):
    """Intrinsic Euler angles of ``R`` for axes ``iseq`` into ``ang`` (3,).

    Bernardes & Viollet (2022), *Quaternion to Euler angles conversion: a direct, general and
    computationally efficient method*, formulated for extrinsic sequences: the intrinsic ``ABC``
    is the extrinsic ``cba`` with the angles reversed. In gimbal lock the third angle is set to 0.
    """
    qw, qx, qy, qz = quat_from_matrix(R)
    i = iseq[2]
    j = iseq[1]
    k = iseq[0]
    symmetric = i == k
    if symmetric:
        k = 3 - i - j
    sign = (i - j) * (j - k) * (k - i) // 2
    qi = _component(i, qx, qy, qz)
    qj = _component(j, qx, qy, qz)
    qk = _component(k, qx, qy, qz)
    if symmetric:
        a = qw
        b = qi
        c = qj
        d = qk * sign
    else:
        a = qw - qj
        b = qi + qk * sign
        c = qj + qw
        d = qk * sign - qi
    e1 = 2.0 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    half_sum = np.arctan2(b, a)
    half_diff = np.arctan2(d, c)
    if abs(e1) <= 1e-7:
        e0 = 2.0 * half_sum
        e2 = 0.0
    elif abs(e1 - np.pi) <= 1e-7:
        e0 = 2.0 * half_diff
        e2 = 0.0
    else:
        e0 = half_sum - half_diff
        e2 = half_sum + half_diff
    if not symmetric:
        e2 *= sign
        e1 -= np.pi / 2.0
    # extrinsic (e0, e1, e2) about (i, j, k) = intrinsic (e2, e1, e0) about iseq
    ang[0] = wrap_angle(e2)
    ang[1] = wrap_angle(e1)
    ang[2] = wrap_angle(e0)


@internal(fastmath={"contract"})
def _axis_rotate(axis, angle, v0, v1, v2):
    # R_axis(angle) v
    c = np.cos(angle)
    s = np.sin(angle)
    if axis == 0:
        return v0, c * v1 - s * v2, s * v1 + c * v2
    if axis == 1:
        return c * v0 + s * v2, v1, -s * v0 + c * v2
    return c * v0 - s * v1, s * v0 + c * v1, v2


@internal(fastmath={"contract"})
def euler_rate_matrix(iseq, ang, T):
    """``T`` (3, 3) with ``omega_world = T(ang) ang_dot`` for intrinsic angles ``ang``."""
    # column 1: e_A
    for r in range(3):
        T[r, 0] = 1.0 if r == iseq[0] else 0.0
    # column 2: R_A(a1) e_B
    b = iseq[1]
    T[0, 1], T[1, 1], T[2, 1] = _axis_rotate(iseq[0], ang[0], 1.0 if b == 0 else 0.0,
                                             1.0 if b == 1 else 0.0, 1.0 if b == 2 else 0.0)
    # column 3: R_A(a1) R_B(a2) e_C
    c = iseq[2]
    t0, t1, t2 = _axis_rotate(b, ang[1], 1.0 if c == 0 else 0.0, 1.0 if c == 1 else 0.0,
                              1.0 if c == 2 else 0.0)
    T[0, 2], T[1, 2], T[2, 2] = _axis_rotate(iseq[0], ang[0], t0, t1, t2)


@internal(fastmath={"contract"})
def euler_rate_drift(iseq, T, angd, out):
    """``Tdot(ang, ang_dot) ang_dot`` (3,) for intrinsic angles, ``T`` from euler_rate_matrix."""
    # dc2 = (e_A a1') x c2 ; dc3 = (e_A a1' + c2 a2') x c3
    w0 = T[0, 0] * angd[0]
    w1 = T[1, 0] * angd[0]
    w2 = T[2, 0] * angd[0]
    d20 = w1 * T[2, 1] - w2 * T[1, 1]
    d21 = w2 * T[0, 1] - w0 * T[2, 1]
    d22 = w0 * T[1, 1] - w1 * T[0, 1]
    u0 = w0 + T[0, 1] * angd[1]
    u1 = w1 + T[1, 1] * angd[1]
    u2 = w2 + T[2, 1] * angd[1]
    d30 = u1 * T[2, 2] - u2 * T[1, 2]
    d31 = u2 * T[0, 2] - u0 * T[2, 2]
    d32 = u0 * T[1, 2] - u1 * T[0, 2]
    out[0] = d20 * angd[1] + d30 * angd[2]
    out[1] = d21 * angd[1] + d31 * angd[2]
    out[2] = d22 * angd[1] + d32 * angd[2]


@kernel(fastmath={"contract"}, forceinline=True)
def task_dims(pos_rows, orient, A):
    """Task dimension m and reference value width nx."""
    r = A.shape[0]
    k = pos_rows.shape[0]
    if orient == NONE:
        return k + r, k + r
    if orient == MATRIX:
        return k + 3 + r, k + 9 + r
    return k + 3 + r, k + 3 + r


TASK_SCRATCH = (10, 3)  # shape of task_eval_into's float scratch (the Euler branch uses it)


@internal(fastmath={"contract"})
def task_eval(pos_rows, orient, iseq, rev, A, b, R, p, J, drift, q, qd, xref, want_drift,
              x, e, Jt, dr):
    """Task value ``x`` (nx,), error ``e = x_d - x`` (m,), Jacobian ``Jt`` (m, dof), drift (m,).

    Returns ``|det T|`` of the Euler rate matrix (1 when the task has no Euler angles): zero at
    the representation singularity (gimbal lock). Allocates its scratch; the integration loop
    calls :func:`task_eval_into` with its own.
    """
    return task_eval_into(pos_rows, orient, iseq, rev, A, b, R, p, J, drift, q, qd, xref,
                          want_drift, x, e, Jt, dr, np.empty(TASK_SCRATCH),
                          np.empty(3, dtype=np.int64))


@internal(fastmath={"contract"}, forceinline=False)
def _euler_rows(iseq, rev, R, J, drift, qd, xref, want_drift, k, x, e, Jt, dr, tw, tpiv):
    """The Euler-angle rows ``k .. k + 2`` of :func:`task_eval_into`; returns ``|det T|``.

    (A call, kept out of the position and pose tasks' inlined path.)
    """
    dof = J.shape[1]
    T = tw[0:3]
    LU = tw[3:6]
    col = tw[6]
    w = tw[7]
    ang = tw[8]
    tdd = tw[9]
    euler_intrinsic(R, iseq, ang)
    euler_rate_matrix(iseq, ang, T)
    for r in range(3):
        for c in range(3):
            LU[r, c] = T[r, c]
    n3 = tpiv.shape[0]  # 3, at run time: a literal 3 would compile lu_* once more
    detT = abs(lu_factor(LU, n3, tpiv))
    # Jt_A = T^-1 J_w, row i of the user's order is intrinsic row (2 - i) when reversed
    for j in range(dof):
        for a in range(3):
            col[a] = J[3 + a, j]
        if detT > 0.0:
            lu_solve(LU, n3, tpiv, col)
        for a in range(3):
            ua = 2 - a if rev else a
            Jt[k + ua, j] = col[a]
    for a in range(3):
        ua = 2 - a if rev else a
        x[k + ua] = ang[a]
    for a in range(3):
        e[k + a] = wrap_angle(xref[k + a] - x[k + a])
    if want_drift:
        # angle rates phi_dot = T^-1 w; drift_A = T^-1 (drift_w - Tdot phi_dot)
        for a in range(3):
            s = 0.0
            for j in range(dof):
                s += J[3 + a, j] * qd[j]
            w[a] = s
        if detT > 0.0:
            lu_solve(LU, n3, tpiv, w)
        euler_rate_drift(iseq, T, w, tdd)
        for a in range(3):
            col[a] = drift[3 + a] - tdd[a]
        if detT > 0.0:
            lu_solve(LU, n3, tpiv, col)
        for a in range(3):
            ua = 2 - a if rev else a
            dr[k + ua] = col[a]
    return detT


@internal(fastmath={"contract"}, forceinline=True)
def task_eval_into(pos_rows, orient, iseq, rev, A, b, R, p, J, drift, q, qd, xref, want_drift,
                   x, e, Jt, dr, tw, tpiv):
    """:func:`task_eval` with caller-owned scratch: allocation-free.

    ``tw`` has the shape :data:`TASK_SCRATCH`, ``tpiv`` is (3,) int64; both serve the
    Euler-angle rows only.
    """
    dof = J.shape[1]
    k = pos_rows.shape[0]
    for a in range(k):
        row = pos_rows[a]
        x[a] = p[row]
        e[a] = xref[a] - p[row]
        for j in range(dof):
            Jt[a, j] = J[row, j]
        if want_drift:
            dr[a] = drift[row]
    detT = 1.0
    m_off = k
    x_off = k
    if orient == MATRIX:
        for r in range(3):
            for c in range(3):
                x[k + 3 * r + c] = R[r, c]
        # R_e = R_d R^T, R_d row-major in xref
        d = k
        e[k], e[k + 1], e[k + 2] = rotation_log_entries(
            xref[d] * R[0, 0] + xref[d + 1] * R[0, 1] + xref[d + 2] * R[0, 2],
            xref[d] * R[1, 0] + xref[d + 1] * R[1, 1] + xref[d + 2] * R[1, 2],
            xref[d] * R[2, 0] + xref[d + 1] * R[2, 1] + xref[d + 2] * R[2, 2],
            xref[d + 3] * R[0, 0] + xref[d + 4] * R[0, 1] + xref[d + 5] * R[0, 2],
            xref[d + 3] * R[1, 0] + xref[d + 4] * R[1, 1] + xref[d + 5] * R[1, 2],
            xref[d + 3] * R[2, 0] + xref[d + 4] * R[2, 1] + xref[d + 5] * R[2, 2],
            xref[d + 6] * R[0, 0] + xref[d + 7] * R[0, 1] + xref[d + 8] * R[0, 2],
            xref[d + 6] * R[1, 0] + xref[d + 7] * R[1, 1] + xref[d + 8] * R[1, 2],
            xref[d + 6] * R[2, 0] + xref[d + 7] * R[2, 1] + xref[d + 8] * R[2, 2])
        for a in range(3):
            for j in range(dof):
                Jt[k + a, j] = J[3 + a, j]
            if want_drift:
                dr[k + a] = drift[3 + a]
        m_off = k + 3
        x_off = k + 9
    elif iseq is not None:  # (orient == EULER; a test of the argument compiles it only then)
        detT = _euler_rows(iseq, rev, R, J, drift, qd, xref, want_drift, k, x, e, Jt, dr, tw,
                           tpiv)
        m_off = k + 3
        x_off = k + 3
    r_aff = A.shape[0]
    for a in range(r_aff):
        s = b[a]
        for j in range(dof):
            s += A[a, j] * q[j]
            Jt[m_off + a, j] = A[a, j]
        x[x_off + a] = s
        e[m_off + a] = xref[x_off + a] - s
        if want_drift:
            dr[m_off + a] = 0.0
    return detT


@kernel(fastmath={"contract"})
def euler_batch(R, iseq, rev):
    """Euler angles (N, 3) of rotations (N, 3, 3) in the user's angle order."""
    R, iseq = borrowed(R), borrowed(iseq)
    N = R.shape[0]
    out = np.empty((N, 3))
    ang = np.empty(3)
    for n in range(N):
        euler_intrinsic(R[n], iseq, ang)
        for a in range(3):
            out[n, 2 - a if rev else a] = ang[a]
    return out


@kernel(fastmath={"contract"})
def euler_rates_batch(iseq, rev, ang_user, w, wd):
    """Angle rates and accelerations (N, 3) from world angular velocity and acceleration.

    ``ang_dot = T^-1 w`` and ``ang_ddot = T^-1 (wd - Tdot ang_dot)``; NaN at gimbal lock.
    """
    iseq, ang_user, w, wd = borrowed(iseq), borrowed(ang_user), borrowed(w), borrowed(wd)
    N = ang_user.shape[0]
    rate = np.empty((N, 3))
    acc = np.empty((N, 3))
    ang = np.empty(3)
    T = np.empty((3, 3))
    LU = np.empty((3, 3))
    piv = np.empty(3, dtype=np.int64)
    n3 = piv.shape[0]
    v = np.empty(3)
    tdd = np.empty(3)
    for n in range(N):
        for a in range(3):
            ang[a] = ang_user[n, 2 - a if rev else a]
        euler_rate_matrix(iseq, ang, T)
        LU[:, :] = T
        if lu_factor(LU, n3, piv) == 0.0:
            rate[n, :] = np.nan
            acc[n, :] = np.nan
            continue
        for a in range(3):
            v[a] = w[n, a]
        lu_solve(LU, n3, piv, v)
        euler_rate_drift(iseq, T, v, tdd)
        for a in range(3):
            rate[n, 2 - a if rev else a] = v[a]
            tdd[a] = wd[n, a] - tdd[a]
        lu_solve(LU, n3, piv, tdd)
        for a in range(3):
            acc[n, 2 - a if rev else a] = tdd[a]
    return rate, acc
