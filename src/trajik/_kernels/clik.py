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

How the loop stays cheap (a step of the 3-joint PUMA costs a few hundred nanoseconds, so a few
nanoseconds matter):

* no allocation per step: :data:`integrate` allocates every buffer (:class:`Work`, :class:`Stages`,
  :class:`Passage`) once, and the kernels of a step only write into them;
* no reference counting per step: :func:`_run` borrows every array it is given
  (:mod:`trajik._kernels.borrow`), and the per-step kernels are inlined into it (``forceinline``;
  :func:`_eval` at Numba level), so no array struct is passed through a call either;
* no repeated factorisation: a square task Jacobian is LU-factored once per step for its
  determinant (manipulability, sign of sigma), the inverse iteration that tracks the smallest
  singular value, and the exact solve;
* code most runs do not use stays out of the inlined path: the singular passage, the Euler-angle
  rows, non-square Jacobians and the first-order laws' accelerations are calls.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from trajik._kernels.borrow import borrowed, kernel_ready
from trajik._kernels.chain import (
    drift_only_into,
    evaluate_into,
    is_identity,
    joint_rates,
    tool_state_into,
)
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
from trajik._kernels.passage import NO_REAL_ROOT, passage_velocity
from trajik._kernels.tasks import TASK_SCRATCH, task_dims, task_eval, task_eval_into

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
FLAG_LIMIT = 64  # some joint or linear limit violated (negative slack)
FLAG_OVERSPEED = 128  # some |qd| above its velocity limit
FLAG_TASK_ERROR = 256  # ||e|| above the run's error tolerance
FLAG_JUMP = 512  # (at the first sample not written) the step to it threw the joints

DIVERGE_RATE = 1e6  # |qd| (rad/s or m/s) beyond which the run is declared diverged


@njit(cache=True, fastmath={"contract"}, forceinline=True)
def is_second_order(law):
    """True for the laws that output a joint acceleration."""
    return law >= SECOND_NO_FF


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
    nz: NDArray[np.float64]  # (dof,) null-space pull
    Jz: NDArray[np.float64]  # (m,)
    proj: NDArray[np.float64]  # (dof,)
    qdd: NDArray[np.float64]  # (dof,) first-order laws: d/dt of the commanded velocity


def work_buffers(nj: int, dof: int, m: int) -> Work:
    """Fresh :class:`Work` for a chain of ``nj`` joints, ``dof`` coordinates and a task of ``m``."""
    k = max(m, dof)
    e = np.empty
    return Work(theta=e(nj), thetad=e(nj), z=e((nj, 3)), o=e((nj, 3)), wv=e((6, nj)),
                R=e((3, 3)), p=e(3), Jt6=e((6, nj)), J=e((6, dof)), drift=e(6),
                tw=e(TASK_SCRATCH), tpiv=e(3, dtype=np.int64), Jt=e((m, dof)), dr=e(m),
                rhs=e(m), out=e(dof), G=e((k, k)), LU=e((k, k)), piv=e(k, dtype=np.int64),
                y=e(k), rdiag=e(k), sv=np.zeros(k), svp=np.zeros(k), nz=e(dof), Jz=e(m),
                proj=e(dof), qdd=e(dof))


class Stages(NamedTuple):
    """The RK4 stages' state and task values."""

    q: NDArray[np.float64]  # (dof,)
    qd: NDArray[np.float64]  # (dof,)
    kq: NDArray[np.float64]  # (4, dof) slopes of q
    kv: NDArray[np.float64]  # (4, dof) slopes of qd
    x: NDArray[np.float64]  # (nx,)
    e: NDArray[np.float64]  # (m,)
    edot: NDArray[np.float64]  # (m,)


