"""Online tracking: one CLIK step per control period, inside a servo loop.

:class:`Tracker` runs the same compiled loop as :func:`trajik.track`, one sample at a time: fed
the samples of a reference, it reproduces ``track``'s trajectory to the bit. It keeps what it has
run (``trajectory()``, ``events``), so the diagnostics of an offline run are there online too.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import flags as _flags
from trajik._kernels import loop as _loop
from trajik._kernels.borrow import kernel_ready
from trajik._kernels.chain import is_identity
from trajik._kernels.laws import work_buffers
from trajik._kernels.packing import Outputs
from trajik.exceptions import InvalidInput, InvalidScheme, SingularityError
from trajik.integration import (
    INTEGRATORS,
    Tolerances,
    build_result,
    check_limited_start,
    output_buffers,
    run_settings,
)
from trajik.kinematics.tasks import Task
from trajik.models import Chain
from trajik.results.events import Event
from trajik.results.trajectory import JointTrajectory
from trajik.schemes.scheme import Scheme

__all__ = ["Tracker"]

_FIRST_CAPACITY = 1024  # samples kept before the history doubles


class Tracker:
    """Closed-loop inverse kinematics one control period at a time.

    Parameters
    ----------
    chain : Chain
    scheme : Scheme, optional
        The CLIK law; scheme (11) with ``Kp = 100``, ``Kd = 20`` when omitted. With
        ``enforce_limits`` every step keeps the limits as :func:`trajik.track` does (``q0``
        and ``qd0`` are checked as there: inside the limits, able to brake).
    q0 : array_like, shape (dof,)
        The configuration at the first step (rad, m).
    dt : float
        The control period (s).
    task : Task, optional
        The task coordinates; the tool position when omitted.
    integrator : {"euler", "rk4"}
        ``"rk4"`` needs the reference at ``t``, ``t + dt/2`` and ``t + dt`` at each step.
    qd0 : array_like, shape (dof,), optional
        Start joint velocity of second-order laws (zero when omitted).
    tolerances : Tolerances, optional
        Only ``task_error`` is read: steps whose ``||e||`` exceeds it are flagged (the start
        is not checked: the loop closes a start error).

    Notes
    -----
    :meth:`step` takes the reference at the current time and returns the joint position,
    velocity and acceleration to command now; the state then moves one period on. A step whose
    law fails (a singular Jacobian for an exact inverse, a divergence) raises and leaves the
    state as it was. Each step costs the compiled loop's step and a few microseconds of Python.

    Examples
    --------
    >>> import numpy as np
    >>> from trajik import Tracker, presets
    >>> arm = presets.puma560_arm()
    >>> tracker = Tracker(arm, q0=np.zeros(3), dt=0.002)
    >>> p0 = arm.fk(np.zeros(3))[:3, 3]
    >>> q, qd, qdd = tracker.step(p0 + [0.0, 1e-4, 0.0], [0.0, 0.05, 0.0])
    >>> q.shape, bool(np.all(q == 0.0)), tracker.t
    ((3,), True, 0.002)
    """

    def __init__(self, chain: Chain, scheme: Scheme | None = None, *, q0: ArrayLike,
                 dt: float, task: Task | None = None, integrator: str = "euler",
                 qd0: ArrayLike | None = None, tolerances: Tolerances | None = None) -> None:
        chain, scheme, tolerances = run_settings(chain, scheme, tolerances)
        if integrator not in INTEGRATORS:
            raise InvalidScheme("integrator", "unknown integrator", got=integrator,
                                expected="'euler' or 'rk4'")
        self.chain, self.scheme = chain, scheme
        self.task = Task.position_only() if task is None else task
        self.dt = validation.time_step(dt, "dt", error=InvalidScheme)
        self.integrator = integrator
        self.tolerances = tolerances
        self._tol2 = self.tolerances.task_error ** 2
        self._kernel: Any = None  # the compiled loop's entry, found at the first step
        assert chain.limits is not None
        dof, m, nx = chain.dof, self.task.m, self.task.nx
        rows = 3 if integrator == "rk4" else 1  # t (and t + dt/2, t + dt)
        self._ref = (np.zeros((rows, nx)), np.zeros((rows, m)), np.zeros((rows, m)))
        task_arrays = self.task.packed(dof)
        self._position_rows = np.asarray(task_arrays.pos_rows, dtype=np.int64)
        red = scheme.redundancy(chain, self.task)
        self._enforce = red.enforce
        packed = scheme.packed(m, dof, chain.limits.velocity, red)
        ready = _loop.ready_bundle
        self._constant = (
            tuple(kernel_ready(a) for a in chain.packed), is_identity(chain.packed.coupling),
            _loop.size_class(m, dof), ready(task_arrays), ready(packed[:-1]),
            ready(red) if red.on else None, integrator == "rk4")
        self._band = (0.0, np.zeros(m), np.empty((0, 2)))
        self._limits = tuple(kernel_ready(a) for a in chain.limits.packed)
        nj = chain.packed.axis.shape[0]
        e = np.empty
        self._scratch = (work_buffers(nj, dof, m, red.rows.shape[0] + red.A.shape[0]),
                         (e(nx), e(m), e(m)),
                         _loop.Stages(q=e(dof), qd=e(dof), kq=e((4, dof)), kv=e((4, dof)),
                                      x=e(nx), e=e(m), edot=e(m)))
        self._q0 = chain.check_q(q0, "q0")
        self._qd0 = np.zeros(dof) if qd0 is None else chain.check_q(qd0, "qd0")
        self.reset(self._q0, self._qd0)

    # -- state ----------------------------------------------------------------------------------
    def reset(self, q: ArrayLike, qd: ArrayLike | None = None) -> None:
        """Start again from ``q`` (and ``qd``, zero when omitted) at ``t = 0``, history cleared."""
        dof = self.chain.dof
        self._q = self.chain.check_q(q, "q")
        self._qd = np.zeros(dof) if qd is None else self.chain.check_q(qd, "qd")
        if self._enforce:
            check_limited_start(self.chain, self.integrator, self.dt, self._q, self._qd,
                                self.scheme.is_second_order)
        work = self._scratch[0]
        work.sv[:] = 0.0  # the smallest singular vector starts afresh
        work.svp[:] = 0.0
        work.prev[:] = self._qd  # (hard limits) the velocity "commanded" before the start
        work.h[0] = self.dt
        self._n = 0
        self._allocate(_FIRST_CAPACITY)

    def _allocate(self, capacity: int) -> None:
        # the history, one row beyond the capacity: the kernel writes a failing step's flags
        # and sigma at the sample it would have reached
        old: tuple[Outputs, NDArray[np.int64]] | None = getattr(self, "_history", None)
        out = output_buffers(self.chain, self.task, capacity + 1, limits=self._enforce)
        flags = np.zeros(capacity + 1, dtype=np.int64)
        t = self.dt * np.arange(capacity + 2, dtype=np.float64)
        if old is not None and self._n:
            for new, prev in zip(out[:-1], old[0][:-1], strict=True):
                if prev.shape[0]:
                    new[:self._n] = prev[:self._n]
            flags[:self._n] = old[1][:self._n]
        self._history = (out, flags)
        self._out, self._flags, self._t = out, flags, t
        self._out_tuple = tuple(out)  # the loop's outputs as the batch run passes them
        self._capacity = capacity

    @property
    def t(self) -> float:
        """The time of the next step (s): ``dt`` times the steps taken."""
        return float(self._t[self._n])

    @property
    def q(self) -> NDArray[np.float64]:
        """The configuration the next step starts from (a copy), shape (dof,)."""
        return self._q.copy()

    @property
    def qd(self) -> NDArray[np.float64]:
        """The joint velocity state of a second-order law (a copy), shape (dof,)."""
        return self._qd.copy()

    # -- the step -------------------------------------------------------------------------------
    def step(self, x_d: ArrayLike, xd_d: ArrayLike, xdd_d: ArrayLike | None = None
             ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """One control period: the joint command for the reference at :attr:`t`.

        Parameters
        ----------
        x_d : array_like
            The task value at :attr:`t`: the task's coordinates (shape (m,), or (nx,) for a pose
            task: position rows then the rotation matrix by rows), a position (3,) for a
            position task, or a homogeneous transform (4, 4) for a pose task. With
            ``integrator="rk4"``, a leading axis of 3: the values at ``t``, ``t + dt/2`` and
            ``t + dt``.
        xd_d : array_like, shape (m,) (or (3, m) for RK4)
            The task velocity (a pose task: linear, then angular velocity, m/s and rad/s).
        xdd_d : array_like, shape (m,) (or (3, m)), optional
            The task acceleration (zero when omitted): second-order laws need it, and it gives
            a first-order law's ``qdd``.

        Returns
        -------
        q, qd, qdd : ndarray, shape (dof,)
            The joint position, velocity and acceleration at :attr:`t` (before the step).

        Raises
        ------
        InvalidInput
            Naming ``x_d``, ``xd_d`` or ``xdd_d`` when a shape is wrong or a value not finite.
        SingularityError
            The law failed at this step (a singular Jacobian with an exact inverse, or a
            divergence); the state is left as it was.
        """
        self._fill(x_d, xd_d, xdd_d)
        k = self._n
        if k + 1 >= self._capacity:
            self._allocate(2 * self._capacity)
        out, flags = self._out, self._flags
        chain, identity, square, task, scheme, red, rk4 = self._constant
        args = (chain, identity, square, task, scheme, red, rk4, self._t[:k + 2], k, k + 1,
                self._ref, self._q, self._qd, self._band, self._limits, self._tol2,
                self._out_tuple, flags, *self._scratch, None)  # (no singular passage online)
        if self._kernel is None:
            self._kernel = _entry_point(args)
        prev = self._scratch[0].prev.copy() if self._enforce else None
        done = self._kernel(*args)
        if done != k + 1 or flags[k + 1] != 0:
            if prev is not None:
                self._scratch[0].prev[:] = prev
            self._fail(k, done)
        self._n = k + 1
        return out.Q[k].copy(), out.QD[k].copy(), out.QDD[k].copy()

    def _fill(self, x_d: ArrayLike, xd_d: ArrayLike, xdd_d: ArrayLike | None) -> None:
        # copied straight into the loop's reference rows when the shapes are the task's own
        # (the common case: a few microseconds matter here); a non-finite value makes the
        # step fail, and _fail names it
        xref, vref, aref = self._ref
        lead = () if xref.shape[0] == 1 else (xref.shape[0],)
        if np.shape(x_d) == (*lead, xref.shape[1]):
            _copy(xref.reshape(np.shape(x_d)), x_d, "x_d")
        else:
            xref[...] = self._task_value(x_d, lead)
        for name, value, buf in (("xd_d", xd_d, vref), ("xdd_d", xdd_d, aref)):
            if value is None:
                buf.fill(0.0)
            elif np.shape(value) == (*lead, buf.shape[1]):
                _copy(buf.reshape(np.shape(value)), value, name)
            else:
                raise InvalidInput(name, "has the wrong shape for the task",
                                   got=np.shape(value), expected=str((*lead, buf.shape[1])))
        if xdd_d is not None and not np.isfinite(aref).all():
            # (a first-order law would return a non-finite qdd without failing)
            raise InvalidInput("xdd_d", "is not finite", got=np.asarray(xdd_d).tolist())

    def _task_value(self, x_d: ArrayLike, lead: tuple[int, ...]) -> NDArray[np.float64]:
        # a (4, 4) transform for a pose or position task, a (3,) position for a position task
        xref = self._ref[0]
        rows, nx = xref.shape
        x = validation.array(x_d, "x_d")
        orientation = self.task.orientation
        if x.shape == (*lead, 4, 4) and orientation in ("matrix", "none"):
            p = x[..., :3, 3].reshape(rows, 3)[:, self._position_rows]
            if orientation == "none":
                return p
            return np.concatenate([p, x[..., :3, :3].reshape(rows, 9)], axis=1)
        if x.shape == (*lead, 3) and orientation == "none" and self.task.n_joint_rows == 0:
            return x.reshape(rows, 3)[:, self._position_rows]
        raise InvalidInput("x_d", "has the wrong shape for the task", got=np.shape(x_d),
                           expected=f"{(*lead, nx)} ({', '.join(self.task.coordinate_names)})"
                           + (" or (4, 4)" if orientation in ("matrix", "none") else ""))

    def _fail(self, k: int, done: int) -> None:
        for name, buf in zip(("x_d", "xd_d", "xdd_d"), self._ref, strict=True):
            if not np.isfinite(buf).all():
                self._flags[k:k + 2] = 0
                raise InvalidInput(name, "is not finite", got=buf.tolist())
        bits = int(self._flags[k]) if done <= k else int(self._flags[k + 1])
        self._flags[k:k + 2] = 0  # nothing of the failed step stays in the history
        sigma = float(self._out.SIG[k if done <= k else k + 1])
        if bits & _flags.FLAG_JUMP:
            why = "the joints jumped within one step (an integration stage hit a singularity)"
        elif bits & _flags.FLAG_SINGULAR:
            why = f"the generalised inverse failed (singular task Jacobian, sigma {sigma:.3g})"
        else:
            why = f"joint speeds exceeded {_flags.DIVERGE_RATE:g} or became non-finite"
        raise SingularityError(f"step at t = {self.t:g} s: {why}; the state is unchanged "
                               "(reset, or use inverse='dls-adaptive')")

    # -- what was run ---------------------------------------------------------------------------
    def trajectory(self) -> JointTrajectory:
        """The steps taken so far as a :class:`~trajik.results.JointTrajectory` (a copy)."""
        n = self._n
        if n == 0:
            raise InvalidInput("trajectory", "no step was taken yet", expected="tracker.step(...)")
        out = self._out._replace(**{k: a[:n].copy() if a.shape[0] else a
                                    for k, a in self._out._asdict().items()})
        return build_result(self.chain, self.scheme, self.task, self.integrator, self.dt,
                            self._t[:n].copy(), out, self._flags[:n].copy(), n,
                            self.tolerances.task_error)

    @property
    def events(self) -> tuple[Event, ...]:
        """The events of the steps taken so far (limits, near-singular, task error)."""
        return self.trajectory().events if self._n else ()

    @property
    def last(self) -> dict[str, Any]:
        """Diagnostics of the last step: ``t``, ``e`` (m,), ``sigma``, manipulability, flags."""
        if self._n == 0:
            raise InvalidInput("last", "no step was taken yet", expected="tracker.step(...)")
        k = self._n - 1
        return {"t": float(self._t[k]), "e": self._out.E[k].copy(),
                "sigma": float(self._out.SIG[k]), "manipulability": float(self._out.MAN[k]),
                "flags": int(self._flags[k])}


def _entry_point(args: tuple[Any, ...]) -> Any:
    """The compiled loop's entry for these argument types, past Numba's type dispatch.

    The dispatcher types every argument on every call (hundreds of microseconds for the loop's
    bundles of arrays); a step's arguments keep one type, so the overload is looked up once.
    The plain function under ``NUMBA_DISABLE_JIT``.
    """
    run = _loop._run
    overloads = getattr(run, "overloads", None)
    if overloads is None:
        return run
    from numba import typeof

    signature = tuple(typeof(a) for a in args)
    if signature not in overloads:
        run.compile(signature)
    return overloads[signature].entry_point


def _copy(dst: NDArray[np.float64], value: ArrayLike, name: str) -> None:
    try:
        np.copyto(dst, value, casting="same_kind")  # refuses complex and strings
    except (TypeError, ValueError):
        raise InvalidInput(name, "must be real numbers", got=repr(value)[:60],
                           expected="an array of floats") from None
