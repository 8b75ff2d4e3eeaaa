"""Kinematic measures of a Jacobian: manipulability, smallest singular value, condition number."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _singular_values(J: ArrayLike) -> NDArray[np.float64]:
    return np.linalg.svd(np.asarray(J, dtype=float), compute_uv=False)


def _scalar_or_array(out: NDArray[np.float64]) -> NDArray[np.float64] | float:
    return float(out) if np.ndim(out) == 0 else out


def manipulability(J: ArrayLike) -> NDArray[np.float64] | float:
    """Yoshikawa's measure ``sqrt(det(J J^T))`` of (m, n) or (N, m, n) Jacobians."""
    return _scalar_or_array(np.prod(_singular_values(J), axis=-1))


def smallest_singular_value(J: ArrayLike) -> NDArray[np.float64] | float:
    """Smallest singular value of (m, n) or (N, m, n) Jacobians."""
    return _scalar_or_array(_singular_values(J)[..., -1])


def sigma_and_manipulability(J: ArrayLike) -> tuple[NDArray[np.float64] | float,
                                                    NDArray[np.float64] | float]:
    """:func:`smallest_singular_value` and :func:`manipulability` from one SVD of each ``J``.

    >>> sigma_and_manipulability([[2.0, 0.0], [0.0, 0.5]])
    (0.5, 1.0)
    """
    s = _singular_values(J)
    return _scalar_or_array(s[..., -1]), _scalar_or_array(np.prod(s, axis=-1))


def condition_number(J: ArrayLike) -> NDArray[np.float64] | float:
    """Ratio of largest to smallest singular value (``inf`` when singular)."""
    s = _singular_values(J)
    with np.errstate(divide="ignore"):
        return _scalar_or_array(s[..., 0] / s[..., -1])
