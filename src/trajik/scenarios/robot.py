"""The ``[robot]`` table: a preset, a URDF file or a DH table, with limits, base and tool."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik import presets, validation
from trajik.exceptions import InvalidModel, ScenarioError
from trajik.models import Chain, JointLimits, LinearLimit, dh_chain
from trajik.models.transforms import rpy_transform
from trajik.scenarios._doc import Table, as_number, as_vector, library_errors, type_name

__all__ = ["ROBOT_KEYS", "build_chain"]

_COMMON = ("name", "degrees", "base", "tool", "limits")
ROBOT_KEYS = {
    "preset": ("preset", *_COMMON),
    "urdf": ("urdf", "base_link", "tip_link", *_COMMON),
    "dh": ("dh", "joint_types", "convention", "coupling", "names", "coordinates", *_COMMON),
}
_DH_KEYS = ("a", "d", "alpha", "theta")
_DEG = np.pi / 180.0


def build_chain(robot: Table, base_dir: Path) -> Chain:
    """Build the chain a ``[robot]`` table describes.

    Parameters
    ----------
    robot : Table
        The ``[robot]`` table.
    base_dir : Path
        Directory relative paths (``urdf``) are resolved against: the scenario file's.

    Returns
    -------
    Chain

    Raises
    ------
    ScenarioError
        Naming the ``robot.*`` key at fault.
    """
    sources = [k for k in ROBOT_KEYS if k in robot]
    if len(sources) != 1:
        raise ScenarioError("robot", "needs exactly one of preset, urdf or dh",
                            got=sources or "none",
                            expected='preset = "puma560_arm", urdf = "arm.urdf" or a [robot.dh] '
                            "table")
    source = sources[0]
    robot.allow(ROBOT_KEYS[source], f"a robot given by {source!r}")
    degrees = robot.boolean("degrees", False)
    if source == "preset":
        name = robot.string("preset", choices=presets.names())
        with library_errors("robot", "robot.preset"):
            chain = presets.get(name)
    elif source == "urdf":
        chain = _from_urdf(robot, base_dir)
    else:
        chain = _from_dh(robot, degrees)
    changes: dict[str, Any] = {}
    if "base" in robot:
        changes["base"] = _transform(robot, "base", degrees) @ chain.base
    if "tool" in robot:
        changes["tool"] = chain.tool @ _transform(robot, "tool", degrees)
    if "limits" in robot:
        changes["limits"] = _limits(Table.child(robot, "limits"), chain, degrees)
    if "name" in robot:
        changes["name"] = robot.string("name")
    if changes:
        with library_errors("robot"):
            chain = dataclasses.replace(chain, **changes)
    return chain


def _from_urdf(robot: Table, base_dir: Path) -> Chain:
    try:
        from trajik.models.urdf import chain_from_urdf
    except ImportError:  # pragma: no cover - the loader ships with trajik
        raise ScenarioError("robot.urdf", "URDF models are not available in this version of "
                            "trajik", expected="preset or dh") from None
    given = robot.string("urdf")
    if not given.strip():  # base_dir / "" is the scenario's directory
        raise ScenarioError("robot.urdf", "must not be empty", got=given,
                            expected="a URDF file, relative to the scenario file")
    path = base_dir / given
    links = {k: robot.string(k) for k in ("base_link", "tip_link") if k in robot}
    with library_errors("robot", "robot.urdf", aliases={"urdf.source": "urdf"}):
        return chain_from_urdf(path, base_link=links.get("base_link"),
                               tip_link=links.get("tip_link"))


def _from_dh(robot: Table, degrees: bool) -> Chain:
    dh = Table.child(robot, "dh", required=True)
    dh.allow(_DH_KEYS, "a DH table")
    a = dh.vector("a")
    n = a.size
    cols = {k: dh.vector(k, n) for k in ("d", "alpha")}
    theta = dh.vector("theta", n) if "theta" in dh else None
    kwargs: dict[str, Any] = {}
    if "joint_types" in robot:
        types = robot.get("joint_types")
        if isinstance(types, list):
            kwargs["joint_types"] = robot.strings("joint_types")
        else:
            kwargs["joint_types"] = robot.string("joint_types")
    if "convention" in robot:
        kwargs["convention"] = robot.string("convention", choices=("standard", "modified"))
    if "coupling" in robot:
        kwargs["coupling"] = robot.matrix("coupling", (n, None))
    for key in ("names", "coordinates"):
        if key in robot:
            kwargs[key] = robot.strings(key)
    with library_errors("robot"):
        return dh_chain(a=a, d=cols["d"], alpha=cols["alpha"], theta=theta, degrees=degrees,
                        name="dh-chain", **kwargs)


def _transform(robot: Table, key: str, degrees: bool) -> NDArray[np.float64]:
    value = robot.get(key)
    field = robot.key(key)
    if isinstance(value, list):
        with library_errors("robot"):
            return validation.transform(robot.matrix(key, (4, 4)), field, error=InvalidModel)
    if not isinstance(value, dict):
        raise ScenarioError(field, f"must be a 4x4 matrix or a table, not {type_name(value)}",
                            got=value, expected="{ xyz = [x, y, z], rpy = [roll, pitch, yaw] }")
    part = Table(value, field)
    part.allow(("xyz", "rpy"), f"robot.{key}")
    xyz = part.vector("xyz", 3, [0.0, 0.0, 0.0])
    rpy = part.vector("rpy", 3, [0.0, 0.0, 0.0])
    return rpy_transform(xyz, rpy * _DEG if degrees else rpy)


def _limits(table: Table, chain: Chain, degrees: bool) -> JointLimits:
    assert chain.limits is not None
    coords = tuple(chain.coordinates or ())
    table.allow((*coords, "linear", "velocity", "acceleration"), f"the limits of {chain.name}")
    prismatic = chain.is_prismatic
    lower, upper = chain.limits.lower.copy(), chain.limits.upper.copy()
    for i, c in enumerate(coords):
        if c not in table:
            continue
        lo, hi = table.vector(c, 2, allow_inf=True)
        scale = _DEG if degrees and not prismatic[i] else 1.0
        if lo > hi:
            raise ScenarioError(table.key(c), "lower bound exceeds upper bound",
                                got=[float(lo), float(hi)],
                                expected="[lower, upper] with lower <= upper")
        lower[i], upper[i] = lo * scale, hi * scale
    linear = chain.limits.linear
    if "linear" in table:
        linear = _linear_limits(table, chain, degrees)
    rates = {}
    for key in ("velocity", "acceleration"):
        rates[key] = getattr(chain.limits, key)
        if key in table:
            v = table.vector(key, len(coords), allow_inf=True)
            if np.any(v <= 0):
                raise ScenarioError(table.key(key), f"{key} limits must be positive",
                                    got=v.tolist(),
                                    expected=f"{len(coords)} numbers > 0 (inf: none)")
            rates[key] = np.where(prismatic, v, v * _DEG) if degrees else v
    with library_errors("robot"):
        return JointLimits(lower, upper, coords, linear, rates["velocity"], rates["acceleration"])


def _linear_limits(table: Table, chain: Chain, degrees: bool) -> tuple[LinearLimit, ...]:
    items = table.get("linear")
    field = table.key("linear")
    if not isinstance(items, list):
        raise ScenarioError(field, f"must be an array of tables, not {type_name(items)}",
                            got=items, expected='[[robot.limits.linear]] with name, '
                            "coefficients, lower, upper")
    out = []
    for k, item in enumerate(items):
        if not isinstance(item, dict):
            raise ScenarioError(f"{field}[{k}]", f"must be a table, not {type_name(item)}",
                                got=item)
        lim = Table(item, f"{field}[{k}]")
        lim.allow(("name", "coefficients", "lower", "upper"), "a linear limit")
        name = lim.string("name", f"linear{k + 1}")
        coeff = as_vector(lim.get("coefficients"), lim.key("coefficients"), chain.dof)
        lo = as_number(lim.get("lower", -np.inf), lim.key("lower"), allow_inf=True)
        hi = as_number(lim.get("upper", np.inf), lim.key("upper"), allow_inf=True)
        angular = not np.any(chain.is_prismatic[np.abs(coeff) > 0])
        scale = _DEG if degrees and angular else 1.0
        if lo > hi:
            raise ScenarioError(lim.key("upper"), "is below lower", got=hi,
                                expected=f">= {lo:g}")
        # the library names the limit limits.linear[<name>]: here that is this table itself
        with library_errors(lim.path, aliases={f"limits.linear[{name}]": ""}):
            out.append(LinearLimit(name, coeff, lo * scale, hi * scale))
    return tuple(out)


def q_in_si(value: Any, field: str, chain: Chain, degrees: bool) -> NDArray[np.float64]:
    """A configuration (dof,) from the document, revolute entries converted from degrees."""
    q = as_vector(value, field, chain.dof)
    if degrees:
        q = np.where(chain.is_prismatic, q, q * _DEG)
    return q
