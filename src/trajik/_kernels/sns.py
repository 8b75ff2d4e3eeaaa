r"""Redundancy resolution and hard joint limits: one kernel for every inverse law.

:func:`redundancy_into` is called by :func:`trajik._kernels.laws.evaluate_law` after the law's
task-space right-hand side ``r`` is built, when the scheme's redundancy is on
(:class:`~trajik._kernels.packing.RedundancyArrays`). With ``D = W^-1`` the diagonal inverse
weights and ``lambda^2`` the scheme's damping, the weighted damped inverse is

.. math:: J^\#_D = D J^T (J D J^T + \lambda^2 I)^{-1}, \qquad N = I - J^\#_D J,

and the law's output (``qd`` for first-order laws, ``qdd`` for second-order ones) is

.. math:: u = J^\#_D (s\, r - J u_N) + u_N

with ``u_N`` the null-space preference: ``sum_k g_k grad H_k`` of the objectives
(:mod:`trajik._kernels.objectives`), minus ``Kn qd`` for second-order laws (the self-motion's
damping), plus, with task priority, the secondary task ``J_2^\#_D r_2 + N_2 (...)`` (Chiaverini's
singularity-robust priority: ``u = J_1^# r_1 + N_1 J_2^# r_2 + N_1 N_2 u_0``). Without limits
``s = 1``: ``u = J^# r + N u_N`` (``docs/theory.md`` §4.2).

With hard limits (saturation in the null space, Flacco, De Luca and Khatib, IEEE T-RO 2015,
Algorithm 1), ``u`` must lie in per-joint bounds ``[lo, hi]`` built from the position, velocity
and acceleration limits (:func:`joint_bounds_into`). While some joint leaves its bounds, the most
critical one is saturated: its weight is set to zero and its value to the bound it crossed (in
``u_N``), and the task is solved again with the remaining joints. The task is scaled (``s < 1``)
only when the joints left cannot realise it: the best scaled set met on the way is taken. The
iteration saturates one joint per pass, so it ends within ``dof`` passes. No allocation, no QP.
"""

from __future__ import annotations

import numpy as np

from trajik._kernels.internal import internal
from trajik._kernels.jit import kernel
from trajik._kernels.linalg import factor_gram, lu_solve
from trajik._kernels.objectives import objective_gradient_into

# A bound crossed by less than this (rad/s, rad/s^2; relative to 1 + |bound|) is met.
_TOL = 1e-12
# Position margin (rad, m) the bounds keep from each limit: round-off of q + h qd stays inside.
_MARGIN = 1e-10
# S rows of the scratch (8, dof): weights, null-space preference, a = J# r, b = u_N - J# J u_N,
# the best scaled set's weights and preference, the preference u_0, and the secondary task's
# share (then a zero preference).
SCRATCH_ROWS = 8


@internal(fastmath={"contract"})
def _factor(Jt, r0, m, dof, d, lam2, G, LU, piv):
    # LU of G = J D J^T + lam2 I for the rows r0..r0+m-1 of Jt; returns the determinant
    for a in range(m):
        for b in range(a, m):
            s = 0.0
            for j in range(dof):
                s += Jt[r0 + a, j] * d[j] * Jt[r0 + b, j]
            G[a, b] = s
            G[b, a] = s
    return factor_gram(G, m, lam2, LU, piv)


@internal(fastmath={"contract"})
def _apply(Jt, r0, m, dof, d, LU, piv, rhs, y, out):
    # out = D J^T (J D J^T + lam2 I)^-1 rhs, from the factors of _factor
    for a in range(m):
        y[a] = rhs[a]
    lu_solve(LU, m, piv, y)
    for j in range(dof):
        s = 0.0
        for a in range(m):
            s += Jt[r0 + a, j] * y[a]
        out[j] = d[j] * s


@internal(fastmath={"contract"})
def _project_into(Jt, r0, m, dof, d, LU, piv, u, y, Ju, out):
    # out = u - J# J u  (the part of u the task rows r0.. do not see, with D-weighting)
    for a in range(m):
        s = 0.0
        for j in range(dof):
            s += Jt[r0 + a, j] * u[j]
        Ju[a] = s
    _apply(Jt, r0, m, dof, d, LU, piv, Ju, y, out)
    for j in range(dof):
        out[j] = u[j] - out[j]


