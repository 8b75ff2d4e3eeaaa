"""Task maps: which task coordinates ``x = f(q)`` the tool must follow.

A :class:`Task` combines tool-position rows, an orientation representation (none, the rotation
matrix with angular-velocity error, or Euler angles through the analytical Jacobian) and task
coordinates affine in the joints (custom charts such as the IRb-6's). It evaluates
``x``, ``e = x_d − x``, ``J_task`` and ``Jdot_task qd`` through the same compiled kernels the
integration loop uses, and adapts a reference's samples to its own layout.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import references as _kr
from trajik._kernels import tasks as _kt
from trajik._kernels.batch import task_batch
from trajik._kernels.packing import TaskArrays
from trajik.exceptions import InvalidReference, InvalidTask
from trajik.models import Chain

__all__ = ["EULER_SEQUENCES", "Task", "TaskReference", "TaskState"]

Orientation = Literal["none", "matrix", "euler"]
_ORIENT_CODE = {"none": _kt.NONE, "matrix": _kt.MATRIX, "euler": _kt.EULER}
_AXES = {"x": 0, "y": 1, "z": 2}
_NO_ROTATION = np.empty(0)  # the rotation spec of a reference without one
EULER_SEQUENCES = tuple(
    s for a in "xyz" for b in "xyz" for c in "xyz" if a != b and b != c for s in (a + b + c,)
)


class TaskState(NamedTuple):
    """Task quantities at a batch of states: value, error, Jacobian, drift, Euler ``|det T|``."""

    x: NDArray[np.float64]  # (N, nx)
    e: NDArray[np.float64]  # (N, m)
    J: NDArray[np.float64]  # (N, m, dof)
    drift: NDArray[np.float64]  # (N, m)
    det_T: NDArray[np.float64]  # (N,)


class TaskReference(NamedTuple):
    """A reference in a task's layout: ``x_d`` (M, nx), ``xd_d`` and ``xdd_d`` (M, m).

    One row per sample of a time grid, or fewer for a reference at rest from some sample on
    (:func:`trajik.integration.sample_reference`): its last row then stands for every later
    sample.
    """

    x: NDArray[np.float64]
    xd: NDArray[np.float64]
    xdd: NDArray[np.float64]


@dataclass(frozen=True)
class Task:
    """Task coordinates of a chain's tool.

    Parameters
    ----------
    position : str
        Which tool-position components (world frame, m) are task coordinates: any of ``"xyz"``
        in order, e.g. ``"xy"`` for a planar arm; ``""`` for none.
    orientation : {"none", "matrix", "euler"}
        ``"matrix"``: orientation error ``log(R_d R^T)`` and angular velocity (full pose).
        ``"euler"``: Euler angles of ``sequence`` (rad) through the analytical Jacobian.
    sequence : str
        Euler sequence as :class:`scipy.spatial.transform.Rotation` names it: upper case
        intrinsic (``"ZYX"``), lower case extrinsic (``"xyz"``). Only with ``"euler"``.
    joint_rows : array_like, shape (r, dof), optional
        Task coordinates affine in the joints, ``x = joint_rows @ q + joint_offset``.
    joint_offset : array_like, shape (r,), optional
    name : str
        Shown in reports.

    Examples
    --------
    >>> Task.position_only().m, Task.pose().m, Task.euler("ZYX").m
    (3, 6, 6)
    """

    position: str = "xyz"
    orientation: Orientation = "none"
    sequence: str | None = None
    joint_rows: NDArray[np.float64] | None = None
    joint_offset: NDArray[np.float64] | None = None
    name: str = field(default="")

    def __post_init__(self) -> None:
        if any(c not in _AXES for c in self.position) or len(set(self.position)) != len(
            self.position
        ):
            raise InvalidTask("task.position", "must list distinct axes among x, y, z",
                              got=self.position, expected="e.g. 'xyz', 'xy', 'z' or ''")
        if self.orientation not in _ORIENT_CODE:
            raise InvalidTask("task.orientation", "unknown orientation representation",
                              got=self.orientation, expected="'none', 'matrix' or 'euler'")
        if self.orientation == "euler":
            seq = self.sequence
            if seq is None or not (seq.isupper() or seq.islower()) or (
                seq.lower() not in EULER_SEQUENCES
            ):
                raise InvalidTask(
                    "task.sequence", "unknown Euler sequence", got=seq,
                    expected="one of the 12 sequences, upper case intrinsic ('ZYX') or lower "
                    "case extrinsic ('xyz')",
                )
        elif self.sequence is not None:
            raise InvalidTask("task.sequence", "only meaningful with orientation='euler'",
                              got=self.sequence)
        if self.joint_rows is not None:
            # (real numbers only, named: a string or ragged row is the user's, not numpy's error)
            A = np.atleast_2d(validation.array(self.joint_rows, "task.joint_rows", copy=True,
                                               error=InvalidTask))  # a private copy
            if A.ndim != 2:
                raise InvalidTask("task.joint_rows", "must be a finite (r, dof) matrix",
                                  got=self.joint_rows)
            b = (np.zeros(A.shape[0]) if self.joint_offset is None
                 else validation.array(self.joint_offset, "task.joint_offset", copy=True,
                                       error=InvalidTask).reshape(-1))
            if b.shape != (A.shape[0],):
                raise InvalidTask("task.joint_offset", "one finite value per joint row",
                                  got=self.joint_offset, expected=f"({A.shape[0]},)")
            object.__setattr__(self, "joint_rows", A)
            object.__setattr__(self, "joint_offset", b)
        elif self.joint_offset is not None:
            raise InvalidTask("task.joint_offset", "given without joint_rows",
                              got=self.joint_offset)
        if self.m == 0:
            raise InvalidTask("task", "has no coordinates", expected="position, orientation "
                              "or joint rows")

    # -- constructors -------------------------------------------------------------------------
    @classmethod
    def position_only(cls, axes: str = "xyz") -> Task:
        """Tool position components ``axes`` (m)."""
        return cls(position=axes, name=f"position {axes}")

    @classmethod
    def pose(cls) -> Task:
        """Full pose: position (m) and orientation error ``log(R_d R^T)`` (rad)."""
        return cls(position="xyz", orientation="matrix", name="pose")

    @classmethod
    def euler(cls, sequence: str, position: str = "xyz") -> Task:
        """Position plus Euler angles of ``sequence`` (scipy naming), analytical Jacobian."""
        return cls(position=position, orientation="euler", sequence=sequence,
                   name=f"position + euler {sequence}")

    @classmethod
    def chart(cls, position: str, joint_rows: ArrayLike, joint_offset: ArrayLike | None = None,
              name: str = "chart") -> Task:
        """Position rows plus task coordinates affine in the joints (a custom chart)."""
        rows = validation.array(joint_rows, "task.joint_rows", error=InvalidTask)
        offset = (None if joint_offset is None
                  else validation.array(joint_offset, "task.joint_offset", error=InvalidTask))
        return cls(position=position, joint_rows=rows, joint_offset=offset, name=name)

    # -- structure ---------------------------------------------------------------------------
    @property
    def n_joint_rows(self) -> int:
        """Number of task coordinates affine in the joints."""
        return 0 if self.joint_rows is None else int(self.joint_rows.shape[0])

    @property
    def m(self) -> int:
        """Task dimension (rows of the task Jacobian)."""
        return len(self.position) + (3 if self.orientation != "none" else 0) + self.n_joint_rows

    @property
    def nx(self) -> int:
        """Width of a task value row (9 orientation entries for the matrix representation)."""
        return self.m + (6 if self.orientation == "matrix" else 0)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """Names of the task coordinates in order, e.g. ``("x", "y", "z", "Z", "Y", "X")``."""
        names = list(self.position)
        if self.orientation == "matrix":
            names += ["wx", "wy", "wz"]
        elif self.orientation == "euler":
            assert self.sequence is not None
            names += [f"{c}{i + 1}" for i, c in enumerate(self.sequence)]
        names += [f"j{i + 1}" for i in range(self.n_joint_rows)]
        return tuple(names)

    @cached_property
    def _euler_code(self) -> tuple[NDArray[np.int64], bool]:
        if self.orientation != "euler":
            return np.zeros(3, dtype=np.int64), False
        assert self.sequence is not None
        seq = self.sequence
        if seq.isupper():
            return np.array([_AXES[c] for c in seq.lower()], dtype=np.int64), False
        # extrinsic abc == intrinsic CBA with the angles reversed
        return np.array([_AXES[c] for c in seq[::-1]], dtype=np.int64), True

    def packed(self, dof: int) -> TaskArrays:
        """The task as kernel arrays for a chain with ``dof`` coordinates (kept per ``dof``)."""
        cache = self.__dict__.setdefault("_packed", {})  # (a frozen dataclass has a __dict__)
        if dof not in cache:
            cache[dof] = self._pack(dof)
        return cache[dof]

    def _pack(self, dof: int) -> TaskArrays:
        if self.joint_rows is not None:
            if self.joint_rows.shape[1] != dof:
                raise InvalidTask("task.joint_rows", "needs one column per coordinate",
                                  got=self.joint_rows.shape, expected=f"(r, {dof})")
            A = np.ascontiguousarray(self.joint_rows)
            assert self.joint_offset is not None
            b = np.ascontiguousarray(self.joint_offset)
        else:
            A = np.zeros((0, dof))
            b = np.zeros(0)
        iseq, rev = self._euler_code
        rows = np.array([_AXES[c] for c in self.position], dtype=np.int64)
        # no Euler sequence (None) unless the task has Euler rows: the kernels then compile
        # without them
        return TaskArrays(rows, _ORIENT_CODE[self.orientation],
                          iseq if self.orientation == "euler" else None, rev, A, b)

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, chain: Chain, q: ArrayLike, qd: ArrayLike | None = None,
                 x_ref: ArrayLike | None = None) -> TaskState:
        """Task value, error against ``x_ref``, Jacobian and drift at states ``q`` (N, dof).

        Parameters
        ----------
        chain : Chain
        q, qd : array_like, shape (dof,) or (N, dof)
            ``qd`` defaults to zero (drift zero).
        x_ref : array_like, shape (nx,) or (N, nx), optional
            Reference values for the error; the current value when omitted (error zero).
        """
        Q, batch = chain.check_q_batch(q)
        QD = np.zeros_like(Q) if qd is None else chain.check_q_batch(qd, "qd")[0]
        if QD.shape != Q.shape:
            raise InvalidTask("qd", "must have the same shape as q", got=QD.shape)
        P = chain.packed
        T = self.packed(chain.dof)
        if x_ref is None:
            XR = np.zeros((Q.shape[0], self.nx))
        else:
            xr = validation.array(x_ref, "x_ref", error=InvalidTask)
            if xr.shape not in ((self.nx,), (Q.shape[0], self.nx)):
                raise InvalidTask("x_ref", "one task value, or one per configuration",
                                  got=xr.shape, expected=f"({self.nx},) or ({Q.shape[0]}, "
                                  f"{self.nx})")
            XR = np.broadcast_to(xr, (Q.shape[0], self.nx)).copy()
        X, E, JT, DR, DT = task_batch(P, T, Q, QD, np.ascontiguousarray(XR))
        if x_ref is None:
            E = np.zeros_like(E)
        state = TaskState(X, E, JT, DR, DT)
        return state if batch else TaskState(*(a[0] for a in state))

    def value(self, chain: Chain, q: ArrayLike) -> NDArray[np.float64]:
        """Task value ``f(q)``, shape (nx,) or (N, nx)."""
        return self.evaluate(chain, q).x

    def jacobian(self, chain: Chain, q: ArrayLike) -> NDArray[np.float64]:
        """Task (analytical) Jacobian ``df/dq``, shape (m, dof) or (N, m, dof)."""
        return self.evaluate(chain, q).J

    # -- references ---------------------------------------------------------------------------
    def adapt(self, samples: Any) -> TaskReference:
        """Bring a reference's samples into this task's layout.

        Accepts vector samples (``x, xd, xdd``) whose width is either ``m`` (already task
        coordinates) or 3 (a position, from which the task's rows are taken), and pose samples
        (``p, v, a, R, w, wd``) for position, pose and Euler tasks.
        """
        if hasattr(samples, "R"):
            return self._adapt_pose(samples)
        x = np.asarray(samples.x, dtype=float)
        xd = np.asarray(samples.xd, dtype=float)
        xdd = np.asarray(samples.xdd, dtype=float)
        if self.orientation == "matrix":
            raise InvalidReference("reference", "a pose task needs a pose reference "
                                   "(position and orientation)", got=f"{x.shape[1]} components")
        if x.shape[1] == self.m:
            return TaskReference(x, xd, xdd)
        if x.shape[1] == 3 and self.orientation == "none" and self.n_joint_rows == 0:
            rows = [_AXES[c] for c in self.position]
            return TaskReference(x[:, rows], xd[:, rows], xdd[:, rows])
        raise InvalidReference("reference", "has the wrong number of components for the task",
                               got=x.shape[1],
                               expected=f"{self.m} ({', '.join(self.coordinate_names)})")

    def _sample_program(self, program: Any, t: NDArray[np.float64]
                        ) -> tuple[TaskReference, int] | None:
        """:meth:`adapt` of a compiled reference's samples at the sorted times ``t``.

        ``program`` is a :class:`trajik.references.base.Program`. Returns the reference in this
        task's layout, filled by one kernel, and the first sample that is not finite (-1:
        none); or None where :meth:`adapt` must do it (Euler angles, a layout it refuses). Once
        every part is at rest the rows stop: the last row stands for the samples after it.
        """
        if program.position is None:
            return None
        width = int(program.position[1])
        rotation = program.rotation
        if rotation is None:  # a vector reference
            if self.orientation == "matrix":
                return None
            if width == self.m:
                rows = np.arange(width, dtype=np.int64)
            elif width == 3 and self.orientation == "none" and self.n_joint_rows == 0:
                rows = self._position_rows
            else:
                return None
            rotation = _NO_ROTATION
        elif self.n_joint_rows or self.orientation == "euler":
            return None
        else:
            rows = self._position_rows
            if self.orientation == "none":
                rotation = _NO_ROTATION
        rest = _kr.rest_time(program.position, False)
        if rotation.size:
            rest = max(rest, _kr.rest_time(rotation, True))
        # the samples up to the rest, and the first at rest (identical to all later ones)
        n = min(t.size, int(np.searchsorted(t, rest, side="right")) + 1)
        t = t[:n]
        X, XD, XDD = np.empty((n, self.nx)), np.empty((n, self.m)), np.empty((n, self.m))
        # (None: a reference without rotation compiles the sampler without it)
        bad = _kr.sample_task(program.position, rotation if rotation.size else None, rows, t,
                              X, XD, XDD)
        return TaskReference(X, XD, XDD), int(bad)

    @cached_property
    def _position_rows(self) -> NDArray[np.int64]:
        # the tool-position components that are task coordinates, in order
        return np.array([_AXES[c] for c in self.position], dtype=np.int64)

    def _adapt_pose(self, s: Any) -> TaskReference:
        if self.n_joint_rows:
            raise InvalidReference("reference", "a chart task needs a vector reference of its "
                                   "coordinates, not a pose", expected=f"{self.m} components")
        rows = [_AXES[c] for c in self.position]
        if rows == [0, 1, 2]:  # every axis in order: no copy (the stacking below copies)
            p, v, a = np.asarray(s.p), np.asarray(s.v), np.asarray(s.a)
        else:
            p, v, a = (np.asarray(s.p)[:, rows], np.asarray(s.v)[:, rows],
                       np.asarray(s.a)[:, rows])
        if self.orientation == "none":
            return TaskReference(p, v, a)
        if self.orientation == "matrix":
            R = np.asarray(s.R).reshape(-1, 9)
            return TaskReference(np.hstack([p, R]), np.hstack([v, s.w]), np.hstack([a, s.wd]))
        iseq, rev = self._euler_code
        ang = np.unwrap(_kt.euler_batch(np.ascontiguousarray(s.R, dtype=float), iseq, rev),
                        axis=0)
        rate, acc = _kt.euler_rates_batch(iseq, rev, np.ascontiguousarray(ang),
                                          np.ascontiguousarray(s.w, dtype=float),
                                          np.ascontiguousarray(s.wd, dtype=float))
        if not np.all(np.isfinite(rate)):
            k = int(np.argmax(~np.isfinite(rate).all(axis=1)))
            raise InvalidReference(
                "reference.orientation", f"reaches the {self.sequence} gimbal lock (Euler "
                f"representation singular) at sample {k}",
                expected="another Euler sequence, or task orientation 'matrix'")
        return TaskReference(np.hstack([p, ang]), np.hstack([v, rate]), np.hstack([a, acc]))

    def describe(self) -> dict[str, Any]:
        """JSON-friendly description."""
        d: dict[str, Any] = {"name": self.name, "position": self.position,
                             "orientation": self.orientation,
                             "coordinates": list(self.coordinate_names)}
        if self.sequence:
            d["sequence"] = self.sequence
        if self.joint_rows is not None:
            assert self.joint_offset is not None
            d["joint_rows"] = self.joint_rows.tolist()
            d["joint_offset"] = self.joint_offset.tolist()
        return d
