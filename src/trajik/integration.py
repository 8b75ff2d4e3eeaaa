"""The run layer below :func:`trajik.track`: sample a reference on a time grid, integrate.

:func:`sample_reference` lays a reference on the grid in a task's layout, :func:`integrate` runs
the compiled loop (:mod:`trajik._kernels.loop`) over it and builds the
:class:`~trajik.results.JointTrajectory` with its events, and :func:`solve_grid` does both: the
call the singularity analysis and the inversion algorithm make (no start check, no passage
planning: those are :func:`trajik.track`'s). :func:`check_start` measures the start.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import flags as _flags
from trajik._kernels import loop as _loop
from trajik._kernels.packing import BandArrays, LimitArrays, Outputs
from trajik._version import __version__
from trajik.exceptions import (
    InvalidInput,
    InvalidReference,
    InvalidScheme,
    InvalidTask,
    SingularityError,
    StartMismatch,
)
from trajik.kinematics.tasks import Task, TaskReference
from trajik.models import Chain
from trajik.results.events import EVENT_GAP, Event, limit_events, runs, status_of
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.scheme import Scheme

__all__ = ["INTEGRATORS", "Band", "Sampled", "Tolerances", "build_result", "check_limited_start",
           "check_start", "check_task", "default_task", "integrate", "output_buffers",
           "run_settings", "sample_reference", "saturation_events", "solve_grid", "time_grid"]

# Whether the compiled loop has run in this process (its first call compiles it or loads it from
# Numba's cache, which the timings should say).
_loop_loaded = False

Integrator = Literal["euler", "rk4"]
INTEGRATORS = ("euler", "rk4")
_NO_CROSSINGS = np.empty((0, 2))


class Band(NamedTuple):
    """The singular passage's band for :func:`integrate`.

    Planned by :func:`trajik.singular.passage.plan`.

    Attributes
    ----------
    steps : float
        Half-width in steps around a predicted zero of the signed smallest singular value.
    gain : ndarray, shape (m,)
        First-order gain (1/s) of the passage velocity inside the band.
    crossings : ndarray, shape (n, 2)
        Intervals ``[start, end]`` (s) the band covers, whatever the run's own sigma does:
        ``[t0, t0]`` for a crossing an analysis predicted, a window of the reduced task.
    mode : int
        :data:`trajik._kernels.passage.PASSAGE` (the singular root, corrected to first order
        in sigma) or ``REDUCED`` (the component along the left null vector dropped: the
        reduced task of an inadmissible crossing).
    """

    steps: float
    gain: NDArray[np.float64]
    crossings: NDArray[np.float64]
    mode: int = 0


@dataclass(frozen=True)
class Tolerances:
    """How far a run may be from its reference: at the start, and along the way.

    Parameters
    ----------
    start : float
        Largest accepted ``||x_d(t_start) - f(q0)||`` (task units: m, rad).
    task_error : float
        A ``task-error`` event marks the stretches where ``||e||`` exceeds this (task units):
        the reference may leave the workspace, or the scheme cannot keep up.
    allow_start_error : bool
        Continue (and record a ``start-error`` event) when the start is off by more than
        ``start``: the loop closes the gap.

    Examples
    --------
    >>> Tolerances(start=1e-4).task_error
    0.01
    """

    start: float = 1e-6
    task_error: float = 1e-2
    allow_start_error: bool = False

    def __post_init__(self) -> None:
        for name in ("start", "task_error"):
            object.__setattr__(self, name, validation.real(
                getattr(self, name), f"tolerances.{name}", positive=True, error=InvalidScheme))
        if not isinstance(self.allow_start_error, (bool, np.bool_)):
            raise InvalidScheme("tolerances.allow_start_error", "must be True or False",
                                got=self.allow_start_error)


def run_settings(chain: Any, scheme: Any, tolerances: Any
                 ) -> tuple[Chain, Scheme, Tolerances]:
    """The objects of a run checked: ``(chain, scheme, tolerances)`` with the defaults filled.

    Raises
    ------
    InvalidInput, InvalidScheme
        Naming ``chain``, ``scheme`` or ``tolerances`` when one is of the wrong type.
    """
    if not isinstance(chain, Chain):
        raise InvalidInput("chain", "is not a Chain", got=type(chain).__name__,
                           expected="a trajik.Chain, e.g. trajik.presets.puma560_arm()")
    scheme = Scheme() if scheme is None else scheme
    if not isinstance(scheme, Scheme):
        raise InvalidScheme("scheme", "is not a Scheme", got=repr(scheme)[:40],
                            expected='trajik.Scheme(law=...), e.g. Scheme("eq11")')
    tolerances = Tolerances() if tolerances is None else tolerances
    if not isinstance(tolerances, Tolerances):
        raise InvalidScheme("tolerances", "is not a Tolerances", got=type(tolerances).__name__,
                            expected="trajik.Tolerances(start=..., task_error=...)")
    return chain, scheme, tolerances


def check_task(task: Any) -> Task | None:
    """``task`` when it is a :class:`~trajik.Task` or None, else an error naming ``task``.

    A task name where the object belongs (``task="position"``) was an AttributeError deep in
    the sampling.
    """
    if task is None or isinstance(task, Task):
        return task
    raise InvalidTask("task", "is not a Task", got=repr(task)[:40],
                      expected="a trajik.Task, e.g. Task.position_only() or Task.pose()")


class Sampled(NamedTuple):
    """A reference laid on a time grid ``t`` (N,) of step ``dt``.

    With the task, the rows in its layout (:class:`~trajik.kinematics.TaskReference`) and the
    integrator they are laid for.
    """

    t: NDArray[np.float64]
    dt: float
    task: Task
    ref: TaskReference
    integrator: str


def time_grid(t_start: float, t_end: float, dt: float) -> NDArray[np.float64]:
    """Samples ``t_start + k dt`` up to ``t_end``; ``dt`` must divide the horizon.

    Raises
    ------
    InvalidScheme
        Naming ``dt`` when it is not positive or does not divide ``t_end - t_start``.

    Examples
    --------
    >>> time_grid(0.0, 0.01, 0.005)
    array([0.   , 0.005, 0.01 ])
    """
    t_start = validation.real(t_start, "t_start", error=InvalidScheme)
    t_end = validation.real(t_end, "t_end", error=InvalidScheme)
    dt = validation.time_step(dt, "dt", largest_time=max(abs(t_start), abs(t_end)),
                              error=InvalidScheme)
    if t_end <= t_start:
        raise InvalidScheme("t_end", "must be after t_start", got=(t_start, t_end))
    horizon = t_end - t_start
    n = round(horizon / dt)
    validation.guard_samples(n + 1, _BYTES_PER_SAMPLE, "dt", error=InvalidScheme)
    if n < 1 or abs(n * dt - horizon) > 1e-9 * max(1.0, horizon):
        raise InvalidScheme("dt", f"does not divide the horizon {horizon:g} s", got=dt,
                            expected=f"a step such as {horizon / max(n, 1):.6g} s")
    t = np.arange(n + 1, dtype=np.float64)  # t_start + k dt, in place (the same numbers)
    t *= dt
    t += t_start
    return t


# What a sample of a run takes (a 7-joint pose task, RK4): the outputs and the reference rows.
_BYTES_PER_SAMPLE = 800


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
                     t_end: float | None, integrator: str) -> Sampled:
    """The reference sampled over the grid ``t_start + k dt`` in the task's layout.

    ``t_start``, ``t_end`` default to the reference's span; ``task`` to the one its samples
    imply (:func:`default_task`). RK4 gets the half steps too: rows ``2k`` at ``t[k]``,
    ``2k + 1`` at ``t[k] + dt/2``. A compiled reference held at rest (e.g. a
    :class:`~trajik.references.Hold` of a path) stops at its first sample at rest: that row
    stands for every later one (see :class:`~trajik.kinematics.TaskReference`).

    Raises
    ------
    InvalidScheme
        Naming ``integrator`` or ``dt`` (see :func:`time_grid`).
    InvalidReference
        The reference has no end time, or is not finite somewhere on the grid.
    """
    if integrator not in INTEGRATORS:
        raise InvalidScheme("integrator", "unknown integrator", got=integrator,
                            expected="'euler' or 'rk4'")
    task = check_task(task)
    if not callable(getattr(reference, "sample", None)):
        raise InvalidReference("reference", "is not a reference (no sample(t) method)",
                               got=type(reference).__name__,
                               expected="a trajik.references object, e.g. PathReference, "
                               "SampledReference.from_csv or FormulaReference")
    t0 = (_span(reference, "t_start", 0.0) if t_start is None else
          validation.real(t_start, "t_start", error=InvalidScheme))
    t1 = (_span(reference, "t_end", None) if t_end is None else
          validation.real(t_end, "t_end", error=InvalidScheme))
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
        return Sampled(t, float(dt), task, ref, integrator)
    held = getattr(reference, "sample_adapted", None)
    # a hold adapts its moving span only, then holds the task's rows (fewer, smaller copies)
    ref = held(t_ref, task.adapt) if held else task.adapt(reference.sample(t_ref))
    if held is None:  # a reference of the user's own: one row per time asked, exactly
        for name, arr in zip(("x", "xd", "xdd"), ref, strict=True):
            validation.array(arr, f"reference.sample(t).{name}", shape=(len(t_ref), None),
                             finite=False, error=InvalidReference)
    _check_reference(ref)
    return Sampled(t, float(dt), task, ref, integrator)


# A smallest singular value above this (task units) at the start cannot be 1e-10 of the largest
# for any chain of sane size (largest < 1e4): the run's own first sample settles the start.
_SURELY_REGULAR = 1e-6


def check_start(chain: Chain, sampled: Sampled, scheme: Scheme, q_start: NDArray[np.float64],
                tolerances: Tolerances, first: tuple[NDArray[np.float64], float] | None = None
                ) -> tuple[float, list[Event]]:
    """Check the start: ``(||x_d(t0) - f(q0)||, [a start-error event when allowed])``.

    ``first``: the task error (m,) and smallest singular value at the first sample of a run
    already made from ``q_start``; the start is then evaluated again only when that singular
    value is small.

    Raises
    ------
    StartMismatch
        ``f(q0)`` is farther than ``tolerances.start`` from the reference's first sample and
        ``tolerances.allow_start_error`` is False.
    SingularityError
        The task Jacobian is singular at ``q_start`` for a law that inverts it exactly.
    """
    task, t0 = sampled.task, float(sampled.t[0])
    J = None
    if first is not None and first[1] > _SURELY_REGULAR:
        e0 = first[0]
    else:
        start = task.evaluate(chain, q_start, x_ref=sampled.ref.x[0])
        e0, J = start.e, start.J
    start_err = float(np.linalg.norm(e0))
    events: list[Event] = []
    if start_err > tolerances.start:
        msg = (f"f(q0) is {start_err:.3g} from x_d({t0:g} s) (tolerance {tolerances.start:g})")
        if not tolerances.allow_start_error:
            raise StartMismatch(f"q0: {msg}; fix q0 (trajik.solve_ik finds one), or pass "
                                "tolerances=Tolerances(allow_start_error=True) to let the loop "
                                "close the gap")
        events.append(Event("start-error", msg, t0, t0, 0, 0, start_err))
    if J is not None and scheme.law_spec.inverts and scheme.inverse in ("exact", "pinv"):
        sv = np.linalg.svd(J, compute_uv=False)
        if sv[-1] <= 1e-10 * max(sv[0], 1e-300):
            raise SingularityError(
                f"q0: the task Jacobian is singular at the start configuration (smallest "
                f"singular value {sv[-1]:.3g}); start away from the singularity, or use "
                "inverse='dls-adaptive' or a transpose law")
    return start_err, events


def solve_grid(chain: Chain, reference: Any, scheme: Scheme, *, q0: ArrayLike, dt: float,
               qd0: ArrayLike | None = None, task: Task | None = None,
               t_start: float | None = None, t_end: float | None = None,
               integrator: Integrator = "euler", task_error: float = 1e-2) -> JointTrajectory:
    """Sample ``reference`` on the grid and integrate ``scheme`` from ``q0``.

    No start check and no passage; the arguments as for :func:`trajik.track`.

    The singularity analysis's prediction run and the inversion algorithm's regular pieces are
    such runs; a user wants :func:`trajik.track`.
    """
    sampled = sample_reference(reference, task, dt, t_start, t_end, integrator)
    q_start = chain.check_q(q0, "q0")
    qd_start = np.zeros(chain.dof) if qd0 is None else chain.check_q(qd0, "qd0")
    return integrate(chain, scheme, sampled, q_start, qd_start, task_error=task_error)


def integrate(chain: Chain, scheme: Scheme, sampled: Sampled, q_start: NDArray[np.float64],
              qd_start: NDArray[np.float64], *, band: Band | None = None,
              task_error: float = 1e-2) -> JointTrajectory:
    """Run the compiled loop over the sampled reference and build the result.

    ``band``: the singular passage's (None: no passage). The result's ``info`` describes the
    run (chain, task, scheme, integrator, dt, timings) and its events are in time order.
    """
    task_error = validation.real(task_error, "task_error", positive=True, error=InvalidScheme)
    task, t, ref = sampled.task, sampled.t, sampled.ref
    dof = chain.dof
    assert chain.limits is not None
    red = scheme.redundancy(chain, task)
    if red.enforce:
        check_limited_start(chain, sampled.integrator, sampled.dt, q_start, qd_start,
                            scheme.is_second_order)
    N = len(t)
    out = output_buffers(chain, task, N, passage=band is not None, limits=red.enforce)
    FLAGS = np.zeros(N, dtype=np.int64)
    packed_band = (BandArrays(0.0, np.zeros(task.m), _NO_CROSSINGS) if band is None else
                   BandArrays(float(band.steps), np.asarray(band.gain, dtype=np.float64),
                              np.asarray(band.crossings, dtype=np.float64).reshape(-1, 2),
                              int(band.mode)))
    global _loop_loaded
    warm = _loop_loaded  # False: this call compiles the loop or loads it from the cache
    tic = time.perf_counter()
    n = _loop.integrate(chain.packed, task.packed(dof),
                        scheme.packed(task.m, dof, chain.limits.velocity, red),
                        sampled.integrator == "rk4", t, (ref.x, ref.xd, ref.xdd), q_start,
                        qd_start, packed_band, LimitArrays(*chain.limits.packed), task_error,
                        out, FLAGS)
    loop_s = time.perf_counter() - tic
    _loop_loaded = True
    if n == 0:
        raise SingularityError(
            f"q0: the task Jacobian is singular (or the law diverges) at the start "
            f"configuration (smallest singular value {out.SIG[0]:.3g}); start away from "
            "the singularity, or use inverse='dls-adaptive' or a transpose law")
    timings = {"loop_s": loop_s, "us_per_step": 1e6 * loop_s / max(N, 1),
               "includes_jit_compile_or_cache_load": not warm}
    return build_result(chain, scheme, task, sampled.integrator, sampled.dt, t, out, FLAGS, n,
                        task_error, band, timings)


def output_buffers(chain: Chain, task: Task, N: int, passage: bool = False,
                   limits: bool = False) -> Outputs:
    """Fresh (uninitialised) loop outputs for ``N`` samples.

    The passage's own only with ``passage``, the hard limits' (task scale, saturated joints)
    only with ``limits``.
    """
    assert chain.limits is not None
    dof, n_band, n_sns, e = chain.dof, N if passage else 0, N if limits else 0, np.empty
    return Outputs(Q=e((N, dof)), QD=e((N, dof)), QDD=e((N, dof)), X=e((N, task.nx)),
                   E=e((N, task.m)), ED=e((N, task.m)), SIG=e(N), MAN=e(N), SIGNED=e(n_band),
                   ALPHA=e((n_band, 2)), SLACK=e((N, len(chain.limits.limit_names))),
                   SCALE=e(n_sns), SATURATED=np.zeros(n_sns, dtype=np.int64), STOP=np.zeros(1))


def build_result(chain: Chain, scheme: Scheme, task: Task, integrator: str, dt: float,
                 t: NDArray[np.float64], out: Outputs, FLAGS: NDArray[np.int64], n: int,
                 task_error: float, band: Band | None = None,
                 timings: dict[str, Any] | None = None) -> JointTrajectory:
    """The :class:`~trajik.results.JointTrajectory` of the loop's first ``n`` samples.

    ``n`` below ``len(t)``: the run diverged at sample ``n`` (``FLAGS[n]`` and ``out`` say
    why). Events come from the per-sample flags, in time order.
    """
    assert chain.limits is not None
    events: list[Event] = []
    diverged = n < len(t)
    if diverged:
        events.append(_divergence(t, n, FLAGS, out))
    t, FLAGS = t[:n], FLAGS[:n]
    out = out._replace(**{k: v[:n] for k, v in out._asdict().items() if k != "STOP"})
    Q, QD, QDD, X, E, ED, SIG, MAN, SIGNED, ALPHA, SLACK, SCALE, SAT, _ = out
    bits = int(np.bitwise_or.reduce(FLAGS)) if len(FLAGS) else 0  # what to look for
    # A second-order law's qdd is its output, finite at every sample the loop kept (it stops
    # at one that is not); first-order laws and the passage band may leave it undefined.
    may_lack_qdd = not scheme.is_second_order or bits & _flags.FLAG_BAND
    if may_lack_qdd and not np.isfinite(QDD).all():
        # The transpose law and the passage band have no closed form for qdd there:
        # differentiate the velocity (central differences).
        missing = ~np.all(np.isfinite(QDD), axis=1)
        fd = np.asarray(np.gradient(QD, t, axis=0)) if len(t) > 1 else np.zeros_like(QD)
        QDD = np.where(missing[:, None], fd, QDD)
    events += _flag_events(t, FLAGS, SIG, scheme, bits, passage_on=band is not None)
    if bits & _flags.FLAG_TASK_ERROR:
        events += _error_events(t, E, FLAGS, task_error)
    if band is not None:
        events += _crossing_events(t, FLAGS, SIGNED, ALPHA)
    if bits & (_flags.FLAG_SATURATED | _flags.FLAG_TASK_SCALED):
        events += saturation_events(t, FLAGS, SCALE, SAT, tuple(chain.limits.names))
    if bits & (_flags.FLAG_LIMIT | _flags.FLAG_OVERSPEED):
        events += limit_events(t, SLACK, chain.limits.limit_names, QD, chain.limits.velocity,
                                chain.coordinates or ())
    events.sort(key=lambda ev: (ev.index_start, ev.index_end))
    info: dict[str, Any] = {
        "trajik_version": __version__, "chain": chain.name, "task": task.describe(),
        "scheme": scheme.describe(chain, task), "integrator": integrator, "dt": dt,
        "passage_window": 0.0 if band is None else float(band.steps)}
    if timings is not None:
        info["timings"] = timings
    return JointTrajectory(
        t=t, q=Q, qd=QD, qdd=QDD, x=X, e=E, edot=ED, sigma=SIG, manipulability=MAN,
        limit_slack=SLACK, flags=FLAGS, coordinates=tuple(chain.coordinates or ()),
        prismatic=tuple(bool(b) for b in chain.is_prismatic),
        task_coordinates=task.coordinate_names, limit_names=chain.limits.limit_names,
        status=status_of(events, diverged=diverged), events=tuple(events), info=info,
        task_scale=SCALE if scheme.enforce_limits else None,
    )


def check_limited_start(chain: Chain, integrator: str, dt: float,
                        q_start: NDArray[np.float64], qd_start: NDArray[np.float64],
                        second_order: bool) -> None:
    """Check that a run with hard limits can start: inside them, and able to brake in time.

    ``integrator`` and ``dt`` (s) are the run's: the first step's position depends on them.

    Raises
    ------
    OutsideLimits
        Naming ``q0``, each joint outside and by how much, and pointing to ``trajik.solve_ik``.
    InvalidInput
        Naming ``qd0`` when a joint starts faster than its velocity limit, or so fast towards a
        bound that its acceleration limit cannot stop it in time (the first step is
        infeasible).
    """
    lim = chain.limits
    assert lim is not None
    lim.check_inside(q_start, "q0")
    vmax, amax = lim.rate_bounds()
    h = dt
    # a second-order law under RK4 holds its acceleration over the step (q moves at once);
    # under Euler the first step's q is q0 + h qd0 whatever it commands
    held = second_order and integrator == "rk4"
    for j, name in enumerate(lim.names):
        v = float(qd_start[j])
        if abs(v) > vmax[j]:
            raise InvalidInput("qd0", f"{name} starts at {v:.6g}, beyond its velocity limit "
                               f"{vmax[j]:g}", got=qd_start.tolist(),
                               expected="a start velocity within the limits")
        if not np.isfinite(amax[j]) or v == 0.0:
            continue
        # the distance to the bound ahead after the first step, and the braking it needs
        q1 = q_start[j] + (h * v if second_order and not held else 0.0)
        room = (lim.upper[j] - q1) if v > 0 else (q1 - lim.lower[j])
        speed = abs(v) - (0.0 if second_order else amax[j] * h)
        slack = 0.0 if held else 0.5 * amax[j] * h
        if speed > 0 and (speed + slack) ** 2 > 2.0 * amax[j] * max(room, 0.0):
            raise InvalidInput("qd0", f"{name} cannot stop before its limit: {abs(v):.6g} at "
                               f"{max(room, 0.0):.6g} from the bound needs more than its "
                               f"acceleration limit {amax[j]:g}", got=qd_start.tolist(),
                               expected="a slower start velocity, or a start farther from the "
                               "bound")


def saturation_events(t: NDArray[np.float64], flags: NDArray[np.int64],
                      scale: NDArray[np.float64], saturated: NDArray[np.int64],
                      names: tuple[str, ...]) -> list[Event]:
    """``task-scaled`` (warning) and ``saturated`` (info) events of a run with hard limits.

    Each names the joints held at their bounds over its span; a ``task-scaled`` event also the
    smallest scale (its ``value``), where the task could not be followed inside the limits.
    """
    def joints(a: int, b: int) -> str:
        bits = int(np.bitwise_or.reduce(saturated[a:b + 1])) if b >= a else 0
        held = [n for j, n in enumerate(names) if bits >> j & 1]
        return ", ".join(held) or "none: the bounds of the free joints leave no room"

    out: list[Event] = []
    scaled = (flags & _flags.FLAG_TASK_SCALED) != 0
    for a, b in runs(scaled, EVENT_GAP):
        smin = float(scale[a:b + 1].min())
        out.append(Event("task-scaled", f"the task was scaled down to {smin:.3g} to keep the "
                         f"limits (joints saturated: {joints(a, b)}): infeasible inside them",
                         float(t[a]), float(t[b]), a, b, smin))
    for a, b in runs(((flags & _flags.FLAG_SATURATED) != 0) & ~scaled, EVENT_GAP):
        out.append(Event("saturated", f"{joints(a, b)} held at a bound; the task was solved "
                         "exactly with the other joints", float(t[a]), float(t[b]), a, b,
                         1.0, "info"))
    return out


def _divergence(t: NDArray[np.float64], n: int, FLAGS: NDArray[np.int64],
                out: Outputs) -> Event:
    value = float(out.SIG[n])
    if FLAGS[n] & _flags.FLAG_JUMP:
        value = float(out.STOP[0])
        reason = (f"the joints jumped at {value:.3g} per second within one step (an "
                  "integration stage hit a singularity)")
    elif FLAGS[n] & _flags.FLAG_SINGULAR:
        reason = "the generalised inverse failed (singular task Jacobian)"
    else:
        reason = f"joint speeds exceeded {_flags.DIVERGE_RATE:g} or became non-finite"
    return Event("diverged", f"{reason}; the trajectory stops at the sample before",
                 float(t[n]), float(t[n]), n, n, value)


def _crossing_events(t: NDArray[np.float64], flags: NDArray[np.int64],
                     signed: NDArray[np.float64], alpha: NDArray[np.float64]) -> list[Event]:
    out: list[Event] = []
    for a, b in runs((flags & _flags.FLAG_BAND) != 0):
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
        no_root = bool(np.any(flags[a:b + 1] & _flags.FLAG_NO_ROOT))
        if no_root:
            branch += "; no real root at some samples: the vertex was taken (inexact)"
        out.append(Event("singular-crossing", f"{where}; {branch}", float(t[a]), float(t[b]),
                         a, b, t_cross, "warning" if no_root else "info"))
    return out


def _check_reference(ref: TaskReference) -> None:
    for name, arr in (("x", ref.x), ("xd", ref.xd), ("xdd", ref.xdd)):
        # a sum is NaN or inf when an entry is (one pass, no temporary); only then (or on an
        # overflow of huge finite values) look at the entries
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is what we look for
            total = np.sum(arr)
        if not np.isfinite(total) and not np.all(np.isfinite(arr)):
            k = int(np.argmax(~np.isfinite(arr).all(axis=1)))
            raise InvalidReference(f"reference.{name}", f"is not finite at sample {k}",
                                   expected="a reference defined over the whole horizon")


def _error_events(t: NDArray[np.float64], e: NDArray[np.float64], flags: NDArray[np.int64],
                  tolerance: float) -> list[Event]:
    out: list[Event] = []
    for a, b in runs((flags & _flags.FLAG_TASK_ERROR) != 0, EVENT_GAP):
        worst = float(np.sqrt(np.einsum("ij,ij->i", e[a:b + 1], e[a:b + 1])).max())
        out.append(Event("task-error", f"||e|| above {tolerance:g} (max {worst:.3g}): the "
                         "reference may leave the workspace, or the scheme cannot keep up",
                         float(t[a]), float(t[b]), a, b, worst))
    return out


def _flag_events(t: NDArray[np.float64], flags: NDArray[np.int64], sigma: NDArray[np.float64],
                 scheme: Scheme, bits: int, passage_on: bool) -> list[Event]:
    out: list[Event] = []
    table = (
        (_flags.FLAG_SINGULAR, "singular", "the generalised inverse failed"),
        (_flags.FLAG_NEAR_SINGULAR, "near-singular",
         f"smallest singular value below threshold {scheme.threshold:g}"),
        (_flags.FLAG_GIMBAL, "gimbal-lock", "Euler-angle representation singular"),
        (_flags.FLAG_VELOCITY_LIMIT, "velocity-limit",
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
