"""The compiled references: programs, their holds, fallbacks, and the run's direct fill.

The independent truths here are the closed forms of the laws and paths, the generic numpy hold
(:func:`trajik.references.base.hold_outside`, which evaluates a reference and copies its end
value), and :meth:`Task.adapt` of a reference's own samples (the layout a run expects).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajik.exceptions import InvalidReference
from trajik.integration import sample_reference
from trajik.kinematics import Task
from trajik.references import (
    Arc,
    ConstantOrientation,
    ConstantVector,
    Ellipse,
    FormulaReference,
    HalfSine,
    Hold,
    HoldPose,
    Line,
    Linear,
    PathReference,
    PoseFromParts,
    Profile,
    Quintic,
    Sinusoidal,
    Slerp,
    Trapezoidal,
    waypoints,
)
from trajik.references.base import hold_outside
from trajik.references.paths import Path, PathPoints

from ._support import fd_check

PROFILES = [Sinusoidal(), HalfSine(), Quintic(), Linear(), Trapezoidal(0.2), Trapezoidal(0.5)]


def _rotation(axis, angle):
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


R_A = _rotation([1.0, 2.0, -1.0], 0.4)
R_B = R_A @ _rotation([0.3, -1.0, 0.5], 0.9)
PATHS = [
    Line([0.4, 0.1, 0.3], [0.5, 0.25, 0.2]),
    Arc([0.0, 0.0, 0.5], [0.3, 0.0, 0.5], [0.0, 0.0, 1.0], 2.0),
    Ellipse([0.1, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.2, 0.1], 0.3, 2.5),
]


def _pose(profile, until=2.0):
    inner = PoseFromParts(PathReference(PATHS[1], profile, duration=1.0, t_start=0.2),
                          Slerp(R_A, R_B, profile, duration=0.6, t_start=0.1))
    return HoldPose(inner, until=until)


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: repr(p))
def test_compiled_laws_match_their_closed_forms(profile):
    tau = np.linspace(0.0, 1.0, 401)
    g = profile.law(tau)
    if isinstance(profile, Sinusoidal):
        a = 2 * np.pi * tau
        want = (tau - np.sin(a) / (2 * np.pi), 1 - np.cos(a), 2 * np.pi * np.sin(a),
                (2 * np.pi) ** 2 * np.cos(a))
    elif isinstance(profile, HalfSine):
        a = np.pi * tau
        want = (0.5 * (1 - np.cos(a)), 0.5 * np.pi * np.sin(a), 0.5 * np.pi**2 * np.cos(a),
                -0.5 * np.pi**3 * np.sin(a))
    elif isinstance(profile, Quintic):
        want = (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4,
                60 * tau - 180 * tau**2 + 120 * tau**3, 60 - 360 * tau + 360 * tau**2)
    elif isinstance(profile, Linear):
        want = (tau, np.ones_like(tau), np.zeros_like(tau), np.zeros_like(tau))
    else:
        f = profile.accel_fraction
        v, acc = 1 / (1 - f), 1 / (f * (1 - f))
        s = np.where(tau < f, 0.5 * acc * tau**2,
                     np.where(tau > 1 - f, 1 - 0.5 * acc * (1 - tau) ** 2, 0.5 * acc * f**2
                              + v * (tau - f)))
        ds = np.where(tau < f, acc * tau, np.where(tau > 1 - f, acc * (1 - tau), v))
        dds = np.where(tau < f, acc, np.where(tau > 1 - f, -acc, 0.0))
        want = (s, ds, dds, np.zeros_like(tau))
    for got, exp in zip(g, want, strict=True):
        np.testing.assert_allclose(got, exp, rtol=1e-12, atol=1e-12)
    outside = profile.law([-0.5, 1.5])
    np.testing.assert_array_equal(outside.s, [0.0, 1.0])
    for d in outside[1:]:
        np.testing.assert_array_equal(d, 0.0)


@pytest.mark.parametrize("path", PATHS, ids=lambda p: type(p).__name__)
def test_compiled_paths_match_the_finite_differences_of_their_points(path):
    sigma = np.linspace(-0.2, 1.2, 57)
    h = 1e-6
    mid, hi, lo = path.evaluate(sigma), path.evaluate(sigma + h), path.evaluate(sigma - h)
    for low, high in ((0, 1), (1, 2), (2, 3)):
        np.testing.assert_allclose((hi[low] - lo[low]) / (2 * h), mid[high], atol=1e-7)
    np.testing.assert_allclose(path.start_point, mid.p[np.argmin(np.abs(sigma))], atol=0.05)


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: repr(p))
@pytest.mark.parametrize("path", PATHS, ids=lambda p: type(p).__name__)
def test_a_compiled_hold_equals_the_generic_hold(profile, path):
    ref = PathReference(path, profile, duration=0.7, t_start=0.2)
    held = Hold(ref, until=2.0)
    assert held._program is not None
    t = np.linspace(-0.5, 2.5, 301)
    generic = hold_outside(ref.sample, t, -math.inf, ref.t_end)
    for a, b in zip(held.sample(t), generic, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("profile", PROFILES[:3], ids=lambda p: repr(p))
def test_a_compiled_pose_hold_equals_the_generic_hold(profile):
    ref = _pose(profile)
    t = np.linspace(-0.5, 2.5, 301)
    generic = hold_outside(ref.reference.sample, t, -math.inf, ref.reference.t_end,
                           values=("p", "R"))
    for a, b in zip(ref.sample(t), generic, strict=True):
        np.testing.assert_array_equal(a, b)
    # the end rotation is R1 itself, not its round-off through Exp
    np.testing.assert_array_equal(ref.sample([2.5]).R[0], R_B)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("task", [Task.pose(), Task.position_only(), Task(position="zx"),
                                  Task(position="y", orientation="matrix")],
                         ids=lambda t: t.position + "/" + t.orientation)
def test_the_runs_direct_fill_equals_adapting_the_samples(task, integrator):
    ref = _pose(Sinusoidal())
    assert ref._program is not None
    t, _, _, filled, _ = sample_reference(ref, task, 0.01, None, None, integrator)
    t_ref = t if integrator == "euler" else t[0] + 0.005 * np.arange(2 * len(t) - 1)
    want = task.adapt(ref.sample(t_ref))
    # the rows stop at the first sample at rest (t > 1.2 s), which stands for the later ones
    first_at_rest = int(np.searchsorted(t_ref, ref.reference.t_end, side="right"))
    assert len(filled.x) == first_at_rest + 1 < len(t_ref)
    for a, b in zip(filled, want, strict=True):
        np.testing.assert_array_equal(_expanded(a, len(t_ref)), b)


def _expanded(rows, n):
    # a reference's rows on a grid of n samples: the last row stands for the later ones
    return rows[np.minimum(np.arange(n), len(rows) - 1)]


@pytest.mark.parametrize("task", [Task.position_only(), Task(position="xz")],
                         ids=lambda t: t.position)
@pytest.mark.parametrize("ref", [
    Hold(PathReference(PATHS[2], Quintic(), duration=0.5), until=1.0),
    ConstantVector([0.1, -0.2, 0.3], t_end=1.0),
], ids=["hold", "constant"])
def test_the_direct_fill_of_vector_references(ref, task):
    t, _, _, filled, _ = sample_reference(ref, task, 0.01, None, None, "euler")
    for a, b in zip(filled, task.adapt(ref.sample(t)), strict=True):
        np.testing.assert_array_equal(_expanded(a, len(t)), b)


def test_constant_parts_compile_and_sample_as_constants():
    ref = PoseFromParts(ConstantVector([0.1, 0.2, 0.3], t_end=1.0), ConstantOrientation(R_A))
    s = ref.sample(np.linspace(0.0, 1.0, 5))
    np.testing.assert_array_equal(s.p, np.tile([0.1, 0.2, 0.3], (5, 1)))
    np.testing.assert_array_equal(s.R, np.broadcast_to(R_A, (5, 3, 3)))
    for d in (s.v, s.a, s.j, s.w, s.wd):
        np.testing.assert_array_equal(d, 0.0)
    _, _, _, filled, _ = sample_reference(ref, Task.pose(), 0.25, None, None, "euler")
    # constant: one row stands for the whole grid
    np.testing.assert_array_equal(filled.x, np.concatenate([[0.1, 0.2, 0.3], R_A.ravel()])[None])


class _Cubic(Profile):
    """Smoothstep ``3 tau^2 - 2 tau^3``: a law of the user's own (no compiled code)."""

    name = "cubic"

    @property
    def peak_rate(self) -> float:
        return 1.5

    def _inside(self, tau):
        return 3 * tau**2 - 2 * tau**3, 6 * tau - 6 * tau**2, 6 - 12 * tau, np.full_like(tau, -12.0)


