"""Forward kinematics, geometric Jacobian and the exact drift ``Jdot(q, qd) qd`` of a serial chain.

A chain of ``nj`` joints is packed as

* ``fixed`` (nj + 1, 4, 4): ``fixed[0]`` = base · origin of joint 0, ``fixed[i]`` the fixed
  transform from the moving frame of joint i−1 to the frame of joint i, ``fixed[nj]`` the tool
  transform;
* ``axis`` (nj, 3): unit joint axis in the joint frame;
* ``kind`` (nj,): 0 revolute (rad), 1 prismatic (m);
* ``coupling`` (nj, dof) and ``offset`` (nj,): joint variables ``theta = C q + theta0`` of the
  actuated coordinates ``q``.

The tool pose is ``fixed[0] M_0 fixed[1] M_1 ... M_{nj-1} fixed[nj]`` with ``M_i`` the joint motion.
"""

from __future__ import annotations

import numpy as np
from numba import njit

REVOLUTE = 0
PRISMATIC = 1


@njit(cache=True)
def joint_values(coupling, offset, q, theta):
    """Write ``theta = C q + theta0`` into ``theta`` (nj,)."""
    nj, dof = coupling.shape
    for i in range(nj):
        s = offset[i]
        for j in range(dof):
            s += coupling[i, j] * q[j]
        theta[i] = s


@njit(cache=True)
def joint_rates(coupling, qd, thetad):
    """Write ``thetad = C qd`` into ``thetad`` (nj,)."""
    nj, dof = coupling.shape
    for i in range(nj):
        s = 0.0
        for j in range(dof):
            s += coupling[i, j] * qd[j]
        thetad[i] = s


@njit(cache=True, inline="always")
def _compose_fixed(R, p, fixed, i):
    # (R, p) <- (R, p) · fixed[i] (homogeneous 4x4); indexing instead of slicing avoids
    # creating (reference-counted) array views in the hot loop
    r00 = R[0, 0] * fixed[i, 0, 0] + R[0, 1] * fixed[i, 1, 0] + R[0, 2] * fixed[i, 2, 0]
    r01 = R[0, 0] * fixed[i, 0, 1] + R[0, 1] * fixed[i, 1, 1] + R[0, 2] * fixed[i, 2, 1]
    r02 = R[0, 0] * fixed[i, 0, 2] + R[0, 1] * fixed[i, 1, 2] + R[0, 2] * fixed[i, 2, 2]
    r10 = R[1, 0] * fixed[i, 0, 0] + R[1, 1] * fixed[i, 1, 0] + R[1, 2] * fixed[i, 2, 0]
    r11 = R[1, 0] * fixed[i, 0, 1] + R[1, 1] * fixed[i, 1, 1] + R[1, 2] * fixed[i, 2, 1]
    r12 = R[1, 0] * fixed[i, 0, 2] + R[1, 1] * fixed[i, 1, 2] + R[1, 2] * fixed[i, 2, 2]
    r20 = R[2, 0] * fixed[i, 0, 0] + R[2, 1] * fixed[i, 1, 0] + R[2, 2] * fixed[i, 2, 0]
    r21 = R[2, 0] * fixed[i, 0, 1] + R[2, 1] * fixed[i, 1, 1] + R[2, 2] * fixed[i, 2, 1]
    r22 = R[2, 0] * fixed[i, 0, 2] + R[2, 1] * fixed[i, 1, 2] + R[2, 2] * fixed[i, 2, 2]
    p0 = p[0] + R[0, 0] * fixed[i, 0, 3] + R[0, 1] * fixed[i, 1, 3] + R[0, 2] * fixed[i, 2, 3]
    p1 = p[1] + R[1, 0] * fixed[i, 0, 3] + R[1, 1] * fixed[i, 1, 3] + R[1, 2] * fixed[i, 2, 3]
    p2 = p[2] + R[2, 0] * fixed[i, 0, 3] + R[2, 1] * fixed[i, 1, 3] + R[2, 2] * fixed[i, 2, 3]
    R[0, 0] = r00
    R[0, 1] = r01
    R[0, 2] = r02
    R[1, 0] = r10
    R[1, 1] = r11
    R[1, 2] = r12
    R[2, 0] = r20
    R[2, 1] = r21
    R[2, 2] = r22
    p[0] = p0
    p[1] = p1
    p[2] = p2