class Passage(NamedTuple):
    """The singular passage's state between samples and its scratch."""

    u_prev: NDArray[np.float64]  # (dof,) singular pair, for sign continuity
    v_prev: NDArray[np.float64]  # (dof,)
    have_prev: NDArray[np.int64]  # (1,)
    qd_last: NDArray[np.float64]  # (dof,) the last joint velocity
    info: NDArray[np.float64]  # (4,)
    Jdt: NDArray[np.float64]  # (6, nj)
    Jd: NDArray[np.float64]  # (6, dof)
    mode: NDArray[np.int64]  # (1,) the band's mode (passage.PASSAGE, REDUCED or BLENDED)


@njit(cache=True, fastmath={"contract"}, forceinline=True)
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


@njit(cache=True, fastmath={"contract"}, forceinline=False)
def _gram_singular_and_factor(Jt, m, dof, sv, svp, predict, G, LU, piv, y, rdiag):
    # _singular_and_factor of a non-square Jacobian (a call: kept out of the inlined path)
    k = gram_into(Jt, m, dof, G)
    det = factor_gram(G, k, 0.0, LU, piv)
    if det == 0.0:
        return 0.0, 0.0, 0.0
    return gram_singular(G, k, LU, piv, sv, svp, y, rdiag, predict), np.sqrt(abs(det)), det


@njit(cache=True, fastmath={"contract"}, forceinline=True)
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


@njit(cache=True, fastmath={"contract"}, forceinline=False)
def _first_order_qdd(chain, identity, pos_rows, orient, iseq, rev, A, b, law, inv, K, lam2,
                     q, xref, vref, aref, w, x, e):
    """``w.qdd = J^# (xdd_d + K edot - Jdot qd)``, the joint acceleration of a first-order law.

    The drift is taken at the commanded velocity ``w.out``; ``w.LU`` holds the factors of ``J``
    at ``q`` for the exact inverse. A call, kept out of the inlined path of the second-order
    laws.
    """
    chain_kind, coupling = chain[2], chain[3]
    m = w.Jt.shape[0]
    dof = q.shape[0]
    # The joint axes and origins of the evaluation at q are still in w.z, w.o, w.p: only the
    # drift at the new velocity is new (the same numbers as evaluating the chain again).
    if identity:
        drift_only_into(chain_kind, w.z, w.o, w.p, w.out, w.wv, w.drift)
    else:
        joint_rates(coupling, w.out, w.thetad)
        drift_only_into(chain_kind, w.z, w.o, w.p, w.thetad, w.wv, w.drift)
    drift = not is_second_order(law)  # True; a literal would compile task_eval_into again
    task_eval_into(pos_rows, orient, iseq, rev, A, b, w.R, w.p, w.J, w.drift, q, w.out, xref,
                   drift, x, e, w.Jt, w.dr, w.tw, w.tpiv)
    for a in range(m):
        s = 0.0
        for j in range(dof):
            s += w.Jt[a, j] * w.out[j]
        gain = K[a] if law == FIRST_INVERSE else 0.0
        w.rhs[a] = aref[a] + gain * (vref[a] - s) - w.dr[a]
    if inv == EXACT and m == dof:
        # J is unchanged (same q): its factors are still in LU
        for a in range(m):
            w.qdd[a] = w.rhs[a]
        lu_solve(w.LU, m, w.piv, w.qdd)
    else:
        apply_inverse(w.Jt, m, dof, inv, lam2, w.rhs, w.qdd, w.G, w.LU, w.piv, w.y)


