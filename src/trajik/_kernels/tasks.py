"""Task maps: tool pose, geometric Jacobian and drift to task value, error, Jacobian and drift.

A task is packed as

* ``pos_rows`` (k,): which tool position components are task coordinates (e.g. ``[0, 1, 2]``);
* ``orient``: 0 none, 1 rotation matrix (error = ``log(R_d R^T)``, velocity = angular velocity),
  2 Euler angles through the analytical Jacobian;
* ``iseq`` (3,), ``rev``: the Euler sequence as intrinsic axes (0=x, 1=y, 2=z) and whether the
  user's angles are in reversed order (an extrinsic sequence ``abc`` is intrinsic ``CBA``);
* ``A`` (r, dof), ``b`` (r,): task coordinates affine in the joint coordinates, ``x = A q + b``
  (charts such as the IRb-6's ``(p, −q2, π − q5, π − q6)``).

Task coordinates are ordered position rows, orientation (3), affine rows. The reference value row
uses the same order but holds the 9 entries of ``R_d`` (row-major) for ``orient == 1``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from trajik._kernels.linalg import lu_factor, lu_solve

NONE = 0
MATRIX = 1
EULER = 2


@njit(cache=True)
def quat_from_matrix(R):
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (Shepperd's method), ``w >= 0``."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = np.sqrt(tr + 1.0) * 2.0
        w = 0.25 * s
        x = (R[2, 1] - R[1, 2]) / s
        y = (R[0, 2] - R[2, 0]) / s
        z = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2.0
        w = (R[2, 1] - R[1, 2]) / s
        x = 0.25 * s
        y = (R[0, 1] + R[1, 0]) / s
        z = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2.0
        w = (R[0, 2] - R[2, 0]) / s
        x = (R[0, 1] + R[1, 0]) / s
        y = 0.25 * s
        z = (R[1, 2] + R[2, 1]) / s
    else:
        s = np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2.0
        w = (R[1, 0] - R[0, 1]) / s
        x = (R[0, 2] + R[2, 0]) / s
        y = (R[1, 2] + R[2, 1]) / s
        z = 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = np.sqrt(w * w + x * x + y * y + z * z)
    return w / n, x / n, y / n, z / n


@njit(cache=True)
def rotation_log(R, out):
    """Rotation vector (axis · angle, rad) of ``R`` into ``out`` (3,), robust near 0 and pi."""
    w, x, y, z = quat_from_matrix(R)
    s = np.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        f = 2.0  # angle/sin(angle/2) -> 2 as angle -> 0
    else:
        f = 2.0 * np.arctan2(s, w) / s
    out[0] = f * x
    out[1] = f * y
    out[2] = f * z


@njit(cache=True)
def wrap_angle(a):
    """``a`` wrapped to ``(-pi, pi]``."""
    return a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi)) if (a <= -np.pi or a > np.pi) \
        else a


@njit(cache=True)
def euler_intrinsic(R, iseq, ang):
    """Intrinsic Euler angles of ``R`` for axes ``iseq`` into ``ang`` (3,).

    Bernardes & Viollet (2022), *Quaternion to Euler angles conversion: a direct, general and
    computationally efficient method*, formulated for extrinsic sequences: the intrinsic ``ABC``
    is the extrinsic ``cba`` with the angles reversed. In gimbal lock the third angle is set to 0.
    """
    qw, qx, qy, qz = quat_from_matrix(R)
    q = np.empty(3)
    q[0] = qx
    q[1] = qy
    q[2] = qz
    i = iseq[2]
    j = iseq[1]
    k = iseq[0]
    symmetric = i == k
    if symmetric:
        k = 3 - i - j
    sign = (i - j) * (j - k) * (k - i) // 2
    if symmetric:
        a = qw
        b = q[i]
        c = q[j]
        d = q[k] * sign
    else:
        a = qw - q[j]
        b = q[i] + q[k] * sign
        c = q[j] + qw
        d = q[k] * sign - q[i]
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


@njit(cache=True)
def _axis_rotate(axis, angle, v, out):
    # out = R_axis(angle) v
    c = np.cos(angle)
    s = np.sin(angle)
    if axis == 0:
        out[0] = v[0]
        out[1] = c * v[1] - s * v[2]
        out[2] = s * v[1] + c * v[2]
    elif axis == 1:
        out[0] = c * v[0] + s * v[2]
        out[1] = v[1]
        out[2] = -s * v[0] + c * v[2]
    else:
        out[0] = c * v[0] - s * v[1]
        out[1] = s * v[0] + c * v[1]
        out[2] = v[2]


@njit(cache=True)
def euler_rate_matrix(iseq, ang, T):
    """``T`` (3, 3) with ``omega_world = T(ang) ang_dot`` for intrinsic angles ``ang``."""
    e = np.zeros(3)
    tmp = np.empty(3)
    c2 = np.empty(3)
    c3 = np.empty(3)
    # column 1: e_A
    for r in range(3):
        T[r, 0] = 1.0 if r == iseq[0] else 0.0
    # column 2: R_A(a1) e_B
    e[:] = 0.0
    e[iseq[1]] = 1.0
    _axis_rotate(iseq[0], ang[0], e, c2)
    # column 3: R_A(a1) R_B(a2) e_C
    e[:] = 0.0
    e[iseq[2]] = 1.0
    _axis_rotate(iseq[1], ang[1], e, tmp)
    _axis_rotate(iseq[0], ang[0], tmp, c3)
    for r in range(3):
        T[r, 1] = c2[r]
        T[r, 2] = c3[r]


@njit(cache=True)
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


@njit(cache=True)
def task_dims(pos_rows, orient, A):
    """Task dimension m and reference value width nx."""
    r = A.shape[0]
    k = pos_rows.shape[0]
    if orient == NONE:
        return k + r, k + r
    if orient == MATRIX:
        return k + 3 + r, k + 9 + r
    return k + 3 + r, k + 3 + r


@njit(cache=True)
def task_eval(pos_rows, orient, iseq, rev, A, b, R, p, J, drift, q, qd, xref, want_drift,
              x, e, Jt, dr):
    """Task value ``x`` (nx,), error ``e = x_d - x`` (m,), Jacobian ``Jt`` (m, dof), drift (m,).

    Returns ``|det T|`` of the Euler rate matrix (1 when the task has no Euler angles): zero at
    the representation singularity (gimbal lock).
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
        Rd = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                Rd[r, c] = xref[k + 3 * r + c]
                x[k + 3 * r + c] = R[r, c]
        Re = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                Re[r, c] = Rd[r, 0] * R[c, 0] + Rd[r, 1] * R[c, 1] + Rd[r, 2] * R[c, 2]
        eo = np.empty(3)
        rotation_log(Re, eo)
        for a in range(3):
            e[k + a] = eo[a]
            for j in range(dof):
                Jt[k + a, j] = J[3 + a, j]
            if want_drift:
                dr[k + a] = drift[3 + a]
        m_off = k + 3
        x_off = k + 9
    elif orient == EULER:
        ang = np.empty(3)
        euler_intrinsic(R, iseq, ang)
        T = np.empty((3, 3))
        euler_rate_matrix(iseq, ang, T)
        LU = T.copy()
        piv = np.empty(3, dtype=np.int64)
        detT = abs(lu_factor(LU, 3, piv))
        col = np.empty(3)
        # Jt_A = T^-1 J_w, row i of the user's order is intrinsic row (2 - i) when reversed
        for j in range(dof):
            for a in range(3):
                col[a] = J[3 + a, j]
            if detT > 0.0:
                lu_solve(LU, 3, piv, col)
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
            w = np.zeros(3)
            for a in range(3):
                s = 0.0
                for j in range(dof):
                    s += J[3 + a, j] * qd[j]
                w[a] = s
            if detT > 0.0:
                lu_solve(LU, 3, piv, w)
            tdd = np.empty(3)
            euler_rate_drift(iseq, T, w, tdd)
            for a in range(3):
                col[a] = drift[3 + a] - tdd[a]
            if detT > 0.0:
                lu_solve(LU, 3, piv, col)
            for a in range(3):
                ua = 2 - a if rev else a
                dr[k + ua] = col[a]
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


