"""Chains from Denavit–Hartenberg tables, standard (distal) or modified (proximal, Craig).

Standard: ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.
Modified: ``A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``.
For a revolute joint ``theta_i`` is the variable (the table's theta is its offset); for a prismatic
joint ``d_i`` is the variable (the table's d is its offset) and theta is fixed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from trajik import validation
from trajik.exceptions import InvalidModel
from trajik.models.chain import Chain, Joint
from trajik.models.limits import JointLimits
from trajik.models.transforms import rot_x, rot_z, trans

__all__ = ["dh_chain"]


def dh_chain(
    *,
    a: ArrayLike,
    d: ArrayLike,
    alpha: ArrayLike,
    theta: ArrayLike | None = None,
    joint_types: str | Sequence[str] | None = None,
    convention: Literal["standard", "modified"] = "standard",
    degrees: bool = False,
    coupling: ArrayLike | None = None,
    names: Sequence[str] | None = None,
    coordinates: Sequence[str] | None = None,
    base: ArrayLike | None = None,
    tool: ArrayLike | None = None,
    limits: JointLimits | None = None,
    name: str = "dh-chain",
) -> Chain:
    """Build a :class:`Chain` from a DH table.

    Parameters
    ----------
    a, d : array_like, shape (n,)
        Link lengths and offsets (m).
    alpha : array_like, shape (n,)
        Link twists (rad, or degrees when ``degrees=True``).
    theta : array_like, shape (n,), optional
        Joint angle offsets (revolute) or fixed angles (prismatic); zero when omitted.
    joint_types : str or sequence of str, optional
        ``"R"``/``"P"`` per joint, e.g. ``"PRRRRR"``; all revolute when omitted.
    convention : {"standard", "modified"}
    degrees : bool
        Interpret ``alpha`` and ``theta`` in degrees (this edge only; the chain is SI).
    coupling : array_like, shape (n, dof), optional
        ``C`` in ``theta_joint = C q + offset``.
    names, coordinates : sequence of str, optional
        Joint names (default ``j1..jn``) and coordinate names (default ``q1..q_dof``).
    base, tool : array_like, shape (4, 4), optional
    limits : JointLimits, optional
    name : str

    Returns
    -------
    Chain

    Examples
    --------
    >>> chain = dh_chain(a=[1.0, 0.7], d=[0, 0], alpha=[0, 0])
    >>> chain.fk([0.0, 0.0])[:3, 3].tolist()
    [1.7, 0.0, 0.0]
    """
    a_ = validation.array(a, "dh.a", shape=(None,), error=InvalidModel)
    n = a_.shape[0]
    if n == 0:
        raise InvalidModel("dh.a", "the DH table is empty", got=[], expected="one row per joint")
    d_ = validation.array(d, "dh.d", shape=(n,), error=InvalidModel)
    alpha_ = validation.array(alpha, "dh.alpha", shape=(n,), error=InvalidModel)
    theta_ = np.zeros(n) if theta is None else validation.array(theta, "dh.theta", shape=(n,),
                                                                error=InvalidModel)
    if degrees:
        alpha_ = np.deg2rad(alpha_)
        theta_ = np.deg2rad(theta_)
    types = _joint_types(joint_types, n)
    if convention not in ("standard", "modified"):
        raise InvalidModel("dh.convention", "unknown DH convention", got=convention,
                           expected="'standard' or 'modified'")
    joint_names = [f"j{i + 1}" for i in range(n)] if names is None else list(names)
    if len(joint_names) != n:
        raise InvalidModel("dh.names", "one name per joint", got=len(joint_names),
                           expected=f"{n} names")

    joints: list[Joint] = []
    offset = np.empty(n)
    # Standard DH: the fixed part of row i-1 (after its motion) is joint i's origin.
    prev_tail = np.eye(4)
    for i in range(n):
        prismatic = types[i] == "P"
        offset[i] = d_[i] if prismatic else theta_[i]
        if convention == "standard":
            origin = prev_tail
            tail = trans(z=0.0 if prismatic else d_[i]) @ trans(x=a_[i]) @ rot_x(alpha_[i])
            if prismatic:
                # Rz(theta) Tz(d) = Tz(d) Rz(theta): the fixed rotation follows the motion.
                tail = rot_z(theta_[i]) @ tail
            prev_tail = tail
        else:
            head = rot_x(alpha_[i]) @ trans(x=a_[i])
            # Modified DH pairs alpha_{i-1}, a_{i-1} with row i: the table's row i holds them.
            if prismatic:
                origin = head @ rot_z(theta_[i])
            else:
                origin = head @ trans(z=d_[i])
        joints.append(Joint(joint_names[i], "prismatic" if prismatic else "revolute", origin))
    tool_T = np.eye(4) if tool is None else validation.array(tool, "dh.tool", shape=(4, 4),
                                                             error=InvalidModel)
    if convention == "standard":
        tool_T = prev_tail @ tool_T
    kwargs: dict[str, Any] = {}
    if coupling is not None:
        kwargs["coupling"] = coupling
    return Chain(
        joints=tuple(joints),
        base=np.eye(4) if base is None else validation.array(base, "dh.base", shape=(4, 4),
                                                             error=InvalidModel),
        tool=tool_T,
        offset=offset,
        coordinates=None if coordinates is None else tuple(coordinates),
        limits=limits,
        name=name,
        **kwargs,
    )


def _joint_types(joint_types: str | Sequence[str] | None, n: int) -> list[str]:
    if joint_types is None:
        return ["R"] * n
    types = [str(t).upper() for t in joint_types]
    bad = [t for t in types if t not in ("R", "P")]
    if bad or len(types) != n:
        raise InvalidModel("dh.joint_types", "one of 'R' or 'P' per joint",
                           got=joint_types, expected=f"{n} letters from R, P, e.g. {'R' * n!r}")
    return types
