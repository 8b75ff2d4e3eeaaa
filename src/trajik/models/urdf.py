"""Serial chains from URDF: the path of joints from a base link to a tip link.

Only the kinematic part of a URDF is read (``<link name>`` and ``<joint>`` with its ``<origin>``,
``<axis>``, ``<limit>`` and ``<mimic>``); inertias, geometry, transmissions and plugins are
ignored. The file is parsed with :mod:`xml.etree.ElementTree`, so no extra dependency is needed.

URDF conventions used here:

* A joint's child link frame is ``T_parent_child = origin · M(q)`` where ``origin`` is
  ``Trans(xyz) · Rz(yaw) Ry(pitch) Rx(roll)`` and ``M(q)`` rotates about (revolute, continuous) or
  translates along (prismatic) the unit ``axis`` given in the joint frame (default ``(1, 0, 0)``).
* ``fixed`` joints carry no coordinate: their origin is merged into the next joint's origin or,
  after the last moving joint, into the tool transform.
* ``<mimic joint="m" multiplier="k" offset="c"/>`` makes the joint variable ``k · q_m + c``: the
  mimic joint becomes a row of the coupling ``C`` in ``theta = C q + theta0``, not a coordinate. Its
  position limits, when it has any, become a :class:`~trajik.models.LinearLimit` on ``q_m``.
* ``<limit velocity>`` becomes the coordinate's speed limit (rad/s, m/s; none when absent);
  ``effort`` is checked (a number >= 0) and otherwise unused.
* ``continuous`` joints are revolute joints without position limits. Revolute and prismatic
  joints without a ``<limit>`` element are left unbounded; a ``<limit>`` without ``lower`` or
  ``upper`` uses URDF's default of 0 for the missing bound.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._files import read_bytes
from trajik.exceptions import InvalidModel
from trajik.models.chain import Chain, Joint, JointKind
from trajik.models.limits import JointLimits, LinearLimit
from trajik.models.transforms import rpy_transform

__all__ = ["chain_from_urdf"]

_MOVING = ("revolute", "continuous", "prismatic")
_SUPPORTED = (*_MOVING, "fixed")
_MULTI_DOF = ("floating", "planar")  # valid URDF, but not a joint of a serial chain
_XACRO_NS = "{http://www.ros.org/wiki/xacro}"


class _Mimic(NamedTuple):
    joint: str
    multiplier: float
    offset: float


class _UrdfJoint(NamedTuple):
    name: str
    type: str
    parent: str
    child: str
    origin: NDArray[np.float64]  # (4, 4)
    axis: NDArray[np.float64]  # (3,), not normalised
    lower: float  # rad or m; -inf when unbounded
    upper: float
    velocity: float  # rad/s or m/s; inf when not given
    mimic: _Mimic | None


def chain_from_urdf(
    source: str | os.PathLike[str],
    base_link: str | None = None,
    tip_link: str | None = None,
    tool: ArrayLike | None = None,
) -> Chain:
    """Build the :class:`~trajik.models.Chain` from ``base_link`` to ``tip_link`` of a URDF.

    Parameters
    ----------
    source : str or path-like
        A path to a ``.urdf`` file, or the XML text itself (a string starting with ``<``).
    base_link : str, optional
        The link whose frame is the chain's world frame; the tree's root link when omitted.
    tip_link : str, optional
        The link the tool is attached to; the unique leaf below ``base_link`` when omitted.
    tool : array_like, shape (4, 4), optional
        Tool frame in the tip link's frame; identity when omitted.

    Returns
    -------
    Chain
        One joint per revolute, continuous or prismatic joint on the path (URDF names); one
        coordinate per such joint that is not a mimic; limits (rad, m) and velocity limits
        (rad/s, m/s) from ``<limit>``.

    Raises
    ------
    InvalidModel
        Naming the URDF element (e.g. ``urdf.joint[elbow].axis``) when the XML is malformed (with
        its line and column), the file is missing, a link name is unknown (the valid names are
        listed), a joint type is not supported by a serial chain (``floating``, ``planar``), an
        axis is zero, a mimic refers to an unknown joint, there is no unique path from base to tip,
        or a lower limit exceeds its upper limit.

    Examples
    --------
    >>> xml = '''<robot name="slider">
    ...   <link name="base"/><link name="carriage"/>
    ...   <joint name="x" type="prismatic">
    ...     <parent link="base"/><child link="carriage"/>
    ...     <origin xyz="0 0 0.5"/><limit lower="0" upper="2" effort="1" velocity="0.5"/>
    ...   </joint>
    ... </robot>'''
    >>> chain = chain_from_urdf(xml)
    >>> chain.coordinates, chain.fk([1.5])[:3, 3].tolist()
    (('x',), [1.5, 0.0, 0.5])
    """
    root = _parse(source)
    links = _links(root)
    joints = [_read_joint(el, k, links) for k, el in enumerate(root.findall("joint"))]
    by_name: dict[str, _UrdfJoint] = {}
    for j in joints:
        if j.name in by_name:
            raise InvalidModel(f"urdf.joint[{j.name}]", "is defined twice",
                               expected="unique joint names")
        by_name[j.name] = j
    parent_of = _parent_joints(joints)
    base = _base(base_link, links, parent_of)
    tip = _tip(tip_link, base, links, joints, parent_of)
    path = _path(base, tip, parent_of)
    tool_T = np.eye(4) if tool is None else validation.transform(tool, "urdf.tool",
                                                                 error=InvalidModel)
    return _build(path, by_name, tool_T, root.get("name") or "urdf", base, tip)


# -- reading --------------------------------------------------------------------------------------
def _parse(source: str | os.PathLike[str]) -> ET.Element:
    if isinstance(source, str) and not source.strip():  # Path("") is ".", a directory
        raise InvalidModel("urdf.source", "is empty", got=source,
                           expected="a path to a URDF file or the XML text")
    try:
        # a byte-order mark before the XML text is no reason to take it for a file name
        if isinstance(source, str) and source.lstrip("\ufeff \t\r\n").startswith("<"):
            root = ET.fromstring(source.lstrip("\ufeff"))
        else:
            if not isinstance(source, (str, os.PathLike)):
                raise InvalidModel("urdf.source", "must be a path or the XML text",
                                   got=type(source).__name__)
            path = Path(source)
            if not path.exists():
                raise InvalidModel("urdf.source", "file not found", got=str(path),
                                   expected="a path to a URDF file or the XML text")
            root = ET.fromstring(read_bytes(path, "urdf.source", error=InvalidModel))
    except ET.ParseError as err:
        line, column = err.position
        raise InvalidModel("urdf", f"malformed XML at line {line}, column {column}",
                           got=str(err)) from None
    except OSError as err:
        raise InvalidModel("urdf.source", f"cannot read the file ({err.strerror})",
                           got=str(source)) from None
    if root.tag != "robot":
        raise InvalidModel("urdf", "the root element must be <robot>", got=f"<{root.tag}>")
    xacro = next((el.tag for el in root.iter() if str(el.tag).startswith(_XACRO_NS)), None)
    if xacro is not None:
        raise InvalidModel("urdf", "is a xacro file, not URDF: its macros are not expanded",
                           got=f"<xacro:{xacro[len(_XACRO_NS):]}>",
                           expected="the URDF that `xacro robot.urdf.xacro > robot.urdf` writes")
    return root


def _links(root: ET.Element) -> list[str]:
    names: list[str] = []
    for k, el in enumerate(root.findall("link")):
        name = el.get("name")
        if not name:
            raise InvalidModel(f"urdf.link[#{k}].name", "is missing", expected='<link name="...">')
        if name in names:
            raise InvalidModel(f"urdf.link[{name}]", "is defined twice",
                               expected="unique link names")
        names.append(name)
    if not names:
        raise InvalidModel("urdf", "the robot has no <link>", expected="at least two links")
    return names


def _floats(
    text: str | None, n: int, field: str, default: tuple[float, ...]
) -> NDArray[np.float64]:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError:
        values = np.array([])
    if values.shape != (n,) or not np.all(np.isfinite(values)):
        raise InvalidModel(field, f"must be {n} finite numbers separated by spaces", got=text,
                           **_xacro_hint(text))
    return values


def _attr_float(el: ET.Element, attr: str, field: str, default: float,
                finite: bool = False) -> float:
    text = el.get(attr)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        raise InvalidModel(f"{field}.{attr}", "must be a number", got=text,
                           **_xacro_hint(text)) from None
    if np.isnan(value):
        raise InvalidModel(f"{field}.{attr}", "must not be NaN", got=text)
    if finite and np.isinf(value):
        raise InvalidModel(f"{field}.{attr}", "must be finite", got=text)
    return value


def _xacro_hint(text: str) -> dict[str, str]:
    # "${pi/2}" or "$(arg x)" left in a value: the file was not run through xacro
    if "${" in text or "$(" in text:
        return {"expected": "numbers, not a xacro expression: expand the file with `xacro` "
                "first"}
    return {}


def _link_ref(el: ET.Element, tag: str, field: str, links: list[str]) -> str:
    ref = el.find(tag)
    name = None if ref is None else ref.get("link")
    if not name:
        raise InvalidModel(f"{field}.{tag}", "is missing", expected=f'<{tag} link="..."/>')
    if name not in links:
        raise InvalidModel(f"{field}.{tag}", "names an unknown link", got=name,
                           expected="one of " + ", ".join(links))
    return name


def _read_joint(el: ET.Element, k: int, links: list[str]) -> _UrdfJoint:
    name = el.get("name")
    if not name:
        raise InvalidModel(f"urdf.joint[#{k}].name", "is missing", expected='<joint name="...">')
    field = f"urdf.joint[{name}]"
    kind = el.get("type")
    if kind not in (*_SUPPORTED, *_MULTI_DOF):
        raise InvalidModel(f"{field}.type", "unknown joint type", got=kind,
                           expected="one of " + ", ".join(_SUPPORTED))
    parent = _link_ref(el, "parent", field, links)
    child = _link_ref(el, "child", field, links)
    if parent == child:
        raise InvalidModel(field, "connects a link to itself", got=parent)

    origin_el = el.find("origin")
    xyz_text = None if origin_el is None else origin_el.get("xyz")
    rpy_text = None if origin_el is None else origin_el.get("rpy")
    xyz = _floats(xyz_text, 3, f"{field}.origin.xyz", (0.0, 0.0, 0.0))
    rpy = _floats(rpy_text, 3, f"{field}.origin.rpy", (0.0, 0.0, 0.0))
    axis_el = el.find("axis")
    axis = _floats(None if axis_el is None else axis_el.get("xyz"), 3, f"{field}.axis",
                   (1.0, 0.0, 0.0))
    if kind in _MOVING and math.hypot(*axis.tolist()) < 1e-12:  # (no overflow, as Joint)
        raise InvalidModel(f"{field}.axis", "must be a non-zero vector", got=axis.tolist())

    lower, upper, velocity = -np.inf, np.inf, np.inf
    limit_el = el.find("limit")
    if limit_el is not None and kind in _MOVING:
        where = f"{field}.limit"
        if kind != "continuous":  # URDF: a continuous joint's lower/upper are ignored
            lower = _attr_float(limit_el, "lower", where, 0.0)
            upper = _attr_float(limit_el, "upper", where, 0.0)
            if lower > upper:
                raise InvalidModel(where, "lower bound exceeds upper bound", got=(lower, upper),
                                   expected="lower <= upper")
            if lower == np.inf or upper == -np.inf:  # no joint value is inside [inf, inf]
                raise InvalidModel(where, "an infinite bound must be -inf below or +inf above",
                                   got=(lower, upper), expected="lower < inf and upper > -inf")
        velocity = _attr_float(limit_el, "velocity", where, np.inf)
        if velocity <= 0:
            raise InvalidModel(f"{where}.velocity", "must be positive", got=velocity,
                               expected="a maximum speed > 0 (rad/s or m/s)")
        # a force or torque bound has no kinematic use here, but a malformed one is still named
        if _attr_float(limit_el, "effort", where, 0.0) < 0:
            raise InvalidModel(f"{where}.effort", "must not be negative",
                               got=limit_el.get("effort"),
                               expected="a maximum effort >= 0 (N m or N)")

    mimic = None
    mimic_el = el.find("mimic")
    if mimic_el is not None and kind in _MOVING:
        master = mimic_el.get("joint")
        if not master:
            raise InvalidModel(f"{field}.mimic.joint", "is missing",
                               expected='<mimic joint="..."/>')
        # (an infinite multiplier or offset would surface as chain.coupling, not named here)
        mimic = _Mimic(master,
                       _attr_float(mimic_el, "multiplier", f"{field}.mimic", 1.0, finite=True),
                       _attr_float(mimic_el, "offset", f"{field}.mimic", 0.0, finite=True))
    return _UrdfJoint(name, kind, parent, child, rpy_transform(xyz, rpy), axis, lower, upper,
                      velocity, mimic)


# -- the tree -------------------------------------------------------------------------------------
def _parent_joints(joints: list[_UrdfJoint]) -> dict[str, _UrdfJoint]:
    parent_of: dict[str, _UrdfJoint] = {}
    for j in joints:
        if j.child in parent_of:
            raise InvalidModel(
                f"urdf.link[{j.child}]", "is the child of several joints: the links do not form a "
                "tree, so there is no unique path through it",
                got=[parent_of[j.child].name, j.name], expected="one parent joint per link")
        parent_of[j.child] = j
    return parent_of


def _base(base_link: str | None, links: list[str], parent_of: dict[str, _UrdfJoint]) -> str:
    if base_link is not None:
        if base_link not in links:
            raise InvalidModel("urdf.base_link", "unknown link", got=base_link,
                               expected="one of " + ", ".join(links))
        return base_link
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        problem = ("has no root link (the joints form a cycle)" if not roots
                   else "has several root links; name the base link")
        raise InvalidModel("urdf.base_link", problem, got=roots,
                           expected="one of " + ", ".join(links))
    return roots[0]


def _tip(tip_link: str | None, base: str, links: list[str], joints: list[_UrdfJoint],
         parent_of: dict[str, _UrdfJoint]) -> str:
    if tip_link is not None:
        if tip_link not in links:
            raise InvalidModel("urdf.tip_link", "unknown link", got=tip_link,
                               expected="one of " + ", ".join(links))
        return tip_link
    children: dict[str, list[str]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j.child)
    leaves: list[str] = []
    stack, seen = [base], {base}
    while stack:
        link = stack.pop()
        below = [c for c in children.get(link, []) if c not in seen]
        seen.update(below)
        stack.extend(reversed(below))
        if not children.get(link):
            leaves.append(link)
    if leaves == [base]:
        raise InvalidModel("urdf.base_link", "no joint below this link", got=base,
                           expected="a link with a chain of joints below it")
    if len(leaves) > 1:
        raise InvalidModel("urdf.tip_link", f"the tree below {base!r} branches: name the tip link",
                           got=sorted(leaves), expected="one of the leaves " + ", ".join(leaves))
    return leaves[0]


def _path(base: str, tip: str, parent_of: dict[str, _UrdfJoint]) -> list[_UrdfJoint]:
    path: list[_UrdfJoint] = []
    link = tip
    seen = {tip}
    while link != base:
        joint = parent_of.get(link)
        if joint is None or joint.parent in seen:
            raise InvalidModel("urdf.tip_link", f"no kinematic path from base link {base!r}",
                               got=tip, expected="a link below the base link")
        path.append(joint)
        link = joint.parent
        seen.add(link)
    if not path:
        raise InvalidModel("urdf.tip_link", "is the base link itself", got=tip,
                           expected="a link below the base link")
    return path[::-1]


# -- the chain ------------------------------------------------------------------------------------
def _master(j: _UrdfJoint, by_name: dict[str, _UrdfJoint]) -> tuple[str, float, float]:
    """The independent joint that ``j`` follows, with the composed multiplier and offset."""
    name, mult, off = j.name, 1.0, 0.0
    seen = {j.name}
    while (m := by_name[name].mimic) is not None:
        field = f"urdf.joint[{name}].mimic.joint"
        if m.joint not in by_name:
            moving = [k for k, v in by_name.items() if v.type in _MOVING and k != name]
            raise InvalidModel(field, "mimics an unknown joint", got=m.joint,
                               expected="one of " + ", ".join(moving))
        if by_name[m.joint].type not in _MOVING:
            raise InvalidModel(field, f"mimics a {by_name[m.joint].type} joint", got=m.joint,
                               expected="a revolute, continuous or prismatic joint")
        if m.joint in seen:
            raise InvalidModel(field, "mimic joints form a cycle", got=sorted(seen))
        seen.add(m.joint)
        # theta_name = m.multiplier * theta_master + m.offset
        name, mult, off = m.joint, mult * m.multiplier, mult * m.offset + off
    return name, mult, off


def _build(path: list[_UrdfJoint], by_name: dict[str, _UrdfJoint], tool: NDArray[np.float64],
           robot: str, base: str, tip: str) -> Chain:
    joints: list[Joint] = []
    moving: list[_UrdfJoint] = []
    pending = np.eye(4)
    for uj in path:
        if uj.type in _MULTI_DOF:
            raise InvalidModel(f"urdf.joint[{uj.name}].type",
                               f"{uj.type} joints are not supported in a serial chain",
                               got=uj.type, expected="one of " + ", ".join(_SUPPORTED))
        if uj.type == "fixed":
            pending = pending @ uj.origin
            continue
        kind: JointKind = "prismatic" if uj.type == "prismatic" else "revolute"
        joints.append(Joint(uj.name, kind, pending @ uj.origin, uj.axis))
        moving.append(uj)
        pending = np.eye(4)
    if not joints:
        raise InvalidModel("urdf.tip_link", f"no moving joint between {base!r} and {tip!r}",
                           got=[uj.name for uj in path])

    masters = [_master(uj, by_name) for uj in moving]
    coords = [uj.name for uj, (m, _, _) in zip(moving, masters, strict=True) if m == uj.name]
    on_path = [uj.name for uj in moving]
    C = np.zeros((len(moving), len(coords)))
    offset = np.zeros(len(moving))
    linear: list[LinearLimit] = []
    for i, (uj, (m, mult, off)) in enumerate(zip(moving, masters, strict=True)):
        if m not in on_path:
            raise InvalidModel(f"urdf.joint[{uj.name}].mimic.joint",
                               f"mimics joint {m!r}, which is not between {base!r} and {tip!r}",
                               got=uj.mimic.joint if uj.mimic else m,
                               expected="one of " + ", ".join(coords) if coords else
                               f"a joint on the path: a base_link above {m!r}")
        if (by_name[m].type == "prismatic") != (uj.type == "prismatic"):
            raise InvalidModel(f"urdf.joint[{uj.name}].mimic.joint",
                               "a mimic joint must be of the same kind (revolute or prismatic) "
                               "as the joint it follows", got=f"{uj.type} mimics {by_name[m].type}")
        c = coords.index(m)
        C[i, c] = mult
        offset[i] = off
        if m != uj.name and (np.isfinite(uj.lower) or np.isfinite(uj.upper)):
            # lower <= mult * q_m + off <= upper
            coefficients = np.zeros(len(coords))
            coefficients[c] = mult
            linear.append(LinearLimit(uj.name, coefficients, uj.lower - off, uj.upper - off))

    lower = np.array([by_name[n].lower for n in coords])
    upper = np.array([by_name[n].upper for n in coords])
    velocity = np.array([by_name[n].velocity for n in coords])
    limits = JointLimits(lower, upper, tuple(coords), tuple(linear),
                         velocity=velocity if np.any(np.isfinite(velocity)) else None)
    return Chain(joints=tuple(joints), tool=pending @ tool, coupling=C, offset=offset,
                 coordinates=tuple(coords), limits=limits, name=robot)
