"""The generic singular passage around a run: what to do at each crossing the analysis found.

:func:`plan` turns a :class:`~trajik.singular.analysis.SingularityReport` into the run's
settings: the band is held open around every admissible crossing, and an inadmissible one is
never forced. Its remedy is either

* ``"damp"`` — adaptive damped least squares over the whole run, with a damping sized for the
  violation (bounded joints, an inexact task near the crossing), or
* ``"reduce"`` — the second paper's remedy: near the crossing the task is reduced by one
  dimension, its component along the left null vector ``u`` is dropped and the robot is treated
  as redundant (the pseudo-inverse of the reduced task ``P J qd = P r``, ``P`` a row basis of
  ``u``'s complement); the full task is restored after it and the error along ``u`` decays with
  the scheme's gain. The reduced window is where the predicted smallest singular value is below
  ``K |rho| / (2 fallback_speed)``, so that restoring the task asks for at most about twice
  ``fallback_speed`` along the null direction.

:func:`finish` adds what only the run can tell: a predicted crossing the run did not pass, and,
for the reduced task, where it was reduced, how large the error grew and how fast the full task
was recovered.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from trajik.exceptions import InvalidScheme
from trajik.results.events import Event, status_of
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.scheme import Scheme
from trajik.singular.analysis import Crossing, SingularityReport

__all__ = ["REMEDIES", "Plan", "finish", "missed_crossings", "plan"]

Remedy = Literal["damp", "reduce"]
REMEDIES: tuple[str, ...] = ("damp", "reduce")

# How far from the analysed crossing time the run's own crossing may be (s, or steps of dt):
# the analysis predicts it on a coarser grid.
_CROSSING_SLACK_S = 0.02
_CROSSING_SLACK_STEPS = 10
# The task counts as recovered once ||e|| is below this after the reduced window (task units).
RECOVERED = 1e-6


class Plan(NamedTuple):
    """How to run through the crossings of a report.

    ``scheme`` and ``window`` (band half-width in steps) for the loop, ``crossings`` the times
    (s) around which the band is held open, ``reduce`` whether the band drops the null direction
    there (the reduced task), ``events`` those known before the run, ``info`` for the result.
    """

    scheme: Scheme
    window: float
    crossings: NDArray[np.float64]
    reduce: bool
    events: list[Event]
    info: dict[str, Any]
    windows: tuple[tuple[float, float, Crossing], ...]  # reduced windows (s) and their crossing


def _residual(c: Crossing) -> float:
    return abs(c.rho_p if c.kind == "kernel-tangent" else c.rho_v)


def first_order_gain(scheme: Scheme) -> float:
    """The gain of the error along ``u`` (1/s): ``K``, ``Kp / Kd`` or 1 for resolved rate."""
    if scheme.law == "resolved-acceleration" or scheme.law == "second-order":
        return float(np.max(np.asarray(scheme.Kp, dtype=float) /
                            np.asarray(scheme.Kd, dtype=float)))
    if scheme.law == "resolved-rate":
        return 1.0
    return float(np.max(np.asarray(scheme.K, dtype=float)))


def plan(report: SingularityReport, scheme: Scheme, t: NDArray[np.float64], window: float,
         remedy: str = "damp", fallback_speed: float = 1.0) -> Plan:
    """The run's settings for the crossings of ``report`` on the time grid ``t`` (s).

    Raises
    ------
    InvalidScheme
        ``remedy`` is not one of :data:`REMEDIES`, or ``fallback_speed`` is not positive.
    """
    if remedy not in REMEDIES:
        raise InvalidScheme("run.passage_remedy", "unknown remedy for inadmissible crossings",
                            got=remedy, expected="'damp' or 'reduce'")
    if not np.isfinite(fallback_speed) or fallback_speed <= 0:
        raise InvalidScheme("run.fallback_speed", "must be a positive speed", got=fallback_speed)
    info: dict[str, Any] = {"singularities": report.as_dict()}
    passed = np.array([c.t for c in report.crossings if c.admissible and c.converged])
    bad = [c for c in report.crossings if not c.admissible]
    if not bad:
        return Plan(scheme, window, passed, False, [], info, ())
    gain = first_order_gain(scheme)
    worst = max(_residual(c) for c in bad)
    damping = max(gain * worst / (2.0 * fallback_speed), 1e-3)
    if remedy == "damp":
        scheme = dataclasses.replace(scheme, inverse="dls-adaptive", damping=damping,
                                     threshold=max(scheme.threshold, 2.0 * damping))
        info["fallback"] = {"inverse": "dls-adaptive", "damping": damping}
        events = [Event(
            "inadmissible-crossing",
            f"{c}; fell back to damped least squares (damping {damping:.3g}): bounded "
            "joints, inexact task near the crossing", c.t, c.t, _index(t, c.t), _index(t, c.t),
            _residual(c)) for c in bad]
        return Plan(scheme, 0.0, np.empty(0), False, events, info, ())
    if len(passed):
        raise InvalidScheme("run.passage_remedy", "the reduced task cannot yet be combined "
                            "with an admissible crossing in the same run",
                            got=f"{len(passed)} admissible and {len(bad)} inadmissible",
                            expected="'damp', or a span with the inadmissible crossing only")
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    windows = []
    for c in bad:
        size = gain * _residual(c) / (2.0 * fallback_speed)
        windows.append((*_below(report.t, report.sigma, c.t, size, dt), c))
    # the band is held open over each window: one "crossing" per step of it
    times = np.concatenate([np.arange(a, b + 0.5 * dt, dt) for a, b, _ in windows])
    info["fallback"] = {"remedy": "reduce", "windows": [[a, b] for a, b, _ in windows]}
    return Plan(scheme, 1.0, times, True, [], info, tuple(windows))


def _index(t: NDArray[np.float64], tc: float) -> int:
    return int(np.argmin(np.abs(t - tc)))


def _below(t: NDArray[np.float64], sigma: NDArray[np.float64], tc: float, level: float,
           dt: float) -> tuple[float, float]:
    """The stretch of ``t`` around ``tc`` where ``sigma < level`` (at least one step each way)."""
    k = _index(t, tc)
    a = b = k
    while a > 0 and sigma[a - 1] < level:
        a -= 1
    while b < len(t) - 1 and sigma[b + 1] < level:
        b += 1
    return min(float(t[a]), tc - dt), max(float(t[b]), tc + dt)


def finish(traj: JointTrajectory, how: Plan, report: SingularityReport, dt: float,
           integrator: str, scheme: Scheme) -> JointTrajectory:
    """The run's result with the events only the run can tell (see the module's docstring)."""
    extra = missed_crossings(traj, report.crossings, dt, integrator, scheme) if how.window else []
    events = list(traj.events)
    if how.reduce:
        # the band's passes inside a reduced window are the reduction, not crossings
        events = [ev for ev in events if not (ev.kind == "singular-crossing" and any(
            a - dt <= ev.t_start and ev.t_end <= b + dt for a, b, _ in how.windows))]
        extra += [_reduced_event(traj, a, b, c) for a, b, c in how.windows]
    if not extra and len(events) == len(traj.events):
        return traj
    merged = sorted(events + extra, key=lambda ev: (ev.index_start, ev.index_end))
    return dataclasses.replace(traj, events=tuple(merged),
                               status=status_of(merged, traj.status == "diverged"))


def _reduced_event(traj: JointTrajectory, a: float, b: float, c: Crossing) -> Event:
    err = traj.error_norm
    ka, kb = _index(traj.t, a), _index(traj.t, b)
    along_u = np.abs(traj.e @ c.u)
    k_max = int(np.argmax(along_u))
    later = np.flatnonzero(err[kb:] < RECOVERED)
    recovered = (f"||e|| below {RECOVERED:g} {float(traj.t[kb + later[0]] - traj.t[kb]):.3g} s "
                 "after the window" if later.size else "||e|| not yet recovered at the end")
    return Event(
        "inadmissible-crossing",
        f"{c}; the task was reduced by its component along u from t = {a:.4g} to {b:.4g} s "
        f"(the robot treated as redundant there), then restored: the error along u grew to "
        f"{along_u[k_max]:.3g} at t = {float(traj.t[k_max]):.4g} s, max joint speed "
        f"{float(np.abs(traj.qd).max()):.3g}; {recovered}", a, b, ka, kb, float(along_u[k_max]))


def missed_crossings(traj: JointTrajectory, crossings: Any, dt: float, integrator: str,
                     scheme: Scheme) -> list[Event]:
    """A warning for each admissible crossing the run did not pass through.

    Near a fold the run can turn back (the velocity-reversing branch, also an exact solution
    of the task) when its state lags the reference, e.g. with forward Euler and a second-order
    law: the task is tracked, but not along the branch the passage is meant to follow.
    """
    slack = max(_CROSSING_SLACK_S, _CROSSING_SLACK_STEPS * dt)
    passed = traj.events_of("singular-crossing")
    out = []
    for c in crossings:
        if not (c.admissible and c.converged) or not traj.t[0] + slack <= c.t <= traj.t[-1] - slack:
            continue
        if any(ev.t_start - slack <= c.t <= ev.t_end + slack for ev in passed):
            continue
        k = _index(traj.t, c.t)
        hint = ("use integrator='rk4' or a smaller dt" if integrator == "euler" and
                scheme.is_second_order else "use a smaller dt or a wider passage_window")
        out.append(Event(
            "missed-crossing",
            f"the analysis predicts a {c.kind} crossing at t = {c.t:.4g} s, but the run did "
            f"not pass it (smallest sigma there {float(traj.sigma[k]):.3g}): it turned back "
            f"onto the other branch; {hint}", c.t, c.t, k, k, float(traj.sigma[k])))
    return out