@njit(cache=True, inline="always")
def _compose_motion(R, p, axis, i, kind, value):
    # (R, p) <- (R, p) · M where M rotates by `value` about unit axis `a` (revolute) or
    # translates by `value` along it (prismatic).
    if kind == PRISMATIC:
        for r in range(3):
            p[r] += value * (R[r, 0] * axis[i, 0] + R[r, 1] * axis[i, 1] + R[r, 2] * axis[i, 2])
        return
    c = np.cos(value)
    s = np.sin(value)
    v = 1.0 - c
    x = axis[i, 0]
    y = axis[i, 1]
    z = axis[i, 2]
    m00 = c + x * x * v
    m01 = x * y * v - z * s
    m02 = x * z * v + y * s
    m10 = y * x * v + z * s
    m11 = c + y * y * v
    m12 = y * z * v - x * s
    m20 = z * x * v - y * s
    m21 = z * y * v + x * s
    m22 = c + z * z * v
    for r in range(3):
        b0 = R[r, 0]
        b1 = R[r, 1]
        b2 = R[r, 2]
        R[r, 0] = b0 * m00 + b1 * m10 + b2 * m20
        R[r, 1] = b0 * m01 + b1 * m11 + b2 * m21
        R[r, 2] = b0 * m02 + b1 * m12 + b2 * m22


@njit(cache=True)
def frames_into(fixed, axis, kind, theta, z, o, R, p):
    """Joint axes and origins in the base frame, and the tool pose.

    Parameters
    ----------
    fixed, axis, kind : packed chain (see module docstring).
    theta : (nj,) joint variables.
    z, o : (nj, 3) outputs: world joint axis and joint frame origin (m).
    R, p : (3, 3), (3,) outputs: tool rotation and position (m).
    """
    nj = axis.shape[0]
    for r in range(3):
        for c in range(3):
            R[r, c] = fixed[0, r, c]
        p[r] = fixed[0, r, 3]
    for i in range(nj):
        for r in range(3):
            o[i, r] = p[r]
            z[i, r] = R[r, 0] * axis[i, 0] + R[r, 1] * axis[i, 1] + R[r, 2] * axis[i, 2]
        _compose_motion(R, p, axis, i, kind[i], theta[i])
        _compose_fixed(R, p, fixed, i + 1)


@njit(cache=True)
def joint_frames(fixed, axis, kind, theta):
    """Pose of every joint frame (before its motion) and of the tool, shape (nj + 1, 4, 4)."""
    nj = axis.shape[0]
    out = np.zeros((nj + 1, 4, 4))
    R = np.empty((3, 3))
    p = np.empty(3)
    for r in range(3):
        for c in range(3):
            R[r, c] = fixed[0, r, c]
        p[r] = fixed[0, r, 3]
    for i in range(nj + 1):
        for r in range(3):
            for c in range(3):
                out[i, r, c] = R[r, c]
            out[i, r, 3] = p[r]
        out[i, 3, 3] = 1.0
        if i < nj:
            _compose_motion(R, p, axis, i, kind[i], theta[i])
            _compose_fixed(R, p, fixed, i + 1)
    return out


@njit(cache=True)
def jacobian_theta_into(kind, z, o, p, Jt):
    """Geometric Jacobian w.r.t. the joint variables, (6, nj), linear rows first, at point ``p``."""
    nj = kind.shape[0]
    for i in range(nj):
        if kind[i] == PRISMATIC:
            for r in range(3):
                Jt[r, i] = z[i, r]
                Jt[3 + r, i] = 0.0
        else:
            dx = p[0] - o[i, 0]
            dy = p[1] - o[i, 1]
            dz = p[2] - o[i, 2]
            Jt[0, i] = z[i, 1] * dz - z[i, 2] * dy
            Jt[1, i] = z[i, 2] * dx - z[i, 0] * dz
            Jt[2, i] = z[i, 0] * dy - z[i, 1] * dx
            for r in range(3):
                Jt[3 + r, i] = z[i, r]


