"""The steps of a CLIK run that :func:`trajik.track` strings together.

Sampling the reference on the time grid (:func:`sample_reference`), checking the start
(:func:`start_events`), and the compiled loop with the result it leaves (:func:`integrate`).
"""

from __future__ import annotations

import time
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from trajik._kernels import clik as _clik
from trajik._kernels import passage as _passage
from trajik.exceptions import InvalidReference, InvalidScheme, SingularityError, StartMismatch
from trajik.kinematics.tasks import Task, TaskReference
from trajik.models import Chain
from trajik.results.events import EVENT_GAP, Event, limit_events, runs, status_of
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.scheme import Scheme

__all__ = ["INTEGRATORS", "check_error_tolerance", "default_task", "integrate", "passage_steps",
           "sample_reference", "start_events", "time_grid"]

# Whether the compiled loop has run in this process (its first call compiles it or loads it from
# Numba's cache, which the timings should say).
_loop_loaded = False

Integrator = Literal["euler", "rk4"]
_NO_CROSSINGS = np.empty(0)
INTEGRATORS = {"euler": _clik.EULER, "rk4": _clik.RK4}


def time_grid(t_start: float, t_end: float, dt: float) -> NDArray[np.float64]:
    """Samples ``t_start + k dt`` up to ``t_end``; ``dt`` must divide the horizon.

    Raises
    ------
    InvalidScheme
        Naming ``run.dt`` when ``dt`` is not positive or does not divide ``t_end − t_start``.
    """
    dt = _number(dt, "run.dt")
    t_start = _number(t_start, "run.t_start")
    t_end = _number(t_end, "run.t_end")
    if not np.isfinite(dt) or dt <= 0:
        raise InvalidScheme("run.dt", "must be a positive time step (s)", got=dt,
                            expected="e.g. 0.002")
    if not (np.isfinite(t_start) and np.isfinite(t_end)) or t_end <= t_start:
        raise InvalidScheme("run.t_end", "must be after t_start", got=(t_start, t_end))
    horizon = t_end - t_start
    n = round(horizon / dt)
    if n < 1 or abs(n * dt - horizon) > 1e-9 * max(1.0, horizon):
        raise InvalidScheme("run.dt", f"does not divide the horizon {horizon:g} s", got=dt,
                            expected=f"a step such as {horizon / max(n, 1):.6g} s")
    t = np.arange(n + 1, dtype=np.float64)  # t_start + k dt, in place (the same numbers)
    t *= dt
    t += t_start
    return t


