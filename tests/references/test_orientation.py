import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.spatial.transform import Slerp as ScipySlerp

from trajik.exceptions import InvalidReference
from trajik.references import (
    ConstantOrientation,
    ConstantVector,
    FormulaReference,
    HoldPose,
    Line,
    PathReference,
    PoseFromParts,
    Quintic,
    Sinusoidal,
    Slerp,
    Trapezoidal,
)
from trajik.references.so3 import exp_so3, hat, log_so3, vee

from ._support import interior_times


def _random_rotations(n, seed):
    return Rotation.random(n, random_state=seed).as_matrix()


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-7, 1e-3, 0.3, 1.5, 3.0, np.pi - 1e-9, np.pi])
def test_exp_against_scipy_and_log_round_trip(angle):
    rng = np.random.default_rng(11)
    axes = rng.normal(size=(50, 3))
    phi = angle * axes / np.linalg.norm(axes, axis=1, keepdims=True)
    R = exp_so3(phi)
    np.testing.assert_allclose(R, Rotation.from_rotvec(phi).as_matrix(), atol=2e-15)
    back = log_so3(R)
    np.testing.assert_allclose(exp_so3(back), R, atol=2e-15)
    if angle < np.pi - 1e-6:
        np.testing.assert_allclose(back, phi, atol=1e-14)
    else:  # a half-turn has two logs, ±phi
        assert np.all(np.linalg.norm(back, axis=1) <= np.pi + 1e-12)