@njit(cache=True)
def apply_coupling_into(Jt, coupling, J):
    """``J = Jt C`` for (6, nj) ``Jt`` and (nj, dof) ``C``."""
    nj, dof = coupling.shape
    for r in range(6):
        for j in range(dof):
            s = 0.0
            for i in range(nj):
                s += Jt[r, i] * coupling[i, j]
            J[r, j] = s


@njit(cache=True)
def drift_theta_into(kind, z, o, p, thetad, Jdt, drift):
    """Time derivative of the joint-variable Jacobian and the drift ``Jdot thetad``.

    Exact (a velocity recursion, no differencing): the world axis of joint i turns with the angular
    velocity ``w_i`` of the links before it, ``zdot_i = w_i x z_i``, and the joint origin moves with
    ``v_i``; each column's derivative follows from those.

    Parameters
    ----------
    kind : (nj,) joint kinds.
    z, o : (nj, 3) world joint axes and origins (from :func:`frames_into`).
    p : (3,) the Jacobian's reference point (tool).
    thetad : (nj,) joint variable rates.
    Jdt : (6, nj) output, ``dJ_theta/dt``.
    drift : (6,) output, ``Jdot_theta thetad``.
    """
    nj = kind.shape[0]
    # Pass 1: angular velocity of each joint frame and the velocity of its origin.
    wx = 0.0
    wy = 0.0
    wz = 0.0
    vx = 0.0
    vy = 0.0
    vz = 0.0
    wv = np.empty((nj, 6))
    for i in range(nj):
        if i > 0:
            dx = o[i, 0] - o[i - 1, 0]
            dy = o[i, 1] - o[i - 1, 1]
            dz = o[i, 2] - o[i - 1, 2]
            vx += wy * dz - wz * dy
            vy += wz * dx - wx * dz
            vz += wx * dy - wy * dx
        wv[i, 0] = wx
        wv[i, 1] = wy
        wv[i, 2] = wz
        wv[i, 3] = vx
        wv[i, 4] = vy
        wv[i, 5] = vz
        td = thetad[i]
        if kind[i] == PRISMATIC:
            vx += z[i, 0] * td
            vy += z[i, 1] * td
            vz += z[i, 2] * td
        else:
            wx += z[i, 0] * td
            wy += z[i, 1] * td
            wz += z[i, 2] * td
    # Velocity of the tool point.
    if nj > 0:
        dx = p[0] - o[nj - 1, 0]
        dy = p[1] - o[nj - 1, 1]
        dz = p[2] - o[nj - 1, 2]
        vx += wy * dz - wz * dy
        vy += wz * dx - wx * dz
        vz += wx * dy - wy * dx
    for r in range(6):
        drift[r] = 0.0
    for i in range(nj):
        w0 = wv[i, 0]
        w1 = wv[i, 1]
        w2 = wv[i, 2]
        zd0 = w1 * z[i, 2] - w2 * z[i, 1]
        zd1 = w2 * z[i, 0] - w0 * z[i, 2]
        zd2 = w0 * z[i, 1] - w1 * z[i, 0]
        if kind[i] == PRISMATIC:
            Jdt[0, i] = zd0
            Jdt[1, i] = zd1
            Jdt[2, i] = zd2
            Jdt[3, i] = 0.0
            Jdt[4, i] = 0.0
            Jdt[5, i] = 0.0
        else:
            rx = p[0] - o[i, 0]
            ry = p[1] - o[i, 1]
            rz = p[2] - o[i, 2]
            ux = vx - wv[i, 3]
            uy = vy - wv[i, 4]
            uz = vz - wv[i, 5]
            Jdt[0, i] = zd1 * rz - zd2 * ry + z[i, 1] * uz - z[i, 2] * uy
            Jdt[1, i] = zd2 * rx - zd0 * rz + z[i, 2] * ux - z[i, 0] * uz
            Jdt[2, i] = zd0 * ry - zd1 * rx + z[i, 0] * uy - z[i, 1] * ux
            Jdt[3, i] = zd0
            Jdt[4, i] = zd1
            Jdt[5, i] = zd2
        for r in range(6):
            drift[r] += Jdt[r, i] * thetad[i]



