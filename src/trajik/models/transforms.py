"""Elementary homogeneous transforms (plain numpy, used when building models).

Angles in radians, lengths in metres.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def rot_x(angle: float) -> NDArray[np.float64]:
    """Rotation about x by ``angle`` (rad), 4x4."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_y(angle: float) -> NDArray[np.float64]:
    """Rotation about y by ``angle`` (rad), 4x4."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def rot_z(angle: float) -> NDArray[np.float64]:
    """Rotation about z by ``angle`` (rad), 4x4."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> NDArray[np.float64]:
    """Translation by ``(x, y, z)`` (m), 4x4."""
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def rpy_transform(xyz: NDArray[np.float64], rpy: NDArray[np.float64]) -> NDArray[np.float64]:
    """URDF origin: translation ``xyz`` (m) then fixed-axis roll, pitch, yaw (rad).

    URDF's convention is ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
    """
    T = rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])
    T[:3, 3] = xyz
    return T
