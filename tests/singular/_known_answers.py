"""A generator of singular crossings with a known answer, drawn from a seed.

Each case is a cubic joint path ``q*(t) = q_c + qd_c tau + a tau^2 / 2 + j tau^3 / 6``
(``tau = t - t0``) through a singular configuration ``q_c`` of the task Jacobian, crossing the
singular set transversally at ``t0``, and its task trajectory ``x_d = f(q*(t))``
(:class:`~trajik.singular.JointPathReference`). The families:

* ``"2R"`` — the planar 2R elbow fold (``q2 = 0``);
* ``"PUMA elbow"`` — the PUMA 560 arm's elbow fold, position task;
* ``"3R"`` — a random 3R arm (random DH lengths and twists), a fold of its position task;
* ``"PUMA wrist"`` — the PUMA 560's wrist at ``q5 = 0``, position + ZYX Euler angles: a
  kernel-tangent crossing.

A drawn path is kept only when the crossing at ``t0`` is the only singular point of the span
(``det J`` changes sign once, the smallest singular value stays clear elsewhere) and, for the
Euler task, gimbal lock stays away: the draw is repeated otherwise, never skipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize as so

from trajik import presets
from trajik.kinematics import Task
from trajik.models import Chain, dh_chain
from trajik.singular.generated import JointPathReference

FAMILIES = ("2R", "PUMA elbow", "3R", "PUMA wrist")
SPEEDS = {"slow": (0.2, 0.35), "fast": (0.8, 2.0)}  # joint speed at the crossing (rad/s)
GRIDS = ("hits", "straddles")
DT = 0.001
T_END = 0.6


@dataclass(frozen=True)
class Case:
    """One drawn crossing: the robot, the task, the reference and where it crosses."""

    name: str
    family: str
    speed: str
    grid: str
    chain: Chain
    task: Task
    ref: JointPathReference
    t0: float  # crossing time (s)
    t_start: float
    t_end: float
    crossing_speed: float  # |qd*(t0)| (rad/s)


def _cubic(q_c, qd_c, a, j, t0):
    def path(t):
        tau = np.asarray(t, dtype=float)[:, None] - t0
        q = q_c + qd_c * tau + a * tau**2 / 2 + j * tau**3 / 6
        qd = qd_c + a * tau + j * tau**2 / 2
        qdd = a + j * tau
        return q, qd, qdd

    return path


def _random_3r(rng):
    a = rng.uniform(0.2, 0.6, 3) * np.array([0.3, 1.0, 1.0])
    d = rng.uniform(-0.2, 0.2, 3)
    alpha = rng.choice([np.pi / 2, -np.pi / 2, 0.0], size=3, p=[0.4, 0.4, 0.2])
    alpha = alpha + rng.uniform(-0.3, 0.3, 3)
    return dh_chain(a=tuple(a), d=tuple(d), alpha=tuple(alpha), names=("q1", "q2", "q3"),
                    name="random3r")


def _robot(family, rng):
    if family == "2R":
        return presets.planar2r(), Task.position_only("xy"), 1
    if family == "PUMA elbow":
        return presets.puma560_arm(), Task.position_only(), 2
    if family == "3R":
        return _random_3r(rng), Task.position_only(), int(rng.integers(1, 3))
    return presets.puma560(), Task.euler("ZYX"), 4


def _det(chain, task, q):
    return float(np.linalg.det(task.jacobian(chain, q)))


def _singular_point(chain, task, joint, rng):
    """A singular configuration: a root of det J along ``joint`` from a random start."""
    for _ in range(200):
        q = rng.uniform(-1.5, 1.5, chain.dof)
        if joint == 4 and chain.dof == 6:  # the wrist: q5 = 0, away from gimbal lock
            q[4] = 0.0
            return q
        grid = q[joint] + np.linspace(-np.pi, np.pi, 61)
        qs = np.repeat(q[None], grid.size, axis=0)
        qs[:, joint] = grid
        dets = np.linalg.det(task.jacobian(chain, qs))
        k = np.flatnonzero(np.sign(dets[:-1]) * np.sign(dets[1:]) < 0)
        if k.size:
            i = int(rng.choice(k))

            def along(x, q=q):
                qq = q.copy()
                qq[joint] = x
                return _det(chain, task, qq)

            q[joint] = so.brentq(along, grid[i], grid[i + 1], xtol=1e-15)
            return q
    raise RuntimeError("no singular point found")  # pragma: no cover - 200 draws


def _clear(chain, task, path, t0, t_end, joint):
    """The span has one singular crossing, at t0, and stays regular elsewhere."""
    t = np.linspace(0.0, t_end, 241)
    q = path(t)[0]
    J = task.jacobian(chain, q)
    det = np.linalg.det(J)
    if int(np.sum(np.sign(det[:-1]) * np.sign(det[1:]) < 0)) != 1:
        return False
    sigma = np.linalg.svd(J, compute_uv=False)[:, -1]
    # no near-contact with another singular point: the analysis examines minima below 1e-2
    minima = np.flatnonzero((sigma[1:-1] <= sigma[:-2]) & (sigma[1:-1] <= sigma[2:])) + 1
    others = minima[np.abs(t[minima] - t0) > 0.01]
    if others.size and sigma[others].min() < 0.015:
        return False
    # and it is a crossing, not a path hugging the singular set: clear of it on both sides
    if sigma[t < t0].max() < 0.015 or sigma[t > t0].max() < 0.015:
        return False
    if chain.dof == 6:  # ZYX Euler angles: keep the pitch away from +-90 deg
        pitch = np.arcsin(np.clip(-chain.fk(q)[:, 2, 0], -1, 1))
        if np.abs(pitch).max() > np.deg2rad(70):
            return False
    return True


def draw(seed: int, family: str, speed: str, grid: str) -> Case:
    """Draw one case of ``family`` with crossing ``speed`` on a grid that ``grid`` the crossing."""
    rng = np.random.default_rng(seed)
    lo, hi = SPEEDS[speed]
    while True:
        chain, task, joint = _robot(family, rng)
        q_c = _singular_point(chain, task, joint, rng)
        J = task.jacobian(chain, q_c)
        _, _, Vt = np.linalg.svd(J)
        v = Vt[-1]
        g = np.zeros(chain.dof)  # gradient of det J: the direction across the singular set
        for i in range(chain.dof):
            dq = np.zeros(chain.dof)
            dq[i] = 1e-6
            g[i] = (_det(chain, task, q_c + dq) - _det(chain, task, q_c - dq)) / 2e-6
        direction = rng.normal(size=chain.dof) + rng.normal() * v
        direction /= np.linalg.norm(direction)
        if abs(direction @ g) < 0.3 * np.linalg.norm(g):
            continue  # too tangential to the singular set: the crossing would be slow in sigma
        s = rng.uniform(lo, hi)
        qd_c = s * direction
        a = rng.uniform(-1.0, 1.0, chain.dof)
        j = rng.uniform(-2.0, 2.0, chain.dof)
        k0 = int(rng.integers(int(0.35 * T_END / DT), int(0.65 * T_END / DT)))
        t0 = k0 * DT if grid == "hits" else (k0 + rng.uniform(0.2, 0.8)) * DT
        path = _cubic(q_c, qd_c, a, j, t0)
        if not _clear(chain, task, path, t0, T_END, joint):
            continue
        ref = JointPathReference(chain, task, path, T_END)
        return Case(f"{family}-{speed}-{grid}-{seed}", family, speed, grid, chain, task, ref,
                    t0, 0.0, T_END, s)
