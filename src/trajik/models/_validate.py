"""Input checking shared by the model constructors: arrays of the right shape, finite values."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik.exceptions import InvalidInput, InvalidModel


def as_array(
    value: Any,
    field: str,
    shape: tuple[int | None, ...],
    error: type[InvalidInput] = InvalidModel,
) -> NDArray[np.float64]:
    """Convert ``value`` to a finite float64 array of ``shape`` (``None`` = any length).

    Raises
    ------
    InvalidInput
        (or the given subclass) naming ``field`` when the value is not numeric, has the wrong
        shape, or holds NaN/inf.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise error(
            field, "must be numeric", got=value, expected=f"array of shape {_fmt(shape)}"
        ) from None
    if arr.ndim != len(shape) or any(
        want is not None and have != want for have, want in zip(arr.shape, shape, strict=False)
    ):
        raise error(
            field, "has the wrong shape", got=f"shape {arr.shape}", expected=f"shape {_fmt(shape)}"
        )
    if not np.all(np.isfinite(arr)):
        raise error(field, "must be finite (no NaN or inf)", got=value)
    return arr


def _fmt(shape: tuple[int | None, ...]) -> str:
    inner = ", ".join("n" if s is None else str(s) for s in shape)
    return f"({inner},)" if len(shape) == 1 else f"({inner})"


def as_transform(value: Any, field: str) -> NDArray[np.float64]:
    """A 4x4 homogeneous transform with an orthonormal, right-handed rotation block."""
    T = as_array(value, field, (4, 4))
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise InvalidModel(field, "rotation block must be orthonormal with det +1", got=T.tolist())
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise InvalidModel(field, "last row must be (0, 0, 0, 1)", got=T[3].tolist())
    return T
