"""The serial chain: joints, coupling, base and tool, limits — and its kinematics methods.

One type covers standard and modified DH tables and general joint placements (a fixed origin
transform plus a joint axis, as URDF uses). Joint variables are linear in the actuated coordinates,
``theta = C q + theta0``, so that parallelogram arms such as the IRb-6 (``theta4 = q4 − q3``) are
described exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import chain as _k
from trajik._kernels.borrow import kernel_ready
from trajik._kernels.packing import ChainArrays
from trajik.exceptions import InvalidModel
from trajik.models.limits import JointLimits

__all__ = ["Chain", "Joint"]

JointKind = Literal["revolute", "prismatic"]
_KIND_CODE = {"revolute": _k.REVOLUTE, "prismatic": _k.PRISMATIC}
_F64 = np.dtype(np.float64)


def _kernel_type(flags: Any) -> bool:
    # C-contiguous and writeable: the array type the kernels are compiled for (kernel_ready)
    return bool(flags.c_contiguous and flags.writeable)


def _turn_z_to(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """A rotation (3, 3) whose third column is the unit vector ``a``: it takes z to ``a``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - (helper @ a) * a
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(a, x), a])


@dataclass(frozen=True)
class Joint:
    """One joint of a serial chain.

    Parameters
    ----------
    name : str
        Unique within the chain.
    kind : {"revolute", "prismatic"}
    origin : array_like, shape (4, 4)
        Fixed transform from the previous joint's moving frame (or the base) to this joint's frame.
    axis : array_like, shape (3,)
        Joint axis in this joint's frame; normalised on construction.
    """

    name: str
    kind: JointKind = "revolute"
    origin: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    axis: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        where = f"joints[{self.name}]"
        if self.kind not in _KIND_CODE:
            raise InvalidModel(f"{where}.kind", "unknown joint kind", got=self.kind,
                               expected="'revolute' or 'prismatic'")
        object.__setattr__(self, "origin", validation.transform(self.origin, f"{where}.origin",
                                                                error=InvalidModel))
        a = validation.array(self.axis, f"{where}.axis", shape=(3,), error=InvalidModel)
        # math.hypot does not overflow: np.linalg.norm of (1e308, 1e308, 0) is inf, and the
        # axis divided by it was silently (0, 0, 0)
        norm = math.hypot(*a.tolist())
        if norm < 1e-12:
            raise InvalidModel(f"{where}.axis", "must be a non-zero vector", got=a.tolist())
        object.__setattr__(self, "axis", a / norm)