class _Helix(Path):
    """A helix: a path of the user's own."""

    @property
    def length(self) -> float:
        return float("nan")

    def _points(self, sigma):
        c, s = np.cos(3 * sigma), np.sin(3 * sigma)
        z = np.zeros_like(sigma)
        return PathPoints(np.stack([c, s, 0.2 * sigma], 1), np.stack([-3 * s, 3 * c, z + 0.2], 1),
                          np.stack([-9 * c, -9 * s, z], 1), np.stack([27 * s, -27 * c, z], 1))


def test_a_profile_of_ones_own_falls_back_and_keeps_exact_derivatives():
    ref = PathReference(PATHS[1], _Cubic(), duration=0.8, t_start=0.1)
    turn = Slerp(R_A, R_B, _Cubic(), duration=0.8, t_start=0.1)
    assert ref._program is None and turn._program is None
    t = np.linspace(0.15, 0.85, 29)
    fd_check(ref.sample, t)
    # the slerp's angular velocity is d/dt of its rotation: hat(w) = Rdot R^T
    h = 1e-6
    R, Rp, Rm = turn.sample(t).R, turn.sample(t + h).R, turn.sample(t - h).R
    W = np.einsum("nij,nkj->nik", (Rp - Rm) / (2 * h), R)
    np.testing.assert_allclose(np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], 1),
                               turn.sample(t).w, atol=1e-7)
    # the run takes the generic path and gets the same rows
    pose = HoldPose(PoseFromParts(ref, turn), until=1.0)
    tt, _, _, filled, _ = sample_reference(pose, Task.pose(), 0.01, None, None, "euler")
    for a, b in zip(filled, Task.pose().adapt(pose.sample(tt)), strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_path_of_ones_own_uses_the_chain_rule():
    ref = PathReference(_Helix(), Quintic(), duration=1.0)
    assert ref._program is None
    fd_check(ref.sample, np.linspace(0.05, 0.95, 31))
    s = ref.sample([0.5])
    np.testing.assert_allclose(s.xd[0], 15 / 8 * np.array([-3 * np.sin(1.5), 3 * np.cos(1.5),
                                                           0.2]), rtol=1e-12)


def test_references_that_do_not_compile_still_run():
    assert FormulaReference(["t", "0", "0"], t_end=1.0)._program is None
    moves = waypoints([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]], [0.5])
    assert moves._program is None
    _, _, _, filled, _ = sample_reference(moves, Task.position_only(), 0.01, None, None, "euler")
    np.testing.assert_allclose(filled.x[-1], [0.1, 0.0, 0.0], atol=1e-15)


