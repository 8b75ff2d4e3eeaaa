"""The one verb: :func:`track` turns a task reference into a joint trajectory.

It validates the settings, samples the reference (:mod:`trajik.integration`), plans the singular
passage when asked (:mod:`trajik.singular.passage`), runs one CLIK scheme in the compiled loop and
returns the trajectory with its diagnostics, amended with what only the whole run can tell (the
start error, crossings the run did not pass).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from trajik.exceptions import InvalidInput
from trajik.integration import (
    Integrator,
    Tolerances,
    check_start,
    integrate,
    run_settings,
    sample_reference,
    time_grid,
)
from trajik.kinematics.tasks import Task
from trajik.models import Chain
from trajik.results.events import Event, status_of
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.scheme import Scheme
from trajik.singular.passage import PassageSettings, plan

__all__ = ["time_grid", "track"]

_F = TypeVar("_F", bound=Callable[..., Any])

# Keywords of earlier versions, and what replaced them (named in the error a caller gets).
_REPLACED = {
    "start_tolerance": "tolerances=Tolerances(start=...)",
    "allow_start_error": "tolerances=Tolerances(allow_start_error=True)",
    "error_tolerance": "tolerances=Tolerances(task_error=...)",
    "passage_window": "passage=PassageSettings(window=...)",
    "admissibility_tolerance": "passage=PassageSettings(admissibility_tolerance=...)",
    "fallback_speed": "passage=PassageSettings(fallback_speed=...)",
}


def _replaced_keywords(fn: _F) -> _F:
    # a keyword of an earlier version gets an error that names its replacement, not a bare
    # TypeError (the signature shown stays fn's own)
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        old = [k for k in kwargs if k in _REPLACED]
        if old:
            raise InvalidInput(old[0], "was replaced", got=f"{old[0]}=...",
                               expected=_REPLACED[old[0]] + " (trajik.Tolerances, "
                               "trajik.PassageSettings)")
        return fn(*args, **kwargs)
    return wrapper  # type: ignore[return-value]


@_replaced_keywords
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
    tolerances: Tolerances | None = None,
    passage: bool | PassageSettings = False,
) -> JointTrajectory:
    """Solve a task trajectory into a joint trajectory by closed-loop inverse kinematics.

    Parameters
    ----------
    chain : Chain
    reference : object with ``sample(t)``
        A :mod:`trajik.references` reference (vector or pose samples), on ``[t_start, t_end]``.
    scheme : Scheme, optional
        The CLIK law; the paper's scheme (11) with ``Kp = 100``, ``Kd = 20`` when omitted.
    q0 : array_like, shape (dof,)
        Start configuration (rad, m); ``f(q0)`` must match ``x_d(t_start)``.
    dt : float
        Sampling time (s); must divide the horizon.
    qd0 : array_like, shape (dof,), optional
        Start joint velocity of second-order schemes (zero when omitted).
    task : Task, optional
        Inferred from the reference when omitted (3 components: position; a pose: pose).
    t_start, t_end : float, optional
        The reference's own span by default.
    integrator : {"euler", "rk4"}
        ``"euler"`` is the paper's discrete implementation (law evaluated at ``t[k]``,
        ``q[k+1] = q[k] + dt qd[k]``); ``"rk4"`` the classical Runge–Kutta scheme (the reference
        is sampled at half steps).
    tolerances : Tolerances, optional
        The start tolerance (1e-6), whether a start off by more is allowed (the loop closes the
        gap), and the task error above which a ``task-error`` event is raised (1e-2).
    passage : bool or PassageSettings
        Analyse the reference's singular crossings first, then drive through the admissible
        ones with the generic singular passage (``docs/theory.md``; square task Jacobian; laws
        ``resolved-rate``, ``inverse`` or ``resolved-acceleration`` with the exact inverse).
        The passage band is held open around each crossing the analysis predicted (a state
        that lags the reference, as with Euler and a second-order law, may see sigma turn back
        short of zero). Each crossing becomes a ``singular-crossing`` event with the branch
        taken and the other root; a predicted crossing the run did not pass, a
        ``missed-crossing`` warning. When a crossing is inadmissible the passage is not
        forced: the run falls back to adaptive damped least squares with a damping sized for
        the violation, and the result carries an ``inadmissible-crossing`` event with the
        crossing time and the residual. ``True`` takes the default
        :class:`~trajik.singular.passage.PassageSettings`.

    Returns
    -------
    JointTrajectory
        ``info`` describes the run (chain, task, scheme, integrator, dt, timings); with
        ``passage`` on, ``info["singularities"]`` holds the analysis.

    Raises
    ------
    StartMismatch
        ``f(q0)`` is farther than ``tolerances.start`` from the start of the reference.
    SingularityError
        The task Jacobian is singular at ``q0`` for an inverse-based law.
    InvalidScheme, InvalidReference, InvalidModel
        Naming the parameter at fault (``dt``, ``integrator``, ``q0``, ``scheme.Kp``, ...).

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
    chain, scheme, tolerances = run_settings(chain, scheme, tolerances)
    settings = PassageSettings.of(passage)
    sampled = sample_reference(reference, task, dt, t_start, t_end, integrator)
    q_start = chain.check_q(q0, "q0")
    qd_start = np.zeros(chain.dof) if qd0 is None else chain.check_q(qd0, "qd0")
    events: list[Event] = []
    start_err: float | None = None
    passage_plan = None
    if settings is not None:  # the analysis needs a checked start
        start_err, events = check_start(chain, sampled, scheme, q_start, tolerances)
        passage_plan = plan(chain, reference, scheme, sampled, q_start, settings)
        scheme = passage_plan.scheme
    traj = integrate(chain, scheme, sampled, q_start, qd_start,
                     band=None if passage_plan is None else passage_plan.band,
                     task_error=tolerances.task_error)
    if start_err is None:  # the run's first sample tells, unless sigma is small there
        start_err, events = check_start(chain, sampled, scheme, q_start, tolerances,
                                        first=(traj.e[0], float(traj.sigma[0])))
    info: dict[str, Any] = {"start_error": start_err}
    if passage_plan is not None:
        events += [*passage_plan.events, *passage_plan.amend(traj, sampled.dt, integrator)]
        traj = dataclasses.replace(traj, events=passage_plan.shown(traj.events, sampled.dt))
        info.update(passage_plan.info)
    return _amended(traj, events, info)


def _amended(traj: JointTrajectory, events: list[Event], info: dict[str, Any]
             ) -> JointTrajectory:
    # traj with more events (in time order, the status updated) and info entries
    if not events:
        traj.info.update(info)  # a result of this call: nobody else holds its info yet
        return traj
    merged = sorted(traj.events + tuple(events), key=lambda ev: (ev.index_start, ev.index_end))
    return dataclasses.replace(traj, events=tuple(merged), info={**traj.info, **info},
                               status=status_of(merged, traj.status == "diverged"))
