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
from trajik._kernels import online as _online
from trajik._kernels.borrow import kernel_ready
from trajik._kernels.chain import is_identity
from trajik._kernels.laws import general_inverse, work_buffers
from trajik._kernels.packing import Outputs
from trajik.exceptions import InvalidInput, InvalidScheme, SingularityError
from trajik.integration import (
    INTEGRATORS,
    Tolerances,
    build_result,
    check_limited_start,
    check_task,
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
_ARRAY, _FLOAT = np.ndarray, np.dtype(np.float64)  # (the fast path's checks: a global is quick)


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
    state as it was. Every array the loop keeps (state, scratch, history, constants) is packed
    at creation into two buffers (:mod:`trajik._kernels.online`), so a step hands the compiled
    loop three arrays instead of about a hundred: it costs the loop's step and a few
    microseconds of Python (``benchmarks/online.py``).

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
        task = check_task(task)
        self.task = Task.position_only() if task is None else task
        self.dt = validation.time_step(dt, "dt", error=InvalidScheme)
        self.integrator = integrator
        self.tolerances = tolerances
        self._tol2 = self.tolerances.task_error ** 2
        assert chain.limits is not None
        dof, m, nx = chain.dof, self.task.m, self.task.nx
        rows = 3 if integrator == "rk4" else 1  # t (and t + dt/2, t + dt)
        task_arrays = self.task.packed(dof)
        self._position_rows = np.asarray(task_arrays.pos_rows, dtype=np.int64)
        red = scheme.redundancy(chain, self.task)
        self._enforce = red.enforce
        packed = scheme.packed(m, dof, chain.limits.velocity, red)
        ready = _loop.ready_bundle
        nj = chain.packed.axis.shape[0]
        e = np.empty
        q = chain.check_q(q0, "q0")
        qd = np.zeros(dof) if qd0 is None else chain.check_q(qd0, "qd0")
        # _run's arguments as track passes them (the time grid and the outputs: _allocate's):
        # the packing keeps their types, so the one compiled loop serves both
        general = general_inverse(packed.inv, packed.transpose, red.on, m, dof)
        self._args = _online.StepArgs(
            chain=tuple(kernel_ready(a) for a in chain.packed),
            identity=is_identity(chain.packed.coupling), square=_loop.size_class(m, dof),
            task=ready(task_arrays), scheme=ready(packed[:-1]),
            red=ready(red) if red.on else None,
            general=general, rk4=integrator == "rk4", t=np.empty(0),
            ref=(np.zeros((rows, nx)), np.zeros((rows, m)), np.zeros((rows, m))), q=q, qd=qd,
            band_arrays=(0.0, np.zeros(m), np.empty((0, 2))),
            limits=tuple(kernel_ready(a) for a in chain.limits.packed), err_tol2=self._tol2,
            outputs=(), FLAGS=np.empty(0, dtype=np.int64),
            work=work_buffers(nj, dof, m, red.rows.shape[0] + red.A.shape[0]),
            sample=(e(nx), e(m), e(m)),
            stages=_loop.Stages(q=e(dof), qd=e(dof), kq=e((4, dof)), kv=e((4, dof)), x=e(nx),
                                e=e(m), edot=e(m)))
        self._n = 0
        self._capacity = 0
        self._out: Outputs
        self._flags: NDArray[np.int64]
        self._kernel: Any = None  # the compiled step, looked up at the first step
        self._packed: _online.Packed | None = None
        self.reset(q, qd)

    # -- state ----------------------------------------------------------------------------------
    def reset(self, q: ArrayLike, qd: ArrayLike | None = None) -> None:
        """Start again from ``q`` (and ``qd``, zero when omitted) at ``t = 0``, history cleared."""
        dof = self.chain.dof
        q = self.chain.check_q(q, "q")
        qd = np.zeros(dof) if qd is None else self.chain.check_q(qd, "qd")
        if self._enforce:
            check_limited_start(self.chain, self.integrator, self.dt, q, qd,
                                self.scheme.is_second_order)
        self._n = 0
        if self._capacity != _FIRST_CAPACITY:
            self._allocate(_FIRST_CAPACITY)
        args = self._args
        args.q[:] = q
        args.qd[:] = qd
        args.work.sv[:] = 0.0  # the smallest singular vector starts afresh
        args.work.svp[:] = 0.0
        args.work.prev[:] = qd  # (hard limits) the velocity "commanded" before the start
        args.work.h[0] = self.dt

    def _allocate(self, capacity: int) -> None:
        # the history, one row beyond the capacity: the kernel writes a failing step's flags
        # and sigma at the sample it would have reached; then every argument of the step is
        # packed anew (the state and scratch carried over)
        out = output_buffers(self.chain, self.task, capacity + 1, limits=self._enforce)
        flags = np.zeros(capacity + 1, dtype=np.int64)
        if self._n:
            for new, prev in zip(out[:-1], self._out[:-1], strict=True):
                if prev.shape[0]:
                    new[:self._n] = prev[:self._n]
            flags[:self._n] = self._flags[:self._n]
        spec = None if self._packed is None else self._packed.spec  # (the same types again)
        packed = _online.pack(self._args._replace(
            t=self.dt * np.arange(capacity + 2, dtype=np.float64), outputs=tuple(out),
            FLAGS=flags), spec)
        args = self._args = packed.views
        self._t, self._flags, self._out = args.t, args.FLAGS, Outputs(*args.outputs)
        lead = () if args.ref[0].shape[0] == 1 else (args.ref[0].shape[0],)
        self._rows = tuple((r.reshape(*lead, r.shape[1]), (*lead, r.shape[1]))
                           for r in args.ref)
        self._buffers = (packed.floats, packed.ints, packed.table, packed.spec)
        self._packed = packed
        self._capacity = capacity

    @property
    def t(self) -> float:
        """The time of the next step (s): ``dt`` times the steps taken."""
        return float(self._t[self._n])

    @property
    def q(self) -> NDArray[np.float64]:
        """The configuration the next step starts from (a copy), shape (dof,)."""
        return self._args.q.copy()

    @property
    def qd(self) -> NDArray[np.float64]:
        """The joint velocity state of a second-order law (a copy), shape (dof,)."""
        return self._args.qd.copy()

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
        k = self._n
        if k + 1 >= self._capacity:
            self._allocate(2 * self._capacity)
        self._fill(x_d, xd_d, xdd_d)
        if self._kernel is None:
            assert self._packed is not None
            self._kernel = _online.entry_point(self._packed)
        prev = self._args.work.prev.copy() if self._enforce else None
        done = self._kernel(*self._buffers, k)
        if done != k + 1:
            if prev is not None:
                self._args.work.prev[:] = prev
            self._fail(k, done)
        self._n = k + 1
        out = self._out
        return out.Q[k].copy(), out.QD[k].copy(), out.QDD[k].copy()

    def _fill(self, x_d: ArrayLike, xd_d: ArrayLike, xdd_d: ArrayLike | None) -> None:
        # An array of floats of the shape of the task's own rows is copied straight into the
        # loop's reference rows, with no more checks than that: the common case, where each
        # microsecond counts (and the kernel checks that the rows are finite, see _fail).
        (xr, sx), (vr, sv), (ar, sa) = self._rows
        if type(x_d) is _ARRAY and x_d.dtype is _FLOAT and x_d.shape == sx:
            xr[...] = x_d
        else:
            self._fill_checked(xr, x_d, "x_d")
        if type(xd_d) is _ARRAY and xd_d.dtype is _FLOAT and xd_d.shape == sv:
            vr[...] = xd_d
        else:
            self._fill_checked(vr, xd_d, "xd_d")
        if type(xdd_d) is _ARRAY and xdd_d.dtype is _FLOAT and xdd_d.shape == sa:
            ar[...] = xdd_d
        elif xdd_d is None:
            ar[...] = 0.0
        else:
            self._fill_checked(ar, xdd_d, "xdd_d")

    def _fill_checked(self, dst: NDArray[np.float64], value: ArrayLike | None, name: str
                      ) -> None:
        # any other input: converted, or refused with its name (ragged lists, whose np.shape
        # raises, and bools included)
        if value is not None:
            value = validation.array(value, name, finite=False)
        if value is not None and np.shape(value) == dst.shape:
            _copy(dst, value, name)
        elif name == "x_d" and value is not None:
            dst[...] = self._task_value(value, dst.shape[:-1]).reshape(dst.shape)
        else:
            raise InvalidInput(name, "has the wrong shape for the task",
                               got=None if value is None else np.shape(value),
                               expected=str(dst.shape))

    def _task_value(self, x_d: ArrayLike, lead: tuple[int, ...]) -> NDArray[np.float64]:
        # a (4, 4) transform for a pose or position task, a (3,) position for a position task
        xref = self._args.ref[0]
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
        if done < 0:
            for name, buf in zip(("x_d", "xd_d", "xdd_d"), self._args.ref, strict=True):
                if not np.isfinite(buf).all():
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


def _copy(dst: NDArray[np.float64], value: ArrayLike, name: str) -> None:
    try:
        np.copyto(dst, value, casting="same_kind")  # refuses complex and strings
    except (TypeError, ValueError):
        raise InvalidInput(name, "must be real numbers", got=repr(value)[:60],
                           expected="an array of floats") from None