@njit(cache=True)
def euler_batch(R, iseq, rev):
    """Euler angles (N, 3) of rotations (N, 3, 3) in the user's angle order."""
    N = R.shape[0]
    out = np.empty((N, 3))
    ang = np.empty(3)
    for n in range(N):
        euler_intrinsic(R[n], iseq, ang)
        for a in range(3):
            out[n, 2 - a if rev else a] = ang[a]
    return out


@njit(cache=True)
def euler_rates_batch(iseq, rev, ang_user, w, wd):
    """Angle rates and accelerations (N, 3) from world angular velocity and acceleration.

    ``ang_dot = T^-1 w`` and ``ang_ddot = T^-1 (wd - Tdot ang_dot)``; NaN at gimbal lock.
    """
    N = ang_user.shape[0]
    rate = np.empty((N, 3))
    acc = np.empty((N, 3))
    ang = np.empty(3)
    T = np.empty((3, 3))
    piv = np.empty(3, dtype=np.int64)
    v = np.empty(3)
    tdd = np.empty(3)
    for n in range(N):
        for a in range(3):
            ang[a] = ang_user[n, 2 - a if rev else a]
        euler_rate_matrix(iseq, ang, T)
        LU = T.copy()
        if lu_factor(LU, 3, piv) == 0.0:
            rate[n, :] = np.nan
            acc[n, :] = np.nan
            continue
        for a in range(3):
            v[a] = w[n, a]
        lu_solve(LU, 3, piv, v)
        euler_rate_drift(iseq, T, v, tdd)
        for a in range(3):
            rate[n, 2 - a if rev else a] = v[a]
            tdd[a] = wd[n, a] - tdd[a]
        lu_solve(LU, 3, piv, tdd)
        for a in range(3):
            acc[n, 2 - a if rev else a] = tdd[a]
    return rate, acc