def test_a_reference_that_overflows_is_refused_naming_the_sample():
    # finite inputs, but 1e300 m in 1e-8 s, sampled at 1e-9 s (the shortest step trajik
    # resolves): the speed (L/T)(1 - cos(2 pi k / 10)) = 1e308 (1 - cos(0.2 pi k)) passes the
    # largest double (1.8e308) first at sample k = 4 (1.81e308; k = 3 gives 1.31e308)
    ref = PathReference(Line([0.0, 0.0, 0.0], [1e300, 0.0, 0.0]), Sinusoidal(), duration=1e-8)
    with pytest.raises(InvalidReference, match=r"reference\.xd: is not finite at sample 4"):
        sample_reference(ref, Task.position_only(), 1e-9, None, None, "euler")


def test_a_line_whose_direction_overflows_is_refused():
    with pytest.raises(InvalidReference, match="Line.end.*overflows"):
        Line([-1e308, 0.0, 0.0], [1e308, 0.0, 0.0])


class _Uncompiled:
    """A reference with the same samples and no compiled program (the generic path)."""

    def __init__(self, ref):
        self._ref = ref
        self.t_start, self.t_end = ref.t_start, ref.t_end

    def sample(self, t):
        return self._ref.sample(t)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("case", ["pose", "position"])
def test_a_run_on_rows_that_stop_at_rest_equals_one_on_every_row(case, integrator):
    from trajik import presets, track
    from trajik.schemes import Scheme

    if case == "pose":
        arm, q0 = presets.puma560(), np.array([0.3, -0.6, 0.4, 0.5, 0.8, -0.4])
        T0 = arm.fk(q0)
        line = Line(T0[:3, 3], T0[:3, 3] + np.array([0.05, 0.08, -0.05]))
        ref = HoldPose(PoseFromParts(
            PathReference(line, Sinusoidal(), 0.3),
            Slerp(T0[:3, :3], T0[:3, :3] @ R_A, Quintic(), 0.2)), until=0.6)
    else:
        arm, q0 = presets.puma560_arm(), np.zeros(3)
        p0 = arm.fk(q0)[:3, 3]
        ref = Hold(PathReference(Line(p0, p0 + np.array([0.0, 0.1, -0.1])), Sinusoidal(), 0.3), 0.6)
    scheme = Scheme("resolved-acceleration", Kp=100.0, Kd=20.0)
    fast = track(arm, ref, scheme, q0=q0, dt=0.002, integrator=integrator)
    full = track(arm, _Uncompiled(ref), scheme, q0=q0, dt=0.002, integrator=integrator)
    assert fast.status == full.status == "ok"
    for name in ("q", "qd", "qdd", "x", "e", "edot", "sigma", "manipulability", "limit_slack"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(full, name), err_msg=name)
