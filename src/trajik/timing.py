r"""Re-timing a joint trajectory under joint velocity and acceleration limits.

:func:`retime` keeps the geometric joint path of a trajectory and finds the fastest timing
along it within the limits: time-optimal path parameterisation by reachability analysis
(TOPP-RA, Pham & Pham 2018, the ``toppra`` package of the ``timing`` extra). The path is the
quintic interpolating spline through every joint sample (C4; the trajectory's own speed and
acceleration at both ends) with the original time ``s`` as path parameter, so that
``dq/ds ≈ qd`` and ``d²q/ds² ≈ qdd``: a spline through the positions alone, because the
velocities and accelerations of an Euler run are not exactly the derivatives of its positions
(and a curve made to match all three wiggles between the samples). The new timing ``s(t)``
gives

.. math::

    \dot q = q'(s)\,\dot s, \qquad \ddot q = q''(s)\,\dot s^2 + q'(s)\,\ddot s .

TOPP-RA enforces the limits at its grid points only: the result is resampled at the run's
``dt``, checked at every sample, and solved again with the limits tightened by the excess
until every sample is within them. Stretches where the joints are at rest (dwells, holds) keep
their durations; each moving stretch is re-timed from rest to rest (a hold in which the loop
still settles onto the reference, as after forward Euler, moves: it is re-timed too, and
shortened).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik.exceptions import InvalidInput
from trajik.kinematics.measures import sigma_and_manipulability
from trajik.kinematics.tasks import Task
from trajik.models import Chain
from trajik.results.events import Event, limit_events, runs, status_of
from trajik.results.resample import coarse_times
from trajik.results.trajectory import JointTrajectory

if TYPE_CHECKING:  # (scipy.interpolate is imported when a trajectory is re-timed)
    from scipy.interpolate import BSpline

__all__ = ["retime"]

#: A sample is at rest when every joint's speed and acceleration are below this fraction of
#: their limits: a hold in which the loop still settles onto the reference is motion.
REST_FRACTION = 1e-6
#: Kinds of the original events that stay true of the re-timed path (moved to the new times);
#: the speed and limit events are found again on the new samples.
_GEOMETRIC_EVENTS = ("singular", "near-singular", "gimbal-lock", "singular-crossing",
                     "inadmissible-crossing", "missed-crossing", "start-error", "task-error",
                     "diverged")


class _Path:
    """The joint path ``q(s)`` on ``[s0, s1]`` as toppra's ``AbstractGeometricPath`` wants it."""

    def __init__(self, spline: BSpline, s0: float, s1: float) -> None:
        self._spline, self._interval = spline, np.array([s0, s1])

    def __call__(self, s: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        return np.asarray(self._spline(s, order))

    @property
    def dof(self) -> int:
        return int(self._spline.c.shape[1])

    @property
    def path_interval(self) -> NDArray[np.float64]:
        return self._interval

    @property
    def waypoints(self) -> None:
        return None


def _joint_spline(traj: JointTrajectory) -> BSpline:
    """The quintic spline through every joint sample over the original time, end rates kept."""
    from scipy.interpolate import make_interp_spline

    return make_interp_spline(traj.t, traj.q, k=5, bc_type=(
        [(1, traj.qd[0]), (2, traj.qdd[0])], [(1, traj.qd[-1]), (2, traj.qdd[-1])]))


class _Warp(NamedTuple):
    """The new timing as pieces: on piece i, ``s = s0 + sd0 tau + sdd tau² / 2``, tau = t − t0."""

    t0: NDArray[np.float64]  # (P + 1,) piece starts and the end, s
    s0: NDArray[np.float64]  # (P,)
    sd0: NDArray[np.float64]  # (P,)
    sdd: NDArray[np.float64]  # (P,)

    def at(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                   NDArray[np.float64]]:
        """``s, sdot, sddot`` at new times ``t``."""
        i = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, self.s0.size - 1)
        tau = t - self.t0[i]
        return (self.s0[i] + tau * (self.sd0[i] + 0.5 * tau * self.sdd[i]),
                self.sd0[i] + tau * self.sdd[i], self.sdd[i])


