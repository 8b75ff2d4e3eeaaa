"""The one verb: :func:`track` turns a task reference into a joint trajectory.

It samples the reference, checks the start, runs one CLIK scheme in the compiled loop
(:mod:`trajik.integration`) and returns the trajectory with its diagnostics. With
``passage=True`` it first analyses the reference's singular crossings
(:func:`trajik.singular.analysis.analyze`), drives through the admissible ones with the generic
singular passage, and never forces an inadmissible one: it falls back to damped least squares
sized for the violation and says so.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from trajik._version import __version__
from trajik.integration import (
    Integrator,
    check_error_tolerance,
    integrate,
    passage_steps,
    sample_reference,
    start_events,
    time_grid,
)
from trajik.kinematics.tasks import Task
from trajik.models import Chain
from trajik.results.events import Event, status_of
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.scheme import Scheme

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
    admissibility_tolerance: float | None = None,
    fallback_speed: float = 1.0,
    passage_remedy: str = "damp",
    error_tolerance: float = 1e-2,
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
    start_tolerance : float
        Largest accepted ``||x_d(t_start) − f(q0)||``.
    allow_start_error : bool
        Continue (and record a ``start-error`` event) when the start is off by more.
    passage : bool
        Analyse the reference's singular crossings first, then drive through the admissible
        ones with the generic singular passage (square task Jacobian; laws
        ``resolved-rate``, ``inverse`` or ``resolved-acceleration`` with the exact inverse;
        :mod:`trajik.singular.passage` says what is done at each crossing).
        The passage band is held open around each crossing the analysis predicted (a state
        that lags the reference, as with Euler and a second-order law, may see sigma turn back
        short of zero). Each crossing becomes a ``singular-crossing`` event with the branch
        taken and the other root; a predicted crossing the run did not pass, a
        ``missed-crossing`` warning. When a crossing is inadmissible the passage is not
        forced: the run falls back to adaptive damped least squares with a damping sized for
        the violation, and the result carries an ``inadmissible-crossing`` event with the
        crossing time and the residual.
    passage_window : float, optional
        Half-width of the passage band in steps, ``eps = window · dt · |dsigma/dt|``; 1 for RK4
        and 8 for Euler by default (an Euler band narrower than a step can pick the wrong branch).
    admissibility_tolerance : float, optional
        Largest residual ``|rho_p|`` (task units) deemed admissible; by default each
        crossing's own resolution (what the reference and the analysis step resolve, see
        :class:`trajik.singular.analysis.Crossing`).
    fallback_speed : float
        Joint speed (rad/s or m/s) the fallback damping is sized for:
        ``lambda = K |rho| / (2 fallback_speed)`` bounds the null-direction speed
        ``sigma |u . r| / (sigma^2 + lambda^2) <= |u . r| / (2 lambda)``.
    passage_remedy : {"damp", "reduce"}
        What to do at an inadmissible crossing: ``"damp"`` falls back to damped least squares
        sized by ``fallback_speed``; ``"reduce"`` reduces the task by its component along the
        left null vector near the crossing (the robot treated as redundant, the second paper's
        remedy) and restores the full task after it (:mod:`trajik.singular.passage`).
    error_tolerance : float
        A ``task-error`` event marks the stretches where ``||e||`` exceeds this (task units, m
        and rad): the reference may leave the workspace, or the scheme cannot keep up.

    Returns
    -------
    JointTrajectory
        ``info`` describes the run (chain, task, scheme, integrator, dt, timings); with
        ``passage`` on, ``info["singularities"]`` holds the analysis.

    Raises
    ------
    StartMismatch
        ``f(q0)`` is farther than ``start_tolerance`` from the start of the reference.
    SingularityError
        The task Jacobian is singular at ``q0`` for an inverse-based law.
    InvalidScheme, InvalidReference
        Naming the setting at fault (``run.dt``, ``run.integrator``, ``scheme.Kp``, ...).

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
    check_error_tolerance(error_tolerance)  # before the sampling: a bad setting fails at once
    t, task, ref = sample_reference(reference, task, dt, t_start, t_end, integrator)
    q_start = chain._q(q0, "q0")[0][0].copy()
    qd_start = np.zeros(chain.dof) if qd0 is None else chain._q(qd0, "qd0")[0][0].copy()
    window = passage_steps(scheme, task, chain.dof, integrator, passage, passage_window)
    start = (chain, task, scheme, q_start, ref.x[0], float(t[0]), start_tolerance,
             allow_start_error)
    start_err: float | None = None
    events: list[Event] = []
    if passage:  # the analysis needs a checked start; otherwise the run's first sample tells
        start_err, events = start_events(*start)
    info: dict[str, Any] = {"trajik_version": __version__, "chain": chain.name}
    how = report = None
    if passage:
        # imported here: the analysis predicts the crossings with a track of its own
        from trajik.singular.analysis import analyze
        from trajik.singular.passage import plan

        report = analyze(chain, reference, task, q0=q_start, dt=max(dt, 0.005),
                         t_start=float(t[0]), t_end=float(t[-1]),
                         tolerance=admissibility_tolerance)
        how = plan(report, scheme, t, window, passage_remedy, fallback_speed)
        scheme, window = how.scheme, how.window
        info.update(how.info)
    info.update(task=task.describe(), scheme=scheme.describe(), integrator=integrator, dt=dt,
                start_error=start_err, passage_window=window)
    traj = integrate(chain, task, scheme, t, ref, q_start, qd_start, integrator, window,
                     error_tolerance, events + (how.events if how else []), info,
                     crossings=how.crossings if how and window > 0 else None,
                     reduce=bool(how and how.reduce))
    if start_err is None:
        start_err, start_ev = start_events(*start, first=(traj.e[0], float(traj.sigma[0])))
        traj = _amended(traj, start_ev, start_error=start_err)
    if how is not None and report is not None:
        from trajik.singular.passage import finish

        traj = finish(traj, how, report, dt, integrator, scheme)
    return traj


def _amended(traj: JointTrajectory, events: list[Event], **info: Any) -> JointTrajectory:
    # traj with more events (in time order, the status updated) and info entries
    if not events:
        traj.info.update(info)  # a result of this call: nobody else holds its info yet
        return traj
    merged = sorted(traj.events + tuple(events), key=lambda ev: (ev.index_start, ev.index_end))
    return dataclasses.replace(traj, events=tuple(merged), info={**traj.info, **info},
                               status=status_of(merged, traj.status == "diverged"))