def test_log_of_random_rotations_against_scipy():
    R = _random_rotations(200, 5)
    np.testing.assert_allclose(log_so3(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-13)


def test_hat_vee():
    w, v = np.array([0.1, -2.0, 0.5]), np.array([3.0, 1.0, -1.0])
    np.testing.assert_allclose(hat(w) @ v, np.cross(w, v))
    np.testing.assert_allclose(vee(hat(w)), w)


@pytest.fixture(params=[0, 1, 2], ids=lambda s: f"seed{s}")
def slerp(request):
    R0, R1 = _random_rotations(2, request.param)
    profile = [Quintic(), Sinusoidal(), Trapezoidal(0.3)][request.param]
    return Slerp(R0, R1, profile, duration=1.3, t_start=0.4)


def test_slerp_ends(slerp):
    s = slerp.sample([0.0, slerp.t_start, slerp.t_end, slerp.t_end + 5.0])
    np.testing.assert_array_equal(s.R[0], slerp.R0)
    np.testing.assert_allclose(s.R[1], slerp.R0, atol=1e-15)
    np.testing.assert_array_equal(s.R[2], slerp.R1)
    np.testing.assert_array_equal(s.R[3], slerp.R1)
    np.testing.assert_array_equal(s.w[[0, 3]], 0.0)
    np.testing.assert_array_equal(s.wd[[0, 3]], 0.0)


def test_slerp_against_scipy(slerp):
    t = np.linspace(slerp.t_start, slerp.t_end, 37)
    s_of_t = slerp.profile.timing(t, slerp.duration, slerp.t_start).s
    oracle = ScipySlerp([0.0, 1.0], Rotation.from_matrix(np.stack([slerp.R0, slerp.R1])))
    np.testing.assert_allclose(slerp.sample(t).R, oracle(s_of_t).as_matrix(), atol=1e-13)


def test_slerp_rotations_are_orthonormal(slerp):
    R = slerp.sample(np.linspace(0.0, 2.0, 101)).R
    np.testing.assert_allclose(
        np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-14
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)


def test_slerp_rates_against_finite_differences(slerp):
    t = interior_times(slerp.t_start, slerp.t_end, slerp.profile.breakpoints, seed=4)
    h = 1e-6
    mid, plus, minus = slerp.sample(t), slerp.sample(t + h), slerp.sample(t - h)
    Rdot = (plus.R - minus.R) / (2 * h)
    w_fd = vee(Rdot @ np.swapaxes(mid.R, 1, 2))  # hat(w) = Rdot R^T, world frame
    np.testing.assert_allclose(mid.w, w_fd, atol=1e-6 * max(1.0, np.abs(mid.w).max()))
    wd_fd = (plus.w - minus.w) / (2 * h)
    np.testing.assert_allclose(mid.wd, wd_fd, atol=1e-6 * max(1.0, np.abs(mid.wd).max()))


def test_slerp_half_turn_and_identity():
    R1 = np.diag([1.0, -1.0, -1.0])
    half = Slerp(np.eye(3), R1, Quintic(), 1.0)
    assert np.linalg.norm(half.phi) == pytest.approx(np.pi)
    np.testing.assert_array_equal(half.sample([1.0]).R[0], R1)
    still = Slerp(R1, R1, Quintic(), 1.0).sample([0.3, 0.7])
    np.testing.assert_allclose(still.R, np.broadcast_to(R1, (2, 3, 3)), atol=1e-15)
    np.testing.assert_array_equal(still.w, 0.0)


def test_constant_orientation():
    R = _random_rotations(1, 9)[0]
    s = ConstantOrientation(R).sample([0.0, 1.0, 2.0])
    np.testing.assert_array_equal(s.R, np.broadcast_to(R, (3, 3, 3)))
    np.testing.assert_array_equal(s.w, 0.0)


def test_pose_from_parts():
    line = PathReference(Line([0, 0, 0], [0.3, 0, 0]), Sinusoidal(), 0.5, t_start=1.0)
    R0, R1 = _random_rotations(2, 3)
    pose = PoseFromParts(line, Slerp(R0, R1, Quintic(), 2.0, t_start=0.5))
    assert (pose.t_start, pose.t_end, pose.duration) == (0.5, 2.5, 2.0)
    t = np.array([0.0, 1.2, 3.0])
    s = pose.sample(t)
    ref_p, ref_R = line.sample(t), pose.orientation.sample(t)
    np.testing.assert_array_equal(s.p, ref_p.x)
    np.testing.assert_array_equal(s.j, ref_p.xddd)
    np.testing.assert_array_equal(s.wd, ref_R.wd)
    # A constant part (zero duration) does not stretch the span.
    fixed = PoseFromParts(line, ConstantOrientation(R0))
    assert (fixed.t_start, fixed.t_end) == (1.0, 1.5)
    assert PoseFromParts(ConstantVector([1, 2, 3]), ConstantOrientation(R0)).duration == 0.0


def test_hold_pose():
    line = PathReference(Line([0, 0, 0], [0.3, 0, 0]), Sinusoidal(), 0.5)
    wobble = FormulaReference(["0.1*t", "0", "0"], t_end=0.5)  # would keep moving without a hold
    R0, R1 = _random_rotations(2, 8)
    for position in (line, wobble):
        held = HoldPose(PoseFromParts(position, Slerp(R0, R1, Quintic(), 0.5)), until=2.0)
        assert held.t_end == 2.0
        s = held.sample([0.25, 1.0, 3.0])
        end = held.reference.sample([0.5])
        np.testing.assert_array_equal(s.p[1:], np.broadcast_to(end.p, (2, 3)))
        np.testing.assert_array_equal(s.R[1:], np.broadcast_to(end.R, (2, 3, 3)))
        for arr in (s.v, s.a, s.j, s.w, s.wd):
            np.testing.assert_array_equal(arr[1:], 0.0)
        assert np.any(s.v[0] != 0.0)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: Slerp(2 * np.eye(3), np.eye(3), Quintic(), 1.0), "Slerp.R0"),
        (lambda: Slerp(np.eye(3), np.diag([1.0, 1.0, -1.0]), Quintic(), 1.0), "Slerp.R1"),
        (lambda: Slerp(np.eye(3), np.eye(3) + 1e-6, Quintic(), 1.0), "Slerp.R1"),
        (lambda: Slerp(np.eye(2), np.eye(3), Quintic(), 1.0), "Slerp.R0"),
        (lambda: Slerp(np.full((3, 3), np.nan), np.eye(3), Quintic(), 1.0), "Slerp.R0"),
        (lambda: Slerp(np.eye(3), np.eye(3), "quintic", 1.0), "Slerp.profile"),
        (lambda: Slerp(np.eye(3), np.eye(3), Quintic(), -1.0), "Slerp.duration"),
        (lambda: ConstantOrientation(-np.eye(3)), "ConstantOrientation.R"),
        (
            lambda: ConstantOrientation(np.eye(3), t_start=1.0, t_end=0.0),
            "ConstantOrientation.t_end",
        ),
        (
            lambda: PoseFromParts(ConstantVector([1, 2]), ConstantOrientation(np.eye(3))),
            "position.dim",
        ),
        (lambda: PoseFromParts(ConstantVector([1, 2, 3]), np.eye(3)), "orientation"),
        (lambda: HoldPose(ConstantVector([1, 2, 3]), 1.0), "reference"),
        (lambda: Slerp(np.eye(3), np.eye(3), Quintic(), 1.0).sample([[0.0]]), "t"),
    ],
)
def test_bad_input(call, field):
    with pytest.raises(InvalidReference) as info:
        call()
    assert str(info.value).startswith(field)
