"""Redundancy in the compiled loop: weighted inverse, null-space objectives, SNS, task priority.

Truth: a numpy twin of the weighted damped inverse and its projector, the task equation
``J qd = s r`` at every SNS solution, the limits themselves at every sample of random redundant
moves (Hypothesis), the exponential decay of damped self-motion, and the primary task's own
error under a conflicting secondary.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajik import Tolerances, presets, track
from trajik._kernels import sns
from trajik.exceptions import InvalidInput, InvalidScheme, OutsideLimits
from trajik.kinematics import Task
from trajik.objectives import CustomGradient, JointLimitAvoidance, Manipulability, Posture
from trajik.references import (
    ConstantOrientation,
    ConstantVector,
    Line,
    PathReference,
    PoseFromParts,
    Sinusoidal,
    Slerp,
)
from trajik.schemes import Scheme

PANDA_Q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
DIRECTION = np.array([-0.96, 0.0, -0.28]) / np.linalg.norm([-0.96, 0.0, -0.28])


def _scratch(m, dof):
    k = max(m, dof)
    return (np.empty((k, k)), np.empty((k, k)), np.empty(k, dtype=np.int64), np.empty(k),
            np.empty(m), np.zeros((sns.SCRATCH_ROWS, dof)))


def _resolve(J, r, u0, lo=None, hi=None, winv=None, lam2=0.0):
    m, dof = J.shape
    out = np.empty(dof)
    enforce = lo is not None
    lo = np.full(dof, -np.inf) if lo is None else lo
    hi = np.full(dof, np.inf) if hi is None else hi
    winv = np.ones(dof) if winv is None else winv
    G, LU, piv, y, Ju, S = _scratch(m, dof)
    ok, s, nsat = sns.resolve_into(np.ascontiguousarray(J), 0, m, dof, r, lam2, winv, u0,
                                   enforce, lo, hi, out, G, LU, piv, y, Ju, S)
    return ok, s, nsat, out


def _twin(J, r, u0, winv, lam2):
    # W^-1 J^T (J W^-1 J^T + lam^2 I)^-1 r + (I - J# J) u0, in numpy
    D = np.diag(winv)
    Jp = D @ J.T @ np.linalg.inv(J @ D @ J.T + lam2 * np.eye(J.shape[0]))
    return Jp @ r + (np.eye(J.shape[1]) - Jp @ J) @ u0


@pytest.mark.parametrize("lam2", [0.0, 1e-2])
def test_weighted_damped_inverse_and_projector_match_their_numpy_twin(rng, lam2):
    for _ in range(5):
        J = rng.normal(size=(3, 7))
        r, u0 = rng.normal(size=3), rng.normal(size=7)
        winv = rng.uniform(0.2, 3.0, 7)
        ok, s, nsat, out = _resolve(J, r, u0, winv=winv, lam2=lam2)
        assert ok and s == 1.0 and nsat == 0
        np.testing.assert_allclose(out, _twin(J, r, u0, winv, lam2), atol=1e-12)


def test_null_space_preference_leaves_the_task_untouched(rng):
    J = rng.normal(size=(3, 7))
    r = rng.normal(size=3)
    for _ in range(5):
        out = _resolve(J, r, 10.0 * rng.normal(size=7))[3]
        np.testing.assert_allclose(J @ out, r, atol=1e-11)


def test_sns_reduces_to_pinv_when_no_limit_is_near(rng):
    J = rng.normal(size=(3, 7))
    r, u0 = rng.normal(size=3), rng.normal(size=7)
    plain = _resolve(J, r, u0)[3]
    ok, s, nsat, out = _resolve(J, r, u0, lo=np.full(7, -1e3), hi=np.full(7, 1e3))
    assert ok and s == 1.0 and nsat == 0
    np.testing.assert_array_equal(out, plain)


def test_sns_saturates_and_keeps_the_task_when_feasible(rng):
    # a bound that the min-norm solution crosses: the joint sits on it, the task stays exact
    J = rng.normal(size=(3, 7))
    r = rng.normal(size=3)
    free = _resolve(J, r, np.zeros(7))[3]
    j = int(np.argmax(np.abs(free)))
    hi = np.full(7, np.inf)
    lo = np.full(7, -np.inf)
    bound = 0.5 * abs(free[j])
    hi[j], lo[j] = bound, -bound
    ok, s, nsat, out = _resolve(J, r, np.zeros(7), lo=lo, hi=hi)
    assert ok and s == 1.0 and nsat >= 1
    assert abs(out[j]) == pytest.approx(bound)
    np.testing.assert_allclose(J @ out, r, atol=1e-11)
    assert np.all(out <= hi + 1e-12) and np.all(out >= lo - 1e-12)


def test_sns_scales_the_task_only_when_infeasible(rng):
    # every joint within +-b: a task velocity too large for them is scaled, in direction kept
    J = rng.normal(size=(3, 7))
    r = rng.normal(size=3)
    b = 0.2 * np.abs(_resolve(J, r, np.zeros(7))[3]).max()
    ok, s, _, out = _resolve(J, r, np.zeros(7), lo=np.full(7, -b), hi=np.full(7, b))
    assert ok and 0.0 < s < 1.0
    assert np.all(np.abs(out) <= b * (1 + 1e-12))
    np.testing.assert_allclose(J @ out, s * r, atol=1e-11)


def _panda_line(length=0.576, duration=2.0, direction=DIRECTION, q0=PANDA_Q0):
    arm = presets.panda()
    p0 = arm.fk(q0)[:3, 3]
    return arm, PathReference(Line(p0, p0 + length * direction), Sinusoidal(), duration=duration)


def test_objectives_leave_the_task_untouched_along_a_panda_move():
    arm, ref = _panda_line(length=0.2)
    mid = 0.5 * (arm.limits.lower + arm.limits.upper)
    for objectives in ([JointLimitAvoidance(20.0)], [Manipulability(5.0)], [Posture(mid, 1.0)],
                       [JointLimitAvoidance(5.0), Manipulability(1.0)]):
        traj = track(arm, ref, Scheme("inverse", inverse="pinv", objectives=objectives),
                     q0=PANDA_Q0, dt=0.002, task=Task.position_only())
        assert traj.error_norm.max() < 1e-4, objectives


def test_limits_hold_on_the_issue_panda_line_and_the_events_say_what_was_lost():
    arm, ref = _panda_line()
    plain = track(arm, ref, Scheme("inverse", inverse="pinv"), q0=PANDA_Q0, dt=0.002,
                  task=Task.position_only())
    assert plain.limit_slack.min() < -0.1  # the issue: panda_joint4 folds past its bound
    traj = track(arm, ref, Scheme("inverse", inverse="pinv", enforce_limits=True),
                 q0=PANDA_Q0, dt=0.002, task=Task.position_only())
    assert traj.limit_slack.min() >= 0.0
    assert not traj.events_of("limit")
    assert traj.task_scale is not None and traj.task_scale.shape == traj.t.shape
    scaled = traj.events_of("task-scaled")
    if traj.task_scale.min() < 1.0:
        assert scaled and "panda_joint4" in scaled[0].message
        assert scaled[0].value == pytest.approx(traj.task_scale.min())


def _assert_inside(traj, arm, dt):
    lim = arm.limits
    vmax, amax = lim.rate_bounds()
    assert traj.limit_slack.min() >= 0.0
    assert np.all(np.abs(traj.qd) <= vmax * (1 + 1e-9))
    acc = np.diff(traj.qd, axis=0) / dt
    assert np.all(np.abs(acc) <= amax * (1 + 1e-6) + 1e-6)


@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(seed=st.integers(0, 2**16), second=st.booleans())
def test_limits_hold_at_every_sample_of_random_redundant_moves(seed, second):
    rng = np.random.default_rng(seed)
    arm = presets.panda()
    lim = arm.limits
    q0 = rng.uniform(lim.lower + 0.3, lim.upper - 0.3)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    arm, ref = _panda_line(rng.uniform(0.1, 0.5), 0.6, direction, q0)
    law = "resolved-acceleration" if second else "inverse"
    objectives = [JointLimitAvoidance(float(rng.uniform(0.0, 20.0)))]
    traj = track(arm, ref, Scheme(law, inverse="pinv", objectives=objectives,
                                  enforce_limits=True), q0=q0, dt=0.002,
                 task=Task.position_only())
    assert traj.status != "diverged"
    _assert_inside(traj, arm, 0.002)


def test_second_order_self_motion_decays_with_its_damping():
    # at rest on the reference, start with a pure null-space velocity: qdd = -N Kn qd makes
    # |qd| decay like exp(-Kn t) (N changes slowly with q); without damping it persists
    arm = presets.panda()
    task = Task.position_only()
    J = task.jacobian(arm, PANDA_Q0)
    null = np.linalg.svd(J)[2][-1]
    qd0 = 0.5 * null
    ref = ConstantVector(arm.fk(PANDA_Q0)[:3, 3], t_end=1.0)
    speeds = {}
    for Kn in (0.0, 5.0):
        traj = track(arm, ref, Scheme("resolved-acceleration", inverse="pinv", null_damping=Kn),
                     q0=PANDA_Q0, qd0=qd0, dt=0.001, task=task)
        speeds[Kn] = np.linalg.norm(traj.qd, axis=1)
        assert traj.error_norm.max() < 1e-3
    assert speeds[0.0][-1] > 0.8 * speeds[0.0][0]
    np.testing.assert_allclose(speeds[5.0][-1], speeds[5.0][0] * np.exp(-5.0), rtol=0.1)


def test_primary_task_stays_exact_under_a_conflicting_secondary():
    # the 3-joint PUMA arm: position primary, orientation secondary (no joint left for it)
    arm = presets.puma560_arm()
    q0 = np.array([0.2, -0.4, 0.6])
    T0 = arm.fk(q0)
    line = Line(T0[:3, 3], T0[:3, 3] + np.array([0.1, 0.1, -0.1]))
    ref = PoseFromParts(PathReference(line, Sinusoidal(), duration=1.0),
                        Slerp(T0[:3, :3], np.eye(3), Sinusoidal(), duration=1.0))
    traj = track(arm, ref, Scheme("inverse", inverse="pinv", primary_rows=3), q0=q0,
                 dt=0.002, task=Task.pose())
    assert np.linalg.norm(traj.e[:, :3], axis=1).max() < 1e-4
    assert np.linalg.norm(traj.e[:, 3:], axis=1).max() > 0.1  # the secondary gives way


def test_secondary_is_followed_where_the_primary_leaves_room():
    arm, _ = _panda_line()
    T0 = arm.fk(PANDA_Q0)
    line = Line(T0[:3, 3], T0[:3, 3] + 0.2 * DIRECTION)
    ref = PoseFromParts(PathReference(line, Sinusoidal(), duration=2.0),
                        ConstantOrientation(T0[:3, :3], t_end=2.0))
    prio = track(arm, ref, Scheme("inverse", inverse="pinv", primary_rows=3), q0=PANDA_Q0,
                 dt=0.002, task=Task.pose())
    alone = track(arm, PathReference(line, Sinusoidal(), duration=2.0),
                  Scheme("inverse", inverse="pinv"), q0=PANDA_Q0, dt=0.002,
                  task=Task.position_only())
    assert np.linalg.norm(prio.e[:, :3], axis=1).max() < 1e-4
    R_alone = arm.fk(alone.q[-1])[:3, :3]
    drift_alone = np.linalg.norm(R_alone - T0[:3, :3])
    assert np.linalg.norm(prio.e[:, 3:], axis=1).max() < 0.1 * drift_alone


def test_bad_redundancy_settings_are_named():
    arm, ref = _panda_line(length=0.1)
    with pytest.raises(InvalidScheme, match="scheme.inverse.*inverse='pinv'"):
        track(arm, ref, Scheme("inverse"), q0=PANDA_Q0, dt=0.002, task=Task.position_only())
    with pytest.raises(InvalidScheme, match="objectives.*no null space"):
        Scheme("inverse", objectives=[JointLimitAvoidance(1.0)]).redundancy(
            presets.puma560_arm(), Task.position_only())
    with pytest.raises(InvalidScheme, match="gain"):
        Scheme("inverse", inverse="pinv", objectives=[JointLimitAvoidance(-1.0)])
    with pytest.raises(InvalidScheme, match="CustomGradient"):
        Scheme("inverse", inverse="pinv", objectives=[CustomGradient(lambda q: -q)])
    with pytest.raises(InvalidScheme, match="transpose"):
        Scheme("transpose", objectives=[JointLimitAvoidance(1.0)])
    with pytest.raises(InvalidScheme, match="null_damping"):
        Scheme("eq11", inverse="pinv", null_damping=-1.0)
    with pytest.raises(InvalidScheme, match="integrator"):
        track(arm, ref, Scheme("inverse", inverse="pinv", enforce_limits=True), q0=PANDA_Q0,
              dt=0.002, task=Task.position_only(), integrator="rk4")


def test_a_start_outside_the_limits_or_unable_to_brake_is_named():
    arm, ref = _panda_line(length=0.1)
    q_out = PANDA_Q0.copy()
    q_out[3] = 0.1  # panda_joint4's upper bound is -0.0698
    with pytest.raises(OutsideLimits, match="panda_joint4.*solve_ik"):
        track(arm, ref, Scheme("inverse", inverse="pinv", enforce_limits=True), q0=q_out,
              dt=0.002, task=Task.position_only())
    near = PANDA_Q0.copy()
    near[5] = arm.limits.upper[5] - 1e-3
    with pytest.raises(InvalidInput, match="qd0.*panda_joint6 cannot stop"):
        track(arm, ref, Scheme("eq11", inverse="pinv", enforce_limits=True), q0=near,
              qd0=np.eye(7)[5] * 2.0, dt=0.002, task=Task.position_only(),
              tolerances=_loose())


def _loose():
    return Tolerances(start=1.0, allow_start_error=True)
