"""The generic singular passage, planned around a run (``trajik.track(..., passage=True)``).

Before the run, :func:`plan` analyses the reference's crossings
(:func:`trajik.singular.analysis.analyze`): the admissible ones are driven through with the
passage velocity inside a band around each (:mod:`trajik._kernels.passage`, in the compiled
loop); an inadmissible one is never forced — the run falls back to adaptive damped least
squares with a damping sized for the violation, and says so. After the run,
:meth:`PassagePlan.amend` warns of every predicted crossing the run did not pass. The method is
described in ``docs/theory.md`` (the generic passage).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik import validation
from trajik.exceptions import InvalidScheme
from trajik.integration import Band, Sampled
from trajik.models import Chain
from trajik.results.events import Event
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.laws import LAWS
from trajik.schemes.scheme import Scheme
from trajik.singular.analysis import Crossing, SingularityReport, analyze

__all__ = ["PassagePlan", "PassageSettings", "plan"]


@dataclass(frozen=True)
class PassageSettings:
    """Settings of the generic singular passage.

    ``track(..., passage=PassageSettings(...))``; ``passage=True`` takes these defaults.

    Parameters
    ----------
    window : float, optional
        Half-width of the passage band in steps, ``eps = window · dt · |dsigma/dt|``; 1 for RK4
        and 8 for Euler by default (an Euler band narrower than a step can pick the wrong
        branch).
    admissibility_tolerance : float
        Largest residual ``|rho_p|`` (task units) or ``|rho_v|`` (per second) deemed
        admissible.
    fallback_speed : float
        Joint speed (rad/s or m/s) the fallback damping at an inadmissible crossing is sized
        for: ``lambda = K |rho| / (2 fallback_speed)`` bounds the null-direction speed
        ``sigma |u . r| / (sigma^2 + lambda^2) <= |u . r| / (2 lambda)``.

    Examples
    --------
    >>> PassageSettings(window=4).window
    4.0
    """

    window: float | None = None
    admissibility_tolerance: float = 1e-6
    fallback_speed: float = 1.0

    def __post_init__(self) -> None:
        if self.window is not None:
            object.__setattr__(self, "window", validation.real(
                self.window, "passage.window", positive=True, error=InvalidScheme))
        for name in ("admissibility_tolerance", "fallback_speed"):
            object.__setattr__(self, name, validation.real(
                getattr(self, name), f"passage.{name}", positive=True, error=InvalidScheme))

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

    def amend(self, traj: JointTrajectory, dt: float, integrator: str) -> list[Event]:
        """A ``missed-crossing`` warning for each predicted crossing ``traj`` did not pass."""
        if self.band is None:
            return []
        return _missed_crossings(traj, self.report.crossings, dt, integrator, self.scheme)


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
        1.0 if sampled.integrator == "rk4" else 8.0)
    report = analyze(chain, reference, task, q0=q_start, dt=max(sampled.dt, 0.005),
                     t_start=float(t[0]), t_end=float(t[-1]),
                     tolerance=settings.admissibility_tolerance)
    info: dict[str, Any] = {"singularities": report.as_dict()}
    bad = [c for c in report.crossings if not c.admissible]
    if not bad:
        predicted = np.array([c.t for c in report.crossings if c.converged], dtype=np.float64)
        return PassagePlan(scheme, Band(steps, _band_gain(scheme, task.m), predicted), report,
                           info=info)
    gain = float(np.max(scheme.error_gain(task.m))) if scheme.law_spec.gains else 1.0
    worst = max(abs(_residual(c)) for c in bad)
    damping = max(gain * worst / (2.0 * settings.fallback_speed), 1e-3)
    fallback = dataclasses.replace(scheme, inverse="dls-adaptive", damping=damping,
                                   threshold=max(scheme.threshold, 2.0 * damping))
    info["fallback"] = {"inverse": "dls-adaptive", "damping": damping}
    events = tuple(Event(
        "inadmissible-crossing",
        f"{c}; fell back to damped least squares (damping {damping:.3g}): bounded joints, "
        "inexact task near the crossing", c.t, c.t, _nearest(t, c.t), _nearest(t, c.t),
        abs(_residual(c))) for c in bad)
    return PassagePlan(fallback, None, report, events, info)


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
