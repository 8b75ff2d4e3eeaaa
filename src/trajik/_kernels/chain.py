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

The ``*_into`` kernels write into caller-owned buffers and allocate nothing; the integration loop
inlines them (``forceinline``). The ``*_one`` and ``*_batch`` kernels are the entry points from
Python: they borrow their array arguments (:mod:`trajik._kernels.borrow`) so that the kernels they
call take them without reference counting. The single-sample ``*_one`` kernels take the chain as
one flat array (:func:`pack_flat`) plus ``kind``: Numba's dispatcher spends ~0.1 µs per array
argument, more than the kinematics of a 6-joint arm.
"""

from __future__ import annotations

import numpy as np

from trajik._kernels.borrow import borrowed
from trajik._kernels.internal import internal
from trajik._kernels.jit import kernel

REVOLUTE = 0
PRISMATIC = 1


@kernel(fastmath={"contract"})
def joint_values(coupling, offset, q, theta):
    """Write ``theta = C q + theta0`` into ``theta`` (nj,)."""
    nj, dof = coupling.shape
    for i in range(nj):
        s = offset[i]
        for j in range(dof):
            s += coupling[i, j] * q[j]
        theta[i] = s


@internal(fastmath={"contract"})
def joint_rates(coupling, qd, thetad):
    """Write ``thetad = C qd`` into ``thetad`` (nj,)."""
    nj, dof = coupling.shape
    for i in range(nj):
        s = 0.0
        for j in range(dof):
            s += coupling[i, j] * qd[j]
        thetad[i] = s


@kernel(fastmath={"contract"}, inline="always")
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


@kernel(fastmath={"contract"}, inline="always")
def _compose_motion(R, p, axis, i, kind, value):
    # (R, p) <- (R, p) · M where M rotates by `value` about unit axis `a` (revolute) or
    # translates by `value` along it (prismatic).
    if kind == PRISMATIC:
        for r in range(3):
            p[r] += value * (R[r, 0] * axis[i, 0] + R[r, 1] * axis[i, 1] + R[r, 2] * axis[i, 2])
        return
    s, c = sincos(value)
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


@internal(fastmath={"contract"})
def _row_times(b0, b1, b2, m00, m01, m02, m10, m11, m12, m20, m21, m22):
    # the row vector (b0, b1, b2) times the 3x3 matrix m
    return (b0 * m00 + b1 * m10 + b2 * m20, b0 * m01 + b1 * m11 + b2 * m21,
            b0 * m02 + b1 * m12 + b2 * m22)


# sincos: fdlibm's argument reduction (pi/2 in a 33-bit head and a 53-bit tail; exact for the
# multiples up to |x| < 1e5) and its kernels __kernel_sin, __kernel_cos (error < 1 ulp).
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_HEAD = 1.57079632673412561417e+00
_PIO2_TAIL = 6.07710050650619224932e-11
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@kernel(fastmath={"contract"}, forceinline=True)
def sincos(x):
    """``(sin x, cos x)``, within 1 ulp of libm's, without a call.

    Inlined polynomials instead of two libm calls: in the integration loop the calls cost about
    as much as the rest of the forward kinematics (a 6-joint arm: ~95 ns of ~185), and each one
    spills the registers of the frame recursion around it. Arguments beyond ``|x| < 1e5`` (and
    inf, NaN) go to libm.
    """
    if not abs(x) < 1e5:
        return np.sin(x), np.cos(x)
    if abs(x) < 7.450580596923828e-09:  # 2**-27: sin x rounds to x, cos x to 1 (and -0 stays)
        return x, 1.0
    n = np.round(x * _INV_PIO2)
    r = x - n * _PIO2_HEAD  # exact
    t = n * _PIO2_TAIL
    y0 = r - t  # the reduced argument y0 + y1, |y0| <= pi/4
    y1 = (r - y0) - t
    z = y0 * y0
    v = z * y0
    rs = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    sn = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * _S1)
    zz = z * z
    rc = z * (_C1 + z * (_C2 + z * _C3)) + zz * zz * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    cs = w + (((1.0 - w) - hz) + (z * rc - y0 * y1))
    quadrant = int(n) & 3
    if quadrant == 0:
        return sn, cs
    if quadrant == 1:
        return cs, -sn
    if quadrant == 2:
        return -sn, -cs
    return -cs, sn


@internal(fastmath={"contract"})
def _axis_angle(x, y, z, s, c):
    # rotation about the unit axis (x, y, z) by the angle of sine s and cosine c, row-major
    v = 1.0 - c
    return (c + x * x * v, x * y * v - z * s, x * z * v + y * s,
            y * x * v + z * s, c + y * y * v, y * z * v - x * s,
            z * x * v - y * s, z * y * v + x * s, c + z * z * v)


@kernel(fastmath={"contract"}, forceinline=True)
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
    # The sines and cosines first, parked in o (overwritten below, after they are read): each
    # depends on its joint variable only, and computed up front they overlap one another, while
    # inside the frame recursion each would wait behind the joints before it (the loop is one
    # chain of dependent operations from q to the next step's q: latency is its cost).
    for i in range(nj):
        o[i, 0], o[i, 1] = sincos(theta[i])
    # The running frame (R, p) lives in scalars: the same products as _compose_motion and
    # _compose_fixed, without a memory round trip per joint.
    r00, r01, r02, p0 = fixed[0, 0, 0], fixed[0, 0, 1], fixed[0, 0, 2], fixed[0, 0, 3]
    r10, r11, r12, p1 = fixed[0, 1, 0], fixed[0, 1, 1], fixed[0, 1, 2], fixed[0, 1, 3]
    r20, r21, r22, p2 = fixed[0, 2, 0], fixed[0, 2, 1], fixed[0, 2, 2], fixed[0, 2, 3]
    for i in range(nj):
        x, y, w = axis[i, 0], axis[i, 1], axis[i, 2]
        # An axis along z (DH chains; Chain.packed turns every joint frame so) is the frame's
        # third column, and its rotation turns the first two columns only: 12 products on the
        # recursion's critical path instead of 27 (and the axis-angle matrix).
        along_z = x == 0.0 and y == 0.0 and w == 1.0
        if along_z:
            z0, z1, z2 = r02, r12, r22
        else:
            z0 = r00 * x + r01 * y + r02 * w
            z1 = r10 * x + r11 * y + r12 * w
            z2 = r20 * x + r21 * y + r22 * w
        sn = o[i, 0]
        cs = o[i, 1]
        o[i, 0], o[i, 1], o[i, 2] = p0, p1, p2
        z[i, 0], z[i, 1], z[i, 2] = z0, z1, z2
        if kind[i] == PRISMATIC:
            value = theta[i]
            p0 += value * z0
            p1 += value * z1
            p2 += value * z2
        elif along_z:
            r00, r01 = cs * r00 + sn * r01, cs * r01 - sn * r00
            r10, r11 = cs * r10 + sn * r11, cs * r11 - sn * r10
            r20, r21 = cs * r20 + sn * r21, cs * r21 - sn * r20
        else:
            m00, m01, m02, m10, m11, m12, m20, m21, m22 = _axis_angle(x, y, w, sn, cs)
            r00, r01, r02 = _row_times(r00, r01, r02, m00, m01, m02, m10, m11, m12, m20, m21, m22)
            r10, r11, r12 = _row_times(r10, r11, r12, m00, m01, m02, m10, m11, m12, m20, m21, m22)
            r20, r21, r22 = _row_times(r20, r21, r22, m00, m01, m02, m10, m11, m12, m20, m21, m22)
        f = i + 1
        f00, f01, f02, f03 = fixed[f, 0, 0], fixed[f, 0, 1], fixed[f, 0, 2], fixed[f, 0, 3]
        f10, f11, f12, f13 = fixed[f, 1, 0], fixed[f, 1, 1], fixed[f, 1, 2], fixed[f, 1, 3]
        f20, f21, f22, f23 = fixed[f, 2, 0], fixed[f, 2, 1], fixed[f, 2, 2], fixed[f, 2, 3]
        p0 = p0 + r00 * f03 + r01 * f13 + r02 * f23
        p1 = p1 + r10 * f03 + r11 * f13 + r12 * f23
        p2 = p2 + r20 * f03 + r21 * f13 + r22 * f23
        r00, r01, r02 = _row_times(r00, r01, r02, f00, f01, f02, f10, f11, f12, f20, f21, f22)
        r10, r11, r12 = _row_times(r10, r11, r12, f00, f01, f02, f10, f11, f12, f20, f21, f22)
        r20, r21, r22 = _row_times(r20, r21, r22, f00, f01, f02, f10, f11, f12, f20, f21, f22)
    R[0, 0], R[0, 1], R[0, 2], p[0] = r00, r01, r02, p0
    R[1, 0], R[1, 1], R[1, 2], p[1] = r10, r11, r12, p1
    R[2, 0], R[2, 1], R[2, 2], p[2] = r20, r21, r22, p2


@kernel(fastmath={"contract"})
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


@kernel(fastmath={"contract"}, forceinline=True)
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


@internal(fastmath={"contract"})
def apply_coupling_into(Jt, coupling, J):
    """``J = Jt C`` for (6, nj) ``Jt`` and (nj, dof) ``C``."""
    nj, dof = coupling.shape
    for r in range(6):
        for j in range(dof):
            s = 0.0
            for i in range(nj):
                s += Jt[r, i] * coupling[i, j]
            J[r, j] = s


@kernel(fastmath={"contract"}, inline="always")
def _link_velocities(kind, z, o, p, thetad, wv):
    """Pass 1 of the drift: the link velocities into ``wv``; returns the tool point's velocity.

    ``wv[:3, i]`` is the angular velocity of joint i's frame, ``wv[3:, i]`` the velocity of its
    origin (both before the joint's own motion).
    """
    nj = kind.shape[0]
    wx = 0.0
    wy = 0.0
    wz = 0.0
    vx = 0.0
    vy = 0.0
    vz = 0.0
    for i in range(nj):
        if i > 0:
            dx = o[i, 0] - o[i - 1, 0]
            dy = o[i, 1] - o[i - 1, 1]
            dz = o[i, 2] - o[i - 1, 2]
            vx += wy * dz - wz * dy
            vy += wz * dx - wx * dz
            vz += wx * dy - wy * dx
        wv[0, i] = wx
        wv[1, i] = wy
        wv[2, i] = wz
        wv[3, i] = vx
        wv[4, i] = vy
        wv[5, i] = vz
        td = thetad[i]
        if kind[i] == PRISMATIC:
            vx += z[i, 0] * td
            vy += z[i, 1] * td
            vz += z[i, 2] * td
        else:
            wx += z[i, 0] * td
            wy += z[i, 1] * td
            wz += z[i, 2] * td
    if nj > 0:
        dx = p[0] - o[nj - 1, 0]
        dy = p[1] - o[nj - 1, 1]
        dz = p[2] - o[nj - 1, 2]
        vx += wy * dz - wz * dy
        vy += wz * dx - wx * dz
        vz += wx * dy - wy * dx
    return vx, vy, vz


@kernel(fastmath={"contract"}, inline="always")
def _column_rate(prismatic, z, o, p, wv, i, vx, vy, vz):
    """Pass 2 of the drift: the six entries of ``dJ_theta[:, i]/dt``.

    From the link velocities ``wv`` and the tool velocity ``(vx, vy, vz)`` of
    :func:`_link_velocities`.
    """
    w0 = wv[0, i]
    w1 = wv[1, i]
    w2 = wv[2, i]
    zd0 = w1 * z[i, 2] - w2 * z[i, 1]
    zd1 = w2 * z[i, 0] - w0 * z[i, 2]
    zd2 = w0 * z[i, 1] - w1 * z[i, 0]
    if prismatic:
        return zd0, zd1, zd2, 0.0, 0.0, 0.0
    rx = p[0] - o[i, 0]
    ry = p[1] - o[i, 1]
    rz = p[2] - o[i, 2]
    ux = vx - wv[3, i]
    uy = vy - wv[4, i]
    uz = vz - wv[5, i]
    return (zd1 * rz - zd2 * ry + z[i, 1] * uz - z[i, 2] * uy,
            zd2 * rx - zd0 * rz + z[i, 2] * ux - z[i, 0] * uz,
            zd0 * ry - zd1 * rx + z[i, 0] * uy - z[i, 1] * ux,
            zd0, zd1, zd2)


@internal(fastmath={"contract"})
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
    # Column i of Jdt holds (w_i, v_i) until pass 2 overwrites it with its derivative.
    vx, vy, vz = _link_velocities(kind, z, o, p, thetad, Jdt)
    for r in range(6):
        drift[r] = 0.0
    for i in range(kind.shape[0]):
        c = _column_rate(kind[i] == PRISMATIC, z, o, p, Jdt, i, vx, vy, vz)
        for r in range(6):
            Jdt[r, i] = c[r]
            drift[r] += c[r] * thetad[i]


@internal(fastmath={"contract"}, forceinline=True)
def drift_only_into(kind, z, o, p, thetad, wv, drift):
    """The drift ``Jdot_theta thetad`` (6,) alone, equal to :func:`drift_theta_into`'s.

    ``wv`` (6, nj) is scratch. Does not form ``Jdot``.
    """
    vx, vy, vz = _link_velocities(kind, z, o, p, thetad, wv)
    d0 = 0.0
    d1 = 0.0
    d2 = 0.0
    d3 = 0.0
    d4 = 0.0
    d5 = 0.0
    for i in range(kind.shape[0]):
        c0, c1, c2, c3, c4, c5 = _column_rate(kind[i] == PRISMATIC, z, o, p, wv, i, vx, vy, vz)
        td = thetad[i]
        d0 += c0 * td
        d1 += c1 * td
        d2 += c2 * td
        d3 += c3 * td
        d4 += c4 * td
        d5 += c5 * td
    drift[0] = d0
    drift[1] = d1
    drift[2] = d2
    drift[3] = d3
    drift[4] = d4
    drift[5] = d5


@internal(fastmath={"contract"})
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


@kernel(fastmath={"contract"})
def is_identity(coupling):
    """True when the coupling matrix is the identity (``theta = q + theta0``)."""
    nj, dof = coupling.shape
    if nj != dof:
        return False
    for i in range(nj):
        for j in range(dof):
            if coupling[i, j] != (1.0 if i == j else 0.0):
                return False
    return True


@internal(fastmath={"contract"}, forceinline=True)
def jacobian_into(fixed, axis, kind, coupling, offset, identity, q, theta, z, o, R, p, Jt, J):
    """Tool pose ``R, p`` and geometric Jacobian ``J`` (6, dof) at ``q``.

    ``identity`` says that ``coupling`` is the identity (:func:`is_identity`): the joint
    variables are then ``q + offset`` and ``J`` is written directly, skipping the products with
    ``C`` (the same values, up to the sign of zeros). Scratch: ``theta`` (nj,), ``z, o``
    (nj, 3) (left holding the joint axes and origins), ``Jt`` (6, nj).
    """
    if identity:
        for i in range(offset.shape[0]):
            theta[i] = offset[i] + q[i]
        frames_into(fixed, axis, kind, theta, z, o, R, p)
        jacobian_theta_into(kind, z, o, p, J)
        return
    joint_values(coupling, offset, q, theta)
    frames_into(fixed, axis, kind, theta, z, o, R, p)
    jacobian_theta_into(kind, z, o, p, Jt)
    apply_coupling_into(Jt, coupling, J)


@internal(fastmath={"contract"}, forceinline=True)
def tool_state_into(fixed, axis, kind, coupling, offset, identity, q, qd, want_drift,
                    theta, thetad, z, o, wv, R, p, Jt, J, drift):
    """The integration loop's per-sample kinematics: pose, Jacobian and drift, no ``Jdot``.

    :func:`jacobian_into`, then, when ``want_drift``, ``drift = Jdot qd`` (6,) by
    :func:`drift_only_into`; the same ``R, p, J, drift`` as :func:`evaluate_into` without
    forming ``Jd``. Scratch: ``theta, thetad`` (nj,), ``z, o`` (nj, 3), ``wv`` and ``Jt``
    (6, nj).
    """
    jacobian_into(fixed, axis, kind, coupling, offset, identity, q, theta, z, o, R, p, Jt, J)
    if want_drift:
        if identity:
            drift_only_into(kind, z, o, p, qd, wv, drift)
        else:
            joint_rates(coupling, qd, thetad)
            drift_only_into(kind, z, o, p, thetad, wv, drift)


# -- entry points called from Python ---------------------------------------------------------


def pack_flat(fixed: np.ndarray, axis: np.ndarray, coupling: np.ndarray,
              offset: np.ndarray) -> np.ndarray:
    """The float arrays of a packed chain in one flat float64 array, for the ``*_one`` kernels.

    Layout: ``[nj, dof, fixed.ravel(), axis.ravel(), coupling.ravel(), offset]`` (see
    :func:`unpack_flat`).
    """
    nj, dof = coupling.shape
    return np.concatenate([np.array([nj, dof], dtype=np.float64), fixed.ravel(), axis.ravel(),
                           coupling.ravel(), offset.ravel()])


@internal(fastmath={"contract"}, forceinline=True)
def unpack_flat(flat):
    """Views ``fixed, axis, coupling, offset`` of a :func:`pack_flat` array."""
    nj = int(flat[0])
    dof = int(flat[1])
    a = 2
    b = a + 16 * (nj + 1)
    c = b + 3 * nj
    d = c + nj * dof
    return (flat[a:b].reshape((nj + 1, 4, 4)), flat[b:c].reshape((nj, 3)),
            flat[c:d].reshape((nj, dof)), flat[d:d + nj])


@kernel(fastmath={"contract"})
def _all_finite(a):
    for v in a:
        if not np.isfinite(v):
            return False
    return True


@kernel(fastmath={"contract"})
def fk_one(flat, kind, q, T):
    """Tool pose at one configuration ``q`` (dof,) into ``T`` (4, 4), the chain packed flat.

    Returns False, leaving ``T`` untouched, when ``q`` holds NaN or inf: the caller's cheap
    check. The same values as :func:`fk_batch`.
    """
    if not _all_finite(q):
        return False
    fixed, axis, coupling, offset = unpack_flat(borrowed(flat))
    nj = axis.shape[0]
    theta = np.empty(nj)
    z = np.empty((nj, 3))
    o = np.empty((nj, 3))
    R = np.empty((3, 3))
    p = np.empty(3)
    T = borrowed(T)
    joint_values(coupling, offset, borrowed(q), theta)
    frames_into(fixed, axis, borrowed(kind), theta, z, o, R, p)
    for r in range(3):
        for c in range(3):
            T[r, c] = R[r, c]
        T[r, 3] = p[r]
        T[3, r] = 0.0
    T[3, 3] = 1.0
    return True


@kernel(fastmath={"contract"})
def jacobian_one(flat, kind, q, J):
    """Geometric Jacobian at ``q`` (dof,) into ``J`` (6, dof); False if ``q`` is not finite."""
    if not _all_finite(q):
        return False
    fixed, axis, coupling, offset = unpack_flat(borrowed(flat))
    nj = axis.shape[0]
    jacobian_into(fixed, axis, borrowed(kind), coupling, offset, is_identity(coupling),
                  borrowed(q), np.empty(nj), np.empty((nj, 3)), np.empty((nj, 3)),
                  np.empty((3, 3)), np.empty(3), np.empty((6, nj)), borrowed(J))
    return True


@kernel(fastmath={"contract"}, inline="always")
def _moving_frames(flat, kind, q, qd):
    # the joint axes, origins and rates at (q, qd) of a chain packed flat, for the drift kernels:
    # (coupling, z, o, p, thetad)
    fixed, axis, coupling, offset = unpack_flat(borrowed(flat))
    nj = axis.shape[0]
    theta = np.empty(nj)
    thetad = np.empty(nj)
    z = np.empty((nj, 3))
    o = np.empty((nj, 3))
    p = np.empty(3)
    joint_values(coupling, offset, borrowed(q), theta)
    joint_rates(coupling, borrowed(qd), thetad)
    frames_into(fixed, axis, kind, theta, z, o, np.empty((3, 3)), p)
    return coupling, z, o, p, thetad


@kernel(fastmath={"contract"})
def drift_one(flat, kind, q, qd, drift):
    """``Jdot(q, qd) qd`` (6,) into ``drift``, without forming ``Jdot``.

    Returns False (``drift`` untouched) if ``q`` or ``qd`` is not finite.
    """
    if not (_all_finite(q) and _all_finite(qd)):
        return False
    kind = borrowed(kind)
    _, z, o, p, thetad = _moving_frames(flat, kind, q, qd)
    drift_only_into(kind, z, o, p, thetad, np.empty((6, kind.shape[0])), borrowed(drift))
    return True


@kernel(fastmath={"contract"})
def jdot_one(flat, kind, q, qd, Jd):
    """``Jdot(q, qd)`` (6, dof) into ``Jd``; False if ``q`` or ``qd`` is not finite."""
    if not (_all_finite(q) and _all_finite(qd)):
        return False
    kind = borrowed(kind)
    coupling, z, o, p, thetad = _moving_frames(flat, kind, q, qd)
    Jdt = np.empty((6, kind.shape[0]))
    drift_theta_into(kind, z, o, p, thetad, Jdt, np.empty(6))
    apply_coupling_into(Jdt, coupling, borrowed(Jd))
    return True


@kernel(fastmath={"contract"})
def fk_batch(fixed, axis, kind, coupling, offset, Q):
    """Tool poses for a batch of configurations: (N, dof) -> (N, 4, 4)."""
    nj = axis.shape[0]
    out = np.zeros((Q.shape[0], 4, 4))
    _fk_batch((fixed, axis, kind, coupling, offset), Q, out, np.empty(nj), np.empty((nj, 3)),
              np.empty((nj, 3)), np.empty((3, 3)), np.empty(3))
    return out


@internal(fastmath={"contract"})
def _fk_batch(chain, Q, out, theta, z, o, R, p):
    # the loop of fk_batch, over borrowed arrays (fk_batch and its caller own them)
    fixed, axis, kind, coupling, offset = borrowed(chain)
    Q, out, theta, z, o, R, p = (borrowed(Q), borrowed(out), borrowed(theta), borrowed(z),
                                 borrowed(o), borrowed(R), borrowed(p))
    for k in range(Q.shape[0]):
        joint_values(coupling, offset, Q[k], theta)
        frames_into(fixed, axis, kind, theta, z, o, R, p)
        for r in range(3):
            for c in range(3):
                out[k, r, c] = R[r, c]
            out[k, r, 3] = p[r]
        out[k, 3, 3] = 1.0


@kernel(fastmath={"contract"})
def jacobian_batch(fixed, axis, kind, coupling, offset, Q):
    """Geometric Jacobians at the tool for a batch: (N, dof) -> (N, 6, dof)."""
    N, dof = Q.shape
    nj = axis.shape[0]
    out = np.empty((N, 6, dof))
    _jacobian_batch((fixed, axis, kind, coupling, offset), Q, out, np.empty(nj),
                    np.empty((nj, 3)), np.empty((nj, 3)), np.empty((3, 3)), np.empty(3),
                    np.empty((6, nj)))
    return out


@internal(fastmath={"contract"})
def _jacobian_batch(chain, Q, out, theta, z, o, R, p, Jt):
    # the loop of jacobian_batch, over borrowed arrays (see _fk_batch)
    fixed, axis, kind, coupling, offset = borrowed(chain)
    Q, out, theta, z, o, R, p, Jt = (borrowed(Q), borrowed(out), borrowed(theta), borrowed(z),
                                     borrowed(o), borrowed(R), borrowed(p), borrowed(Jt))
    for k in range(Q.shape[0]):
        joint_values(coupling, offset, Q[k], theta)
        frames_into(fixed, axis, kind, theta, z, o, R, p)
        jacobian_theta_into(kind, z, o, p, Jt)
        apply_coupling_into(Jt, coupling, out[k])


@kernel(fastmath={"contract"})
def drift_batch(fixed, axis, kind, coupling, offset, Q, QD):
    """``Jdot(q, qd) qd`` (N, 6) and ``Jdot`` (N, 6, dof) for a batch of states."""
    N, dof = Q.shape
    nj = axis.shape[0]
    drifts = np.empty((N, 6))
    jdots = np.empty((N, 6, dof))
    _drift_batch((fixed, axis, kind, coupling, offset), Q, QD, drifts, jdots, np.empty(nj),
                 np.empty(nj), np.empty((nj, 3)), np.empty((nj, 3)), np.empty((3, 3)),
                 np.empty(3), np.empty((6, nj)))
    return drifts, jdots


@internal(fastmath={"contract"})
def _drift_batch(chain, Q, QD, drifts, jdots, theta, thetad, z, o, R, p, Jdt):
    # the loop of drift_batch, over borrowed arrays (see _fk_batch)
    fixed, axis, kind, coupling, offset = borrowed(chain)
    Q, QD, drifts, jdots = borrowed(Q), borrowed(QD), borrowed(drifts), borrowed(jdots)
    theta, thetad, z, o = borrowed(theta), borrowed(thetad), borrowed(z), borrowed(o)
    R, p, Jdt = borrowed(R), borrowed(p), borrowed(Jdt)
    for k in range(Q.shape[0]):
        joint_values(coupling, offset, Q[k], theta)
        joint_rates(coupling, QD[k], thetad)
        frames_into(fixed, axis, kind, theta, z, o, R, p)
        drift_theta_into(kind, z, o, p, thetad, Jdt, drifts[k])
        apply_coupling_into(Jdt, coupling, jdots[k])
