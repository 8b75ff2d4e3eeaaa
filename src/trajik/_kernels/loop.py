"""The compiled CLIK integration loop: any law of :mod:`trajik._kernels.laws`, Euler or RK4.

How the loop stays cheap (a step of the 3-joint PUMA costs a few hundred nanoseconds, so a few
nanoseconds matter):

* no allocation per step: :func:`integrate` allocates every buffer (:class:`~trajik._kernels.
  laws.Work`, :class:`Stages`, :class:`Passage`) once, and the kernels of a step only write
  into them;
* no reference counting per step: :func:`_run` borrows every array it is given
  (:mod:`trajik._kernels.borrow`), and the per-step kernels are inlined into it
  (``forceinline``; the law's evaluation at Numba level), so no array struct is passed through
  a call either;
* the arguments travel as the bundles of :mod:`trajik._kernels.packing`, unpacked once;
* code most runs do not use stays out of the inlined path: the singular passage, the Euler-angle
  rows, non-square Jacobians and the first-order laws' accelerations are calls;
* and code a run does not use is not compiled for it at all: the redundancy bundle ``red``, the
  passage state ``passage``, the inverses other than exact ``general`` and the task's Euler
  sequence are None when off, and ``square``
  (:func:`size_class`) picks one copy of the square factorisation. Numba prunes a branch on
  ``arg is None`` before typing, so each combination is its own, smaller compile (see
  ARCHITECTURE.md, "Compile only what a run uses").
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from trajik._kernels.borrow import borrowed, kernel_ready
from trajik._kernels.chain import is_identity
from trajik._kernels.flags import (
    DIVERGE_RATE,
    FLAG_BAND,
    FLAG_JUMP,
    FLAG_LIMIT,
    FLAG_NO_ROOT,
    FLAG_OVERSPEED,
    FLAG_SINGULAR,
    FLAG_TASK_ERROR,
)
from trajik._kernels.jit import kernel
from trajik._kernels.laws import evaluate_law, general_inverse, work_buffers
from trajik._kernels.passage import INFO_SIZE, NO_REAL_ROOT, passage_velocity
from trajik._kernels.tasks import task_dims

EULER = 0
RK4 = 1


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
    info: NDArray[np.float64]  # (passage.INFO_SIZE,)
    Jdt: NDArray[np.float64]  # (6, nj)
    Jd: NDArray[np.float64]  # (6, dof)
    mode: NDArray[np.int64]  # (1,) the band's mode (passage.PASSAGE or REDUCED)



def integrate(chain, task, scheme, rk4, t, ref, q0, qd0, band, limits, err_tol, outputs,
              FLAGS):
    """Integrate the scheme over the time grid ``t`` (N,); returns the samples written.

    Parameters
    ----------
    chain, task, scheme, band, limits, outputs
        The bundles :class:`~trajik._kernels.packing.ChainArrays`, ``TaskArrays``,
        ``SchemeArrays``, ``BandArrays``, ``LimitArrays`` and ``Outputs`` (the outputs (N, ...)
        are written in place).
    rk4 : bool
        Classical Runge-Kutta; forward Euler otherwise.
    ref : tuple of ndarray
        ``(x_d (M, nx), xd_d (M, m), xdd_d (M, m))``: one row per sample (Euler) or per half
        step (RK4: rows ``2k`` at ``t[k]``, ``2k + 1`` at ``t[k] + h/2``), or fewer: a
        reference at rest from some sample on may stop there, its last row standing for every
        later one.
    q0, qd0 : ndarray, shape (dof,)
        The start state.
    err_tol : float
        ``||e||`` above it sets :data:`~trajik._kernels.flags.FLAG_TASK_ERROR`.
    FLAGS : ndarray of int64, shape (N,)
        Receives each sample's condition bits (:mod:`trajik._kernels.flags`).

    Returns
    -------
    int
        The number of samples written: ``N`` on success, fewer when the run diverged or the
        inverse failed at sample ``n`` (samples from ``n`` on are not written).

    Notes
    -----
    With ``band.steps > 0`` (square task Jacobians, inverse laws) a step whose start lies
    within ``band.steps`` steps of a predicted zero of the signed smallest singular value is
    integrated with the singular-passage velocity of :mod:`trajik._kernels.passage` (gain
    ``band.K``); a second-order scheme then has its velocity state overwritten with it. So is
    a sample within ``band.steps`` steps of one of the intervals ``band.crossings`` (n, 2) (s;
    ``[t0, t0]`` for a crossing an analysis predicted, a reduced-task window).
    ``outputs.SIGNED`` receives the signed smallest singular value, ``outputs.ALPHA`` (N, 2)
    the chosen and the other root in the band (both written only with the band on: pass empty
    arrays otherwise).

    Each sample is also measured against the limits: ``outputs.SLACK`` (N, n_limits) receives
    the distance of every limit to its nearer bound, and ``FLAGS`` the bits ``FLAG_LIMIT``,
    ``FLAG_OVERSPEED`` (``|qd| > vmax``) and ``FLAG_TASK_ERROR``. A step whose joint increments
    exceed ``DIVERGE_RATE`` times the step ends the run: ``FLAGS[n] = FLAG_JUMP`` at the sample
    it would have reached and ``outputs.STOP[0]`` the joint speed it implied.

    Allocates the loop's buffers and calls the compiled :func:`_run` once.
    """
    dof = q0.shape[0]
    nj = chain.axis.shape[0]
    m, nx = task_dims(task.pos_rows, task.orient, task.A)
    e = np.empty
    stages = Stages(q=e(dof), qd=e(dof), kq=e((4, dof)), kv=e((4, dof)), x=e(nx), e=e(m),
                    edot=e(m))
    passage = Passage(u_prev=np.zeros(dof), v_prev=np.zeros(dof),
                      have_prev=np.zeros(1, dtype=np.int64),
                      qd_last=np.array(qd0, dtype=np.float64), info=np.zeros(INFO_SIZE),
                      Jdt=e((6, nj)), Jd=e((6, dof)),
                      mode=np.full(1, int(band.mode), dtype=np.int64))
    c = kernel_ready
    red = scheme.redundancy
    work = work_buffers(nj, dof, m, red.rows.shape[0] + red.A.shape[0])
    work.prev[:] = qd0  # the velocity "commanded" before the first sample
    work.h[0] = t[1] - t[0] if t.shape[0] > 1 else 1.0  # (the grid is uniform)
    general = general_inverse(scheme.inv, scheme.transpose, red.on, m, dof)
    return _run(tuple(c(a) for a in chain), is_identity(chain.coupling), size_class(m, dof),
                ready_bundle(task), ready_bundle(scheme[:-1]),
                ready_bundle(red) if red.on else None, general, bool(rk4), c(t), 0,
                t.shape[0],
                tuple(c(a) for a in ref), np.array(q0, dtype=np.float64),
                np.array(qd0, dtype=np.float64),
                (float(band.steps), c(band.K), c(band.crossings)), tuple(c(a) for a in limits),
                float(err_tol) ** 2, tuple(outputs), FLAGS, work,
                (e(nx), e(m), e(m)), stages, passage if band.steps > 0 else None)


def size_class(m: int, dof: int) -> tuple[int, ...] | None:
    """The loop's size class (see :func:`~trajik._kernels.laws.singular_and_factor`).

    The square sizes of the 3-joint arm and of a 6-joint pose task get a copy of the loop with
    the size a constant; every other size shares one copy.
    """
    return (0,) * m if m == dof and m in (3, 6) else None


def ready_bundle(bundle):
    """The bundle as a plain tuple of kernel-ready fields (one Numba type for every caller)."""
    return tuple(kernel_ready(v) if isinstance(v, np.ndarray) else v for v in bundle)


@kernel(fastmath={"contract"})
def _run(chain, identity, square, task, scheme, red, general, rk4, t, first, stop, ref, q, qd,
         band_arrays, limits, err_tol2, outputs, FLAGS, work, sample, stages, passage):
    """The loop of :func:`integrate`; ``q``, ``qd`` (the state) are updated in place.

    ``chain``, ``task``, ``scheme`` (without its redundancy), ``band_arrays``, ``limits`` and
    ``outputs`` are the bundles of :mod:`trajik._kernels.packing`; ``identity``: the coupling is
    the identity; ``square`` the size class (:func:`size_class`); ``red`` the
    :class:`~trajik._kernels.packing.RedundancyArrays` or None; ``general`` True when the law
    inverts other than exactly, else None (:func:`~trajik._kernels.laws.general_inverse`);
    ``ref`` the reference rows ``(x_d, xd_d, xdd_d)``, ``work`` a
    :class:`~trajik._kernels.laws.Work`, ``sample`` the task value, error and rate at the
    sample, ``stages`` the :class:`Stages` of RK4 and ``passage`` the :class:`Passage` with the
    band on, else None. Samples ``first`` to ``stop - 1`` of the
    time grid ``t`` are run, their reference rows starting at row 0 of ``ref``; with one more
    time in ``t`` than ``stop`` (an online tracker's step), the state is integrated past the
    last sample and ``FLAGS`` needs that extra entry. The law is evaluated at one call site,
    :func:`~trajik._kernels.laws.evaluate_law` (inlined): stage 0 at the sample (Euler's only
    stage), stages 1-3 inside an RK4 step.
    """
    # Every array here is owned by the caller for the whole call: borrow them all, so that the
    # kernels below take them without reference counting (see trajik._kernels.borrow).
    fixed, axis, kind, coupling, offset = borrowed(chain)
    pos_rows, orient, iseq, rev, A, b = task
    pos_rows, iseq, A, b = borrowed(pos_rows), borrowed(iseq), borrowed(A), borrowed(b)
    law, inv, second, transpose, K, Kp, Kd, Kv, lam_max, eps, vmax = scheme
    # (its arrays too: the law unpacks the scheme at every evaluation, and an owned array
    # there costs two atomic reference counts each time)
    rd = borrowed(red)
    K, Kp, Kd, Kv = borrowed(K), borrowed(Kp), borrowed(Kd), borrowed(Kv)
    vmax, t = borrowed(vmax), borrowed(t)
    xref, vref, aref = borrowed(ref)
    passage_m, K_band, crossings = band_arrays
    q, qd, K_band, crossings = borrowed(q), borrowed(qd), borrowed(K_band), borrowed(crossings)
    Q, QD, QDD, X, E, ED, SIG, MAN, SIGNED, ALPHA, SLACK, SCALE, SAT, STOP = borrowed(outputs)
    lim_lo, lim_hi, lim_C = borrowed(limits)
    FLAGS, w, st, ps = borrowed(FLAGS), borrowed(work), borrowed(stages), borrowed(passage)
    x, e, edot = borrowed(sample)
    # the bundles again, of borrowed arrays, for the law
    task = (pos_rows, orient, iseq, rev, A, b)
    scheme = (law, inv, second, transpose, K, Kp, Kd, Kv, lam_max, eps, vmax)
    N = stop
    dof = q.shape[0]
    m, nx = task_dims(pos_rows, orient, A)
    step = 2 if rk4 else 1
    n_stages = 4 if rk4 else 1
    last_row = xref.shape[0] - 1  # rows past it: the last one (a reference at rest)
    reach = passage_m * (t[1] - t[0]) if t.shape[0] > 1 else 0.0  # the band's half-width in time
    prev_signed = 0.0
    sig = man = detJ = signed = h = sig_s = 0.0
    band = order2 = False
    # RK4 with hard limits: the stages of a step keep its sample's bounds (trajik._kernels.
    # sns); a second-order law holds the sample's acceleration over the step
    w.stage[1] = 1 if rk4 else 0
    enforce = False
    if red is not None:
        enforce = rd[1]  # (RedundancyArrays.enforce)
    held = rk4 and second and enforce
    for n in range(first, stop):
        k = n - first  # the sample's rows in ref start at step * k
        r = min(step * k, last_row)
        for stage in range(n_stages):
            # the state to evaluate, its reference row, and where its task values go
            if stage == 0:
                sq, sqd, rr, sx, se, sed = q, qd, r, x, e, edot
            else:
                c = 0.5 if stage < 3 else 1.0
                rr = min(step * k + (1 if stage < 3 else 2), last_row)
                for j in range(dof):
                    st.q[j] = q[j] + c * h * st.kq[stage - 1, j]
                    st.qd[j] = qd[j] + c * h * st.kv[stage - 1, j] if order2 else qd[j]
                sq, sqd, sx, se, sed = st.q, st.qd, st.x, st.e, st.edot
            fl = 0
            w.stage[0] = stage
            if stage == 0 or not (band or held):
                fl, sig_s, man_s, _, detJ_s = evaluate_law(
                    (fixed, axis, kind, coupling, offset), identity, square, task, scheme, rd,
                    general, sq, sqd, xref[rr], vref[rr], aref[rr], w, sx, se, sed, not rk4)
                if stage == 0:
                    sig, man, detJ = sig_s, man_s, detJ_s
            if stage == 0:
                band = False
                signed = sig
            # (`passage is not None` tests the argument itself: Numba then compiles the passage
            # only for the runs that have one)
            if passage is not None and stage == 0:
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
                # zero and take the velocity-reversing branch; and over a reduced-task window
                for i in range(crossings.shape[0]):
                    if crossings[i, 0] - reach <= t[n] <= crossings[i, 1] + reach:
                        band = True
                prev_signed = signed
            if passage is None:
                pass
            elif band:
                passage_velocity(fixed, axis, kind, coupling, offset,
                                 pos_rows, orient, iseq, rev, A, b, K_band, sq,
                                 xref[rr], vref[rr], aref[rr], ps.u_prev, ps.v_prev,
                                 ps.have_prev, ps.mode, ps.qd_last, w.out, ps.info, w.theta,
                                 w.thetad, w.z, w.o, w.R, w.p, w.Jt6, w.J, ps.Jdt, ps.Jd,
                                 w.drift, sx, se, w.Jt, w.dr)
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
                if (fl & FLAG_SINGULAR) != 0 and passage is None:
                    # the stage landed on a singularity: said at the sample it would reach
                    FLAGS[n + 1] = FLAG_SINGULAR
                    SIG[n + 1] = sig_s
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
            if passage is not None:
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
            if SCALE.shape[0] > 0:
                SCALE[n] = w.scale[0]
                SAT[n] = w.saturated[0]
            bad = (fl & FLAG_SINGULAR) != 0
            for j in range(dof):
                if not np.isfinite(w.out[j]) or abs(QD[n, j]) > DIVERGE_RATE:
                    bad = True
            if bad:
                return n
            if passage is not None:
                for j in range(dof):
                    ps.qd_last[j] = QD[n, j]
            if n == N - 1 and t.shape[0] == N:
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
                elif enforce:
                    # the step's velocity (q moves by h times it), whose acceleration the next
                    # bounds limit (QD keeps the law's velocity at the sample, as without
                    # limits: the online tracker's last sample is then track's)
                    w.prev[j] = (kq[0, j] + 2.0 * kq[1, j] + 2.0 * kq[2, j] + kq[3, j]) / 6.0
        if passage is not None and second and band:
            # hybrid: overwrite the velocity state with the passage velocity at the new state
            rr = min(step * (k + 1), last_row)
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