def retime(traj: JointTrajectory, chain: Chain, reference: Any = None, *,
           velocity: str | float | ArrayLike = "robot",
           acceleration: str | float | ArrayLike = "robot", task: Task | None = None,
           dt: float | None = None, attempts: int = 10) -> JointTrajectory:
    """The trajectory's joint path on the fastest timing within joint velocity and acceleration.

    Parameters
    ----------
    traj : JointTrajectory
        A trajectory of ``chain`` (e.g. from :func:`trajik.track`).
    chain : Chain
        Its robot: the task values are computed again at the new samples.
    reference : object with ``sample(t)``, optional
        The reference the run tracked. When given, the task errors are computed again against
        it, at the original time of each new sample (the same point of the path). Without it,
        ``e`` is the original error at the same point of the path (interpolated between the
        original samples) and ``edot`` the original rate times ``ds/dt``: along an unchanged
        path the error does not change, only its rate.
    velocity, acceleration : "robot", float or array_like, shape (dof,)
        Limits of ``|qd|`` (rad/s, m/s) and ``|qdd|`` (rad/s², m/s²), positive and finite;
        ``"robot"`` takes ``chain.limits.velocity`` (and ``chain.limits.acceleration`` where
        the limits carry one).
    task : Task, optional
        The task of the run; rebuilt from ``traj.info["task"]`` when omitted.
    dt : float, optional
        Sampling time of the result (s); the original one by default. The last step is
        shorter when the new duration is not a whole number of steps (the timing itself is
        not stretched: the limits stay reached).
    attempts : int
        How many times to solve with tightened limits before giving up.

    Returns
    -------
    JointTrajectory
        The new times, ``q, qd, qdd``, the task values, errors, singular values, limit slack;
        the original events that belong to the path (singular stretches, task errors) moved to
        the new times, limit events found again, and a ``retimed`` event (information) with
        the old and new durations. ``info["retime"]`` holds the limits, the largest ratios
        ``|qd|/vmax`` and ``|qdd|/amax`` per joint, the attempts, the durations and the run
        time.

    Raises
    ------
    InvalidInput
        Limits that are zero, negative, not finite or of the wrong length, a robot without
        the limits asked for, a trajectory that does not move or is not finite, no task.
    TrajikError
        ``toppra`` missing (``pip install "trajik[timing]"``), or no timing within the limits
        found (the message says which).

    Examples
    --------
    >>> import numpy as np
    >>> from trajik import presets, track
    >>> from trajik.references import Line, PathReference, Sinusoidal
    >>> arm = presets.puma560_arm()
    >>> p0 = arm.fk(np.zeros(3))[:3, 3]
    >>> ref = PathReference(Line(p0, p0 + [0.0, 0.3, -0.3]), Sinusoidal(), duration=0.5)
    >>> fast = track(arm, ref, q0=np.zeros(3), dt=0.002)
    >>> slow = retime(fast, arm, ref, velocity=1.0, acceleration=5.0)
    >>> bool(np.abs(slow.qd).max() <= 1.0), bool(slow.t[-1] > fast.t[-1])
    (True, True)
    """
    tic = time.perf_counter()
    if not isinstance(traj, JointTrajectory):
        raise InvalidInput("traj", "must be a JointTrajectory", got=type(traj).__name__)
    if chain.dof != traj.dof:
        raise InvalidInput("chain", "has another number of coordinates than the trajectory",
                           got=chain.dof, expected=f"{traj.dof}")
    vmax = _limit(velocity, chain, "velocity")
    amax = _limit(acceleration, chain, "acceleration")
    task = task if task is not None else _task_of(traj)
    step = _step(traj, dt)
    if not isinstance(attempts, int) or attempts < 1:
        raise InvalidInput("attempts", "must be a whole number >= 1", got=attempts)
    for label, arr in (("q", traj.q), ("qd", traj.qd), ("qdd", traj.qdd)):
        if not np.all(np.isfinite(arr)):
            raise InvalidInput(f"traj.{label}", "is not finite everywhere",
                               expected="a trajectory that did not diverge")
    moving = _moving_stretches(traj, vmax, amax)
    toppra = _toppra()
    v_in, a_in = vmax.copy(), amax.copy()
    attempt = 0
    while True:
        attempt += 1
        warp = _warp(traj, moving, v_in, a_in, toppra)
        t_new, s, sd, sdd = _sampled(warp, step, float(traj.t[0]), traj.dof)
        q, qd, qdd = _compose(traj, s, sd, sdd)
        ratio_v = np.abs(qd).max(axis=0) / vmax
        ratio_a = np.abs(qdd).max(axis=0) / amax
        if ratio_v.max() <= 1.0 and ratio_a.max() <= 1.0:
            break
        if attempt == attempts:
            raise InvalidInput("retime", f"no timing within the limits after {attempts} "
                               f"attempts (|qd|/vmax up to {ratio_v.max():.6g}, |qdd|/amax up "
                               f"to {ratio_a.max():.6g})", expected="more attempts, or a "
                               "smaller dt")
        # tighten only the limits exceeded, by their excess and a little more
        v_in = v_in / np.maximum(ratio_v * (1.0 + 2e-4), 1.0)
        a_in = a_in / np.maximum(ratio_a * (1.0 + 2e-4), 1.0)
    return _result(traj, chain, task, reference, t_new, s, sd, q, qd, qdd, {
        "velocity": vmax.tolist(), "acceleration": amax.tolist(),
        "max_velocity_ratio": ratio_v.tolist(), "max_acceleration_ratio": ratio_a.tolist(),
        "attempts": attempt, "duration_before_s": float(traj.t[-1] - traj.t[0]),
        "duration_after_s": float(t_new[-1] - t_new[0]), "dt": step,
        "retime_s": time.perf_counter() - tic})


