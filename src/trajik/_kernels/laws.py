"""The CLIK laws, compiled: one evaluation of a law at a state (see :func:`evaluate_law`).

Codes (``law``; the table with names, equations and gains is :data:`trajik.schemes.laws.LAWS`):

==  ==========================  =====================================================
0   resolved rate (open loop)   ``qd = J^# xd_d``
1   first order, inverse (6)    ``qd = J^# (xd_d + K e)``
2   first order, transpose (5)  ``qd = J^T K e``
3   second order (9)            ``qdd = J^# (-Jdot qd + Kp e - Kd J qd)``
4   second order, transpose     ``qdd = J^T (Kp e + Kd edot) - Kv qd``  (10)
5   second order, inverse (11)  ``qdd = J^# (xdd_d - Jdot qd + Kd edot + Kp e)``
==  ==========================  =====================================================

``J^#`` is the generalised inverse chosen by ``inv`` (see :mod:`trajik._kernels.linalg`). With
the scheme's redundancy on (null-space objectives, joint weights, task priority, hard limits, or
a second-order law on a redundant task) the output goes through the one kernel
:func:`trajik._kernels.sns.redundancy_into` instead: the weighted damped inverse, the null-space
projection and saturation in the null space. A law's formula is :func:`law_rhs`; everything
else here is shared by all laws: the chain and task evaluation, the smallest singular value,
the inverse and the velocity limits.

How it stays cheap (see :mod:`trajik._kernels.loop`): a square task Jacobian is LU-factored once
per evaluation for its determinant (manipulability, sign of sigma), the inverse iteration that
tracks the smallest singular value, and the exact solve; code most runs do not use stays out
of the inlined path (the Euler-angle rows, non-square Jacobians and the first-order laws'
accelerations are calls).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import types
from numba.extending import overload
from numpy.typing import NDArray

from trajik._kernels.chain import drift_only_into, joint_rates, tool_state_into
from trajik._kernels.flags import (
    FLAG_GIMBAL,
    FLAG_NEAR_SINGULAR,
    FLAG_SATURATED,
    FLAG_SINGULAR,
    FLAG_TASK_SCALED,
    FLAG_VELOCITY_LIMIT,
)
from trajik._kernels.internal import internal
from trajik._kernels.linalg import (
    DLS_ADAPTIVE,
    EXACT,
    PINV,
    apply_inverse,
    factor_gram,
    gram_into,
    gram_singular,
    gram_solve,
    init_singular_vector,
    lu_factor_unrolled,
    lu_solve,
    square_singular,
)
from trajik._kernels.sns import SCRATCH_ROWS, redundancy_into
from trajik._kernels.tasks import TASK_SCRATCH, task_dims, task_eval_into

RESOLVED_RATE = 0
FIRST_INVERSE = 1
FIRST_TRANSPOSE = 2
SECOND_NO_FF = 3
SECOND_TRANSPOSE = 4
SECOND_INVERSE = 5


class Work(NamedTuple):
    """The buffers of one evaluation of the law (see :func:`work_buffers`)."""

    theta: NDArray[np.float64]  # (nj,) joint variables
    thetad: NDArray[np.float64]  # (nj,)
    z: NDArray[np.float64]  # (nj, 3) world joint axes
    o: NDArray[np.float64]  # (nj, 3) world joint origins
    wv: NDArray[np.float64]  # (6, nj) link velocities (drift scratch)
    R: NDArray[np.float64]  # (3, 3) tool rotation
    p: NDArray[np.float64]  # (3,) tool position
    Jt6: NDArray[np.float64]  # (6, nj) Jacobian in the joint variables
    J: NDArray[np.float64]  # (6, dof) geometric Jacobian
    drift: NDArray[np.float64]  # (6,) Jdot qd
    tw: NDArray[np.float64]  # TASK_SCRATCH, task map scratch
    tpiv: NDArray[np.int64]  # (3,)
    Jt: NDArray[np.float64]  # (m, dof) task Jacobian
    dr: NDArray[np.float64]  # (m,) task drift
    rhs: NDArray[np.float64]  # (m,)
    out: NDArray[np.float64]  # (dof,) the law's output (qd or qdd)
    G: NDArray[np.float64]  # (k, k) Gram matrix, k = max(m, dof)
    LU: NDArray[np.float64]  # (k, k) factors of J or G
    piv: NDArray[np.int64]  # (k,)
    y: NDArray[np.float64]  # (k,)
    rdiag: NDArray[np.float64]  # (k,) reciprocal pivots
    sv: NDArray[np.float64]  # (k,) smallest singular vector, carried between samples
    svp: NDArray[np.float64]  # (k,) its value at the sample before (for the extrapolation)
    nz: NDArray[np.float64]  # (dof,) scratch of trajik._kernels.sns
    Jz: NDArray[np.float64]  # (m,)
    proj: NDArray[np.float64]  # (dof,)
    qdd: NDArray[np.float64]  # (dof,) first-order laws: d/dt of the commanded velocity
    # redundancy and hard limits (trajik._kernels.sns)
    sns: NDArray[np.float64]  # (SCRATCH_ROWS, dof)
    lo: NDArray[np.float64]  # (dof,) bounds of the output
    hi: NDArray[np.float64]  # (dof,)
    prev: NDArray[np.float64]  # (dof,) first order: the velocity commanded at the last sample
    h: NDArray[np.float64]  # (1,) the time step (s)
    stage: NDArray[np.int64]  # (2,) the RK4 stage evaluated (0: at a sample), 1 for RK4
    scale: NDArray[np.float64]  # (1,) the task scale of the last evaluation
    saturated: NDArray[np.int64]  # (1,) its saturated joints, one bit each
    # the objectives' scratch (trajik._kernels.objectives.workspace, for mo task rows)
    dJt: NDArray[np.float64]  # (nj, 6, nj)
    oJ: NDArray[np.float64]  # (mo, dof)
    odJ: NDArray[np.float64]  # (dof, mo, dof)
    oM: NDArray[np.float64]  # (mo, mo)
    oP: NDArray[np.float64]  # (mo, dof)
    ob: NDArray[np.float64]  # (mo,)
    og: NDArray[np.float64]  # (dof,)
    opiv: NDArray[np.int64]  # (mo,)


def work_buffers(nj: int, dof: int, m: int, mo: int = 0) -> Work:
    """Fresh :class:`Work` for a chain of ``nj`` joints, ``dof`` coordinates and a task of ``m``.

    ``mo``: the task rows of a manipulability objective (0: none).
    """
    k = max(m, dof)
    e = np.empty
    ni = nj if mo else 0
    return Work(theta=e(nj), thetad=e(nj), z=e((nj, 3)), o=e((nj, 3)), wv=e((6, nj)),
                R=e((3, 3)), p=e(3), Jt6=e((6, nj)), J=e((6, dof)), drift=e(6),
                tw=e(TASK_SCRATCH), tpiv=e(3, dtype=np.int64), Jt=e((m, dof)), dr=e(m),
                rhs=e(m), out=e(dof), G=e((k, k)), LU=e((k, k)), piv=e(k, dtype=np.int64),
                y=e(k), rdiag=e(k), sv=np.zeros(k), svp=np.zeros(k), nz=e(dof), Jz=e(m),
                proj=e(dof), qdd=e(dof), sns=np.zeros((SCRATCH_ROWS, dof)), lo=e(dof),
                hi=e(dof), prev=np.zeros(dof), h=np.zeros(1),
                stage=np.zeros(2, dtype=np.int64), scale=np.ones(1),
                saturated=np.zeros(1, dtype=np.int64),
                dJt=e((ni, 6, ni)), oJ=e((mo, dof)), odJ=e((dof, mo, dof)), oM=e((mo, mo)),
                oP=e((mo, dof)), ob=e(mo), og=e(dof), opiv=e(mo, dtype=np.int64))



SHARED_INVERSE_SIZES = (6,)
"""Square sizes whose exact inverse is compiled with the others (see :func:`general_inverse`)."""


def general_inverse(inv: int, transpose: bool, redundancy: bool, m: int, dof: int
                    ) -> bool | None:
    """The switch ``general`` of :func:`evaluate_law`: True when the law inverts but not exactly.

    True: every generalised inverse but the exact inverse of a square Jacobian, which the
    factorisation for sigma solves already (:func:`_apply_factored_inverse` and the inverses of
    :func:`~trajik._kernels.linalg.apply_inverse` are compiled). None for the exact inverse of a
    square Jacobian, a transpose law and redundancy resolution (which inverts by itself): Numba
    then compiles none of them (see ARCHITECTURE.md, "Compile only what a run uses"). First-
    and second-order laws share a kind: the PUMA demo runs both.

    Except the square sizes of :data:`SHARED_INVERSE_SIZES`: a 6-joint arm on a full task meets
    singularities its exact inverse cannot pass, and the singularity analysis of such a run
    predicts with the damped inverse (:func:`trajik.singular.analysis.analyze`), as the IRb-6
    demo compares the two. So its exact and damped runs share one compile of the law (the exact
    inverse is still solved with the factorisation, :func:`_apply_factored_inverse` never runs
    for it): measured, the IRb-6 demo's kernels compile in 9 s less work on the 2 cores, while
    a 6-joint exact run compiles ~2.5 s more the first time.

    >>> general_inverse(EXACT, transpose=False, redundancy=False, m=3, dof=3) is None
    True
    >>> general_inverse(PINV, transpose=False, redundancy=False, m=3, dof=7)
    True
    >>> general_inverse(EXACT, transpose=False, redundancy=False, m=6, dof=6)
    True
    """
    if transpose or redundancy:
        return None
    if inv == EXACT and m == dof and m not in SHARED_INVERSE_SIZES:
        return None
    return True


def singular_and_factor(square, Jt, m, dof, sv, svp, predict, G, LU, piv, y, rdiag, solve, rhs,
                        out):
    """:func:`_singular_and_factor` for the size class ``square`` of the run.

    ``square``: None for any size, or a tuple of ``n`` zeros for a square ``n x n`` task
    Jacobian. With a tuple, Numba compiles only a copy for the constant size ``n``: LLVM then
    unrolls the tiny loops of the LU factorisation, the inverse iteration and the exact solve
    (measured: the 6x6 sigma and factors in half the time; int64 sizes folded only after
    inlining ran ~8% slower), and nothing of the Gram path of a non-square Jacobian.
    """
    if square is not None:
        return _square_singular_and_factor(Jt, len(square), sv, svp, predict, LU, piv, y,
                                           rdiag, solve, rhs, out)
    return _singular_and_factor(Jt, m, dof, sv, svp, predict, G, LU, piv, y, rdiag, solve, rhs,
                                out)


@overload(singular_and_factor, jit_options={"fastmath": {"contract"}, "forceinline": True})
def _singular_and_factor_sized(square, Jt, m, dof, sv, svp, predict, G, LU, piv, y, rdiag,
                               solve, rhs, out):
    # chosen when the caller is typed: the size becomes a compile-time constant
    if isinstance(square, types.NoneType):
        def general(square, Jt, m, dof, sv, svp, predict, G, LU, piv, y, rdiag, solve, rhs,
                    out):
            return _singular_and_factor(Jt, m, dof, sv, svp, predict, G, LU, piv, y, rdiag,
                                        solve, rhs, out)
        return general
    n = len(square)

    def sized(square, Jt, m, dof, sv, svp, predict, G, LU, piv, y, rdiag, solve, rhs, out):
        return _square_singular_and_factor(Jt, n, sv, svp, predict, LU, piv, y, rdiag, solve,
                                           rhs, out)
    return sized


@internal(fastmath={"contract"}, forceinline=True)
def _singular_and_factor(Jt, m, dof, sv, svp, predict, G, LU, piv, y, rdiag, solve, rhs, out):
    """Smallest singular value, manipulability and determinant of the task Jacobian.

    A square ``Jt`` is LU-factored once into ``LU``: the determinant gives the manipulability
    ``|det J|`` and the sign of sigma, the same factors serve the inverse iteration (through
    ``J`` and ``J^T``) and, for the exact inverse, the solve. Otherwise the Gram matrix goes
    into ``G`` and its factors into ``LU`` (:func:`_gram_singular_and_factor`). Returns
    ``(sigma, manip, det, solved)`` with ``det`` the determinant of the factored matrix (``J``
    or ``G``), 0 when it is singular. ``sv``, ``svp`` and ``predict`` are the inverse
    iteration's (:func:`~trajik._kernels.linalg.square_singular`).

    With ``solve`` (the exact inverse of a square ``J``) ``out = J^-1 rhs`` is solved right
    after the factorisation, before the inverse iteration, and ``solved`` is True: the next
    step's state depends on the solve, not on sigma, so the iteration's latency can overlap the
    rest of the loop instead of sitting on its critical path.
    """
    if m != dof:
        # (sizes as int64: the constant sizes of the square copies would compile the call for
        # each, for nothing)
        sigma, manip, det = _gram_singular_and_factor(Jt, np.int64(m), np.int64(dof), sv, svp,
                                                      predict, G, LU, piv, y, rdiag)
        return sigma, manip, det, False
    return _square_singular_and_factor(Jt, m, sv, svp, predict, LU, piv, y, rdiag, solve, rhs,
                                       out)


@internal(fastmath={"contract"}, forceinline=True)
def _square_singular_and_factor(Jt, m, sv, svp, predict, LU, piv, y, rdiag, solve, rhs, out):
    # _singular_and_factor of a square Jacobian (m x m)
    for a in range(m):
        for c in range(m):
            LU[a, c] = Jt[a, c]
    det = lu_factor_unrolled(LU, m, piv)
    if det == 0.0:
        return 0.0, 0.0, 0.0, False
    if solve:
        for a in range(m):
            out[a] = rhs[a]
        lu_solve(LU, m, piv, out)
    return square_singular(Jt, m, LU, piv, sv, svp, y, rdiag, predict), abs(det), det, solve


@internal(fastmath={"contract"}, forceinline=False)
def _gram_singular_and_factor(Jt, m, dof, sv, svp, predict, G, LU, piv, y, rdiag):
    # _singular_and_factor of a non-square Jacobian (a call: kept out of the inlined path)
    k = gram_into(Jt, m, dof, G)
    det = factor_gram(G, k, 0.0, LU, piv)
    if det == 0.0:
        return 0.0, 0.0, 0.0
    return gram_singular(G, k, LU, piv, sv, svp, y, rdiag, predict), np.sqrt(abs(det)), det


@internal(fastmath={"contract"}, forceinline=True)
def _apply_factored_inverse(Jt, m, dof, inv, lam2, det, rhs, out, G, LU, piv, y):
    """``out = J^# rhs`` reusing the factors :func:`_singular_and_factor` left in ``LU``.

    The exact inverse solves with the factors of ``J``; an undamped Gram inverse of a non-square
    ``J`` reuses those of ``G``; anything else factors again (:func:`apply_inverse`). ``det`` is
    the determinant of the factored matrix; False when the inverse does not exist.
    """
    if inv == EXACT and m == dof:
        if det == 0.0:
            return False
        for a in range(m):
            out[a] = rhs[a]
        lu_solve(LU, m, piv, out)
        return True
    if m != dof and (inv == PINV or lam2 == 0.0):
        if det == 0.0:
            return False
        gram_solve(Jt, m, dof, LU, piv, y, rhs, out)
        return True
    return apply_inverse(Jt, m, dof, inv, lam2, rhs, out, G, LU, piv, y)


@internal(fastmath={"contract"}, forceinline=False)
def _first_order_qdd(chain, identity, task, general, inv, transpose, K, lam2, q, xref, vref, aref,
                     w, x, e):
    """``w.qdd = J^# (xdd_d + K edot - Jdot qd)``: a first-order inverse law's acceleration.

    The drift is taken at the commanded velocity ``w.out``; ``w.LU`` holds the factors of ``J``
    at ``q`` for the exact inverse. ``general``: as for :func:`evaluate_law` (None: the exact
    inverse of a square ``J``, and nothing of the other inverses is compiled). A call, kept out
    of the inlined path of the second-order laws.
    """
    chain_kind, coupling = chain[2], chain[3]
    pos_rows, orient, iseq, rev, A, b = task
    m = w.Jt.shape[0]
    dof = q.shape[0]
    # The joint axes and origins of the evaluation at q are still in w.z, w.o, w.p: only the
    # drift at the new velocity is new (the same numbers as evaluating the chain again).
    if identity:
        drift_only_into(chain_kind, w.z, w.o, w.p, w.out, w.wv, w.drift)
    else:
        joint_rates(coupling, w.out, w.thetad)
        drift_only_into(chain_kind, w.z, w.o, w.p, w.thetad, w.wv, w.drift)
    drift = not transpose  # True; a literal would compile task_eval_into again
    task_eval_into(pos_rows, orient, iseq, rev, A, b, w.R, w.p, w.J, w.drift, q, w.out, xref,
                   drift, x, e, w.Jt, w.dr, w.tw, w.tpiv)
    for a in range(m):
        s = 0.0
        for j in range(dof):
            s += w.Jt[a, j] * w.out[j]
        # d/dt of the law's right-hand side along the solution (K is zero for an open loop)
        w.rhs[a] = aref[a] + K[a] * (vref[a] - s) - w.dr[a]
    if general is not None and not (inv == EXACT and m == dof):
        apply_inverse(w.Jt, m, dof, inv, lam2, w.rhs, w.qdd, w.G, w.LU, w.piv, w.y)
    else:
        # the exact inverse of a square J, which is unchanged (same q): its factors are still
        # in LU
        for a in range(m):
            w.qdd[a] = w.rhs[a]
        lu_solve(w.LU, m, w.piv, w.qdd)


@internal(fastmath={"contract"}, forceinline=True)
def law_rhs(law, m, dof, Jt, dr, qd, e, edot, vref, aref, K, Kp, Kd, rhs):
    """The task-space right-hand side ``rhs`` (m,) of the law with code ``law``.

    First-order laws command ``qd = J^# rhs`` (or ``J^T rhs``), second-order laws
    ``qdd = J^# rhs``; ``Jt`` (m, dof) is the task Jacobian, ``dr`` (m,) the task drift
    ``Jdot qd``, ``e``, ``edot`` the task error and its rate, ``vref``, ``aref`` the reference
    velocity and acceleration. The one place a law's formula lives: a new law is a new code in
    :data:`trajik.schemes.laws.LAWS` and a new branch here.
    """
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
    else:  # SECOND_INVERSE
        for a in range(m):
            rhs[a] = aref[a] - dr[a] + Kd[a] * edot[a] + Kp[a] * e[a]


@internal(fastmath={"contract"}, forceinline=True)
def evaluate_law(chain, identity, square, task, scheme, red, general, q, qd, xref, vref, aref,
                 w, x, e, edot, predict):
    """Evaluate the law at the state ``q, qd``. Returns ``(flags, sigma, manip, detT, detJ)``.

    ``xref, vref, aref`` are the reference rows; the task value, error and error rate go into
    ``x, e, edot``, everything else into the :class:`Work` ``w``. First-order laws write the
    joint velocity into ``w.out``, second-order laws the joint acceleration; ``w.qdd`` receives,
    for first-order inverse laws, the analytic time derivative of the commanded velocity along
    the solution. ``detJ`` is the determinant of a square task Jacobian (0 otherwise).
    ``predict``: the evaluations are equally spaced in time (Euler), so the inverse iteration
    for sigma may start from the extrapolated singular vector. ``chain``, ``task`` and
    ``scheme`` are the bundles of :mod:`trajik._kernels.packing` (``chain`` as a plain tuple
    of its arrays, ``scheme`` without its redundancy), ``red`` the scheme's
    :class:`~trajik._kernels.packing.RedundancyArrays`, or None when it is off: Numba then
    compiles the law without the redundancy kernels. ``square`` is the run's size class (see
    :func:`singular_and_factor`), ``general`` whether it inverts other than exactly (see
    :func:`general_inverse`). Allocation-free.
    """
    chain_fixed, chain_axis, chain_kind, coupling, offset = chain
    pos_rows, orient, iseq, rev, A, b = task
    law, inv, second, transpose, K, Kp, Kd, Kv, lam_max, eps, vmax = scheme
    dof = q.shape[0]
    tool_state_into(chain_fixed, chain_axis, chain_kind, coupling, offset, identity, q, qd,
                    second, w.theta, w.thetad, w.z, w.o, w.wv, w.R, w.p, w.Jt6, w.J, w.drift)
    m = task_dims(pos_rows, orient, A)[0]
    detT = task_eval_into(pos_rows, orient, iseq, rev, A, b, w.R, w.p, w.J, w.drift, q, qd,
                          xref, second, x, e, w.Jt, w.dr, w.tw, w.tpiv)
    for a in range(m):
        s = 0.0
        for j in range(dof):
            s += w.Jt[a, j] * qd[j]
        edot[a] = vref[a] - s
    law_rhs(law, m, dof, w.Jt, w.dr, qd, e, edot, vref, aref, K, Kp, Kd, w.rhs)
    solve = inv == EXACT and not transpose
    flags = 0
    if detT < 1e-9 and orient == 2:
        flags |= FLAG_GIMBAL
    if w.sv[0] == 0.0:
        # sv is zero until started: at the first sample, start at the exact singular vector
        # (an eigh; the call returns at once for a started vector whose first entry is 0)
        init_singular_vector(w.Jt, m, dof, w.G, w.sv)
    # (one copy, for the run's size class: see singular_and_factor)
    sigma, manip, det, solved = singular_and_factor(
        square, w.Jt, m, dof, w.sv, w.svp, predict, w.G, w.LU, w.piv, w.y, w.rdiag, solve,
        w.rhs, w.out)
    detJ = det if m == dof else 0.0
    lam2 = 0.0
    if inv == DLS_ADAPTIVE:
        if sigma < eps:
            lam2 = lam_max * lam_max * (1.0 - (sigma / eps) ** 2)
            flags |= FLAG_NEAR_SINGULAR
    else:
        lam2 = lam_max * lam_max
        if sigma < eps:
            flags |= FLAG_NEAR_SINGULAR
    if transpose:
        for j in range(dof):
            s = 0.0
            for a in range(m):
                s += w.Jt[a, j] * w.rhs[a]
            w.out[j] = s
        if second:
            for j in range(dof):
                w.out[j] -= Kv[j] * qd[j]
    ok = True  # (a transpose law inverts nothing)
    if red is not None:
        # objectives, weights, task priority, hard limits: one kernel (a call, off the fast path)
        # (the Jacobian in the joint variables: J itself for an identity coupling)
        Jth = w.J if identity else w.Jt6
        ok, nsat, tscale = redundancy_into(chain_kind, coupling, w.z, w.o, w.p, Jth, q, qd,
                                          second, transpose, w.Jt, m, dof, lam2, w.rhs, red, w)
        if nsat > 0:
            flags |= FLAG_SATURATED
        if tscale < 1.0:
            flags |= FLAG_TASK_SCALED
    elif not transpose:
        # (the exact inverse of a square J was solved with the factorisation, unless J is
        # singular: then nothing else is either)
        ok = solved
        if general is not None:
            ok = solved or _apply_factored_inverse(w.Jt, m, dof, inv, lam2, det, w.rhs, w.out,
                                                   w.G, w.LU, w.piv, w.y)
    if not ok:  # the generalised inverse failed: the output is undefined
        flags |= FLAG_SINGULAR
        for j in range(dof):
            w.out[j] = np.nan
        return flags, sigma, manip, detT, detJ
    if not second:
        scale = 1.0
        for j in range(dof):
            if abs(w.out[j]) > vmax[j]:
                scale = min(scale, vmax[j] / abs(w.out[j]))
        if scale < 1.0:
            flags |= FLAG_VELOCITY_LIMIT
            for j in range(dof):
                w.out[j] *= scale
        if red is None and not transpose:
            _first_order_qdd(chain, identity, task, general, inv, transpose, K, lam2, q, xref,
                             vref, aref, w, x, e)
        else:
            for j in range(dof):
                w.qdd[j] = np.nan
    return flags, sigma, manip, detT, detJ

