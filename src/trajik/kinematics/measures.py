"""Kinematic measures of a Jacobian: manipulability, smallest singular value, condition number."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _singular_values(J: ArrayLike) -> NDArray[np.float64]:
    return np.linalg.svd(np.asarray(J, dtype=float), compute_uv=False)


def manipulability(J: ArrayLike) -> NDArray[np.float64] | float:
    """Yoshikawa's measure ``sqrt(det(J J^T))`` of (m, n) or (N, m, n) Jacobians."""
    s = _singular_values(J)
    out = np.prod(s, axis=-1)
    return float(out) if np.ndim(out) == 0 else out


def smallest_singular_value(J: ArrayLike) -> NDArray[np.float64] | float:
    """Smallest singular value of (m, n) or (N, m, n) Jacobians."""
    s = _singular_values(J)
    out = s[..., -1]
    return float(out) if np.ndim(out) == 0 else out


def condition_number(J: ArrayLike) -> NDArray[np.float64] | float:
    """Ratio of largest to smallest singular value (``inf`` when singular)."""
    s = _singular_values(J)
    with np.errstate(divide="ignore"):
        out = s[..., 0] / s[..., -1]
    return float(out) if np.ndim(out) == 0 else out
