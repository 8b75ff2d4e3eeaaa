"""The inversion algorithm of Muszyński & Tchoń (steps 1-7) for the IRb-6 on a track.

docs/theory.md §3: (1) resolved-motion-rate control ``qd = J^-1 yd_d`` from ``q(0)`` while the chart
Jacobian is regular; (2) when its smallest singular value falls below a threshold the trajectory
has entered a neighbourhood of the singular set ``q2 = ±90°``; (3)-(6) there the normal form
(:func:`trajik.singular.irb6.solve_normal_form`) maps ``y_d`` to ``η_d``, inverts (25) and maps
back; (7) the pieces are glued into one :class:`~trajik.results.JointTrajectory` with continuous
``q`` and ``qd``, and the jumps at the seams are reported. The paper's transformations are global,
so :func:`normal_form_trajectory` also solves the whole interval through (4)-(6).

Both return the per-sample diagnostics of :func:`trajik.track` (task error through the chain's
chart task, smallest singular value, limit slack) and events, one ``singular-crossing`` per
crossing of ``q2 = 90°`` with its admissibility residual (26) and branch.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import presets
from trajik._version import __version__
from trajik.exceptions import InvalidInput, InvalidModel, InvalidReference
from trajik.integration import solve_grid
from trajik.kinematics import Task, sigma_and_manipulability, smallest_singular_value
from trajik.models import Chain
from trajik.results.events import Event, limit_events, status_of
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.scheme import Scheme
from trajik.singular import irb6

__all__ = ["Inversion", "Piece", "Seam", "invert_irb6", "normal_form_trajectory"]

FloatArray = NDArray[np.float64]
Reference = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


class Piece(NamedTuple):
    """One stretch of the glued trajectory, samples ``index_start..index_end`` (inclusive).

    ``kind`` is ``"regular"`` (resolved-rate control by :func:`trajik.track`) or
    ``"normal-form"``; ``reason`` says why a regular piece ended.
    """

    kind: Literal["regular", "normal-form"]
    index_start: int
    index_end: int
    t_start: float
    t_end: float
    reason: str = ""


class Seam(NamedTuple):
    """Where two pieces meet: both are evaluated at the same ``sample`` (index; time ``t``, s).

    ``dq``, ``dqd``, ``dqdd`` are the largest differences between the two pieces there, over the
    joints (m, m/s, m/s² for q1; rad, rad/s, rad/s² otherwise); ``sigma`` is the chart
    Jacobian's smallest singular value at the seam.
    """

    kind: Literal["enter", "leave"]
    sample: int
    t: float
    dq: float
    dqd: float
    dqdd: float
    sigma: float


@dataclass(frozen=True, eq=False)
class Inversion:
    """Result of :func:`invert_irb6`.

    Attributes
    ----------
    trajectory : JointTrajectory
        The glued joint trajectory with its diagnostics.
    pieces : tuple of Piece
        Regular and normal-form stretches, in time order.
    seams : tuple of Seam
        Every junction, with the jumps in ``q``, ``qd`` and ``qdd`` there.
    solutions : tuple of irb6.NormalFormSolution
        The normal-form solution of each singular piece (branch, rejected branch, residual (26)).
    """

    trajectory: JointTrajectory
    pieces: tuple[Piece, ...]
    seams: tuple[Seam, ...]
    solutions: tuple[irb6.NormalFormSolution, ...]

    @property
    def max_seam_jump(self) -> tuple[float, float]:
        """Largest ``(dq, dqd)`` over the seams (0 when there are none)."""
        return (max((s.dq for s in self.seams), default=0.0),
                max((s.dqd for s in self.seams), default=0.0))


def normal_form_trajectory(
    reference: Any,
    t: ArrayLike,
    *,
    chain: Chain | None = None,
    geometry: irb6.IRb6Geometry = irb6.IRB6,
    branch: Literal["auto"] | int = "auto",
    admissibility_tol: float = 1e-9,
) -> JointTrajectory:
    """The normal-form solution on the whole interval, through the global transformations.

    Parameters
    ----------
    reference : object with ``sample(t)``
        Vector reference of the chart (3) coordinates that gives the jerk (``Samples.xddd``).
    t : array_like, shape (N,)
        Strictly increasing sample times [s].
    chain : Chain, optional
        :func:`trajik.presets.irb6_on_track` by default; its limits choose the branch of (20).
    geometry : irb6.IRb6Geometry
        Must match ``chain``.
    branch : {"auto", 1, -1}
    admissibility_tol : float
        Largest acceptable residual (26) [m].

    Returns
    -------
    JointTrajectory
        ``info["normal_form"]`` holds the branch, the rejected branch and its violated limits,
        the singular instants and the residuals (26).

    Raises
    ------
    InadmissibleCrossing, SingularityError, InvalidReference
        As :func:`trajik.singular.irb6.solve_normal_form`; a reference without its jerk.
    """
    chain, task = _setup(chain, geometry)
    t = np.array(t, dtype=float)
    ref = _sample(reference, t)
    tic = time.perf_counter()
    sol = irb6.solve_normal_form(t, *ref, geometry=geometry, limits=chain.limits, branch=branch,
                                 admissibility_tol=admissibility_tol)
    elapsed = time.perf_counter() - tic
    events = _crossing_events(sol, t, None)
    info = {"method": "normal form (25), global transformations (4)-(6)",
            "normal_form": _describe(sol), "timings": {"solve_s": elapsed}}
    return _trajectory(chain, task, t, ref, sol.q, sol.qd, sol.qdd, np.zeros(len(t), np.int64),
                       events, info)


def invert_irb6(
    reference: Any,
    t: ArrayLike,
    *,
    chain: Chain | None = None,
    q0: ArrayLike | None = None,
    scheme: Scheme | None = None,
    integrator: Literal["euler", "rk4"] = "rk4",
    sigma_threshold: float = 0.05,
    geometry: irb6.IRb6Geometry = irb6.IRB6,
    branch: Literal["auto"] | int = "auto",
    admissibility_tol: float = 1e-9,
) -> Inversion:
    """The paper's algorithm: resolved rate while regular, the normal form near ``q2 = 90°``.

    A regular piece is integrated by :func:`trajik.track` (``scheme``, default resolved-rate
    control ``qd = J^-1 yd_d``) on the chart task from its start state until the chart
    Jacobian's smallest singular value drops below ``sigma_threshold``. From that sample the
    normal form takes over on the branch of (20) that continues the incoming configuration, until
    the singular value has passed its minimum and is back above the threshold; the next regular
    piece starts from the normal-form state there. The normal form owns the samples of its
    neighbourhood, a regular piece the others; at each seam both are evaluated and compared.

    Parameters
    ----------
    reference : object with ``sample(t)``
        Vector reference of the chart (3) coordinates that gives the jerk (``Samples.xddd``).
    t : array_like, shape (N,)
        Uniform sample times [s], ``N >= 2``; the step is the integration step.
    chain : Chain, optional
        :func:`trajik.presets.irb6_on_track` by default.
    q0 : array_like, shape (6,), optional
        Start configuration; by default the normal-form solution at ``t[0]`` (position level).
    scheme : Scheme, optional
        Law of the regular pieces; ``Scheme("resolved-rate")`` by default.
    integrator : {"euler", "rk4"}
    sigma_threshold : float
        Smallest singular value of the chart Jacobian that marks the neighbourhood of the
        singular set (its units: m and dimensionless mixed, as the chart's).
    geometry : irb6.IRb6Geometry
        Must match ``chain``.
    branch : {"auto", 1, -1}
        Branch of (20) tried first in each neighbourhood; the other is taken if it continues the
        incoming configuration better.
    admissibility_tol : float
        Largest acceptable residual (26) [m].

    Returns
    -------
    Inversion

    Raises
    ------
    InadmissibleCrossing
        A crossing of ``q2 = 90°`` violates (26): no bounded joint solution exists through it.
        Checked on the whole reference before anything is integrated.
    InvalidInput, InvalidReference
        A non-uniform grid, a bad threshold, a reference without its jerk.

    Examples
    --------
    >>> from trajik.references import Samples
    >>> class Ellipse:
    ...     def sample(self, t):
    ...         return Samples(np.atleast_1d(t), *irb6.example27_reference(np.atleast_1d(t)))
    >>> inv = invert_irb6(Ellipse(), np.linspace(0.0, 6.0, 3001))
    >>> [p.kind for p in inv.pieces]
    ['regular', 'normal-form', 'regular']
    >>> bool(max(inv.max_seam_jump) < 1e-9)
    True
    """
    chain, task = _setup(chain, geometry)
    t = np.array(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InvalidInput("t", "needs at least two samples", got=t.shape, expected="(N,), N >= 2")
    dt = float(t[-1] - t[0]) / (t.size - 1)
    if not dt > 0 or np.abs(np.diff(t) - dt).max() > 1e-9 * dt:
        raise InvalidInput("t", "must be uniform (its step is the integration step)",
                           got=f"steps {np.diff(t).min():.6g}..{np.diff(t).max():.6g} s")
    if not (np.isfinite(sigma_threshold) and sigma_threshold > 0):
        raise InvalidInput("sigma_threshold", "must be positive", got=sigma_threshold,
                           expected="e.g. 0.05")
    scheme = Scheme("resolved-rate") if scheme is None else scheme
    ref = _sample(reference, t)
    t0s, residuals = irb6.crossings(t, *ref, geometry=geometry, tol=admissibility_tol)  # (26) first
    N = t.size
    opts: dict[str, Any] = {"geometry": geometry, "limits": chain.limits,
                            "admissibility_tol": admissibility_tol}
    if q0 is None:
        q_start = _solve(t, ref, slice(0, 1), branch, opts).q[0]
    else:
        q_start = np.asarray(q0, dtype=float)
    qd_start = np.linalg.solve(task.jacobian(chain, q_start), ref[1][0])
    Q, QD, QDD = (np.empty((N, 6)) for _ in range(3))
    flags = np.zeros(N, dtype=np.int64)
    pieces: list[Piece] = []
    seams: list[Seam] = []
    solutions: list[irb6.NormalFormSolution] = []
    events: list[Event] = []
    i, pending = 0, None  # pending: the normal-form piece whose leave seam is still to measure
    tic = time.perf_counter()
    while True:
        reg = solve_grid(chain, reference, scheme, q0=q_start, qd0=qd_start, dt=dt, task=task,
                         integrator=integrator, t_start=float(t[i]), t_end=float(t[-1]))
        if pending is not None:
            state = (reg.q[0], reg.qd[0], reg.qdd[0])
            seams.append(_seam("leave", i, t, state, pending, -1, task, chain))
        low = np.flatnonzero(reg.sigma[1:] < sigma_threshold) + 1
        n = len(reg.t)
        if low.size == 0 and n == N - i:  # regular to the end
            _copy((Q, QD, QDD), reg, i, n)
            flags[i:] = reg.flags
            events += _shift(reg.events, t, i, n)
            pieces.append(Piece("regular", i, N - 1, float(t[i]), float(t[-1])))
            break
        k = int(low[0]) if low.size else n - 1
        why = (f"sigma = {reg.sigma[k]:.4g} < {sigma_threshold:g}" if low.size else
               "diverged before the singular neighbourhood: " + "; ".join(
                   ev.message for ev in reg.events_of("diverged")))
        a = i + k
        _copy((Q, QD, QDD), reg, i, k)
        flags[i:a] = reg.flags[:k]
        events += _shift(reg.events, t, i, k)
        if k:
            pieces.append(Piece("regular", i, a - 1, float(t[i]), float(t[a - 1]), why))
        sol = _singular_piece(t, ref, a, reg.q[k], sigma_threshold, branch, opts, chain, task)
        seams.append(_seam("enter", a, t, (reg.q[k], reg.qd[k], reg.qdd[k]), sol, 0, task,
                           chain))
        solutions.append(sol)
        b = a + len(sol.t) - 1  # the normal form's last sample: the leave seam, or the end
        end = b if b == N - 1 else b - 1  # the seam sample belongs to the next regular piece
        for dst, src in zip((Q, QD, QDD), (sol.q, sol.qd, sol.qdd), strict=True):
            dst[a:end + 1] = src[:end + 1 - a]
        pieces.append(Piece("normal-form", a, end, float(t[a]), float(t[end])))
        events += _crossing_events(sol, t, (a, end))
        if b == N - 1:
            break
        i, q_start, qd_start, pending = b, sol.q[-1], sol.qd[-1], sol
    elapsed = time.perf_counter() - tic
    traj = _trajectory(chain, task, t, ref, Q, QD, QDD, flags, events, {
        "method": "inversion algorithm (steps 1-7): resolved rate + normal form (25)",
        "scheme": scheme.describe(), "integrator": integrator, "dt": dt,
        "sigma_threshold": sigma_threshold, "singular_times_s": t0s.tolist(),
        "admissibility_residual_m": residuals.tolist(), "timings": {"loop_s": elapsed}})
    traj.info["pieces"] = [p._asdict() for p in pieces]
    traj.info["seams"] = [s._asdict() for s in seams]
    traj.info["normal_form"] = [_describe(s) for s in solutions]
    return Inversion(traj, tuple(pieces), tuple(seams), tuple(solutions))


# --- helpers ------------------------------------------------------------------------------------
def _setup(chain: Chain | None, g: irb6.IRb6Geometry) -> tuple[Chain, Task]:
    chain = presets.irb6_on_track() if chain is None else chain
    task = presets.irb6_chart()
    probe = np.array([0.4, 1.0, 1.4, -0.2, 0.3, 0.5])  # a regular configuration inside (1)
    if chain.dof != 6 or np.abs(task.value(chain, probe) - irb6.chart(probe, g)).max() > 1e-9:
        raise InvalidModel("chain", "is not the IRb-6 of the normal form's geometry",
                           got=chain.name, expected=f"presets.irb6_on_track() with {g}")
    return chain, task


def _sample(reference: Any, t: FloatArray) -> Reference:
    s = reference.sample(t)
    if s.xddd is None:
        raise InvalidReference("reference", "the normal form needs the jerk of the reference "
                               "(its samples have xddd = None)",
                               expected="a reference with exact third derivatives")
    return (np.asarray(s.x, dtype=float), np.asarray(s.xd, dtype=float),
            np.asarray(s.xdd, dtype=float), np.asarray(s.xddd, dtype=float))


def _copy(out: tuple[FloatArray, ...], reg: JointTrajectory, i: int, k: int) -> None:
    for dst, src in zip(out, (reg.q, reg.qd, reg.qdd), strict=True):
        dst[i:i + k] = src[:k]


def _shift(events: tuple[Event, ...], t: FloatArray, i: int, k: int) -> list[Event]:
    """A regular piece's events within its first ``k`` samples, indexed on the whole grid."""
    out = []
    for ev in events:
        if ev.kind in ("limit", "velocity-limit") or ev.index_start >= k:
            continue  # limits are re-measured on the glued trajectory; later events never happen
        end = min(ev.index_end, k - 1) + i
        out.append(ev._replace(index_start=ev.index_start + i, index_end=end, t_end=float(t[end])))
    return out


def _solve(t: FloatArray, ref: Reference, w: slice, branch: Literal["auto"] | int,
           opts: dict[str, Any]) -> irb6.NormalFormSolution:
    return irb6.solve_normal_form(t[w], ref[0][w], ref[1][w], ref[2][w], ref[3][w],
                                  branch=branch, **opts)


def _singular_piece(t: FloatArray, ref: Reference, a: int, q_in: FloatArray, threshold: float,
                    branch: Literal["auto"] | int, opts: dict[str, Any], chain: Chain,
                    task: Task) -> irb6.NormalFormSolution:
    """Normal form from sample ``a`` until sigma is back above ``threshold`` (inclusive)."""
    eta2 = np.abs(ref[0][:, 3] + 0.5 * np.pi)  # |q2 - 90°| along any solution of the chart
    beyond = np.flatnonzero(eta2[a + 1:] > 2.0 * eta2[a]) + a + 1
    last = len(t) - 1
    for c in (int(beyond[0]) if beyond.size else last, last):  # a window, else up to the end
        sol = _solve(t, ref, slice(a, c + 1), branch, opts)
        if np.abs(sol.q[0] - q_in).max() > 1e-6 and sol.rejected.defined:
            # continuity first: the other branch of (20) if it continues the incoming piece
            other = _solve(t, ref, slice(a, c + 1), -sol.branch, opts)
            if np.abs(other.q[0] - q_in).max() < np.abs(sol.q[0] - q_in).max():
                sol = other
        sigma = np.asarray(smallest_singular_value(task.jacobian(chain, sol.q)))
        lowest = max(int(np.argmin(sigma)), 1)
        back = np.flatnonzero(sigma[lowest:] >= threshold) + lowest
        if back.size or c == last:
            end = a + (int(back[0]) if back.size else c - a)
            return _solve(t, ref, slice(a, end + 1), sol.branch, opts)
    raise AssertionError("unreachable")  # pragma: no cover


def _seam(kind: Literal["enter", "leave"], index: int, t: FloatArray,
          other: tuple[FloatArray, ...], sol: irb6.NormalFormSolution, k: int, task: Task,
          chain: Chain) -> Seam:
    """Compare a regular piece's state at sample ``index`` with the normal form's sample ``k``."""
    d = [float(np.abs(x - s[k]).max())
         for x, s in zip(other, (sol.q, sol.qd, sol.qdd), strict=True)]
    sigma = float(smallest_singular_value(task.jacobian(chain, sol.q[k])))
    return Seam(kind, index, float(t[index]), d[0], d[1], d[2], sigma)


def _crossing_events(sol: irb6.NormalFormSolution, t: FloatArray,
                     span: tuple[int, int] | None) -> list[Event]:
    out = []
    rej = sol.rejected
    other = f"branch {rej.branch:+d} rejected: {rej.reason}" if rej.reason else ""
    for t0, res in zip(sol.singular_times, sol.admissibility, strict=True):
        i = int(np.argmin(np.abs(t - t0)))
        a, b = span if span is not None else (i, i)
        ta, tb = (float(t[a]), float(t[b])) if span is not None else (float(t0), float(t0))
        msg = (f"normal form (25) through q2 = 90° at t = {t0:.6g} s; admissibility residual "
               f"(26) η_d1(t0) = {res:.3g} m; branch {sol.branch:+d} of (20)"
               + (f"; {other}" if other else ""))
        out.append(Event("singular-crossing", msg, ta, tb, a, b, float(t0), "info"))
    if span is not None and not out:
        out.append(Event("near-singular", "normal form (25) in the neighbourhood of q2 = 90° "
                         "(no crossing)", float(t[span[0]]), float(t[span[1]]), *span,
                         severity="info"))
    return out


def _describe(sol: irb6.NormalFormSolution) -> dict[str, Any]:
    rej = sol.rejected
    return {"t_start": float(sol.t[0]), "t_end": float(sol.t[-1]), "branch": sol.branch,
            "violations": [str(v) for v in sol.violations],
            "singular_times_s": sol.singular_times.tolist(),
            "admissibility_residual_m": sol.admissibility.tolist(),
            "rejected_branch": {"branch": rej.branch, "defined": rej.defined,
                                "reason": rej.reason,
                                "violations": [str(v) for v in rej.violations],
                                "margin": None if not np.isfinite(rej.margin) else rej.margin}}


def _trajectory(chain: Chain, task: Task, t: FloatArray, ref: Reference, q: FloatArray,
                qd: FloatArray, qdd: FloatArray, flags: NDArray[np.int64], events: list[Event],
                info: dict[str, Any]) -> JointTrajectory:
    """Pack joint samples with the diagnostics :func:`trajik.track` gives."""
    assert chain.limits is not None
    st = task.evaluate(chain, q, qd, x_ref=ref[0])
    slack = chain.limits.slack(q)
    events += limit_events(t, slack, chain.limits.limit_names, qd, chain.limits.velocity,
                           tuple(chain.coordinates or ()))
    events.sort(key=lambda ev: (ev.index_start, ev.index_end))
    info = {"trajik_version": __version__, "chain": chain.name, "task": task.describe(), **info}
    sigma, manip = sigma_and_manipulability(st.J)
    return JointTrajectory(
        t=t, q=q, qd=qd, qdd=qdd, x=st.x, e=st.e, edot=ref[1] - np.einsum("nij,nj->ni", st.J, qd),
        sigma=np.asarray(sigma), manipulability=np.asarray(manip), limit_slack=slack, flags=flags,
        coordinates=tuple(chain.coordinates or ()),
        prismatic=tuple(bool(b) for b in chain.is_prismatic),
        task_coordinates=task.coordinate_names, limit_names=chain.limits.limit_names,
        status=status_of(events), events=tuple(events), info=info)