@njit(cache=True)
def evaluate_into(fixed, axis, kind, coupling, offset, q, qd, want_drift,
                  theta, thetad, z, o, R, p, Jt, J, Jdt, Jd, drift):
    """Everything a scheme needs at one sample, written into caller-owned buffers.

    Computes the tool pose ``R, p``, the geometric Jacobian ``J`` (6, dof) and, when
    ``want_drift``, ``Jd = dJ/dt`` (6, dof) and ``drift = Jdot qd`` (6,).
    """
    joint_values(coupling, offset, q, theta)
    frames_into(fixed, axis, kind, theta, z, o, R, p)
    jacobian_theta_into(kind, z, o, p, Jt)
    apply_coupling_into(Jt, coupling, J)
    if want_drift:
        joint_rates(coupling, qd, thetad)
        drift_theta_into(kind, z, o, p, thetad, Jdt, drift)
        apply_coupling_into(Jdt, coupling, Jd)


@njit(cache=True)
def fk_batch(fixed, axis, kind, coupling, offset, Q):
    """Tool poses for a batch of configurations: (N, dof) -> (N, 4, 4)."""
    N = Q.shape[0]
    nj = axis.shape[0]
    out = np.zeros((N, 4, 4))
    theta = np.empty(nj)
    z = np.empty((nj, 3))
    o = np.empty((nj, 3))
    R = np.empty((3, 3))
    p = np.empty(3)
    for k in range(N):
        joint_values(coupling, offset, Q[k], theta)
        frames_into(fixed, axis, kind, theta, z, o, R, p)
        for r in range(3):
            for c in range(3):
                out[k, r, c] = R[r, c]
            out[k, r, 3] = p[r]
        out[k, 3, 3] = 1.0
    return out


@njit(cache=True)
def jacobian_batch(fixed, axis, kind, coupling, offset, Q):
    """Geometric Jacobians at the tool for a batch: (N, dof) -> (N, 6, dof)."""
    N, dof = Q.shape
    nj = axis.shape[0]
    out = np.empty((N, 6, dof))
    theta = np.empty(nj)
    z = np.empty((nj, 3))
    o = np.empty((nj, 3))
    R = np.empty((3, 3))
    p = np.empty(3)
    Jt = np.empty((6, nj))
    for k in range(N):
        joint_values(coupling, offset, Q[k], theta)
        frames_into(fixed, axis, kind, theta, z, o, R, p)
        jacobian_theta_into(kind, z, o, p, Jt)
        apply_coupling_into(Jt, coupling, out[k])
    return out


@njit(cache=True)
def drift_batch(fixed, axis, kind, coupling, offset, Q, QD):
    """``Jdot(q, qd) qd`` (N, 6) and ``Jdot`` (N, 6, dof) for a batch of states."""
    N, dof = Q.shape
    nj = axis.shape[0]
    drifts = np.empty((N, 6))
    jdots = np.empty((N, 6, dof))
    theta = np.empty(nj)
    thetad = np.empty(nj)
    z = np.empty((nj, 3))
    o = np.empty((nj, 3))
    R = np.empty((3, 3))
    p = np.empty(3)
    Jdt = np.empty((6, nj))
    for k in range(N):
        joint_values(coupling, offset, Q[k], theta)
        joint_rates(coupling, QD[k], thetad)
        frames_into(fixed, axis, kind, theta, z, o, R, p)
        drift_theta_into(kind, z, o, p, thetad, Jdt, drifts[k])
        apply_coupling_into(Jdt, coupling, jdots[k])
    return drifts, jdots
