"""A hand-written Numba CLIK loop for the 3-joint PUMA: the yardstick of ``startup.py``.

What a competent user would write in an afternoon for the CLIK paper's example (scheme (11),
forward Euler at 2 ms, the 0.5 m line of ``trajik demo puma``): standard DH forward kinematics,
the geometric Jacobian, ``Jdot qd`` by a central difference of ``J`` along ``qd``, and
``np.linalg.solve``. Self-contained (numpy and numba only), so that its cold start measures what
compiling such a loop costs on this machine, not trajik's imports. Run as a script it compiles
(cold when ``NUMBA_CACHE_DIR`` is empty), runs the example and prints the final position error.
"""

from __future__ import annotations

import numpy as np
from numba import njit

A = np.array([0.0, 0.4318, 0.0203])
D = np.array([0.0, 0.0, 0.15005])
ALPHA = np.deg2rad(np.array([90.0, 0.0, -90.0]))
D4 = 0.4318  # the wrist centre along z3


@njit(cache=True)
def fk_jacobian(q):
    """Wrist-centre position (3,) and position Jacobian (3, 3) of the standard DH arm."""
    T = np.eye(4)
    z = np.zeros((4, 3))
    o = np.zeros((4, 3))
    z[0, 2] = 1.0
    for i in range(3):
        ct, st = np.cos(q[i]), np.sin(q[i])
        ca, sa = np.cos(ALPHA[i]), np.sin(ALPHA[i])
        Ti = np.array([[ct, -st * ca, st * sa, A[i] * ct],
                       [st, ct * ca, -ct * sa, A[i] * st],
                       [0.0, sa, ca, D[i]],
                       [0.0, 0.0, 0.0, 1.0]])
        T = T @ Ti
        z[i + 1] = T[:3, 2]
        o[i + 1] = T[:3, 3]
    p = o[3] + D4 * z[3]
    J = np.empty((3, 3))
    for i in range(3):
        J[:, i] = np.cross(z[i], p - o[i])
    return p, J


@njit(cache=True)
def clik_11(p0, direction, length, duration, t_end, dt, Kp, Kd, q0):
    """Scheme (11) along the line with a sinusoidal profile, held after ``duration``."""
    n = round(t_end / dt) + 1
    Q = np.empty((n, 3))
    E = np.empty(n)
    q = q0.copy()
    qd = np.zeros(3)
    for k in range(n):
        t = k * dt
        if t < duration:
            s = length * (t / duration - np.sin(2 * np.pi * t / duration) / (2 * np.pi))
            sd = length / duration * (1.0 - np.cos(2 * np.pi * t / duration))
            sdd = length / duration * 2 * np.pi / duration * np.sin(2 * np.pi * t / duration)
        else:
            s, sd, sdd = length, 0.0, 0.0
        xd, vd, ad = p0 + s * direction, sd * direction, sdd * direction
        p, J = fk_jacobian(q)
        h = 1e-6
        _, Jp = fk_jacobian(q + h * qd)
        _, Jm = fk_jacobian(q - h * qd)
        drift = (Jp - Jm) @ qd / (2 * h)
        e = xd - p
        edot = vd - J @ qd
        qdd = np.linalg.solve(J, ad - drift + Kd * edot + Kp * e)
        Q[k] = q
        E[k] = np.sqrt(e @ e)
        q = q + dt * qd
        qd = qd + dt * qdd
    return Q, E


def main() -> None:
    q0 = np.zeros(3)
    p0, _ = fk_jacobian(q0)
    direction = np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0)
    Q, E = clik_11(p0, direction, 0.5, 0.5, 1.0, 0.002, 100.0, 20.0, q0)
    print(f"hand-written CLIK (11): {len(Q)} samples, max |e| {E.max():.3e} m")


if __name__ == "__main__":
    main()