@internal(fastmath={"contract"})
def _scale_and_critical(dof, d, a, b, u, lo, hi):
    """Largest task scale ``s`` in [0, 1] keeping ``s a + b`` in bounds, and the joint to saturate.

    Flacco et al. (2015), Algorithm 2 over the free joints (``d > 0``). When no scale keeps
    every free joint in bounds the scale is 0 and the joint is the one farthest out at ``s = 1``.
    """
    smin = -np.inf
    smax = np.inf
    crit = -1
    worst = -1
    worst_out = 0.0
    for j in range(dof):
        if d[j] <= 0.0:
            continue
        over = max(u[j] - hi[j], lo[j] - u[j])
        if over > worst_out:
            worst_out = over
            worst = j
        if a[j] != 0.0:
            s_lo = (lo[j] - b[j]) / a[j]
            s_hi = (hi[j] - b[j]) / a[j]
            if s_lo > s_hi:
                s_lo, s_hi = s_hi, s_lo
        elif lo[j] <= b[j] <= hi[j]:
            continue
        else:
            s_lo, s_hi = np.inf, -np.inf
        smin = max(smin, s_lo)
        if s_hi < smax:
            smax = s_hi
            crit = j
    if smin > smax or smax < 0.0 or smin > 1.0 or crit < 0:
        return 0.0, worst
    return min(smax, 1.0), crit


@kernel(fastmath={"contract"})
def resolve_into(Jt, r0, m, dof, rhs, lam2, winv, un0, enforce, lo, hi, out, G, LU, piv, y, Ju,
                 S):
    """``out = J^#_D (s rhs - J u_N) + u_N`` for task rows ``r0..r0+m-1``, with SNS if ``enforce``.

    ``winv`` (dof,) inverse weights, ``un0`` (dof,) the null-space preference, ``lo, hi`` (dof,)
    the bounds of ``out`` (read with ``enforce`` only); ``S`` (:data:`SCRATCH_ROWS`, dof)
    scratch. Returns ``(ok, scale, n_saturated)``; ``ok`` False when the task Jacobian is
    singular (undamped) with every joint free.
    """
    d, un, a, b, d_best, un_best = S[0], S[1], S[2], S[3], S[4], S[5]
    nfree = 0
    for j in range(dof):
        d[j] = winv[j]
        un[j] = un0[j]
        if winv[j] > 0.0:
            nfree += 1
    s_best = -1.0
    nsat = nsat_best = 0
    for it in range(dof + 1):
        det = _factor(Jt, r0, m, dof, d, lam2, G, LU, piv) if nfree >= m else 0.0
        if det == 0.0:
            if it == 0:
                return False, 0.0, 0
            # no joints left to realise the task: the best scaled set met on the way (it was
            # factored before: regular)
            for j in range(dof):
                d[j] = d_best[j]
                un[j] = un_best[j]
            _factor(Jt, r0, m, dof, d, lam2, G, LU, piv)
            _apply(Jt, r0, m, dof, d, LU, piv, rhs, y, a)
            _project_into(Jt, r0, m, dof, d, LU, piv, un, y, Ju, b)
            for j in range(dof):
                # (a joint of an infeasible set, scale 0, is kept in bounds: the task pays)
                out[j] = min(max(s_best * a[j] + b[j], lo[j]), hi[j])
            return True, s_best, nsat_best
        _apply(Jt, r0, m, dof, d, LU, piv, rhs, y, a)
        _project_into(Jt, r0, m, dof, d, LU, piv, un, y, Ju, b)
        out_of_bounds = False
        for j in range(dof):
            out[j] = a[j] + b[j]
            if enforce and d[j] > 0.0:
                tol = _TOL * (1.0 + abs(out[j]))
                if out[j] > hi[j] + tol or out[j] < lo[j] - tol:
                    out_of_bounds = True
        if not out_of_bounds:
            if enforce:
                for j in range(dof):
                    out[j] = min(max(out[j], lo[j]), hi[j])
            return True, 1.0, nsat
        scale, crit = _scale_and_critical(dof, d, a, b, out, lo, hi)
        if scale > s_best:
            s_best = scale
            nsat_best = nsat
            for j in range(dof):
                d_best[j] = d[j]
                un_best[j] = un[j]
        d[crit] = 0.0
        un[crit] = hi[crit] if out[crit] > hi[crit] else lo[crit]
        nfree -= 1
        nsat += 1
    return True, 1.0, nsat  # (not reached: nfree < m ends the loop first)


