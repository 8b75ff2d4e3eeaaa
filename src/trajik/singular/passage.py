"""The generic singular passage, planned around a run (``trajik.track(..., passage=True)``).

Before the run, :func:`plan` analyses the reference's crossings
(:func:`trajik.singular.analysis.analyze`): the admissible ones are driven through with the
passage velocity inside a band around each (:mod:`trajik._kernels.passage`, in the compiled
loop); an inadmissible one is never forced — the run falls back to adaptive damped least
squares with a damping sized for the violation (``remedy="damp"``), or, with
``remedy="reduce"``, the second paper's remedy: near the crossing the task is reduced by one
dimension, its component along the left null vector ``u`` is dropped and the robot is treated
as redundant (the pseudo-inverse of the reduced task ``P J qd = P r``, ``P`` a row basis of
``u``'s complement; in the band of :mod:`trajik._kernels.passage`); the full task is restored
after it and the error along ``u`` decays with the scheme's gain. The reduced window is where
the predicted smallest singular value is below ``K |rho| / (2 fallback_speed)``, so that
restoring the task asks for about twice ``fallback_speed`` at most along the null direction.
After the run, :meth:`PassagePlan.amend` warns of every predicted crossing the run did not
pass and says where the task was reduced, how large the error grew and how fast the full task
was recovered. The method is described in ``docs/theory.md`` (the generic passage).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik import validation
from trajik._kernels import passage as _kp
from trajik.exceptions import InvalidScheme
from trajik.integration import Band, Sampled
from trajik.models import Chain
from trajik.results.events import Event
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.laws import LAWS
from trajik.schemes.scheme import Scheme
from trajik.singular.analysis import Crossing, SingularityReport, analyze

__all__ = ["REMEDIES", "PassagePlan", "PassageSettings", "plan"]


#: Remedies of an inadmissible crossing (:class:`PassageSettings`).
REMEDIES = ("damp", "reduce")
# The task counts as recovered once ||e|| is below this after a reduced window (task units).
RECOVERED = 1e-6


@dataclass(frozen=True)
class PassageSettings:
    """Settings of the generic singular passage.

    ``track(..., passage=PassageSettings(...))``; ``passage=True`` takes these defaults.

    Parameters
    ----------
    window : float, optional
        Half-width of the passage band in steps, ``eps = window · dt · |dsigma/dt|``; 2 for RK4
        and 8 for Euler by default (an Euler band narrower than a step can pick the wrong
        branch).
    admissibility_tolerance : float, optional
        Largest residual ``|rho_p|`` (task units) deemed admissible; by default each
        crossing's own resolution (what the reference's acceleration along ``u`` and the
        analysis step resolve, :class:`~trajik.singular.analysis.Crossing`).
    fallback_speed : float
        Joint speed (rad/s or m/s) the remedy at an inadmissible crossing is sized for:
        ``lambda = K |rho| / (2 fallback_speed)`` bounds the null-direction speed
        ``sigma |u . r| / (sigma^2 + lambda^2) <= |u . r| / (2 lambda)``; the reduced task's
        window is where the predicted sigma is below ``lambda``.
    remedy : {"damp", "reduce"}
        At an inadmissible crossing: damped least squares, or the reduced task (see the
        module's docstring).

    Examples
    --------
    >>> PassageSettings(window=4).window
    4.0
    """

    window: float | None = None
    admissibility_tolerance: float | None = None
    fallback_speed: float = 1.0
    remedy: str = "damp"

    def __post_init__(self) -> None:
        for name in ("window", "admissibility_tolerance"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, validation.real(
                    getattr(self, name), f"passage.{name}", positive=True, error=InvalidScheme))
        object.__setattr__(self, "fallback_speed", validation.real(
            self.fallback_speed, "passage.fallback_speed", positive=True, error=InvalidScheme))
        if self.remedy not in REMEDIES:
            raise InvalidScheme("passage.remedy", "unknown remedy for inadmissible crossings",
                                got=self.remedy, expected="'damp' or 'reduce'")

    @classmethod
    def of(cls, passage: bool | PassageSettings) -> PassageSettings | None:
        """``passage`` as given to :func:`trajik.track`: settings, or None for no passage."""
        if isinstance(passage, PassageSettings):
            return passage
        if isinstance(passage, (bool, np.bool_)):
            return cls() if passage else None
        raise InvalidScheme("passage", "must be True, False or a PassageSettings",
                            got=type(passage).__name__,
                            expected="passage=True, or passage=PassageSettings(window=...)")


@dataclass(frozen=True)
class PassagePlan:
    """What the run does at the reference's crossings.

    The scheme to run (the fallback's at an inadmissible crossing), the band, and the events
    and description known before the run.
    """

    scheme: Scheme
    band: Band | None
    report: SingularityReport
    events: tuple[Event, ...] = ()
    info: dict[str, Any] = field(default_factory=dict)
    windows: tuple[tuple[float, float, Crossing], ...] = ()  # reduced-task windows (s)

    def amend(self, traj: JointTrajectory, dt: float, integrator: str) -> list[Event]:
        """The events only the run tells.

        A ``missed-crossing`` warning for each predicted crossing ``traj`` did not pass; for
        each reduced window, an ``inadmissible-crossing`` event that says how large the error
        grew and how fast the full task was recovered.
        """
        if self.band is None:
            return []
        if self.windows:
            return [_reduced_event(traj, a, b, c) for a, b, c in self.windows]
        return _missed_crossings(traj, self.report.crossings, dt, integrator, self.scheme)

    def shown(self, events: tuple[Event, ...], dt: float) -> tuple[Event, ...]:
        """``events`` without the band's passes inside a reduced window (the reduction)."""
        return tuple(ev for ev in events if not (ev.kind == "singular-crossing" and any(
            a - dt <= ev.t_start and ev.t_end <= b + dt for a, b, _ in self.windows)))


def check_supported(scheme: Scheme, m: int, dof: int) -> None:
    """Refuse a task or a law the generic passage does not serve, naming the setting."""
    if m != dof:
        raise InvalidScheme("passage", f"the generic passage needs a square task Jacobian "
                            f"(task {m} x {dof} joints)",
                            expected="a non-redundant task, or passage off")
    if not scheme.law_spec.passage or scheme.inverse != "exact":
        raise InvalidScheme("passage", "the generic passage works with the exact inverse of "
                            "the laws " + ", ".join(n for n, law in LAWS.items() if law.passage),
                            got=f"{scheme.law} / {scheme.inverse}")


def plan(chain: Chain, reference: Any, scheme: Scheme, sampled: Sampled,
         q_start: NDArray[np.float64], settings: PassageSettings) -> PassagePlan:
    """Analyse the crossings of ``reference`` over the sampled grid and plan the run.

    Raises
    ------
    InvalidScheme
        The passage does not serve this task or law (:func:`check_supported`).
    """
    task, t = sampled.task, sampled.t
    check_supported(scheme, task.m, chain.dof)
    steps = settings.window if settings.window is not None else (
        2.0 if sampled.integrator == "rk4" else 8.0)
    report = analyze(chain, reference, task, q0=q_start, dt=max(sampled.dt, 0.005),
                     t_start=float(t[0]), t_end=float(t[-1]),
                     tolerance=settings.admissibility_tolerance)
    info: dict[str, Any] = {"singularities": report.as_dict()}
    bad = [c for c in report.crossings if not c.admissible]
    if not bad:
        predicted = np.array([(c.t, c.t) for c in report.crossings if c.converged],
                             dtype=np.float64).reshape(-1, 2)
        return PassagePlan(scheme, Band(steps, _band_gain(scheme, task.m), predicted, _kp.PASSAGE),
                           report, info=info)
    gain = float(np.max(scheme.error_gain(task.m))) if scheme.law_spec.gains else 1.0
    worst = max(abs(_residual(c)) for c in bad)
    damping = max(gain * worst / (2.0 * settings.fallback_speed), 1e-3)
    if settings.remedy == "reduce":
        return _reduce(scheme, task.m, t, report, bad, gain, settings.fallback_speed, info)
    fallback = dataclasses.replace(scheme, inverse="dls-adaptive", damping=damping,
                                   threshold=max(scheme.threshold, 2.0 * damping))
    info["fallback"] = {"inverse": "dls-adaptive", "damping": damping}
    events = tuple(Event(
        "inadmissible-crossing",
        f"{c}; fell back to damped least squares (damping {damping:.3g}): bounded joints, "
        "inexact task near the crossing", c.t, c.t, _nearest(t, c.t), _nearest(t, c.t),
        abs(_residual(c))) for c in bad)
    return PassagePlan(fallback, None, report, events, info)


def _reduce(scheme: Scheme, m: int, t: NDArray[np.float64], report: SingularityReport,
            bad: list[Crossing], gain: float, speed: float, info: dict[str, Any]) -> PassagePlan:
    """The reduced task over a window around each inadmissible crossing (module docstring)."""
    if any(c.admissible and c.converged for c in report.crossings):
        raise InvalidScheme("passage.remedy", "the reduced task cannot yet share a run with an "
                            "admissible crossing", got="'reduce'",
                            expected="'damp', or a span with the inadmissible crossings only")
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    windows = tuple((*_below(report.t, report.sigma, c.t, gain * abs(_residual(c)) / (2 * speed),
                             dt), c) for c in bad)
    # the band is held open over each window
    spans = np.array([(a, b) for a, b, _ in windows], dtype=np.float64)
    info["fallback"] = {"remedy": "reduce", "windows": spans.tolist()}
    return PassagePlan(scheme, Band(1.0, _band_gain(scheme, m), spans, _kp.REDUCED), report,
                       info=info, windows=windows)


def _below(t: NDArray[np.float64], sigma: NDArray[np.float64], tc: float, level: float,
           dt: float) -> tuple[float, float]:
    """The stretch of ``t`` around ``tc`` where ``sigma < level`` (at least one step each way)."""
    k = _nearest(t, tc)
    a = b = k
    while a > 0 and sigma[a - 1] < level:
        a -= 1
    while b < len(t) - 1 and sigma[b + 1] < level:
        b += 1
    return min(float(t[a]), tc - dt), max(float(t[b]), tc + dt)


def _reduced_event(traj: JointTrajectory, a: float, b: float, c: Crossing) -> Event:
    err = traj.error_norm
    ka, kb = _nearest(traj.t, a), _nearest(traj.t, b)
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


def _band_gain(scheme: Scheme, m: int) -> NDArray[np.float64]:
    # the passage velocity closes the error at the law's own time constant (none: open loop)
    return scheme.error_gain(m)


def _residual(c: Crossing) -> float:
    return c.rho_p if c.kind == "kernel-tangent" else c.rho_v


def _nearest(t: NDArray[np.float64], time: float) -> int:
    return int(np.argmin(np.abs(t - time)))


# How far from the analysed crossing time the run's own crossing may be (s, or steps of dt):
# the analysis predicts it on a coarser grid.
_CROSSING_SLACK_S = 0.02
_CROSSING_SLACK_STEPS = 10


def _missed_crossings(traj: JointTrajectory, crossings: tuple[Crossing, ...], dt: float,
                      integrator: str, scheme: Scheme) -> list[Event]:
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
        k = _nearest(traj.t, c.t)
        hint = ("use integrator='rk4' or a smaller dt" if integrator == "euler" and
                scheme.is_second_order else "use a smaller dt or a wider passage window")
        out.append(Event(
            "missed-crossing",
            f"the analysis predicts a {c.kind} crossing at t = {c.t:.4g} s, but the run did "
            f"not pass it (smallest sigma there {float(traj.sigma[k]):.3g}): it turned back "
            f"onto the other branch; {hint}", c.t, c.t, k, k, float(traj.sigma[k])))
    return out