@dataclass(frozen=True)
class Chain:
    """A serial kinematic chain with actuated coordinates ``q`` (dof,).

    Parameters
    ----------
    joints : tuple of Joint
        From base to tool.
    base : array_like, shape (4, 4)
        Pose of the first joint's parent frame in the world (``T_world_base``).
    tool : array_like, shape (4, 4)
        Tool frame in the last joint's moving frame.
    coupling : array_like, shape (n_joints, dof), optional
        ``C`` in ``theta = C q + theta0``; identity when omitted.
    offset : array_like, shape (n_joints,), optional
        ``theta0`` (rad or m); zero when omitted.
    coordinates : tuple of str, optional
        Names of the actuated coordinates; the joint names when the coupling is the identity.
    limits : JointLimits, optional
        Unlimited when omitted.
    name : str
        Shown in reports.

    Examples
    --------
    >>> import numpy as np
    >>> from trajik import presets
    >>> arm = presets.puma560_arm()
    >>> np.round(arm.fk(np.zeros(3))[:3, 3], 5)
    array([ 0.4521 , -0.15005,  0.4318 ])
    """

    joints: tuple[Joint, ...]
    base: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    tool: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    coupling: NDArray[np.float64] | None = None
    offset: NDArray[np.float64] | None = None
    coordinates: tuple[str, ...] | None = None
    limits: JointLimits | None = None
    name: str = "chain"

    def __post_init__(self) -> None:
        joints = tuple(self.joints)
        if not joints:
            raise InvalidModel("chain.joints", "a chain needs at least one joint", got=joints)
        for j in joints:
            if not isinstance(j, Joint):
                raise InvalidModel("chain.joints", "every entry must be a Joint", got=j)
        names = [j.name for j in joints]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise InvalidModel("chain.joints", "joint names must be unique", got=dupes)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "base", validation.transform(self.base, "chain.base",
                                                              error=InvalidModel))
        object.__setattr__(self, "tool", validation.transform(self.tool, "chain.tool",
                                                              error=InvalidModel))
        nj = len(joints)
        if self.coupling is None:
            C = np.eye(nj)
        else:
            C = validation.array(self.coupling, "chain.coupling", shape=(nj, None),
                                 error=InvalidModel)
            if C.shape[1] == 0 or np.linalg.matrix_rank(C) < C.shape[1]:
                raise InvalidModel("chain.coupling", "columns must be linearly independent "
                                   "(every coordinate must move some joint)", got=C.tolist())
        object.__setattr__(self, "coupling", C)
        dof = C.shape[1]
        off = (np.zeros(nj) if self.offset is None else
               validation.array(self.offset, "chain.offset", shape=(nj,), error=InvalidModel))
        object.__setattr__(self, "offset", off)
        if self.coordinates is None:
            coords = tuple(names) if dof == nj else tuple(f"q{i + 1}" for i in range(dof))
        else:
            coords = tuple(self.coordinates)
            if len(coords) != dof:
                raise InvalidModel("chain.coordinates", "one name per coordinate",
                                   got=len(coords), expected=f"{dof} names")
        object.__setattr__(self, "coordinates", coords)
        # A coordinate is prismatic when it moves prismatic joints only.
        kinds = np.array([_KIND_CODE[j.kind] for j in joints])
        for c in range(dof):
            used = kinds[np.abs(C[:, c]) > 0]
            if len(set(used.tolist())) > 1:
                raise InvalidModel("chain.coupling", f"coordinate {coords[c]} mixes revolute "
                                   "and prismatic joints", got=C[:, c].tolist())
        if self.limits is None:
            object.__setattr__(self, "limits", JointLimits.unlimited(coords))
        elif self.limits.dof != dof:
            raise InvalidModel("chain.limits", "limits must cover every coordinate",
                               got=self.limits.dof, expected=f"{dof}")

    # -- structure -------------------------------------------------------------------------
    @property
    def dof(self) -> int:
        """Number of actuated coordinates."""
        assert self.coupling is not None
        return int(self.coupling.shape[1])

    @property
    def n_joints(self) -> int:
        """Number of joints (equals :attr:`dof` unless coupled)."""
        return len(self.joints)

    @cached_property
    def is_prismatic(self) -> NDArray[np.bool_]:
        """Per coordinate: True when it is a length (m), False for an angle (rad)."""
        assert self.coupling is not None
        kinds = np.array([j.kind == "prismatic" for j in self.joints])
        return np.array([bool(np.any(kinds[np.abs(self.coupling[:, c]) > 0]))
                         for c in range(self.dof)])

    @cached_property
    def _axis_turns(self) -> NDArray[np.float64] | None:
        # Per joint, the rotation T_i (3, 3) with T_i e_z = axis_i (the identity for a z axis);
        # None when every axis is z.
        if all(j.axis[0] == 0.0 and j.axis[1] == 0.0 and j.axis[2] == 1.0 for j in self.joints):
            return None
        return np.array([_turn_z_to(j.axis) for j in self.joints])

    @cached_property
    def packed(self) -> ChainArrays:
        """The chain compiled to flat arrays, once.

        Every joint frame is turned so that its axis is z (``T_i`` of :attr:`_axis_turns`: the
        motion about or along ``a_i`` is ``T_i M_z T_i^T``, and ``T_i^T`` goes into the next
        fixed transform): the kernels' fast path for z axes then serves every chain. Axes
        already along z leave the transforms untouched.
        """
        nj = self.n_joints
        fixed = np.empty((nj + 1, 4, 4))
        fixed[0] = self.base @ self.joints[0].origin
        for i in range(1, nj):
            fixed[i] = self.joints[i].origin
        fixed[nj] = self.tool
        axis = np.array([j.axis for j in self.joints])
        turns = self._axis_turns
        if turns is not None:
            for i in range(nj):
                H = np.eye(4)
                H[:3, :3] = turns[i]
                fixed[i] = fixed[i] @ H
                fixed[i + 1] = H.T @ fixed[i + 1]
            axis = np.tile([0.0, 0.0, 1.0], (nj, 1))
        kind = np.array([_KIND_CODE[j.kind] for j in self.joints], dtype=np.int64)
        assert self.coupling is not None and self.offset is not None
        return ChainArrays(fixed, axis, kind, np.ascontiguousarray(self.coupling),
                           np.ascontiguousarray(self.offset))

    # -- input checking ----------------------------------------------------------------------
    @cached_property
    def _one(self) -> tuple[NDArray[np.float64], NDArray[np.int64], tuple[int]]:
        # What the single-sample fast path needs, in one attribute: the packed float arrays as
        # one flat array (one dispatch argument instead of four), the joint kinds, and the
        # shape a coordinate vector must have.
        P = self.packed
        return _k.pack_flat(P.fixed, P.axis, P.coupling, P.offset), P.kind, (self.dof,)

    def check_q(self, q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
        """One configuration of this chain, checked: a private float copy, shape (dof,).

        Raises
        ------
        InvalidModel
            Naming ``name`` when ``q`` is not ``dof`` finite real numbers (a batch, a complex
            or ragged array, too few or too many values).

        Examples
        --------
        >>> from trajik import presets
        >>> presets.planar2r().check_q([0.1, 0.2], "q0")
        array([0.1, 0.2])
        """
        return np.array(validation.array(q, name, shape=(self.dof,), error=InvalidModel))

    def check_q_batch(self, q: ArrayLike, name: str = "q") -> tuple[NDArray[np.float64], bool]:
        """One configuration (dof,) or a batch (N, dof), as ``(Q (N, dof), is_batch)``.

        ``Q`` is C-contiguous and writeable (the one array type the kernels are compiled for);
        it may share memory with ``q``: callers copy before they write.
        """
        # C-contiguous and writeable: a read-only array (a result's q) would compile the
        # kernels once more for its type
        out = validation.array(q, name, error=InvalidModel)
        if out.ndim == 1:
            out = validation.array(out, name, shape=(self.dof,), error=InvalidModel)
            return kernel_ready(out)[None, :], False
        out = validation.array(out, name, shape=(None, self.dof), error=InvalidModel)
        return kernel_ready(out), True

    # -- kinematics -------------------------------------------------------------------------
    def fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tool pose in the world frame, ``T_world_tool``.

        Parameters
        ----------
        q : array_like, shape (dof,) or (N, dof)
            Coordinates (rad for revolute, m for prismatic).

        Returns
        -------
        ndarray, shape (4, 4) or (N, 4, 4)
        """
        # Fast path: a C-contiguous float64 ndarray of shape (dof,); the kernel checks that it is
        # finite. Anything else goes through _q, which validates (naming the field) and converts.
        flat, kind, shape = self._one
        if (type(q) is np.ndarray and q.dtype is _F64 and q.shape == shape
                and _kernel_type(q.flags)):
            T = np.empty((4, 4))
            if _k.fk_one(flat, kind, q, T):
                return T
        Q, batch = self.check_q_batch(q)
        P = self.packed
        T = _k.fk_batch(P.fixed, P.axis, P.kind, P.coupling, P.offset, Q)
        return T if batch else T[0]

    def frames(self, q: ArrayLike) -> NDArray[np.float64]:
        """Every joint frame (before its motion) and the tool, shape (n_joints + 1, 4, 4).

        For a standard DH chain, entry ``i`` is DH frame ``i`` (frame 0 is the base).
        """
        Q, batch = self.check_q_batch(q)
        if batch:
            return np.array([self.frames(row) for row in Q])
        P = self.packed
        theta = P.coupling @ Q[0] + P.offset
        F = _k.joint_frames(P.fixed, P.axis, P.kind, theta)
        turns = self._axis_turns
        if turns is not None:
            # the packed joint frames are turned so that their axes are z: turn them back
            F[:-1, :3, :3] = F[:-1, :3, :3] @ turns.transpose(0, 2, 1)
        return F

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Geometric Jacobian at the tool point, world frame, linear rows first.

        Returns
        -------
        ndarray, shape (6, dof) or (N, 6, dof)
            ``[v; w] = J qd`` with ``v`` the tool point's velocity (m/s) and ``w`` the angular
            velocity (rad/s), both in the world frame.
        """
        flat, kind, shape = self._one
        if (type(q) is np.ndarray and q.dtype is _F64 and q.shape == shape
                and _kernel_type(q.flags)):  # the fast path of fk
            J = np.empty((6, shape[0]))
            if _k.jacobian_one(flat, kind, q, J):
                return J
        Q, batch = self.check_q_batch(q)
        P = self.packed
        J = _k.jacobian_batch(P.fixed, P.axis, P.kind, P.coupling, P.offset, Q)
        return J if batch else J[0]

    def jdot_qdot(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
        """Exact drift term ``Jdot(q, qd) qd`` (6,) or (N, 6), so that ``xdd = J qdd + Jdot qd``."""
        flat, kind, shape = self._one
        if (type(q) is np.ndarray and q.dtype is _F64 and q.shape == shape
                and _kernel_type(q.flags) and type(qd) is np.ndarray and qd.dtype is _F64
                and qd.shape == shape and _kernel_type(qd.flags)):  # the fast path of fk
            drift = np.empty(6)
            if _k.drift_one(flat, kind, q, qd, drift):
                return drift
        return self._drift(q, qd)[0]

    def jdot(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
        """Time derivative of the geometric Jacobian along ``qd``, (6, dof) or (N, 6, dof)."""
        flat, kind, shape = self._one
        if (type(q) is np.ndarray and q.dtype is _F64 and q.shape == shape
                and _kernel_type(q.flags) and type(qd) is np.ndarray and qd.dtype is _F64
                and qd.shape == shape and _kernel_type(qd.flags)):  # the fast path of fk
            Jd = np.empty((6, shape[0]))
            if _k.jdot_one(flat, kind, q, qd, Jd):
                return Jd
        return self._drift(q, qd)[1]

    def _drift(self, q: ArrayLike, qd: ArrayLike) -> tuple[NDArray[np.float64],
                                                          NDArray[np.float64]]:
        Q, batch = self.check_q_batch(q)
        QD, _ = self.check_q_batch(qd, "qd")
        if QD.shape != Q.shape:
            raise InvalidModel("qd", "must have the same shape as q", got=QD.shape,
                               expected=f"{Q.shape}")
        P = self.packed
        drift, jdot = _k.drift_batch(P.fixed, P.axis, P.kind, P.coupling, P.offset, Q, QD)
        return (drift, jdot) if batch else (drift[0], jdot[0])

    def describe(self) -> dict[str, Any]:
        """JSON-friendly summary: name, dof, coordinates, kinds, limits (SI units)."""
        assert self.limits is not None
        return {
            "name": self.name,
            "dof": self.dof,
            "coordinates": list(self.coordinates or ()),
            "prismatic": [bool(b) for b in self.is_prismatic],
            "limits": self.limits.as_dict(),
        }