@internal(fastmath={"contract"})
def joint_bounds_into(second, held, h, q, qd, prev, qmin, qmax, vmax, amax, lo, hi):
    """Bounds ``[lo, hi]`` (dof,) of the next output that keep every limit at every sample.

    First order (``u = qd``, ``q+ = q + h u``; ``prev`` the last commanded velocity):
    ``(q_min - q)/h <= u <= (q_max - q)/h``, ``|u| <= v_max``, ``|u - prev| <= a_max h``, and
    braking viability ``|u| <= sqrt(2 a_max d) - a_max h / 2`` towards a bound at distance
    ``d`` (the distance Euler needs to stop from ``u`` at ``a_max`` is at most
    ``(u + a_max h/2)^2 / (2 a_max)``). Second order (``u = qdd``; ``q+ = q + h qd`` is already
    fixed, ``qd+ = qd + h u``): the sample after next inside, ``|qd+| <= v_max``,
    ``|u| <= a_max``, and ``qd+`` viable from ``q+``. Second order with ``held`` (RK4: ``u``
    held over the step, ``q+ = q + h qd + h^2 u / 2`` exactly): ``q+`` inside, the rates as
    before, and ``qd+`` viable from ``q+ = q + h (qd + qd+)/2``, i.e.
    ``qd+^2 + a_max h qd+ <= 2 a_max (q_max - q - h qd / 2)``. These stay consistent from a
    viable state (each step's bounds contain braking at ``a_max``); where round-off makes them
    cross, the position's bounds win over the rates'.
    """
    dof = q.shape[0]
    for j in range(dof):
        a = amax[j]
        up = qmax[j] - _MARGIN
        dn = qmin[j] + _MARGIN
        if second and held:
            v = qd[j]
            p_hi = (up - q[j] - h * v) / (0.5 * h * h)
            p_lo = (dn - q[j] - h * v) / (0.5 * h * h)
            if np.isfinite(a):
                ah = a * h
                room_hi = max(ah * ah + 8.0 * a * (up - q[j] - 0.5 * h * v), 0.0)
                room_lo = max(ah * ah + 8.0 * a * (q[j] - dn + 0.5 * h * v), 0.0)
                p_hi = min(p_hi, (0.5 * (np.sqrt(room_hi) - ah) - v) / h)
                p_lo = max(p_lo, (-0.5 * (np.sqrt(room_lo) - ah) - v) / h)
            r_hi = min(a, (vmax[j] - v) / h)
            r_lo = max(-a, (-vmax[j] - v) / h)
        elif second:
            v = qd[j]
            q1 = q[j] + h * v
            p_hi = (up - q1 - h * v) / (h * h)
            p_lo = (dn - q1 - h * v) / (h * h)
            if np.isfinite(a):
                p_hi = min(p_hi, (np.sqrt(2.0 * a * max(up - q1, 0.0)) - 0.5 * a * h - v) / h)
                p_lo = max(p_lo, (-np.sqrt(2.0 * a * max(q1 - dn, 0.0)) + 0.5 * a * h - v) / h)
            r_hi = min(a, (vmax[j] - v) / h)
            r_lo = max(-a, (-vmax[j] - v) / h)
        else:
            p_hi = (up - q[j]) / h
            p_lo = (dn - q[j]) / h
            if np.isfinite(a):
                p_hi = min(p_hi, np.sqrt(2.0 * a * max(up - q[j], 0.0)) - 0.5 * a * h)
                p_lo = max(p_lo, -np.sqrt(2.0 * a * max(q[j] - dn, 0.0)) + 0.5 * a * h)
            r_hi = min(vmax[j], prev[j] + a * h)
            r_lo = max(-vmax[j], prev[j] - a * h)
        lo[j] = max(p_lo, r_lo)
        hi[j] = min(p_hi, r_hi)
        if lo[j] > hi[j]:
            c = min(max(0.5 * (r_lo + r_hi), p_lo), p_hi) if p_lo <= p_hi else 0.5 * (p_lo + p_hi)
            lo[j] = c
            hi[j] = c