def _number(value: Any, field_name: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InvalidScheme(field_name, "must be a number (s)", got=value) from None


def _span(reference: Any, name: str, default: float | None) -> float | None:
    value = getattr(reference, name, None)
    return default if value is None else float(value)


def default_task(samples: Any) -> Task:
    """The task a reference's samples imply: a pose, or a 3-component position."""
    if hasattr(samples, "R"):
        return Task.pose()
    width = np.asarray(samples.x).shape[1]
    if width == 3:
        return Task.position_only()
    raise InvalidReference("task", f"cannot be inferred from a {width}-component reference",
                           expected="pass task=Task(...) (position, pose, euler or a chart)")


def sample_reference(reference: Any, task: Task | None, dt: float, t_start: float | None,
                     t_end: float | None, integrator: str
                     ) -> tuple[NDArray[np.float64], Task, TaskReference]:
    """The time grid (N,), the task, and the reference sampled over the grid in its layout.

    ``t_start``, ``t_end`` default to the reference's span; ``task`` to the one its samples
    imply (:func:`default_task`). RK4 gets the half steps too: rows ``2k`` at ``t[k]``,
    ``2k + 1`` at ``t[k] + dt/2``. A compiled reference held at rest (e.g. a
    :class:`~trajik.references.Hold` of a path) stops at its first sample at rest: that row
    stands for every later one (see :class:`~trajik.kinematics.TaskReference`).

    Raises
    ------
    InvalidScheme
        Naming ``run.integrator`` or ``run.dt`` (see :func:`time_grid`).
    InvalidReference
        The reference has no end time, or is not finite somewhere on the grid.
    """
    if integrator not in INTEGRATORS:
        raise InvalidScheme("run.integrator", "unknown integrator", got=integrator,
                            expected="'euler' or 'rk4'")
    if not callable(getattr(reference, "sample", None)):
        raise InvalidReference("reference", "is not a reference (no sample(t) method)",
                               got=type(reference).__name__,
                               expected="a trajik.references object, e.g. PathReference, "
                               "SampledReference.from_csv or FormulaReference")
    t0 = _span(reference, "t_start", 0.0) if t_start is None else _number(t_start, "run.t_start")
    t1 = _span(reference, "t_end", None) if t_end is None else _number(t_end, "run.t_end")
    if t1 is None:
        raise InvalidReference("t_end", "the reference has no end time", expected="t_end=...")
    assert t0 is not None
    t = time_grid(t0, t1, dt)
    t_ref = t if integrator == "euler" else np.asarray(t0 + 0.5 * dt * np.arange(2 * len(t) - 1),
                                                       dtype=np.float64)
    if task is None:
        task = default_task(reference.sample(t_ref[:1]))
    program = getattr(reference, "_program", None)
    filled = task._sample_program(program, t_ref) if program is not None else None
    if filled is not None:  # a compiled reference, sampled straight into the task's layout
        ref, bad = filled
        if bad >= 0:
            _check_reference(ref)  # names the first sample that is not finite
        return t, task, ref
    held = getattr(reference, "sample_adapted", None)
    # a hold adapts its moving span only, then holds the task's rows (fewer, smaller copies)
    ref = held(t_ref, task.adapt) if held else task.adapt(reference.sample(t_ref))
    _check_reference(ref)
    return t, task, ref


# A smallest singular value above this (task units) at the start cannot be 1e-10 of the largest
# for any chain of sane size (largest < 1e4): the run's own first sample settles the start.
_SURELY_REGULAR = 1e-6


def start_events(chain: Chain, task: Task, scheme: Scheme, q_start: NDArray[np.float64],
                 x_start: NDArray[np.float64], t0: float, tolerance: float,
                 allow_error: bool, first: tuple[NDArray[np.float64], float] | None = None
                 ) -> tuple[float, list[Event]]:
    """Check the start: ``(||x_d(t0) − f(q0)||, [a start-error event when allowed])``.

    ``first``: the task error (m,) and smallest singular value at the first sample of a run
    already made from ``q_start``; the start is then evaluated again only when that singular
    value is small.

    Raises
    ------
    StartMismatch
        ``f(q0)`` is farther than ``tolerance`` from ``x_start`` and ``allow_error`` is False.
    SingularityError
        The task Jacobian is singular at ``q_start`` for a law that inverts it exactly.
    """
    J = None
    if first is not None and first[1] > _SURELY_REGULAR:
        e0 = first[0]
    else:
        start = task.evaluate(chain, q_start, x_ref=x_start)
        e0, J = start.e, start.J
    start_err = float(np.linalg.norm(e0))
    events: list[Event] = []
    if start_err > tolerance:
        msg = (f"f(q0) is {start_err:.3g} from x_d({t0:g} s) (tolerance {tolerance:g})")
        if not allow_error:
            raise StartMismatch(f"q0: {msg}; fix q0 (trajik.schemes.solve_ik finds one), or "
                                "pass allow_start_error=True to let the loop close the gap")
        events.append(Event("start-error", msg, t0, t0, 0, 0, start_err))
    uses_inverse = scheme.law not in ("transpose", "second-order-transpose")
    if J is not None and uses_inverse and scheme.inverse in ("exact", "pinv"):
        sv = np.linalg.svd(J, compute_uv=False)
        if sv[-1] <= 1e-10 * max(sv[0], 1e-300):
            raise SingularityError(
                f"q0: the task Jacobian is singular at the start configuration (smallest "
                f"singular value {sv[-1]:.3g}); start away from the singularity, or use "
                "inverse='dls-adaptive' or a transpose law")
    return start_err, events


def check_error_tolerance(error_tolerance: float) -> None:
    """Refuse a task-error tolerance that is not a positive number, naming the setting."""
    try:
        ok = bool(np.isfinite(error_tolerance) and error_tolerance > 0)
    except TypeError:
        ok = False
    if not ok:
        raise InvalidScheme("run.error_tolerance", "must be a positive number (task units)",
                            got=error_tolerance, expected="e.g. 0.01")


def integrate(chain: Chain, task: Task, scheme: Scheme, t: NDArray[np.float64],
              ref: TaskReference, q_start: NDArray[np.float64], qd_start: NDArray[np.float64],
              integrator: str, window: float, error_tolerance: float,
              events: list[Event], info: dict[str, Any],
              crossings: NDArray[np.float64] | None = None,
              reduce: bool = False) -> JointTrajectory:
    """Run the compiled loop over the sampled reference and build the result.

    ``ref`` is the reference in the task's layout (:meth:`Task.adapt`), ``window`` the passage
    half-width in steps (0: no passage), ``events`` those found before the run and ``info`` the
    run's description, completed with the timings. The result's events are in time order.
    ``crossings``: times (s) of crossings an analysis predicted; with the passage on, the band
    covers each of them whatever the run's own sigma does. ``reduce``: the band drops the
    task's component along the left null vector instead of passing (the reduced task).
    """
    check_error_tolerance(error_tolerance)
    dof = chain.dof
    events = list(events)
    assert chain.limits is not None
    P = chain.packed
    T = task.packed(dof)
    S = scheme.packed(task.m, dof, chain.limits.velocity)
    N = len(t)
    Q = np.empty((N, dof))
    QD = np.empty((N, dof))
    QDD = np.empty((N, dof))
    X = np.empty((N, task.nx))
    E = np.empty((N, task.m))
    ED = np.empty((N, task.m))
    SIG = np.empty(N)
    MAN = np.empty(N)
    FLAGS = np.zeros(N, dtype=np.int64)
    n_passage = N if window > 0 else 0  # the passage's own outputs: only with it on
    SIGNED = np.empty(n_passage)
    ALPHA = np.empty((n_passage, 2))
    lim_lo, lim_hi, lim_C = chain.limits.packed
    SLACK = np.empty((N, lim_lo.size))
    STOP = np.zeros(1)
    K_band = np.zeros(task.m)
    if window > 0 and scheme.law == "inverse":
        K_band = S.K
    elif window > 0 and scheme.law == "resolved-acceleration":
        K_band = S.Kp / S.Kd  # the first-order gain with the same error time constant
    global _loop_loaded
    warm = _loop_loaded  # False: this call compiles the loop or loads it from the cache
    tic = time.perf_counter()
    n = _clik.integrate(P.fixed, P.axis, P.kind, P.coupling, P.offset,
                        T.pos_rows, T.orient, T.iseq, T.rev, T.A, T.b,
                        S.law, S.inv, S.K, S.Kp, S.Kd, S.Kv, S.lam_max, S.eps, S.null_gain,
                        S.q_rest, S.vmax, INTEGRATORS[integrator], t,
                        np.ascontiguousarray(ref.x), np.ascontiguousarray(ref.xd),
                        np.ascontiguousarray(ref.xdd), q_start, qd_start, float(window), K_band,
                        _NO_CROSSINGS if crossings is None else np.asarray(crossings, float),
                        lim_lo, lim_hi, lim_C, error_tolerance,
                        Q, QD, QDD, X, E, ED, SIG, MAN, FLAGS, SIGNED, ALPHA, SLACK, STOP,
                        mode=_passage.REDUCED if reduce else (
                            _passage.PASSAGE if scheme.is_second_order else _passage.BLENDED))
    loop_s = time.perf_counter() - tic
    _loop_loaded = True
    status = "ok"
    if n < N:
        if n == 0:
            raise SingularityError(
                f"q0: the task Jacobian is singular (or the law diverges) at the start "
                f"configuration (smallest singular value {SIG[0]:.3g}); start away from the "
                "singularity, or use inverse='dls-adaptive' or a transpose law")
        status = "diverged"
        value = float(SIG[n])
        if FLAGS[n] & _clik.FLAG_JUMP:
            value = float(STOP[0])
            reason = (f"the joints jumped at {value:.3g} per second within one step (an "
                      "integration stage hit a singularity)")
        elif FLAGS[n] & _clik.FLAG_SINGULAR:
            reason = "the generalised inverse failed (singular task Jacobian)"
        else:
            reason = f"joint speeds exceeded {_clik.DIVERGE_RATE:g} or became non-finite"
        events.append(Event("diverged", f"{reason}; the trajectory stops at the sample before",
                            float(t[n]), float(t[n]), n, n, value))
        sl = slice(0, n)
        t, Q, QD, QDD, X, E, ED = t[sl], Q[sl], QD[sl], QDD[sl], X[sl], E[sl], ED[sl]
        SIG, MAN, FLAGS = SIG[sl], MAN[sl], FLAGS[sl]
        SIGNED, ALPHA, SLACK = SIGNED[sl], ALPHA[sl], SLACK[sl]
    bits = int(np.bitwise_or.reduce(FLAGS)) if len(FLAGS) else 0  # what to look for
    # A second-order law's qdd is its output, finite at every sample the loop kept (it stops
    # at one that is not); first-order laws and the passage band may leave it undefined.
    may_lack_qdd = not scheme.is_second_order or bits & _clik.FLAG_BAND
    if may_lack_qdd and not np.isfinite(QDD).all():
        # The transpose law and the passage band have no closed form for qdd there:
        # differentiate the velocity (central differences).
        missing = ~np.all(np.isfinite(QDD), axis=1)
        fd = np.asarray(np.gradient(QD, t, axis=0)) if len(t) > 1 else np.zeros_like(QD)
        QDD = np.where(missing[:, None], fd, QDD)
    events += _flag_events(t, FLAGS, SIG, scheme, bits, passage_on=window > 0)
    if bits & _clik.FLAG_TASK_ERROR:
        events += _error_events(t, E, FLAGS, error_tolerance)
    if window > 0:
        events += _crossing_events(t, FLAGS, SIGNED, ALPHA)
    if bits & (_clik.FLAG_LIMIT | _clik.FLAG_OVERSPEED):
        events += limit_events(t, SLACK, chain.limits.limit_names, QD, chain.limits.velocity,
                                chain.coordinates or ())
    events.sort(key=lambda ev: (ev.index_start, ev.index_end))
    status = status_of(events, diverged=status == "diverged")
    info = {**info, "timings": {"loop_s": loop_s, "us_per_step": 1e6 * loop_s / max(N, 1),
                                "includes_jit_compile_or_cache_load": not warm}}
    return JointTrajectory(
        t=t, q=Q, qd=QD, qdd=QDD, x=X, e=E, edot=ED, sigma=SIG, manipulability=MAN,
        limit_slack=SLACK, flags=FLAGS, coordinates=tuple(chain.coordinates or ()),
        prismatic=tuple(bool(b) for b in chain.is_prismatic),
        task_coordinates=task.coordinate_names, limit_names=chain.limits.limit_names,
        status=status, events=tuple(events), info=info,
    )


def passage_steps(scheme: Scheme, task: Task, dof: int, integrator: str, passage: bool,
                  window: float | None) -> float:
    """The passage band's half-width in steps (0 with the passage off), validated.

    Raises
    ------
    InvalidScheme
        The passage is asked for a redundant task or a law it does not serve, or ``window`` is
        given without it or is not positive.
    """
    if not passage:
        if window is not None:
            raise InvalidScheme("run.passage_window", "given without passage=True", got=window)
        return 0.0
    if task.m != dof:
        raise InvalidScheme("run.passage", f"the generic passage needs a square task Jacobian "
                            f"(task {task.m} x {dof} joints)",
                            expected="a non-redundant task, or passage off")
    if scheme.law not in ("resolved-rate", "inverse", "resolved-acceleration") or (
        scheme.inverse != "exact"
    ):
        raise InvalidScheme("run.passage", "the generic passage works with the exact inverse "
                            "of the laws resolved-rate, inverse and resolved-acceleration",
                            got=f"{scheme.law} / {scheme.inverse}")
    if window is None:
        return 1.0 if integrator == "rk4" else 8.0
    if not np.isfinite(window) or window <= 0:
        raise InvalidScheme("run.passage_window", "must be a positive number of steps",
                            got=window)
    return float(window)


def _crossing_events(t: NDArray[np.float64], flags: NDArray[np.int64],
                     signed: NDArray[np.float64], alpha: NDArray[np.float64]) -> list[Event]:
    out: list[Event] = []
    for a, b in runs((flags & _clik.FLAG_BAND) != 0):
        seg = signed[max(a - 1, 0):b + 2]
        ts = t[max(a - 1, 0):b + 2]
        k = np.flatnonzero(np.sign(seg[:-1]) * np.sign(seg[1:]) <= 0)
        if k.size:
            i = int(k[0])
            s0, s1 = seg[i], seg[i + 1]
            t_cross = float(ts[i] if s0 == s1 else ts[i] + (ts[i + 1] - ts[i]) * s0 / (s0 - s1))
            where = f"crossed sigma = 0 at t = {t_cross:.6g} s"
        else:
            t_cross = float("nan")
            where = "entered the band without crossing (turned back)"
        mid = (a + b) // 2
        other = alpha[mid, 1]
        branch = (f"null velocity alpha = {alpha[mid, 0]:.4g}"
                  + (f", other root {other:.4g} (velocity-reversing branch not taken)"
                     if np.isfinite(other) else ", no second finite root (kernel-tangent)"))
        no_root = bool(np.any(flags[a:b + 1] & _clik.FLAG_NO_ROOT))
        if no_root:
            branch += "; no real root at some samples: the vertex was taken (inexact)"
        out.append(Event("singular-crossing", f"{where}; {branch}", float(t[a]), float(t[b]),
                         a, b, t_cross, "warning" if no_root else "info"))
    return out


def _check_reference(ref: TaskReference) -> None:
    for name, arr in (("x", ref.x), ("xd", ref.xd), ("xdd", ref.xdd)):
        # a sum is NaN or inf when an entry is (one pass, no temporary); only then (or on an
        # overflow of huge finite values) look at the entries
        if not np.isfinite(np.sum(arr)) and not np.all(np.isfinite(arr)):
            k = int(np.argmax(~np.isfinite(arr).all(axis=1)))
            raise InvalidReference(f"reference.{name}", f"is not finite at sample {k}",
                                   expected="a reference defined over the whole horizon")


def _error_events(t: NDArray[np.float64], e: NDArray[np.float64], flags: NDArray[np.int64],
                  tolerance: float) -> list[Event]:
    out: list[Event] = []
    for a, b in runs((flags & _clik.FLAG_TASK_ERROR) != 0, EVENT_GAP):
        worst = float(np.sqrt(np.einsum("ij,ij->i", e[a:b + 1], e[a:b + 1])).max())
        out.append(Event("task-error", f"||e|| above {tolerance:g} (max {worst:.3g}): the "
                         "reference may leave the workspace, or the scheme cannot keep up",
                         float(t[a]), float(t[b]), a, b, worst))
    return out


def _flag_events(t: NDArray[np.float64], flags: NDArray[np.int64], sigma: NDArray[np.float64],
                 scheme: Scheme, bits: int, passage_on: bool) -> list[Event]:
    out: list[Event] = []
    table = (
        (_clik.FLAG_SINGULAR, "singular", "the generalised inverse failed"),
        (_clik.FLAG_NEAR_SINGULAR, "near-singular",
         f"smallest singular value below threshold {scheme.threshold:g}"),
        (_clik.FLAG_GIMBAL, "gimbal-lock", "Euler-angle representation singular"),
        (_clik.FLAG_VELOCITY_LIMIT, "velocity-limit",
         "joint velocity scaled down to honour its limit"),
    )
    for bit, kind, text in table:
        if not bits & bit:
            continue
        for a, b in runs((flags & bit) != 0, EVENT_GAP):
            smin = float(sigma[a:b + 1].min())
            # With the passage on, near-singular stretches are the passage's business: the
            # crossing event says whether it was exact.
            severity = "info" if passage_on and kind == "near-singular" else "warning"
            out.append(Event(kind, f"{text} (min sigma {smin:.3g})", float(t[a]), float(t[b]),
                             a, b, smin, severity))
    return out