@njit(cache=True, fastmath={"contract"}, inline="always")
def _eval(chain, identity, pos_rows, orient, iseq, rev, A, b,
          law, inv, K, Kp, Kd, Kv, lam_max, eps, null_gain, q_rest, vmax,
          q, qd, xref, vref, aref, w, x, e, edot, predict):
    """Evaluate the law at the state ``q, qd``. Returns ``(flags, sigma, manip, detT, detJ)``.

    ``xref, vref, aref`` are the reference rows; the task value, error and error rate go into
    ``x, e, edot``, everything else into the :class:`Work` ``w``. First-order laws write the
    joint velocity into ``w.out``, second-order laws the joint acceleration; ``w.qdd`` receives,
    for first-order inverse laws, the analytic time derivative of the commanded velocity along
    the solution. ``detJ`` is the determinant of a square task Jacobian (0 otherwise).
    ``predict``: the evaluations are equally spaced in time (Euler), so the inverse iteration
    for sigma may start from the extrapolated singular vector. Allocation-free. (At most 30
    arguments: CPython passes more as ``*args``, which Numba cannot inline.)
    """
    chain_fixed, chain_axis, chain_kind, coupling, offset = chain
    dof = q.shape[0]
    second = is_second_order(law)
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
    transpose = law == FIRST_TRANSPOSE or law == SECOND_TRANSPOSE
    if law == RESOLVED_RATE:
        for a in range(m):
            w.rhs[a] = vref[a]
    elif law == FIRST_INVERSE:
        for a in range(m):
            w.rhs[a] = vref[a] + K[a] * e[a]
    elif law == FIRST_TRANSPOSE:
        for a in range(m):
            w.rhs[a] = K[a] * e[a]
    elif law == SECOND_NO_FF:
        for a in range(m):
            s = 0.0
            for j in range(dof):
                s += w.Jt[a, j] * qd[j]
            w.rhs[a] = -w.dr[a] + Kp[a] * e[a] - Kd[a] * s
    elif law == SECOND_TRANSPOSE:
        for a in range(m):
            w.rhs[a] = Kp[a] * e[a] + Kd[a] * edot[a]
    else:
        for a in range(m):
            w.rhs[a] = aref[a] - w.dr[a] + Kd[a] * edot[a] + Kp[a] * e[a]
    solve = inv == EXACT and not transpose
    flags = 0
    if detT < 1e-9 and orient == 2:
        flags |= FLAG_GIMBAL
    if w.sv[0] == 0.0:
        # sv is zero until started: at the first sample, start at the exact singular vector
        # (an eigh; the call returns at once for a started vector whose first entry is 0)
        init_singular_vector(w.Jt, m, dof, w.G, w.sv)
    # The square sizes of the 3-joint arm and the 6-joint pose task get their own inlined copy
    # with the size a constant: LLVM then unrolls the tiny loops of the LU factorisation, the
    # inverse iteration and the exact solve (measured: the 6x6 sigma and factors in half the
    # time). Literal sizes: Numba compiles these few callees once per size, and each copy is
    # optimised with its size known (int64 sizes, folded only after inlining, ran ~8% slower).
    if m == dof == 3:
        sigma, manip, det, solved = _singular_and_factor(
            w.Jt, 3, 3, w.sv, w.svp, predict, w.G, w.LU, w.piv, w.y, w.rdiag, solve, w.rhs,
            w.out)
    elif m == dof == 6:
        sigma, manip, det, solved = _singular_and_factor(
            w.Jt, 6, 6, w.sv, w.svp, predict, w.G, w.LU, w.piv, w.y, w.rdiag, solve, w.rhs,
            w.out)
    else:
        sigma, manip, det, solved = _singular_and_factor(
            w.Jt, m, dof, w.sv, w.svp, predict, w.G, w.LU, w.piv, w.y, w.rdiag, solve, w.rhs,
            w.out)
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
        if law == SECOND_TRANSPOSE:
            for j in range(dof):
                w.out[j] -= Kv[j] * qd[j]
    else:
        # (the exact inverse of a square J was solved with the factorisation)
        ok = solved or _apply_factored_inverse(w.Jt, m, dof, inv, lam2, det, w.rhs, w.out, w.G,
                                               w.LU, w.piv, w.y)
        if not ok:
            flags |= FLAG_SINGULAR
            for j in range(dof):
                w.out[j] = np.nan
            return flags, sigma, manip, detT, detJ
        if null_gain > 0.0 and m < dof:
            # (I - J^+ J) z with z pulling towards q_rest (velocity) or its PD version.
            for j in range(dof):
                if second:
                    w.nz[j] = null_gain * (null_gain * (q_rest[j] - q[j]) - 2.0 * qd[j])
                else:
                    w.nz[j] = null_gain * (q_rest[j] - q[j])
            for a in range(m):
                s = 0.0
                for j in range(dof):
                    s += w.Jt[a, j] * w.nz[j]
                w.Jz[a] = s
            # the Moore-Penrose inverse (apply_inverse's PINV, spelled out: no literal mode)
            k = gram_into(w.Jt, m, dof, w.G)
            if factor_gram(w.G, k, 0.0, w.LU, w.piv) != 0.0:
                gram_solve(w.Jt, m, dof, w.LU, w.piv, w.y, w.Jz, w.proj)
            for j in range(dof):
                w.out[j] += w.nz[j] - w.proj[j]
    if not second:
        scale = 1.0
        for j in range(dof):
            if abs(w.out[j]) > vmax[j]:
                scale = min(scale, vmax[j] / abs(w.out[j]))
        if scale < 1.0:
            flags |= FLAG_VELOCITY_LIMIT
            for j in range(dof):
                w.out[j] *= scale
        if law == RESOLVED_RATE or law == FIRST_INVERSE:
            _first_order_qdd(chain, identity, pos_rows, orient, iseq, rev, A, b, law, inv, K,
                             lam2, q, xref, vref, aref, w, x, e)
        else:
            for j in range(dof):
                w.qdd[j] = np.nan
    return flags, sigma, manip, detT, detJ


