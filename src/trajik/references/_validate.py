"""Input checks shared by the reference constructors; every failure is an InvalidReference."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import _checks
from trajik.exceptions import InvalidReference

#: Tolerance on ``R^T R - I`` and ``det R - 1`` for a matrix to count as a rotation.
ROTATION_TOL = 1e-9


def as_float(value: Any, field: str, *, positive: bool = False) -> float:
    """Return ``value`` as a finite float (optionally > 0), else raise naming ``field``."""
    # bool is an int subclass (True as a duration is a mistake, not 1 s); strings are refused so
    # that a quoted number in a scenario file is reported, not silently converted.
    if isinstance(value, (bool, np.bool_)) or not (
        isinstance(value, numbers.Real)
        or (isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf")
    ):
        raise InvalidReference(field, "must be a real number", got=value)
    out = float(value)
    if not math.isfinite(out):
        raise InvalidReference(field, "must be finite", got=value)
    if positive and out <= 0.0:
        raise InvalidReference(field, "must be positive", got=value, expected="a float > 0")
    return out


def as_array(value: Any, field: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """Return a finite, read-only float64 copy of ``value`` of ``shape`` (``None``: any)."""
    return _checks.as_array(value, field, shape, InvalidReference, readonly=True)


def as_vector3(value: Any, field: str) -> NDArray[np.float64]:
    """Return a finite 3-vector (m)."""
    return as_array(value, field, (3,))


def as_rotation(value: Any, field: str) -> NDArray[np.float64]:
    """Return a 3x3 rotation matrix, checked orthonormal with det +1 to :data:`ROTATION_TOL`."""
    R = as_array(value, field, (3, 3))
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > ROTATION_TOL:
        raise InvalidReference(
            field,
            "must be an orthonormal matrix",
            got=f"max |R^T R - I| = {err:.3g}",
            expected=f"<= {ROTATION_TOL:g}",
        )
    det = float(np.linalg.det(R))
    if abs(det - 1.0) > ROTATION_TOL:
        raise InvalidReference(
            field, "must be a proper rotation", got=f"det = {det:.6g}", expected="det = +1"
        )
    return R


def as_times(t: ArrayLike, field: str = "t") -> NDArray[np.float64]:
    """Return sample times (s) as a finite 1-D float64 array; a scalar becomes shape (1,)."""
    try:
        arr = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidReference(
            field, "must be numeric", got=t, expected="a 1-D array of times"
        ) from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise InvalidReference(
            field, "must be 1-D", got=f"shape {arr.shape}", expected="shape (N,)"
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise InvalidReference(f"{field}[{bad}]", "must be finite", got=float(arr[bad]))
    return arr


def check_increasing(t: NDArray[np.float64], field: str) -> None:
    """Raise unless ``t`` is strictly increasing, naming the first offending index."""
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        problem = (
            "duplicates the previous time"
            if steps[i - 1] == 0.0
            else "is earlier than the previous time"
        )
        raise InvalidReference(
            f"{field}[{i}]", problem, got=float(t[i]), expected=f"a time > {float(t[i - 1])!r}"
        )


_fmt = _checks.shape_text


def degree_mask(degrees: bool | Sequence[bool], m: int, item: str) -> tuple[bool, ...]:
    """Which of ``m`` components are in degrees: one flag for all, or one per ``item``."""
    if isinstance(degrees, (bool, np.bool_)):
        return (bool(degrees),) * m
    if isinstance(degrees, str) or not isinstance(degrees, Sequence):
        raise InvalidReference("degrees", "must be a bool or a sequence of bools", got=degrees)
    if len(degrees) != m:
        raise InvalidReference(
            "degrees", f"needs one flag per {item}", got=len(degrees), expected=str(m)
        )
    for i, flag in enumerate(degrees):
        if not isinstance(flag, (bool, np.bool_)):
            raise InvalidReference(f"degrees[{i}]", "must be a bool", got=flag)
    return tuple(bool(f) for f in degrees)
