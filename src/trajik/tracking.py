"""The one verb: :func:`track` turns a task reference into a joint trajectory.

It runs one CLIK scheme (:func:`trajik.integration.run_clik`); with ``passage=True`` it first
analyses the reference's singular crossings (:func:`trajik.singular.analysis.analyze`), drives
through the admissible ones with the generic singular passage, and never forces an inadmissible
one: it falls back to damped least squares sized for the violation and says so.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from trajik.exceptions import InvalidScheme
from trajik.integration import Integrator, default_task, run_clik, time_grid
from trajik.kinematics.tasks import Task
from trajik.models import Chain
from trajik.results.events import Event, status_of
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.scheme import Scheme
from trajik.singular.analysis import analyze

__all__ = ["time_grid", "track"]


def track(
    chain: Chain,
    reference: Any,
    scheme: Scheme | None = None,
    *,
    q0: ArrayLike,
    dt: float,
    qd0: ArrayLike | None = None,
    task: Task | None = None,
    t_start: float | None = None,
    t_end: float | None = None,
    integrator: Integrator = "euler",
    start_tolerance: float = 1e-6,
    allow_start_error: bool = False,
    passage: bool = False,
    passage_window: float | None = None,
    admissibility_tolerance: float = 1e-6,
    fallback_speed: float = 1.0,
    error_tolerance: float = 1e-2,
) -> JointTrajectory:
    """Solve a task trajectory into a joint trajectory by closed-loop inverse kinematics.

    Parameters
    ----------
    chain, reference, scheme, q0, dt, qd0, task, t_start, t_end, integrator,
    start_tolerance, allow_start_error, passage_window, error_tolerance
        See :func:`trajik.integration.run_clik`.
    passage : bool
        Analyse the reference's singular crossings first, then drive through the admissible
        ones with the generic singular passage (SPEC 4.1). When a crossing is inadmissible the
        passage is not forced: the run falls back to adaptive damped least squares with a
        damping sized for the violation, and the result carries an ``inadmissible-crossing``
        event with the crossing time and the residual.
    admissibility_tolerance : float
        Largest residual ``|rho_p|`` (task units) or ``|rho_v|`` (per second) deemed admissible.
    fallback_speed : float
        Joint speed (rad/s or m/s) the fallback damping is sized for:
        ``lambda = K |rho| / (2 fallback_speed)`` bounds the null-direction speed
        ``sigma |u . r| / (sigma^2 + lambda^2) <= |u . r| / (2 lambda)``.

    Returns
    -------
    JointTrajectory
        ``info["singularities"]`` holds the analysis when ``passage`` is on.

    Examples
    --------
    >>> import numpy as np
    >>> from trajik import presets, track
    >>> from trajik.references import Hold, Line, PathReference, Sinusoidal
    >>> arm = presets.puma560_arm()
    >>> p0 = arm.fk(np.zeros(3))[:3, 3]
    >>> line = Line(p0, p0 + 0.5 * np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0))
    >>> ref = Hold(PathReference(line, Sinusoidal(), duration=0.5), until=1.0)
    >>> traj = track(arm, ref, q0=np.zeros(3), dt=0.002)
    >>> traj.status, bool(traj.error_norm.max() < 5e-3)
    ('ok', True)
    """
    scheme = Scheme() if scheme is None else scheme
    common: dict[str, Any] = dict(q0=q0, dt=dt, qd0=qd0, t_start=t_start, t_end=t_end,
                                  integrator=integrator, start_tolerance=start_tolerance,
                                  allow_start_error=allow_start_error,
                                  error_tolerance=error_tolerance)
    if not passage:
        return run_clik(chain, reference, scheme, task=task, passage_window=passage_window,
                        **common)
    if task is None:
        t0 = getattr(reference, "t_start", 0.0) if t_start is None else t_start
        task = default_task(reference.sample(np.array([float(t0)])))
    if not np.isfinite(fallback_speed) or fallback_speed <= 0:
        raise InvalidScheme("run.fallback_speed", "must be a positive speed", got=fallback_speed)
    report = analyze(chain, reference, task, q0=q0, dt=max(dt, 0.005), t_start=t_start,
                     t_end=t_end, tolerance=admissibility_tolerance)
    bad = [c for c in report.crossings if not c.admissible]
    extra_events: list[Event] = []
    if not bad:
        traj = run_clik(chain, reference, scheme, task=task, passage=True,
                        passage_window=passage_window, **common)
    else:
        gain = _first_order_gain(scheme)
        worst = max(abs(c.rho_p if c.kind == "kernel-tangent" else c.rho_v) for c in bad)
        damping = max(gain * worst / (2.0 * fallback_speed), 1e-3)
        fallback = dataclasses.replace(scheme, inverse="dls-adaptive", damping=damping,
                                       threshold=max(scheme.threshold, 2.0 * damping))
        traj = run_clik(chain, reference, fallback, task=task, **common)
        for c in bad:
            k = int(np.argmin(np.abs(traj.t - c.t)))
            extra_events.append(Event(
                "inadmissible-crossing",
                f"{c}; fell back to damped least squares (damping {damping:.3g}): bounded "
                "joints, inexact task near the crossing", c.t, c.t, k, k,
                abs(c.rho_p if c.kind == "kernel-tangent" else c.rho_v)))
    info = {**traj.info, "singularities": report.as_dict()}
    if bad:
        info["fallback"] = {"inverse": "dls-adaptive", "damping": damping}
    events = traj.events + tuple(extra_events)
    status = status_of(events, diverged=traj.status == "diverged")
    return dataclasses.replace(traj, events=events, info=info, status=status)


def _first_order_gain(scheme: Scheme) -> float:
    if scheme.law == "resolved-acceleration" or scheme.law == "second-order":
        return float(np.max(np.asarray(scheme.Kp, dtype=float) /
                            np.asarray(scheme.Kd, dtype=float)))
    if scheme.law == "resolved-rate":
        return 1.0
    return float(np.max(np.asarray(scheme.K, dtype=float)))