class _Integrate:
    """The type of :data:`integrate`: a plain function over the compiled loop :func:`_run`.

    ``integrate.signatures`` lists the compiled loop's signatures, as a Numba dispatcher's does:
    empty until a call in this process has compiled or loaded it.
    """

    @property
    def signatures(self) -> list:
        return getattr(_run, "signatures", [])  # a plain function under NUMBA_DISABLE_JIT

    def __call__(self, chain_fixed, chain_axis, chain_kind, coupling, offset,
                 pos_rows, orient, iseq, rev, A, b,
                 law, inv, K, Kp, Kd, Kv, lam_max, eps, null_gain, q_rest, vmax,
                 integrator, t, xref, vref, aref, q0, qd0, passage_m, K_band, crossings,
                 lim_lo, lim_hi, lim_C, err_tol,
                 Q, QD, QDD, X, E, ED, SIG, MAN, FLAGS, SIGNED, ALPHA, SLACK, STOP,
                 mode=0):
        """Integrate the scheme over the time grid ``t`` (N,).

        The reference arrays have one row per sample (Euler) or per half step (RK4: rows ``2k``
        at ``t[k]``, ``2k + 1`` at ``t[k] + h/2``), or fewer: a reference at rest from some
        sample on may stop there, its last row standing for every later one. Outputs (N, ...)
        are written in place.

        With ``passage_m > 0`` (square task Jacobians, inverse laws) a step whose start lies
        within ``passage_m`` steps of a predicted zero of the signed smallest singular value is
        integrated with the singular-passage velocity of :mod:`trajik._kernels.passage` (gain
        ``K_band``); a second-order scheme then has its velocity state overwritten with it. So
        is a sample within ``passage_m`` steps of one of the times ``crossings`` (s; the
        crossings an analysis predicted, empty for none). ``mode`` is the band's mode
        (:data:`trajik._kernels.passage.PASSAGE`, ``BLENDED`` or ``REDUCED``: the reduced task
        of an inadmissible crossing, whose component along the left null vector is not
        tracked there).
        ``SIGNED`` receives the signed smallest singular value, ``ALPHA`` (N, 2) the chosen and
        the other root in the band (both written only with the passage on: pass empty arrays
        otherwise).

        Each sample is also measured against the limits: ``SLACK`` (N, n_limits) receives the
        distance of every limit to its nearer bound (``lim_lo``, ``lim_hi`` (n_limits,): the
        joints' bounds, then those of the linear limits with coefficient rows ``lim_C``
        (n_limits - dof, dof)), and ``FLAGS`` the bits :data:`FLAG_LIMIT`,
        :data:`FLAG_OVERSPEED` (``|qd| > vmax``) and :data:`FLAG_TASK_ERROR`
        (``||e|| > err_tol``). A step whose joint increments exceed :data:`DIVERGE_RATE` times
        the step ends the run: ``FLAGS[n] = FLAG_JUMP`` at the sample it would have reached and
        ``STOP[0]`` the joint speed it implied.

        Returns
        -------
        int
            The number of samples written: ``N`` on success, fewer when the run diverged or the
            inverse failed at sample ``n`` (samples from ``n`` on are not written).

        Notes
        -----
        Allocates the loop's buffers and calls the compiled :func:`_run` once.
        """
        dof = q0.shape[0]
        nj = chain_axis.shape[0]
        m, nx = task_dims(pos_rows, orient, A)
        e = np.empty
        stages = Stages(q=e(dof), qd=e(dof), kq=e((4, dof)), kv=e((4, dof)), x=e(nx), e=e(m),
                        edot=e(m))
        passage = Passage(u_prev=np.zeros(dof), v_prev=np.zeros(dof),
                          have_prev=np.zeros(1, dtype=np.int64),
                          qd_last=np.array(qd0, dtype=np.float64), info=e(4), Jdt=e((6, nj)),
                          Jd=e((6, dof)), mode=np.full(1, int(mode), dtype=np.int64))
        c = kernel_ready
        return _run((c(chain_fixed), c(chain_axis), c(chain_kind), c(coupling), c(offset)),
                    is_identity(coupling), c(pos_rows), orient, c(iseq), rev, c(A), c(b),
                    law, inv, c(K), c(Kp), c(Kd), c(Kv), lam_max, eps, null_gain, c(q_rest),
                    c(vmax), integrator == RK4, c(t), c(xref), c(vref), c(aref),
                    np.array(q0, dtype=np.float64), np.array(qd0, dtype=np.float64),
                    float(passage_m), c(K_band), c(crossings), (c(lim_lo), c(lim_hi), c(lim_C)),
                    float(err_tol) ** 2,
                    (Q, QD, QDD, X, E, ED, SIG, MAN, SIGNED, ALPHA, SLACK, STOP), FLAGS,
                    work_buffers(nj, dof, m), e(nx), e(m), e(m), stages, passage)


