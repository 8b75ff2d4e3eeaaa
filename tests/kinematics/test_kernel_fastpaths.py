"""The loop kernels' fast paths give the numbers of the plain formulas, up to round-off.

The inlined sincos against libm, the z-axis packing of :attr:`Chain.packed` against the chain's
transforms multiplied out, the extrapolated inverse iteration's sigma against the SVD, and the
loop's unrolled LU factorisation against the plain one.
"""

import numpy as np
import pytest
from numba import njit

import trajik
from trajik import presets
from trajik._kernels.chain import sincos
from trajik._kernels.linalg import lu_factor, lu_factor_unrolled
from trajik.demos.puma import puma_line, solve
from trajik.kinematics import Task
from trajik.models.chain import Chain, Joint


@njit(cache=True)
def _sincos_many(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincos(x[i])


@njit(cache=True)
def _factor_both(A, k, LU1, piv1, LU2, piv2):
    # both factorisations of A's leading k x k block, k a constant (as in the loop's copies) when
    # the sizes below are literals
    LU1[:, :] = A
    LU2[:, :] = A
    if k == 3:
        return lu_factor(LU1, 3, piv1), lu_factor_unrolled(LU2, 3, piv2)
    if k == 6:
        return lu_factor(LU1, 6, piv1), lu_factor_unrolled(LU2, 6, piv2)
    return lu_factor(LU1, k, piv1), lu_factor_unrolled(LU2, k, piv2)


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5, 6, 7, 9])
def test_unrolled_lu_is_the_plain_lu(k):
    rng = np.random.default_rng(k)
    for trial in range(50):
        A = rng.normal(size=(k, k))
        if trial % 5 == 1:
            A[:, rng.integers(k)] *= 1e-16  # a pivot below the tolerance: singular, det 0
        if trial % 5 == 2 and k > 1:
            A[rng.integers(k)] = A[rng.integers(k)]  # a repeated row (singular or not)
        LU1, LU2 = np.empty((k, k)), np.empty((k, k))
        piv1, piv2 = np.zeros(k, dtype=np.int64), np.zeros(k, dtype=np.int64)
        d1, d2 = _factor_both(A, k, LU1, piv1, LU2, piv2)
        assert d1 == d2  # bitwise: the same operations in the same order
        if d1 != 0.0:
            np.testing.assert_array_equal(LU1, LU2)
            np.testing.assert_array_equal(piv1, piv2)


@pytest.mark.parametrize("scale", [1e-9, 1.0, 4.0, 1e4, 1e6])
def test_sincos_within_one_ulp_of_libm(scale):
    x = np.random.default_rng(7).uniform(-scale, scale, 200_000)
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_many(x, s, c)
    assert np.all(np.abs(s - np.sin(x)) <= np.spacing(np.abs(np.sin(x))))
    assert np.all(np.abs(c - np.cos(x)) <= np.spacing(np.abs(np.cos(x))))


def test_sincos_special_values():
    x = np.array([0.0, -0.0, 5e-324, np.pi / 2, np.inf, -np.inf, np.nan])
    s, c = np.empty_like(x), np.empty_like(x)
    with np.errstate(invalid="ignore"):  # sin(inf) under NUMBA_DISABLE_JIT
        _sincos_many(x, s, c)
    np.testing.assert_array_equal(np.signbit(s[:2]), [False, True])  # sin(-0) = -0
    np.testing.assert_array_equal(c[:3], 1.0)
    assert s[3] == 1.0 and abs(c[3]) < 1e-16
    assert np.all(np.isnan(s[4:])) and np.all(np.isnan(c[4:]))


def _rot(axis, angle):
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K
    return T


def _oblique_chain():
    rng = np.random.default_rng(3)
    axes = ([0.0, 0.0, 1.0], [0.0, 1.0, 1.0], [1.0, 0.0, 0.0], [0.3, -0.2, -0.9],
            [0.0, 0.0, -1.0])
    kinds = ("revolute", "revolute", "prismatic", "revolute", "revolute")
    joints = []
    for i, (a, kind) in enumerate(zip(axes, kinds, strict=True)):
        origin = _rot(rng.normal(size=3), rng.uniform(-2, 2))
        origin[:3, 3] = rng.normal(size=3) * 0.3
        joints.append(Joint(f"j{i}", kind, origin, np.array(a)))
    tool = _rot([1.0, 1.0, 0.0], 0.4)
    tool[:3, 3] = [0.05, 0.0, 0.1]
    return Chain(tuple(joints), base=_rot([0.0, 1.0, 0.0], 0.3), tool=tool)


def _frames_by_hand(chain, q):
    # the joint frames (before their motion) and the tool, the transforms multiplied out
    T = chain.base.copy()
    out = []
    for j, v in zip(chain.joints, q, strict=True):
        T = T @ j.origin
        out.append(T.copy())
        if j.kind == "revolute":
            T = T @ _rot(j.axis, v)
        else:
            M = np.eye(4)
            M[:3, 3] = v * j.axis
            T = T @ M
    out.append(T @ chain.tool)
    return np.array(out)


def test_z_axis_packing_keeps_frames_and_pose():
    chain = _oblique_chain()
    np.testing.assert_array_equal(chain.packed.axis, np.tile([0.0, 0.0, 1.0], (5, 1)))
    for q in np.random.default_rng(4).uniform(-2, 2, (20, chain.dof)):
        F = _frames_by_hand(chain, q)
        np.testing.assert_allclose(chain.frames(q), F, atol=1e-14)
        np.testing.assert_allclose(chain.fk(q), F[-1], atol=1e-14)


def test_z_axis_packing_leaves_dh_chains_alone():
    chain = presets.puma560()
    P = chain.packed
    assert chain._axis_turns is None
    np.testing.assert_array_equal(P.fixed[1:-1], np.array([j.origin for j in chain.joints[1:]]))


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_loop_sigma_matches_svd(integrator):
    run = puma_line(integrator)
    traj = solve(run)
    J = Task.position_only().jacobian(run.chain, traj.q)
    sv = np.linalg.svd(J, compute_uv=False)
    np.testing.assert_allclose(traj.sigma, sv[:, -1], rtol=1e-8)


def test_loop_sigma_matches_svd_pose_task():
    arm = presets.puma560()
    q0 = np.array([0.3, -0.6, 0.4, 0.5, 0.8, -0.4])
    T0 = arm.fk(q0)
    ref = trajik.references.HoldPose(trajik.references.PoseFromParts(
        trajik.references.PathReference(
            trajik.references.Line(T0[:3, 3], T0[:3, 3] + np.array([0.1, 0.15, -0.1])),
            trajik.references.Sinusoidal(), duration=1.0),
        trajik.references.Slerp(T0[:3, :3], T0[:3, :3] @ _rot([1.0, 2.0, -1.0], 0.6)[:3, :3],
                                trajik.references.Sinusoidal(), duration=1.0)), until=1.5)
    traj = trajik.track(arm, ref, trajik.schemes.Scheme("resolved-acceleration", Kp=100.0,
                                                         Kd=20.0),
                        q0=q0, dt=0.002, task=Task.pose())
    sv = np.linalg.svd(Task.pose().jacobian(arm, traj.q), compute_uv=False)
    np.testing.assert_allclose(traj.sigma, sv[:, -1], rtol=1e-8)
