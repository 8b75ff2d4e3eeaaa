"""The compiled CLIK integration loop: every law of SPEC section 2, Euler and RK4.

Laws (``law``):

==  ==========================  =====================================================
0   resolved rate (open loop)   ``qd = J^# xd_d``
1   first order, inverse (6)    ``qd = J^# (xd_d + K e)``
2   first order, transpose (5)  ``qd = J^T K e``
3   second order (9)            ``qdd = J^# (-Jdot qd + Kp e - Kd J qd)``
4   second order, transpose     ``qdd = J^T (Kp e + Kd edot) - Kv qd``  (10)
5   second order, inverse (11)  ``qdd = J^# (xdd_d - Jdot qd + Kd edot + Kp e)``
==  ==========================  =====================================================

``J^#`` is the generalised inverse chosen by ``inv`` (see :mod:`trajik._kernels.linalg`); with a
null-space gain, ``(I - J^+ J)`` times a joint-centring term is added (redundant chains).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from trajik._kernels.chain import evaluate_into
from trajik._kernels.linalg import (
    DLS_ADAPTIVE,
    apply_inverse,
    gram_into,
    lu_factor,
    smallest_singular,
)
from trajik._kernels.passage import NO_REAL_ROOT, passage_velocity
from trajik._kernels.tasks import task_dims, task_eval

RESOLVED_RATE = 0
FIRST_INVERSE = 1
FIRST_TRANSPOSE = 2
SECOND_NO_FF = 3
SECOND_TRANSPOSE = 4
SECOND_INVERSE = 5

EULER = 0
RK4 = 1

FLAG_SINGULAR = 1  # the generalised inverse failed (exactly singular)
FLAG_NEAR_SINGULAR = 2  # smallest singular value below the scheme's threshold
FLAG_GIMBAL = 4  # Euler-angle representation singular
FLAG_VELOCITY_LIMIT = 8  # joint velocity scaled to honour its limit
FLAG_BAND = 16  # integrated with the singular-passage velocity
FLAG_NO_ROOT = 32  # singular passage: no real root, the vertex was taken

DIVERGE_RATE = 1e6  # |qd| (rad/s or m/s) beyond which the run is declared diverged


@njit(cache=True)
def is_second_order(law):
    """True for the laws that output a joint acceleration."""
    return law >= SECOND_NO_FF



@njit(cache=True)
def _eval(chain_fixed, chain_axis, chain_kind, coupling, offset,
          pos_rows, orient, iseq, rev, A, b,
          law, inv, K, Kp, Kd, Kv, lam_max, eps, null_gain, q_rest, vmax,
          q, qd, xref, vref, aref,
          W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift,
          x, e, edot, Jt, dr, rhs, out, G, LU, piv, y, sv, qdd_out):
    """Evaluate the law at one state. Returns (flags, sigma, manip, detT).

    First-order laws write the joint velocity into ``out``; second-order laws write the joint
    acceleration into ``out``. ``qdd_out`` receives, for first-order inverse laws, the analytic
    time derivative of the commanded velocity along the solution.
    """
    dof = q.shape[0]
    second = is_second_order(law)
    evaluate_into(chain_fixed, chain_axis, chain_kind, coupling, offset, q, qd, second,
                  W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift)
    m = task_dims(pos_rows, orient, A)[0]
    detT = task_eval(pos_rows, orient, iseq, rev, A, b, W_R, W_p, W_J, W_drift, q, qd, xref,
                     second, x, e, Jt, dr)
    for a in range(m):
        s = 0.0
        for j in range(dof):
            s += Jt[a, j] * qd[j]
        edot[a] = vref[a] - s
    flags = 0
    if detT < 1e-9 and orient == 2:
        flags |= FLAG_GIMBAL
    k = gram_into(Jt, m, dof, G)
    sigma, manip = smallest_singular(G, k, sv, LU, piv, y)
    lam2 = 0.0
    if inv == DLS_ADAPTIVE:
        if sigma < eps:
            lam2 = lam_max * lam_max * (1.0 - (sigma / eps) ** 2)
            flags |= FLAG_NEAR_SINGULAR
    else:
        lam2 = lam_max * lam_max
        if sigma < eps:
            flags |= FLAG_NEAR_SINGULAR
    transpose = law == FIRST_TRANSPOSE or law == SECOND_TRANSPOSE
    if law == RESOLVED_RATE:
        for a in range(m):
            rhs[a] = vref[a]
    elif law == FIRST_INVERSE:
        for a in range(m):
            rhs[a] = vref[a] + K[a] * e[a]
    elif law == FIRST_TRANSPOSE:
        for a in range(m):
            rhs[a] = K[a] * e[a]
    elif law == SECOND_NO_FF:
        for a in range(m):
            s = 0.0
            for j in range(dof):
                s += Jt[a, j] * qd[j]
            rhs[a] = -dr[a] + Kp[a] * e[a] - Kd[a] * s
    elif law == SECOND_TRANSPOSE:
        for a in range(m):
            rhs[a] = Kp[a] * e[a] + Kd[a] * edot[a]
    else:
        for a in range(m):
            rhs[a] = aref[a] - dr[a] + Kd[a] * edot[a] + Kp[a] * e[a]
    if transpose:
        for j in range(dof):
            s = 0.0
            for a in range(m):
                s += Jt[a, j] * rhs[a]
            out[j] = s
        if law == SECOND_TRANSPOSE:
            for j in range(dof):
                out[j] -= Kv[j] * qd[j]
    else:
        if not apply_inverse(Jt, m, dof, inv, lam2, rhs, out, G, LU, piv, y):
            flags |= FLAG_SINGULAR
            for j in range(dof):
                out[j] = np.nan
            return flags, sigma, manip, detT
        if null_gain > 0.0 and m < dof:
            # (I - J^+ J) z with z pulling towards q_rest (velocity) or its PD version.
            z = np.empty(dof)
            for j in range(dof):
                if second:
                    z[j] = null_gain * (null_gain * (q_rest[j] - q[j]) - 2.0 * qd[j])
                else:
                    z[j] = null_gain * (q_rest[j] - q[j])
            Jz = np.empty(m)
            for a in range(m):
                s = 0.0
                for j in range(dof):
                    s += Jt[a, j] * z[j]
                Jz[a] = s
            proj = np.empty(dof)
            apply_inverse(Jt, m, dof, 1, 0.0, Jz, proj, G, LU, piv, y)
            for j in range(dof):
                out[j] += z[j] - proj[j]
    if not second:
        scale = 1.0
        for j in range(dof):
            if abs(out[j]) > vmax[j]:
                scale = min(scale, vmax[j] / abs(out[j]))
        if scale < 1.0:
            flags |= FLAG_VELOCITY_LIMIT
            for j in range(dof):
                out[j] *= scale
        if law == RESOLVED_RATE or law == FIRST_INVERSE:
            # qdd = J^# (xdd_d + K edot - Jdot qd), the drift taken at the commanded velocity
            evaluate_into(chain_fixed, chain_axis, chain_kind, coupling, offset, q, out, True,
                          W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd,
                          W_drift)
            task_eval(pos_rows, orient, iseq, rev, A, b, W_R, W_p, W_J, W_drift, q, out, xref,
                      True, x, e, Jt, dr)
            for a in range(m):
                s = 0.0
                for j in range(dof):
                    s += Jt[a, j] * out[j]
                gain = K[a] if law == FIRST_INVERSE else 0.0
                rhs[a] = aref[a] + gain * (vref[a] - s) - dr[a]
            apply_inverse(Jt, m, dof, inv, lam2, rhs, qdd_out, G, LU, piv, y)
        else:
            for j in range(dof):
                qdd_out[j] = np.nan
    return flags, sigma, manip, detT


@njit(cache=True)
def integrate(chain_fixed, chain_axis, chain_kind, coupling, offset,
              pos_rows, orient, iseq, rev, A, b,
              law, inv, K, Kp, Kd, Kv, lam_max, eps, null_gain, q_rest, vmax,
              integrator, t, xref, vref, aref, q0, qd0, passage_m, K_band,
              Q, QD, QDD, X, E, ED, SIG, MAN, DETT, FLAGS, SIGNED, ALPHA):
    """Integrate the scheme over the time grid ``t`` (N,).

    The reference arrays have one row per sample (Euler) or per half step (RK4: rows ``2k`` at
    ``t[k]``, ``2k + 1`` at ``t[k] + h/2``). Outputs (N, ...) are written in place.

    With ``passage_m > 0`` (square task Jacobians, inverse laws) a step whose start lies within
    ``passage_m`` steps of a predicted zero of the signed smallest singular value is integrated
    with the singular-passage velocity of :mod:`trajik._kernels.passage` (gain ``K_band``); a
    second-order scheme then has its velocity state overwritten with it. ``SIGNED`` receives the
    signed smallest singular value, ``ALPHA`` (N, 2) the chosen and the other root in the band.

    Returns
    -------
    int
        The number of samples written: ``N`` on success, fewer when the run diverged or the
        inverse failed at sample ``n`` (samples from ``n`` on are not written).
    """
    N = t.shape[0]
    dof = q0.shape[0]
    nj = chain_axis.shape[0]
    m, nx = task_dims(pos_rows, orient, A)
    second = is_second_order(law)
    W_theta = np.empty(nj)
    W_thetad = np.empty(nj)
    W_z = np.empty((nj, 3))
    W_o = np.empty((nj, 3))
    W_R = np.empty((3, 3))
    W_p = np.empty(3)
    W_Jt = np.empty((6, nj))
    W_J = np.empty((6, dof))
    W_Jdt = np.empty((6, nj))
    W_Jd = np.empty((6, dof))
    W_drift = np.empty(6)
    kk = max(m, dof)
    x = np.empty(nx)
    e = np.empty(m)
    edot = np.empty(m)
    Jt = np.empty((m, dof))
    dr = np.empty(m)
    rhs = np.empty(m)
    out = np.empty(dof)
    G = np.empty((kk, kk))
    LU = np.empty((kk, kk))
    piv = np.empty(kk, dtype=np.int64)
    y = np.empty(kk)
    sv = np.zeros(kk)
    qdd_aux = np.empty(dof)
    xs = np.empty(nx)
    es = np.empty(m)
    eds = np.empty(m)
    q = q0.copy()
    qd = qd0.copy()
    qs = np.empty(dof)
    qds = np.empty(dof)
    kq = np.empty((4, dof))
    kv = np.empty((4, dof))
    # singular passage state
    u_prev = np.zeros(dof)
    v_prev = np.zeros(dof)
    have_prev = np.zeros(1, dtype=np.int64)
    qd_last = qd0.copy()
    info = np.empty(4)
    prev_signed = 0.0
    step = 2 if integrator == RK4 else 1
    for n in range(N):
        r = step * n
        fl, sig, man, dT = _eval(chain_fixed, chain_axis, chain_kind, coupling, offset,
                                 pos_rows, orient, iseq, rev, A, b,
                                 law, inv, K, Kp, Kd, Kv, lam_max, eps, null_gain, q_rest, vmax,
                                 q, qd, xref[r], vref[r], aref[r],
                                 W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J, W_Jdt, W_Jd,
                                 W_drift, x, e, edot, Jt, dr, rhs, out, G, LU, piv, y, sv,
                                 qdd_aux)
        band = False
        signed = sig
        if passage_m > 0.0:
            for a in range(m):
                for c in range(dof):
                    LU[a, c] = Jt[a, c]
            detJ = lu_factor(LU, m, piv)
            signed = sig if detJ > 0.0 else (-sig if detJ < 0.0 else 0.0)
            if n > 0:
                # Predicted steps to the zero of the signed sigma (negative once crossed): the
                # band covers the steps within passage_m of it and any step that contains it.
                change = signed - prev_signed
                if signed == 0.0 or (fl & FLAG_SINGULAR) != 0:
                    band = True
                elif change != 0.0:
                    ahead = -signed / change
                    band = -passage_m <= ahead <= passage_m + 1.0
            prev_signed = signed
        ALPHA[n, 0] = np.nan
        ALPHA[n, 1] = np.nan
        if band:
            passage_velocity(chain_fixed, chain_axis, chain_kind, coupling, offset,
                             pos_rows, orient, iseq, rev, A, b, K_band, q,
                             xref[r], vref[r], aref[r], u_prev, v_prev, have_prev, qd_last,
                             out, info, W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J,
                             W_Jdt, W_Jd, W_drift, x, e, Jt, dr)
            fl = (fl & ~FLAG_SINGULAR) | FLAG_BAND
            if int(info[3]) & NO_REAL_ROOT:
                fl |= FLAG_NO_ROOT
            ALPHA[n, 0] = info[0]
            ALPHA[n, 1] = info[1]
            for a in range(m):
                s = 0.0
                for j in range(dof):
                    s += Jt[a, j] * out[j]
                edot[a] = vref[r, a] - s
            for j in range(dof):
                qdd_aux[j] = np.nan
        else:
            have_prev[0] = 0
        for j in range(dof):
            Q[n, j] = q[j]
            if second and not band:
                QD[n, j] = qd[j]
                QDD[n, j] = out[j]
            else:
                QD[n, j] = out[j]
                QDD[n, j] = qdd_aux[j]
        for a in range(nx):
            X[n, a] = x[a]
        for a in range(m):
            E[n, a] = e[a]
            ED[n, a] = edot[a]
        if not second and not band:
            for a in range(m):
                s = 0.0
                for j in range(dof):
                    s += Jt[a, j] * out[j]
                ED[n, a] = vref[r, a] - s
        SIG[n] = sig
        SIGNED[n] = signed
        MAN[n] = man
        DETT[n] = dT
        FLAGS[n] = fl
        bad = (fl & FLAG_SINGULAR) != 0
        for j in range(dof):
            if not np.isfinite(out[j]) or abs(QD[n, j]) > DIVERGE_RATE:
                bad = True
        if bad:
            return n
        for j in range(dof):
            qd_last[j] = QD[n, j]
        if n == N - 1:
            break
        h = t[n + 1] - t[n]
        # first order: the state is q; second order: (q, qd); a band step is first order.
        order2 = second and not band
        if integrator != RK4:
            for j in range(dof):
                if order2:
                    q[j] += h * qd[j]
                    qd[j] += h * out[j]
                else:
                    q[j] += h * out[j]
        else:
            for j in range(dof):
                kq[0, j] = qd[j] if order2 else out[j]
                kv[0, j] = out[j]
            for stage in range(1, 4):
                c = 0.5 if stage < 3 else 1.0
                rr = r + (1 if stage < 3 else 2)
                for j in range(dof):
                    qs[j] = q[j] + c * h * kq[stage - 1, j]
                    qds[j] = qd[j] + c * h * kv[stage - 1, j] if order2 else qd[j]
                if band:
                    passage_velocity(chain_fixed, chain_axis, chain_kind, coupling, offset,
                                     pos_rows, orient, iseq, rev, A, b, K_band, qs,
                                     xref[rr], vref[rr], aref[rr], u_prev, v_prev, have_prev,
                                     qd_last, out, info, W_theta, W_thetad, W_z, W_o, W_R,
                                     W_p, W_Jt, W_J, W_Jdt, W_Jd, W_drift, xs, es, Jt, dr)
                    fl2 = 0
                else:
                    fl2, _s, _m, _d = _eval(chain_fixed, chain_axis, chain_kind, coupling,
                                            offset, pos_rows, orient, iseq, rev, A, b,
                                            law, inv, K, Kp, Kd, Kv, lam_max, eps, null_gain,
                                            q_rest, vmax, qs, qds, xref[rr], vref[rr],
                                            aref[rr], W_theta, W_thetad, W_z, W_o, W_R, W_p,
                                            W_Jt, W_J, W_Jdt, W_Jd, W_drift, xs, es, eds, Jt,
                                            dr, rhs, out, G, LU, piv, y, sv, qdd_aux)
                if (fl2 & FLAG_SINGULAR) != 0 and passage_m <= 0.0:
                    return n + 1
                for j in range(dof):
                    kq[stage, j] = qds[j] if order2 else out[j]
                    kv[stage, j] = out[j]
            for j in range(dof):
                q[j] += h / 6.0 * (kq[0, j] + 2.0 * kq[1, j] + 2.0 * kq[2, j] + kq[3, j])
                if order2:
                    qd[j] += h / 6.0 * (kv[0, j] + 2.0 * kv[1, j] + 2.0 * kv[2, j] + kv[3, j])
        if second and band:
            # hybrid: overwrite the velocity state with the passage velocity at the new state
            rr = step * (n + 1)
            passage_velocity(chain_fixed, chain_axis, chain_kind, coupling, offset,
                             pos_rows, orient, iseq, rev, A, b, K_band, q,
                             xref[rr], vref[rr], aref[rr], u_prev, v_prev, have_prev, qd_last,
                             qd, info, W_theta, W_thetad, W_z, W_o, W_R, W_p, W_Jt, W_J,
                             W_Jdt, W_Jd, W_drift, xs, es, Jt, dr)
    return N


@njit(cache=True)
def task_batch(chain_fixed, chain_axis, chain_kind, coupling, offset,
               pos_rows, orient, iseq, rev, A, b, Q, QD, XREF):
    """Task value, error, Jacobian and drift for a batch of states (N, dof).

    Returns ``X (N, nx), E (N, m), JT (N, m, dof), DR (N, m), DETT (N,)``.
    """
    N, dof = Q.shape
    nj = chain_axis.shape[0]
    m, nx = task_dims(pos_rows, orient, A)
    X = np.empty((N, nx))
    E = np.empty((N, m))
    JT = np.empty((N, m, dof))
    DR = np.empty((N, m))
    DETT = np.empty(N)
    theta = np.empty(nj)
    thetad = np.empty(nj)
    z = np.empty((nj, 3))
    o = np.empty((nj, 3))
    R = np.empty((3, 3))
    p = np.empty(3)
    Jt6 = np.empty((6, nj))
    J = np.empty((6, dof))
    Jdt = np.empty((6, nj))
    Jd = np.empty((6, dof))
    drift = np.empty(6)
    for n in range(N):
        evaluate_into(chain_fixed, chain_axis, chain_kind, coupling, offset, Q[n], QD[n], True,
                      theta, thetad, z, o, R, p, Jt6, J, Jdt, Jd, drift)
        DETT[n] = task_eval(pos_rows, orient, iseq, rev, A, b, R, p, J, drift, Q[n], QD[n],
                            XREF[n], True, X[n], E[n], JT[n], DR[n])
    return X, E, JT, DR, DETT
