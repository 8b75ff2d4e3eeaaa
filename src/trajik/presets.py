"""Built-in robots: the papers' PUMA 560 and IRb-6, a planar 2R, and arms people own.

The PUMA 560 and the IRb-6 follow the papers' tables (``docs/theory.md``); every preset is a
plain :class:`~trajik.models.Chain`. The Franka Emika Panda, the Universal Robots UR5e and the
KUKA LBR iiwa 14 R820 are read from the URDF files shipped in ``trajik/data/robots/`` (each with
its source and licence in a NOTICE and LICENSE beside it), with the limits those files publish
and, where the manufacturer publishes them, acceleration limits.

Examples
--------
>>> from trajik import presets
>>> sorted(presets.names())
['iiwa14', 'irb6', 'panda', 'planar2r', 'puma560', 'puma560_arm', 'ur5e']
>>> presets.get("irb6").dof
6
>>> presets.panda().limits.acceleration.tolist()
[15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from importlib import resources
from typing import NamedTuple

import numpy as np

from trajik.exceptions import UnknownPreset
from trajik.kinematics.tasks import Task
from trajik.models import Chain, JointLimits, LinearLimit, chain_from_urdf, dh_chain
from trajik.models.transforms import trans

__all__ = ["describe", "get", "iiwa14", "irb6_chart", "irb6_on_track", "names", "panda",
           "planar2r", "puma560", "puma560_arm", "ur5e"]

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


# Franka's "Robot and interface specifications" (joint space limits), ddq_max in rad/s^2; the
# position and speed limits of the same table are those of panda.urdf (q_min, q_max, dq_max).
PANDA_ACCELERATION = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)


def _shipped(robot: str, base_link: str, tip_link: str, name: str) -> Chain:
    # the XML text rather than a path: the package data may live inside a zip file
    text = resources.files("trajik") / "data" / "robots" / robot / f"{robot}.urdf"
    chain = chain_from_urdf(text.read_text(encoding="utf-8"), base_link=base_link,
                            tip_link=tip_link)
    return dataclasses.replace(chain, name=name)


def panda() -> Chain:
    """Franka Emika Panda, 7R, from ``panda_link0`` to the hand's TCP frame ``panda_hand_tcp``.

    The tool frame is the flange (``panda_link8``, 0.107 m beyond joint 7), the hand turned by
    −45° about z, and the TCP 0.1034 m further along z, as in Franka's description. Limits:
    position and speed from the URDF, acceleration from Franka's specification
    (:data:`PANDA_ACCELERATION`).
    """
    chain = _shipped("panda", "panda_link0", "panda_hand_tcp", "panda")
    assert chain.limits is not None
    limits = dataclasses.replace(chain.limits, acceleration=np.array(PANDA_ACCELERATION))
    return dataclasses.replace(chain, limits=limits)


def ur5e() -> Chain:
    """Universal Robots UR5e, 6R, from ``base_link`` to the flange frame ``tool0``.

    Limits from UR's ROS description (UR5e user manual): ±2π rad (the elbow ±π) and π rad/s on
    every joint; UR publishes no acceleration limits.
    """
    return _shipped("ur5e", "base_link", "tool0", "ur5e")


def iiwa14() -> Chain:
    """KUKA LBR iiwa 14 R820, 7R, from ``base_link`` to the flange frame ``tool0``.

    Limits from KUKA's data sheet as the ROS-Industrial description has them: ±170°, ±120°,
    ±170°, ±120°, ±170°, ±120°, ±175° and 85, 85, 100, 75, 130, 135, 135 °/s; KUKA publishes no
    acceleration limits.
    """
    return _shipped("iiwa14", "base_link", "tool0", "iiwa14")


class _Entry(NamedTuple):
    factory: Callable[[], Chain]
    description: str


_REGISTRY: dict[str, _Entry] = {
    "puma560": _Entry(puma560, "PUMA 560, 6R, standard DH (d1 = 0), tool = DH frame 6"),
    "puma560_arm": _Entry(puma560_arm, "PUMA 560 first three joints, tool point = wrist centre"),
    "irb6": _Entry(irb6_on_track, "ASEA IRb-6 on a track, 1P+5R with parallelogram coupling"),
    "planar2r": _Entry(planar2r, "planar 2R arm, links 1.0 m and 0.7 m"),
    "panda": _Entry(panda, "Franka Emika Panda, 7R, panda_link0 to panda_hand_tcp (URDF)"),
    "ur5e": _Entry(ur5e, "Universal Robots UR5e, 6R, base_link to tool0 (URDF)"),
    "iiwa14": _Entry(iiwa14, "KUKA LBR iiwa 14 R820, 7R, base_link to tool0 (URDF)"),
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
