r"""Rotation-vector exponential and logarithm on SO(3), batched, in plain numpy.

Both are accurate to round-off over the whole range: near the identity through Taylor series of
:math:`\sin\theta/\theta` and :math:`(1-\cos\theta)/\theta^2`, near a half-turn by reading the
axis from the symmetric part of ``R`` (where ``R - R^T`` vanishes and carries no information).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["exp_so3", "hat", "log_so3", "vee"]

Array = NDArray[np.float64]

# Below this angle the closed forms lose digits to cancellation; the series to θ⁴ are exact there
# to ~θ⁶/5040 < 1e-22.
_SMALL = 1e-3


def hat(w: ArrayLike) -> Array:
    """Return the skew-symmetric matrix ``[w]×`` with ``hat(w) @ v == cross(w, v)``.

    Parameters
    ----------
    w : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    w = np.asarray(w, dtype=np.float64)
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def vee(S: ArrayLike) -> Array:
    """Return ``w`` such that ``hat(w)`` is the skew part of ``S``, shape (..., 3)."""
    S = np.asarray(S, dtype=np.float64)
    return 0.5 * np.stack(
        [S[..., 2, 1] - S[..., 1, 2], S[..., 0, 2] - S[..., 2, 0], S[..., 1, 0] - S[..., 0, 1]],
        axis=-1,
    )


def exp_so3(phi: ArrayLike) -> Array:
    r"""Return the rotation of the rotation vector ``phi`` (axis times angle, rad).

    .. math:: \exp[\phi]_\times = I + \frac{\sin\theta}{\theta}[\phi]_\times
              + \frac{1-\cos\theta}{\theta^2}[\phi]_\times^2, \quad \theta = \|\phi\|

    Parameters
    ----------
    phi : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> np.round(exp_so3([0.0, 0.0, np.pi / 2]), 12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    phi = np.asarray(phi, dtype=np.float64)
    th2 = np.sum(phi * phi, axis=-1)
    th = np.sqrt(th2)
    small = th < _SMALL
    safe = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th2 / 6.0 + th2**2 / 120.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - th2 / 24.0 + th2**2 / 720.0, (1.0 - np.cos(safe)) / safe**2)
    K = hat(phi)
    return np.eye(3) + a[..., None, None] * K + b[..., None, None] * (K @ K)


def log_so3(R: ArrayLike) -> Array:
    """Return the rotation vector ``phi`` (rad), ``|phi| <= π``, with ``exp_so3(phi) == R``.

    For a half-turn (``|phi| = π``) both ``±phi`` are valid; one of them is returned.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices (not checked here).

    Returns
    -------
    ndarray, shape (..., 3)
    """
    R = np.asarray(R, dtype=np.float64)
    v = vee(R)  # sin(θ) n
    sin_th = np.linalg.norm(v, axis=-1)
    cos_th = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    th = np.arctan2(sin_th, cos_th)

    far = th > 0.5 * np.pi

    # θ ≤ π/2: phi = v θ / sin θ, with the series of θ / sin θ near 0.
    small = th < _SMALL
    ratio = np.where(
        small, 1.0 + th**2 / 6.0 + 7.0 * th**4 / 360.0, th / np.where(small | far, 1.0, sin_th)
    )
    phi_near = ratio[..., None] * v

    # θ > π/2: (R + R^T)/2 = cos θ I + (1 - cos θ) n n^T, with 1 - cos θ ≥ 1 (well conditioned);
    # the largest diagonal entry gives the column of n n^T with the most digits, v gives the sign.
    one_minus_cos = np.where(far, 1.0 - cos_th, 1.0)[..., None, None]
    nnT = (0.5 * (R + np.swapaxes(R, -1, -2)) - cos_th[..., None, None] * np.eye(3)) / one_minus_cos
    k = np.argmax(np.diagonal(nnT, axis1=-2, axis2=-1), axis=-1)
    col = np.take_along_axis(nnT, k[..., None, None], axis=-1)[..., 0]
    n = col / np.sqrt(np.maximum(np.take_along_axis(col, k[..., None], axis=-1), 1e-300))
    sign = np.where(np.sum(n * v, axis=-1) < 0.0, -1.0, 1.0)
    phi_far = (sign * th)[..., None] * n

    return np.where(far[..., None], phi_far, phi_near)
