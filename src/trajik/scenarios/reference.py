"""The ``[reference]`` table: a path with a timing law, formulas in ``t``, or sampled data.

Every reference is one of :mod:`trajik.references`; this module only reads the table. Points may
be written ``"fk(q0)"``: the tool position (or orientation) at the start configuration
``run.q0``, so that a path starts exactly where the robot is.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik.exceptions import ScenarioError
from trajik.models import Chain
from trajik.models.transforms import rpy_transform
from trajik.references import (
    Arc,
    ConstantOrientation,
    Ellipse,
    FormulaReference,
    Hold,
    HoldPose,
    Line,
    PathReference,
    PoseFromParts,
    PoseReference,
    Profile,
    SampledReference,
    Slerp,
    profile_from_name,
    waypoints,
)
from trajik.references.profiles import PROFILES
from trajik.scenarios._doc import Table, as_matrix, as_vector, library_errors, type_name

__all__ = ["FK_Q0", "PARQUET_SUFFIXES", "REFERENCE_KEYS", "REFERENCE_TYPES", "build_reference"]

FK_Q0 = "fk(q0)"
#: File suffixes a ``csv`` reference reads as Parquet.
PARQUET_SUFFIXES = (".parquet", ".pq")
_PATH_COMMON = ("type", "profile", "duration", "t_start", "hold_until", "degrees",
                "orientation")
REFERENCE_KEYS = {
    "line": (*_PATH_COMMON, "start", "end", "direction", "length"),
    "arc": (*_PATH_COMMON, "start", "center", "axis", "angle", "via", "end"),
    "ellipse": (*_PATH_COMMON, "center", "axis_u", "axis_v", "angle_start", "angle_end"),
    "formula": ("type", "expressions", "degrees", "t_start", "t_end", "hold_until",
                "orientation"),
    "waypoints": ("type", "points", "durations", "rotations", "profile", "t_start",
                  "hold_until", "degrees", "orientation"),
    "csv": ("type", "path", "time_column", "columns", "smoothing", "degree", "degrees",
            "hold_until", "orientation"),
}
REFERENCE_TYPES = tuple(REFERENCE_KEYS)
_ORIENTATION_KEYS = ("start", "end", "profile", "duration", "t_start", "degrees")
_DEG = np.pi / 180.0
# Library field -> scenario key, where the names differ.
_ALIASES = {"R0": "start", "R1": "end", "p0": "start", "p_mid": "via", "p1": "end",
            "until": "hold_until", "position.dim": "orientation"}


class _Start:
    """What ``"fk(q0)"`` stands for: the tool pose at ``run.q0`` (None when q0 is solved)."""

    def __init__(self, chain: Chain, q0: NDArray[np.float64] | None) -> None:
        self.chain = chain
        self.q0 = q0

    def pose(self, field: str) -> NDArray[np.float64]:
        if self.q0 is None:
            raise ScenarioError(field, f"{FK_Q0!r} needs an explicit start configuration",
                                got=FK_Q0, expected='run.q0 = [...] (not "ik"), or a point')
        return self.chain.fk(self.q0)


def build_reference(ref: Table, chain: Chain, q0: NDArray[np.float64] | None,
                    base_dir: Path) -> Any:
    """Build the reference a ``[reference]`` table describes.

    Parameters
    ----------
    ref : Table
        The ``[reference]`` table.
    chain : Chain
        The robot (for ``"fk(q0)"`` points).
    q0 : ndarray, shape (dof,), or None
        The start configuration when given explicitly (SI).
    base_dir : Path
        Directory a relative CSV ``path`` is resolved against.

    Returns
    -------
    VectorReference or PoseReference
    """
    kind = ref.string("type", choices=REFERENCE_TYPES)
    ref.allow(REFERENCE_KEYS[kind], f"a {kind!r} reference")
    start = _Start(chain, q0)
    timing: dict[str, Any] = {}
    with library_errors("reference", aliases=_ALIASES):
        if kind in ("line", "arc", "ellipse"):
            degrees = ref.boolean("degrees", False)
            timing = {"profile": _profile(ref, "profile"),
                      "duration": ref.number("duration", positive=True),
                      "t_start": ref.number("t_start", 0.0)}
            path = _path(kind, ref, start, degrees)
            position: Any = PathReference(path, timing["profile"], duration=timing["duration"],
                                          t_start=timing["t_start"])
        elif kind == "waypoints":
            degrees = ref.boolean("degrees", False)
            position, timing = _waypoints(ref, start, degrees)
        elif kind == "formula":
            degrees = False
            position = _formula(ref)
        else:
            degrees = False
            position = _csv(ref, base_dir)
        reference: Any = position
        if "orientation" in ref and "rotations" in ref:
            raise ScenarioError(ref.key("orientation"), "cannot be combined with 'rotations'",
                                expected="rotations (one per waypoint) or one orientation")
        if "orientation" in ref:
            orientation = _orientation(Table.child(ref, "orientation"), start, degrees, timing)
            reference = PoseFromParts(position, orientation)
        if "hold_until" in ref:
            until = ref.number("hold_until")
            holder = HoldPose if isinstance(reference, PoseReference) else Hold
            reference = holder(reference, until=until)
    return reference


def _point(ref: Table, key: str, start: _Start) -> NDArray[np.float64]:
    return _point_value(ref.get(key), ref.key(key), start)


def _point_value(value: Any, field: str, start: _Start) -> NDArray[np.float64]:
    if value == FK_Q0:
        return start.pose(field)[:3, 3]
    if isinstance(value, str):
        raise ScenarioError(field, "unknown point", got=value,
                            expected=f"[x, y, z] in m or {FK_Q0!r}")
    if isinstance(value, list) and len(value) in (1, 2):
        # a planar robot's user writes [x, y] for a task on axes "xy"
        raise ScenarioError(field, "has the wrong length", got=len(value),
                            expected="[x, y, z] in m: a point has three coordinates even for a "
                            "task on fewer axes (those it does not track take any value, "
                            "e.g. 0)")
    return as_vector(value, field, 3)


def _path(kind: str, ref: Table, start: _Start, degrees: bool) -> Any:
    scale = _DEG if degrees else 1.0
    if kind == "line":
        p0 = _point(ref, "start", start)
        if "end" in ref:
            for key in ("direction", "length"):
                if key in ref:
                    raise ScenarioError(ref.key(key), "cannot be combined with 'end'",
                                        got=ref.get(key), expected="either end, or direction "
                                        "and length")
            return Line(p0, _point(ref, "end", start))
        direction = ref.vector("direction", 3)
        norm = float(np.linalg.norm(direction))
        if norm == 0.0:
            raise ScenarioError(ref.key("direction"), "must be non-zero",
                                got=direction.tolist())
        return Line(p0, p0 + ref.number("length", positive=True) * (direction / norm))
    if kind == "arc":
        p0 = _point(ref, "start", start)
        if "via" in ref:
            for key in ("center", "axis", "angle"):
                if key in ref:
                    raise ScenarioError(ref.key(key), "cannot be combined with 'via'",
                                        got=ref.get(key), expected="either start, via, end or "
                                        "start, center, axis, angle")
            return Arc.through(p0, _point(ref, "via", start), _point(ref, "end", start))
        if "end" in ref:
            raise ScenarioError(ref.key("end"), "needs 'via' (an arc through three points)",
                                expected="start, via, end or start, center, axis, angle")
        return Arc(_point(ref, "center", start), p0, ref.vector("axis", 3),
                   ref.number("angle") * scale)
    return Ellipse(_point(ref, "center", start), ref.vector("axis_u", 3),
                   ref.vector("axis_v", 3), ref.number("angle_start") * scale,
                   ref.number("angle_end") * scale)


def _profile(ref: Table, key: str, default: Any = "sinusoidal") -> Profile:
    value = ref.get(key, default)
    if isinstance(value, Profile):
        return value
    if isinstance(value, str):
        return profile_from_name(ref.string(key, default, choices=tuple(PROFILES)))
    if not isinstance(value, dict):
        raise ScenarioError(ref.key(key), f"must be a name or a table, not {type_name(value)}",
                            got=value, expected="one of " + ", ".join(PROFILES))
    table = Table(value, ref.key(key))
    name = table.string("name", choices=tuple(PROFILES))
    params = {k: table.number(k) for k in value if k != "name"}
    with library_errors("reference"):
        return profile_from_name(name, **params)


def _waypoints(ref: Table, start: _Start, degrees: bool) -> tuple[Any, dict[str, Any]]:
    # the move, and the timing an `orientation` table defaults to (the whole move)
    points = ref.get("points")
    field = ref.key("points")
    if not isinstance(points, list) or len(points) < 2:
        raise ScenarioError(field, "must be an array of at least two points", got=points,
                            expected=f'[[x, y, z], ...] in m, the first may be "{FK_Q0}"')
    P = np.array([_point_value(v, f"{field}[{i}]", start) for i, v in enumerate(points)])
    n = len(points) - 1
    value = ref.get("durations")
    durations: Any = (ref.vector("durations", n) if isinstance(value, list)
                      else ref.number("durations", positive=True))
    rotations = None
    if "rotations" in ref:
        rot = ref.get("rotations")
        rfield = ref.key("rotations")
        if not isinstance(rot, list) or len(rot) != len(points):
            raise ScenarioError(rfield, "needs one rotation per point", got=rot,
                                expected=f"{len(points)} of [roll, pitch, yaw], 3x3 or "
                                f"{FK_Q0!r}")
        rotations = np.array([_rotation_value(v, f"{rfield}[{i}]", start, degrees)
                              for i, v in enumerate(rot)])
    profile = _profile(ref, "profile")
    t0 = ref.number("t_start", 0.0)
    move = waypoints(P, durations, profile=profile, rotations=rotations, t_start=t0)
    return move, {"profile": profile, "duration": move.duration, "t_start": t0}


def _formula(ref: Table) -> FormulaReference:
    expressions = ref.strings("expressions")
    if not expressions:
        raise ScenarioError(ref.key("expressions"), "must not be empty",
                            expected=FORMULA_EXAMPLE)
    return FormulaReference(expressions, t_end=ref.number("t_end"),
                            t_start=ref.number("t_start", 0.0), degrees=_degree_flags(ref))


def _degree_flags(ref: Table) -> bool | list[bool]:
    # `degrees`: one bool for all components, or an array of one per component
    degrees = ref.get("degrees", False)
    if isinstance(degrees, list):
        return [_flag(ref, "degrees", i, v) for i, v in enumerate(degrees)]
    return ref.boolean("degrees", False)


FORMULA_EXAMPLE = 'one formula in t per task coordinate, e.g. ["0.7*sin(0.5*t)", "-0.8"]'


def _flag(ref: Table, key: str, i: int, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ScenarioError(f"{ref.key(key)}[{i}]", f"must be true or false, not "
                            f"{type_name(value)}", got=value)
    return value


def _csv(ref: Table, base_dir: Path) -> SampledReference:
    path = base_dir / ref.string("path")
    kwargs: dict[str, Any] = {"time_column": ref.string("time_column", "t")}
    if "columns" in ref:
        kwargs["columns"] = ref.strings("columns")
    if "smoothing" in ref:
        kwargs["smoothing"] = ref.number("smoothing", nonnegative=True)
    if "degree" in ref:
        kwargs["degree"] = ref.integer("degree")
    # the same keys read a Parquet file (pyarrow, an optional extra) by its suffix
    reader = (SampledReference.from_parquet if path.suffix.lower() in PARQUET_SUFFIXES
              else SampledReference.from_csv)
    return reader(path, degrees=_degree_flags(ref), **kwargs)


def _rotation(table: Table, key: str, start: _Start, degrees: bool) -> NDArray[np.float64]:
    return _rotation_value(table.get(key), table.key(key), start, degrees)


def _rotation_value(value: Any, field: str, start: _Start,
                    degrees: bool) -> NDArray[np.float64]:
    if value == FK_Q0:
        return start.pose(field)[:3, :3]
    if isinstance(value, list) and value and all(isinstance(r, list) for r in value):
        return as_matrix(value, field, (3, 3))
    if isinstance(value, list):
        rpy = as_vector(value, field, 3)
        return rpy_transform(np.zeros(3), rpy * _DEG if degrees else rpy)[:3, :3]
    raise ScenarioError(field, f"must be [roll, pitch, yaw], a 3x3 matrix or {FK_Q0!r}, not "
                        f"{type_name(value)}", got=value)


def _orientation(table: Table, start: _Start, degrees: bool, timing: dict[str, Any]) -> Any:
    table.allow(_ORIENTATION_KEYS, "an orientation")
    degrees = table.boolean("degrees", degrees)
    R0 = _rotation(table, "start", start, degrees)
    if "end" not in table:
        for key in ("profile", "duration", "t_start"):
            if key in table:
                raise ScenarioError(table.key(key), "needs an end orientation",
                                    expected="orientation.end")
        return ConstantOrientation(R0)
    R1 = _rotation(table, "end", start, degrees)
    profile = _profile(table, "profile", timing.get("profile", "sinusoidal"))
    duration = (table.number("duration", positive=True) if "duration" in table or
                "duration" not in timing else float(timing["duration"]))
    t0 = table.number("t_start", timing.get("t_start", 0.0))
    with library_errors(table.path, aliases=_ALIASES):
        return Slerp(R0, R1, profile, duration=duration, t_start=t0)
