"""Built-in robots: the PUMA 560 (whole and arm), the ASEA IRb-6 on a track, a planar 2R.

Parameters follow ``docs/theory.md``; every preset is a plain :class:`~trajik.models.Chain`.

Examples
--------
>>> from trajik import presets
>>> sorted(presets.names())
['irb6', 'planar2r', 'puma560', 'puma560_arm']
>>> presets.get("irb6").dof
6
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from trajik.exceptions import UnknownPreset
from trajik.kinematics.tasks import Task
from trajik.models import Chain, JointLimits, LinearLimit, dh_chain
from trajik.models.transforms import trans

__all__ = ["describe", "get", "irb6_chart", "irb6_on_track", "names", "planar2r", "puma560",
           "puma560_arm"]

_PUMA_A = (0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0)
_PUMA_D = (0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0)
_PUMA_ALPHA_DEG = (90.0, 0.0, -90.0, 90.0, -90.0, 0.0)
# The widely used PUMA 560 joint ranges (degrees).
_PUMA_LIMITS_DEG = ((-160, 160), (-225, 45), (-45, 225), (-110, 170), (-100, 100), (-266, 266))

# IRb-6 geometry (m), docs/theory.md §3.
IRB6_D1, IRB6_A2, IRB6_A3, IRB6_D6 = 0.7, 0.45, 0.67, 0.095


def puma560() -> Chain:
    """The 6-joint PUMA 560, standard DH, ``d1 = 0``, tool frame = DH frame 6."""
    lo, hi = np.deg2rad(np.array(_PUMA_LIMITS_DEG, dtype=float)).T
    names = tuple(f"q{i + 1}" for i in range(6))
    return dh_chain(a=_PUMA_A, d=_PUMA_D, alpha=_PUMA_ALPHA_DEG, degrees=True, names=names,
                    limits=JointLimits(lo, hi, names), name="puma560")


def puma560_arm() -> Chain:
    """The PUMA 560's first three joints; tool point = wrist centre, ``d4 = 0.4318`` m along z3."""
    lo, hi = np.deg2rad(np.array(_PUMA_LIMITS_DEG[:3], dtype=float)).T
    names = ("q1", "q2", "q3")
    return dh_chain(a=_PUMA_A[:3], d=_PUMA_D[:3], alpha=_PUMA_ALPHA_DEG[:3], degrees=True,
                    names=names, tool=trans(z=_PUMA_D[3]), limits=JointLimits(lo, hi, names),
                    name="puma560_arm")


def irb6_on_track() -> Chain:
    """ASEA IRb-6 on a track: a prismatic track ``q1`` (m) and five revolute joints.

    The DH angles are absolute angles of the parallelogram arm, ``theta4 = q4 − q3`` and
    ``theta5 = q5 − q4``; joint limits (1) of the paper, including ``65° < q3 − q4 < 130°``.
    """
    C = np.eye(6)
    C[3, 2] = -1.0
    C[4, 3] = -1.0
    names = tuple(f"q{i + 1}" for i in range(6))
    deg = np.pi / 180.0
    lower = np.array([0.0, -170 * deg, 50 * deg, -40 * deg, -90 * deg, -180 * deg])
    upper = np.array([1.5, 170 * deg, 130 * deg, 25 * deg, 90 * deg, 180 * deg])
    coupled = LinearLimit("q3-q4", np.array([0.0, 0, 1, -1, 0, 0]), 65 * deg, 130 * deg)
    return dh_chain(
        a=(0.0, 0.0, IRB6_A2, IRB6_A3, 0.0, 0.0),
        d=(0.0, IRB6_D1, 0.0, 0.0, 0.0, IRB6_D6),
        alpha=(90.0, 90.0, 0.0, 0.0, 90.0, -90.0),
        degrees=True,
        joint_types="PRRRRR",
        coupling=C,
        names=("track", "j2", "j3", "j4", "j5", "j6"),
        coordinates=names,
        limits=JointLimits(lower, upper, names, (coupled,)),
        name="irb6",
    )


def irb6_chart() -> Task:
    """The IRb-6's own task chart (3): ``y = (p, −q2, π − q5, π − q6)``.

    Position plus YZY Euler angles ``R = Ry(y4) Rz(y5) Ry(y6)`` in the robot's chart, which
    prescribes ``q2`` and ``q6`` separately and so stays regular at the YZY gimbal lock
    (``y5 = π``) and at the wrist singularity ``q5 = 0`` of the geometric Jacobian. Its Jacobian
    determinant is ``−a2 a3 cos q2 sin(q3 − q4)`` (4): singular at ``q2 = ±90°``.
    """
    rows = np.zeros((3, 6))
    rows[0, 1] = rows[1, 4] = rows[2, 5] = -1.0
    return Task.chart("xyz", rows, np.array([0.0, np.pi, np.pi]), name="irb6 chart (3)")


def planar2r(l1: float = 1.0, l2: float = 0.7) -> Chain:
    """A planar two-link arm in the xy plane (links ``l1``, ``l2`` in m), for teaching and tests.

    Singular (a fold) at ``q2 = 0`` and ``q2 = ±pi``.
    """
    return dh_chain(a=(l1, l2), d=(0.0, 0.0), alpha=(0.0, 0.0), names=("q1", "q2"),
                    name="planar2r")


class _Entry(NamedTuple):
    factory: Callable[[], Chain]
    description: str


_REGISTRY: dict[str, _Entry] = {
    "puma560": _Entry(puma560, "PUMA 560, 6R, standard DH (d1 = 0), tool = DH frame 6"),
    "puma560_arm": _Entry(puma560_arm, "PUMA 560 first three joints, tool point = wrist centre"),
    "irb6": _Entry(irb6_on_track, "ASEA IRb-6 on a track, 1P+5R with parallelogram coupling"),
    "planar2r": _Entry(planar2r, "planar 2R arm, links 1.0 m and 0.7 m"),
}


def names() -> list[str]:
    """Names of the built-in robots."""
    return list(_REGISTRY)


def describe() -> dict[str, str]:
    """Name → one-line description of each preset."""
    return {k: v.description for k, v in _REGISTRY.items()}


def get(name: str) -> Chain:
    """The preset called ``name``.

    Raises
    ------
    UnknownPreset
        Listing the valid names.
    """
    try:
        return _REGISTRY[name].factory()
    except KeyError:
        raise UnknownPreset("robot.preset", "unknown robot", got=name,
                            expected="one of " + ", ".join(names())) from None