integrate = _Integrate()
integrate.__doc__ = _Integrate.__call__.__doc__


@njit(cache=True, fastmath={"contract"})
def _run(chain, identity, pos_rows, orient, iseq, rev, A, b,
         law, inv, K, Kp, Kd, Kv, lam_max, eps, null_gain, q_rest, vmax,
         rk4, t, xref, vref, aref, q, qd, passage_m, K_band, crossings, limits, err_tol2,
         outputs, FLAGS, work, x, e, edot, stages, passage):
    """The loop of :data:`integrate`; ``q``, ``qd`` (the state) are updated in place.

    ``chain`` is the packed chain, ``outputs`` the float outputs of :data:`integrate` in order,
    ``work`` a :class:`Work`, ``x, e, edot`` the task value, error and rate at the sample,
    ``stages`` the :class:`Stages` of RK4 and ``passage`` the :class:`Passage` (used when
    ``passage_m > 0``). The law is evaluated at one call site, :func:`_eval` (inlined): stage 0
    at the sample (Euler's only stage), stages 1-3 inside an RK4 step.
    """
    # Every array here is owned by the caller for the whole call: borrow them all, so that the
    # kernels below take them without reference counting (see trajik._kernels.borrow).
    fixed, axis, kind, coupling, offset = borrowed(chain)
    pos_rows, iseq, A, b = borrowed(pos_rows), borrowed(iseq), borrowed(A), borrowed(b)
    K, Kp, Kd, Kv = borrowed(K), borrowed(Kp), borrowed(Kd), borrowed(Kv)
    q_rest, vmax, t = borrowed(q_rest), borrowed(vmax), borrowed(t)
    xref, vref, aref = borrowed(xref), borrowed(vref), borrowed(aref)
    q, qd, K_band, crossings = borrowed(q), borrowed(qd), borrowed(K_band), borrowed(crossings)
    Q, QD, QDD, X, E, ED, SIG, MAN, SIGNED, ALPHA, SLACK, STOP = borrowed(outputs)
    lim_lo, lim_hi, lim_C = borrowed(limits)
    FLAGS, w, st, ps = borrowed(FLAGS), borrowed(work), borrowed(stages), borrowed(passage)
    x, e, edot = borrowed(x), borrowed(e), borrowed(edot)
    N = t.shape[0]
    dof = q.shape[0]
    m, nx = task_dims(pos_rows, orient, A)
    second = is_second_order(law)
    step = 2 if rk4 else 1
    n_stages = 4 if rk4 else 1
    last_row = xref.shape[0] - 1  # rows past it: the last one (a reference at rest)
    passage_on = passage_m > 0.0
    reach = passage_m * (t[1] - t[0]) if N > 1 else 0.0  # the band's half-width in time
    prev_signed = 0.0
    sig = man = detJ = signed = h = 0.0
    band = order2 = False
    for n in range(N):
        r = min(step * n, last_row)
        for stage in range(n_stages):
            # the state to evaluate, its reference row, and where its task values go
            if stage == 0:
                sq, sqd, rr, sx, se, sed = q, qd, r, x, e, edot
            else:
                c = 0.5 if stage < 3 else 1.0
                rr = min(step * n + (1 if stage < 3 else 2), last_row)
                for j in range(dof):
                    st.q[j] = q[j] + c * h * st.kq[stage - 1, j]
                    st.qd[j] = qd[j] + c * h * st.kv[stage - 1, j] if order2 else qd[j]
                sq, sqd, sx, se, sed = st.q, st.qd, st.x, st.e, st.edot
            fl = 0
            if stage == 0 or not band:
                fl, sig_s, man_s, _, detJ_s = _eval(
                    (fixed, axis, kind, coupling, offset), identity,
                    pos_rows, orient, iseq, rev, A, b,
                    law, inv, K, Kp, Kd, Kv, lam_max, eps, null_gain, q_rest, vmax,
                    sq, sqd, xref[rr], vref[rr], aref[rr], w, sx, se, sed, not rk4)
                if stage == 0:
                    sig, man, detJ = sig_s, man_s, detJ_s
            if stage == 0:
                band = False
                signed = sig
            if stage == 0 and passage_on:
                ALPHA[n, 0] = np.nan
                ALPHA[n, 1] = np.nan
                signed = sig if detJ > 0.0 else (-sig if detJ < 0.0 else 0.0)
                if n > 0:
                    # Predicted steps to the zero of the signed sigma (negative once crossed):
                    # the band covers the steps within passage_m of it and any step that
                    # contains it.
                    change = signed - prev_signed
                    if signed == 0.0 or (fl & FLAG_SINGULAR) != 0:
                        band = True
                    elif change != 0.0:
                        ahead = -signed / change
                        band = -passage_m <= ahead <= passage_m + 1.0
                # around a crossing the analysis predicted, whatever sigma does: a state that
                # lags the reference (Euler, second order) can see sigma turn back short of
                # zero and take the velocity-reversing branch
                for tc in crossings:
                    if abs(t[n] - tc) <= reach:
                        band = True
                prev_signed = signed
            if band:
                passage_velocity(fixed, axis, kind, coupling, offset,
                                 pos_rows, orient, iseq, rev, A, b, K_band, sq,
                                 xref[rr], vref[rr], aref[rr], ps.u_prev, ps.v_prev,
                                 ps.have_prev, ps.mode, ps.qd_last, w.out, ps.info, w.theta,
                                 w.thetad,
                                 w.z, w.o, w.R, w.p, w.Jt6, w.J, ps.Jdt, ps.Jd, w.drift, sx, se,
                                 w.Jt, w.dr)
                if stage == 0:
                    fl = (fl & ~FLAG_SINGULAR) | FLAG_BAND
                    if int(ps.info[3]) & NO_REAL_ROOT:
                        fl |= FLAG_NO_ROOT
                    ALPHA[n, 0] = ps.info[0]
                    ALPHA[n, 1] = ps.info[1]
                    for a in range(m):
                        s = 0.0
                        for j in range(dof):
                            s += w.Jt[a, j] * w.out[j]
                        edot[a] = vref[r, a] - s
                    for j in range(dof):
                        w.qdd[j] = np.nan
            elif stage == 0:
                ps.have_prev[0] = 0
            if stage > 0:
                if (fl & FLAG_SINGULAR) != 0 and passage_m <= 0.0:
                    return n + 1
                for j in range(dof):
                    st.kq[stage, j] = st.qd[j] if order2 else w.out[j]
                    st.kv[stage, j] = w.out[j]
                continue
            # stage 0: record the sample
            for j in range(dof):
                Q[n, j] = q[j]
                if second and not band:
                    QD[n, j] = qd[j]
                    QDD[n, j] = w.out[j]
                else:
                    QD[n, j] = w.out[j]
                    QDD[n, j] = w.qdd[j]
            for a in range(nx):
                X[n, a] = x[a]
            for a in range(m):
                E[n, a] = e[a]
                ED[n, a] = edot[a]
            if not second and not band:
                for a in range(m):
                    s = 0.0
                    for j in range(dof):
                        s += w.Jt[a, j] * w.out[j]
                    ED[n, a] = vref[r, a] - s
            SIG[n] = sig
            MAN[n] = man
            if passage_on:
                SIGNED[n] = signed
            # limits, speeds and the task error, measured here: the result's events then need
            # no pass over the samples unless a bit is set
            for lim in range(lim_lo.shape[0]):
                if lim < dof:
                    v = q[lim]
                else:
                    v = 0.0
                    for j in range(dof):
                        v += lim_C[lim - dof, j] * q[j]
                slack = min(v - lim_lo[lim], lim_hi[lim] - v)
                SLACK[n, lim] = slack
                if slack < 0.0:
                    fl |= FLAG_LIMIT
            for j in range(dof):
                if abs(QD[n, j]) > vmax[j]:
                    fl |= FLAG_OVERSPEED
            e2 = 0.0
            for a in range(m):
                e2 += e[a] * e[a]
            if e2 > err_tol2:
                fl |= FLAG_TASK_ERROR
            FLAGS[n] = fl
            bad = (fl & FLAG_SINGULAR) != 0
            for j in range(dof):
                if not np.isfinite(w.out[j]) or abs(QD[n, j]) > DIVERGE_RATE:
                    bad = True
            if bad:
                return n
            for j in range(dof):
                ps.qd_last[j] = QD[n, j]
            if n == N - 1:
                return N
            h = t[n + 1] - t[n]
            # first order: the state is q; second order: (q, qd); a band step is first order.
            order2 = second and not band
            if not rk4:
                for j in range(dof):
                    if order2:
                        q[j] += h * qd[j]
                        qd[j] += h * w.out[j]
                    else:
                        q[j] += h * w.out[j]
            else:
                for j in range(dof):
                    st.kq[0, j] = qd[j] if order2 else w.out[j]
                    st.kv[0, j] = w.out[j]
        if rk4:
            kq, kv = st.kq, st.kv
            for j in range(dof):
                q[j] += h / 6.0 * (kq[0, j] + 2.0 * kq[1, j] + 2.0 * kq[2, j] + kq[3, j])
                if order2:
                    qd[j] += h / 6.0 * (kv[0, j] + 2.0 * kv[1, j] + 2.0 * kv[2, j] + kv[3, j])
        if second and band:
            # hybrid: overwrite the velocity state with the passage velocity at the new state
            rr = min(step * (n + 1), last_row)
            passage_velocity(fixed, axis, kind, coupling, offset,
                             pos_rows, orient, iseq, rev, A, b, K_band, q,
                             xref[rr], vref[rr], aref[rr], ps.u_prev, ps.v_prev, ps.have_prev,
                             ps.mode, ps.qd_last, qd, ps.info, w.theta, w.thetad, w.z, w.o,
                             w.R, w.p, w.Jt6, w.J, ps.Jdt, ps.Jd, w.drift, st.x, st.e, w.Jt,
                             w.dr)
        # An RK4 stage that lands on a singularity can throw q within one step while the
        # sampled velocities stay moderate: the position increment tells (NaN included).
        jump = 0.0
        for j in range(dof):
            d = abs(q[j] - Q[n, j])
            if not d <= jump:
                jump = d
        if not jump <= DIVERGE_RATE * h:
            FLAGS[n + 1] = FLAG_JUMP
            STOP[0] = jump / h
            return n + 1
    return N