def _toppra() -> Any:
    try:
        import toppra
    except ImportError:
        raise InvalidInput("retime", "re-timing needs the toppra package", got="toppra missing",
                           expected='pip install "trajik[timing]"') from None
    toppra.setup_logging("ERROR")
    return toppra


def _limit(value: Any, chain: Chain, kind: str) -> NDArray[np.float64]:
    dof = chain.dof
    if isinstance(value, str):
        if value != "robot":
            raise InvalidInput(kind, "unknown limit", got=value,
                               expected=f'"robot", a number or {dof} numbers')
        own = getattr(chain.limits, kind, None)
        if own is None:
            raise InvalidInput(kind, f"the robot {chain.name!r} has no {kind} limits",
                               got="robot", expected=f"explicit limits, {dof} numbers")
        value = own
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (dof,)).copy() if np.ndim(
            value) == 0 else np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(kind, "must be numbers", got=value) from None
    unit = "rad/s or m/s" if kind == "velocity" else "rad/s² or m/s²"
    if arr.shape != (dof,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InvalidInput(kind, "must be positive and finite, one per coordinate", got=value,
                           expected=f"{dof} values > 0 ({unit})")
    return arr


def _task_of(traj: JointTrajectory) -> Task:
    d = traj.info.get("task")
    if not isinstance(d, dict):
        raise InvalidInput("task", "the trajectory does not say which task it tracked",
                           expected="task=trajik.Task(...)")
    rows = d.get("joint_rows")
    return Task(position=d["position"], orientation=d["orientation"],
                sequence=d.get("sequence"),
                joint_rows=None if rows is None else np.asarray(rows, dtype=float),
                joint_offset=None if rows is None else np.asarray(d["joint_offset"], float),
                name=d.get("name", ""))


def _step(traj: JointTrajectory, dt: float | None) -> float:
    value = dt if dt is not None else traj.info.get("dt", float(traj.t[1] - traj.t[0]))
    return validation.time_step(value, "dt")  # (a quoted "0.01" is refused, not converted)


def _moving_stretches(traj: JointTrajectory, vmax: NDArray[np.float64],
                      amax: NDArray[np.float64]) -> list[tuple[int, int]]:
    """Sample ranges ``[a, b]`` of motion, each with the rest sample before and after it."""
    if len(traj.t) < 2:
        raise InvalidInput("traj", "has fewer than two samples", got=len(traj.t))
    busy: NDArray[np.bool_] = np.asarray(
        (np.abs(traj.qd) > REST_FRACTION * vmax).any(axis=1)
        | (np.abs(traj.qdd) > REST_FRACTION * amax).any(axis=1), dtype=bool)
    out = [(max(a - 1, 0), min(b + 1, len(busy) - 1)) for a, b in runs(busy)]
    out = [(a, b) for a, b in out if b > a]
    if not out:
        # (at rest is relative to the limits: with limits of 1e300 every motion is at rest)
        raise InvalidInput("traj", "does not move: its joint speeds and accelerations stay "
                           f"below {REST_FRACTION:g} of the limits", expected="a trajectory "
                           "with motion to re-time, and limits of the joints' own scale")
    return out


def _warp(traj: JointTrajectory, moving: Sequence[tuple[int, int]], vmax: NDArray[np.float64],
          amax: NDArray[np.float64], toppra: Any) -> _Warp:
    """The new timing: each moving stretch time-optimal from rest to rest, rests as they were."""
    from toppra import constraint

    t = traj.t
    spline = _joint_spline(traj)
    s0: list[NDArray[np.float64]] = []
    sd0: list[NDArray[np.float64]] = []
    sdd: list[NDArray[np.float64]] = []
    dur: list[NDArray[np.float64]] = []
    last = 0
    vel = constraint.JointVelocityConstraint(np.column_stack([-vmax, vmax]))
    acc = constraint.JointAccelerationConstraint(
        np.column_stack([-amax, amax]),
        discretization_scheme=constraint.DiscretizationType.Interpolation)
    for a, b in moving:
        if a > last:  # at rest from sample `last` to `a`: the same duration
            s0.append(t[last:last + 1])
            sd0.append(np.ones(1))
            sdd.append(np.zeros(1))
            dur.append(np.array([t[a] - t[last]]))
        # the sample times and the midpoints between them: the limits hold at grid points only
        knots = t[a:b + 1]
        grid = np.empty(2 * knots.size - 1)
        grid[0::2] = knots
        grid[1::2] = 0.5 * (knots[:-1] + knots[1:])
        algo = toppra.algorithm.TOPPRA([vel, acc], _Path(spline, t[a], t[b]), gridpoints=grid,
                                       solver_wrapper="seidel")
        _, sd, _ = algo.compute_parameterization(0.0, 0.0)
        if sd is None or not np.all(np.isfinite(sd)):
            raise InvalidInput("retime", f"no timing within the limits for the motion from "
                               f"t = {t[a]:.4g} s to {t[b]:.4g} s (TOPP-RA failed)",
                               expected="feasible limits, a path that keeps moving")
        ds = np.diff(grid)
        v = np.maximum(sd, 0.0)
        pair = v[:-1] + v[1:]
        if np.any(pair <= 0):
            k = int(np.argmax(pair <= 0))
            raise InvalidInput("retime", f"the timing stops on the path at t = {grid[k]:.4g} "
                               "s (path speed zero within the limits)",
                               expected="limits the path can be followed within")
        s0.append(grid[:-1])
        sd0.append(v[:-1])
        sdd.append((v[1:] ** 2 - v[:-1] ** 2) / (2.0 * ds))
        dur.append(2.0 * ds / pair)
        last = b
    if last < len(t) - 1:
        s0.append(t[last:last + 1])
        sd0.append(np.ones(1))
        sdd.append(np.zeros(1))
        dur.append(np.array([t[-1] - t[last]]))
    t0 = np.concatenate([[0.0], np.cumsum(np.concatenate(dur))])
    return _Warp(t0, np.concatenate(s0), np.concatenate(sd0), np.concatenate(sdd))


def _sampled(warp: _Warp, dt: float, t_start: float, dof: int
             ) -> tuple[NDArray[np.float64], ...]:
    """New times ``t_start + k dt`` and the end, and ``s, sdot, sddot`` there."""
    tau = coarse_times(np.array([0.0, float(warp.t0[-1])]), dt, dof=dof)
    s, sd, sdd = warp.at(tau)
    return t_start + tau, s, sd, sdd


def _compose(traj: JointTrajectory, s: NDArray[np.float64], sd: NDArray[np.float64],
             sdd: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    s = np.clip(s, traj.t[0], traj.t[-1])
    spline = _joint_spline(traj)
    p, dp, ddp = spline(s), spline(s, 1), spline(s, 2)
    return p, dp * sd[:, None], ddp * (sd * sd)[:, None] + dp * sdd[:, None]


def _interp_rows(x: NDArray[np.float64], xp: NDArray[np.float64],
                 fp: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.column_stack([np.interp(x, xp, fp[:, j]) for j in range(fp.shape[1])]) \
        if fp.shape[1] else np.zeros((x.size, 0))


def _result(traj: JointTrajectory, chain: Chain, task: Task, reference: Any,
            t: NDArray[np.float64], s: NDArray[np.float64], sd: NDArray[np.float64],
            q: NDArray[np.float64], qd: NDArray[np.float64], qdd: NDArray[np.float64],
            report: dict[str, Any]) -> JointTrajectory:
    s = np.clip(s, traj.t[0], traj.t[-1])
    if reference is not None:
        ref = task.adapt(reference.sample(s))
        state = task.evaluate(chain, q, x_ref=ref.x)
        e = state.e
        edot = ref.xd * sd[:, None] - np.einsum("nij,nj->ni", state.J, qd)
    else:
        state = task.evaluate(chain, q)
        e = _interp_rows(s, traj.t, traj.e)
        edot = _interp_rows(s, traj.t, traj.edot) * sd[:, None]
    assert chain.limits is not None
    slack = chain.limits.slack(q)
    report["path_deviation_m"] = _tool_deviation(chain, traj, s, q)
    events = [_moved(ev, traj, s, t) for ev in traj.events if ev.kind in _GEOMETRIC_EVENTS]
    events += limit_events(t, slack, chain.limits.limit_names, qd, chain.limits.velocity,
                           tuple(chain.coordinates or ()))
    before, after = report["duration_before_s"], report["duration_after_s"]
    events.append(Event(
        "retimed", f"re-timed within the joint velocity and acceleration limits: {before:.6g} s "
        f"-> {after:.6g} s (max |qd|/vmax {max(report['max_velocity_ratio']):.4f}, max "
        f"|qdd|/amax {max(report['max_acceleration_ratio']):.4f})", float(t[0]), float(t[-1]),
        0, len(t) - 1, after, "info"))
    events.sort(key=lambda ev: (ev.index_start, ev.index_end))
    info = {k: v for k, v in traj.info.items() if k != "timings"}
    info.update(dt=report["dt"], retime=report)
    sigma, manip = sigma_and_manipulability(state.J)
    return dataclasses.replace(
        traj, t=t, q=q, qd=qd, qdd=qdd, x=state.x, e=e, edot=edot,
        sigma=np.asarray(sigma), manipulability=np.asarray(manip), limit_slack=slack,
        flags=np.zeros(len(t), dtype=np.int64), coordinates=tuple(chain.coordinates or ()),
        limit_names=chain.limits.limit_names,
        status=status_of(events, traj.status == "diverged"), events=tuple(events), info=info)


def _moved(ev: Event, traj: JointTrajectory, s: NDArray[np.float64],
           t: NDArray[np.float64]) -> Event:
    """An original event at the new times of the same points of the path."""
    a = int(np.clip(np.searchsorted(s, ev.t_start), 0, len(t) - 1))
    b = int(np.clip(np.searchsorted(s, ev.t_end), a, len(t) - 1))
    return ev._replace(t_start=float(t[a]), t_end=float(t[b]), index_start=a, index_end=b)


def _tool_deviation(chain: Chain, traj: JointTrajectory, s: NDArray[np.float64],
                    q: NDArray[np.float64]) -> float:
    """Largest distance (m) from a new tool position to the original tool polyline."""
    new = chain.fk(q)[:, :3, 3]
    old = chain.fk(traj.q)[:, :3, 3]
    k = np.clip(np.searchsorted(traj.t, s, side="right") - 1, 0, len(traj.t) - 2)
    best = np.full(len(s), np.inf)
    for shift in (-1, 0, 1):  # the segment of s and its neighbours
        i = np.clip(k + shift, 0, len(traj.t) - 2)
        p0, p1 = old[i], old[i + 1]
        d = p1 - p0
        lam = np.clip(np.einsum("ij,ij->i", new - p0, d)
                      / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(new - p0 - lam[:, None] * d, axis=1))
    return float(best.max())