@internal(fastmath={"contract"})
def redundancy_into(kind, coupling, z, o, p, Jt6, q, qd, second, transpose, Jt, m, dof, lam2,
                    rhs, red, w):
    """The law's output ``w.out`` with objectives, weights, priority and limits (see above).

    ``z, o, p, Jt6`` are the frames at ``q`` (:func:`trajik._kernels.chain.tool_state_into`),
    ``Jt`` (m, dof) the task Jacobian, ``rhs`` (m,) the law's right-hand side, ``red`` the
    :class:`~trajik._kernels.packing.RedundancyArrays`, ``w`` the law's
    :class:`~trajik._kernels.laws.Work` (a transpose law's ``w.out = J^T r - Kv qd`` is
    already written: it is only kept in bounds). Writes ``w.scale[0]`` (the task scale, 1
    when whole) and, first order with limits, ``w.prev`` (the velocity commanded; the loop
    writes an RK4 step's mean velocity there). The bounds are computed at a sample
    (``w.stage[0] == 0``) and kept for the RK4 stages after it. Returns
    ``(ok, n_saturated, scale)``.
    """
    (_, enforce, winv, kinds, params, rows, A, Kn, qmin, qmax, amax, vmax, n1, custom) = red
    S = w.sns
    un0 = S[6]
    if kinds.shape[0] > 0:
        objective_gradient_into(kind, z, o, p, Jt6, coupling, q, rows, A, kinds, params, custom,
                                un0, (w.dJt, w.oJ, w.odJ, w.oM, w.oP, w.ob, w.og, w.opiv))
    else:
        for j in range(dof):
            un0[j] = 0.0
    if second:
        for j in range(dof):
            un0[j] -= Kn * qd[j]
    if enforce and w.stage[0] == 0:
        # (an RK4 stage keeps the bounds of its sample: every stage's output inside them, so
        # is their weighted mean, the step's; a second-order stage is not evaluated, the
        # sample's acceleration is held over the step)
        joint_bounds_into(second, w.stage[1] != 0, w.h[0], q, qd, w.prev, qmin, qmax, vmax,
                          amax, w.lo, w.hi)
    ok = True
    nsat = 0
    scale = 1.0
    mask = 0
    if transpose:
        if enforce:
            for j in range(dof):
                v = min(max(w.out[j], w.lo[j]), w.hi[j])
                if v != w.out[j]:
                    nsat += 1
                    mask |= 1 << j
                w.out[j] = v
    else:
        n_prim = m if n1 <= 0 or n1 >= m else n1
        if n_prim < m:
            # the secondary rows n_prim.. as the primary's null-space preference
            m2 = m - n_prim
            sec = S[7]
            if _factor(Jt, n_prim, m2, dof, winv, lam2, w.G, w.LU, w.piv) != 0.0:
                _project_into(Jt, n_prim, m2, dof, winv, w.LU, w.piv, un0, w.y, w.Jz, sec)
                _apply(Jt, n_prim, m2, dof, winv, w.LU, w.piv, rhs[n_prim:], w.y, un0)
                for j in range(dof):
                    un0[j] += sec[j]
            # (a singular secondary leaves the objectives' preference as it is: best effort)
        ok, scale, nsat = resolve_into(Jt, 0, n_prim, dof, rhs, lam2, winv, un0, enforce, w.lo,
                                       w.hi, w.out, w.G, w.LU, w.piv, w.y, w.Jz, S)
        preferred = False
        for j in range(dof):
            preferred = preferred or un0[j] != 0.0
        if ok and enforce and scale < 1.0 and preferred:
            # The task comes before the null-space preference (objectives, damping, a
            # secondary task): when the task must be scaled with it, try the task alone.
            for j in range(dof):
                w.nz[j] = w.out[j]
                w.proj[j] = S[0, j]
                S[7, j] = 0.0
            nsat_p = nsat
            ok2, scale2, nsat2 = resolve_into(Jt, 0, n_prim, dof, rhs, lam2, winv, S[7],
                                              enforce, w.lo, w.hi, w.out, w.G, w.LU, w.piv,
                                              w.y, w.Jz, S)
            if ok2 and scale2 > scale:
                scale, nsat = scale2, nsat2
            else:
                for j in range(dof):
                    w.out[j] = w.nz[j]
                    S[0, j] = w.proj[j]
                nsat = nsat_p
        if nsat > 0:
            for j in range(dof):
                if S[0, j] == 0.0 and winv[j] > 0.0:
                    mask |= 1 << j
    if enforce and not second:
        for j in range(dof):
            w.prev[j] = w.out[j]
    w.scale[0] = scale
    w.saturated[0] = mask
    return ok, nsat, scale