def task_batch(chain_fixed, chain_axis, chain_kind, coupling, offset,
               pos_rows, orient, iseq, rev, A, b, Q, QD, XREF):
    """Task value, error, Jacobian and drift for a batch of states (N, dof).

    Returns ``X (N, nx), E (N, m), JT (N, m, dof), DR (N, m), DETT (N,)``. A plain function
    that allocates them and calls the compiled :func:`_task_batch`.
    """
    N, dof = Q.shape
    nj = chain_axis.shape[0]
    m, nx = task_dims(pos_rows, orient, A)
    out = (np.empty((N, nx)), np.empty((N, m)), np.empty((N, m, dof)), np.empty((N, m)),
           np.empty(N))
    e = np.empty
    scratch = (e(nj), e(nj), e((nj, 3)), e((nj, 3)), e((3, 3)), e(3), e((6, nj)), e((6, dof)),
               e((6, nj)), e((6, dof)), e(6))
    c = kernel_ready
    _task_batch((c(chain_fixed), c(chain_axis), c(chain_kind), c(coupling), c(offset)),
                c(pos_rows), orient, c(iseq), rev, c(A), c(b), c(Q), c(QD), c(XREF), out,
                scratch, True)
    return out


@njit(cache=True, fastmath={"contract"})
def _task_batch(chain, pos_rows, orient, iseq, rev, A, b, Q, QD, XREF, outputs, scratch,
                want_drift):
    """The loop of :func:`task_batch` (``outputs`` = its results, ``scratch`` its buffers).

    Per sample, the chain's :func:`~trajik._kernels.chain.evaluate_into` and the task's
    :func:`~trajik._kernels.tasks.task_eval`: calls, not inlined code (a batch is not the
    integration loop, and the singular passage compiles the same two).
    """
    fixed, axis, kind, coupling, offset = borrowed(chain)  # owned by the caller (see _run)
    pos_rows, iseq, A, b = borrowed(pos_rows), borrowed(iseq), borrowed(A), borrowed(b)
    Q, QD, XREF = borrowed(Q), borrowed(QD), borrowed(XREF)
    X, E, JT, DR, DETT = borrowed(outputs)
    theta, thetad, z, o, R, p, Jt6, J, Jdt, Jd, drift = borrowed(scratch)
    for n in range(Q.shape[0]):
        evaluate_into(fixed, axis, kind, coupling, offset, Q[n], QD[n], want_drift, theta,
                      thetad, z, o, R, p, Jt6, J, Jdt, Jd, drift)
        DETT[n] = task_eval(pos_rows, orient, iseq, rev, A, b, R, p, J, drift, Q[n], QD[n],
                            XREF[n], want_drift, X[n], E[n], JT[n], DR[n])
