"""Input checking shared by the model constructors: arrays of the right shape, finite values."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik import _checks
from trajik.exceptions import InvalidInput, InvalidModel

_F64 = np.dtype(np.float64)


def as_array(
    value: Any,
    field: str,
    shape: tuple[int | None, ...],
    error: type[InvalidInput] = InvalidModel,
) -> NDArray[np.float64]:
    """:func:`trajik._checks.as_array` raising :class:`InvalidModel` by default.

    A float64 ndarray of the right shape that is finite is returned as it is (what
    ``_checks.as_array`` returns for it) after cheaper checks; anything else, and every error
    message, goes through ``_checks.as_array``.
    """
    if type(value) is np.ndarray and value.dtype is _F64 and value.ndim == len(shape):
        for have, want in zip(value.shape, shape, strict=True):
            if want is not None and have != want:
                break
        else:
            if all_finite(value):
                return value
    return _checks.as_array(value, field, shape, error)


def all_finite(arr: NDArray[np.float64]) -> bool:
    """True when the float64 array ``arr`` holds no NaN or inf.

    Small arrays (the coordinate vectors and transforms of most calls) are checked in Python,
    several times faster than the two NumPy calls ``np.isfinite(arr).all()`` used for the rest.
    """
    if arr.size <= 16:
        return all(map(math.isfinite, arr.ravel().tolist()))
    return bool(np.isfinite(arr).all())


def as_transform(value: Any, field: str) -> NDArray[np.float64]:
    """A 4x4 homogeneous transform with an orthonormal, right-handed rotation block."""
    T = as_array(value, field, (4, 4))
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise InvalidModel(field, "rotation block must be orthonormal with det +1", got=T.tolist())
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise InvalidModel(field, "last row must be (0, 0, 0, 1)", got=T[3].tolist())
    return T
