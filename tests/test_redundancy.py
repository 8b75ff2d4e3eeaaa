"""Redundancy in the compiled loop: weighted inverse, null-space objectives, SNS, task priority.

Truth: a numpy twin of the weighted damped inverse and its projector, the task equation
``J qd = s r`` at every SNS solution, the limits themselves at every sample of random redundant
moves (Hypothesis), the exponential decay of damped self-motion, and the primary task's own
error under a conflicting secondary.
"""

import dataclasses

import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajik import Tolerances, Tracker, presets, track
from trajik._kernels import sns
from trajik.exceptions import InvalidInput, InvalidScheme, OutsideLimits
from trajik.integration import sample_reference
from trajik.kinematics import Task
from trajik.models import JointLimits, LinearLimit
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
    # SNS alone (objectives=[]) is local: it stops joint 4 at its bound and loses the task
    traj = track(arm, ref, Scheme("inverse", inverse="pinv", enforce_limits=True,
                                  objectives=[]),
                 q0=PANDA_Q0, dt=0.002, task=Task.position_only())
    assert traj.limit_slack.min() >= 0.0
    assert not traj.events_of("limit")
    assert traj.task_scale is not None and traj.task_scale.shape == traj.t.shape
    assert traj.task_scale.min() < 1.0
    scaled = traj.events_of("task-scaled")
    assert scaled and "panda_joint4" in scaled[0].message
    assert scaled[0].value == pytest.approx(traj.task_scale.min())
    assert traj.info["scheme"]["added_objectives"] == []


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_enforce_limits_alone_tracks_the_issue_panda_line_inside_the_limits(integrator):
    # the issue's targets: no sample outside, task error <= 1e-4 m at 2 ms (the scheme adds
    # its limit avoidance, and says so)
    arm, ref = _panda_line()
    traj = track(arm, ref, Scheme("inverse", K=100.0, inverse="pinv", enforce_limits=True),
                 q0=PANDA_Q0, dt=0.002, task=Task.position_only(), integrator=integrator)
    _assert_inside(traj, arm, 0.002, rk4=integrator == "rk4")
    assert traj.error_norm.max() <= 1e-4
    assert traj.task_scale.min() == 1.0 and not traj.events_of("task-scaled")
    (added,) = traj.info["scheme"]["added_objectives"]
    assert added.startswith("JointLimitAvoidance(gain=")


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_enforce_limits_alone_keeps_the_panda_line_whole_with_a_second_order_law(integrator):
    # law (11) lags more than (6) (its own error 1.8e-4 m here without limits): the task is
    # kept whole (scale 1) inside the limits, and the error stays that of the law
    arm, ref = _panda_line()
    traj = track(arm, ref, Scheme("eq11", inverse="pinv", enforce_limits=True), q0=PANDA_Q0,
                 dt=0.002, task=Task.position_only(), integrator=integrator)
    if integrator == "rk4":
        _assert_inside_rk4_held(traj, arm, 0.002)
    else:
        _assert_inside(traj, arm, 0.002)
    assert traj.task_scale.min() == 1.0
    assert traj.error_norm.max() < 5e-4


def test_enforce_limits_is_plain_pinv_along_a_move_in_the_middle_of_the_ranges():
    # the added limit avoidance acts only near the bounds, and SNS only at them
    arm = presets.panda()
    lim = arm.limits
    q0 = 0.5 * (lim.lower + lim.upper) + 0.05
    _, ref = _panda_line(0.05, 1.0, DIRECTION, q0)
    limited = track(arm, ref, Scheme("inverse", inverse="pinv", enforce_limits=True), q0=q0,
                    dt=0.002, task=Task.position_only())
    plain = track(arm, ref, Scheme("inverse", inverse="pinv"), q0=q0, dt=0.002,
                  task=Task.position_only())
    span = lim.upper - lim.lower
    assert np.all(np.abs(plain.q - 0.5 * (lim.lower + lim.upper)) < 0.2 * span)
    assert limited.info["scheme"]["added_objectives"]
    np.testing.assert_allclose(limited.q, plain.q, atol=1e-12)
    assert limited.task_scale.min() == 1.0 and not limited.events


def test_the_added_limit_avoidance_follows_its_rule_and_yields_to_given_objectives():
    arm, task = presets.panda(), Task.position_only()
    lim = arm.limits
    g = Scheme("inverse", K=100.0, inverse="pinv", enforce_limits=True
               ).default_limit_avoidance(arm, task)
    assert g is not None
    assert g.gain == pytest.approx(7 * np.min(lim.upper - lim.lower) ** 2 * 100.0 * 0.4)
    assert g.zone == 0.2
    g2 = Scheme("eq11", Kd=20.0, inverse="pinv", enforce_limits=True
                ).default_limit_avoidance(arm, task)
    assert g2 is not None
    assert g2.gain == pytest.approx(7 * np.min(lim.upper - lim.lower) ** 2 * 20.0 ** 2)
    for s in (Scheme("inverse", inverse="pinv", enforce_limits=True, objectives=[]),
              Scheme("inverse", inverse="pinv", enforce_limits=True,
                     objectives=[Manipulability(1.0)]),
              Scheme("inverse", inverse="pinv"),
              Scheme("inverse", inverse="pinv", enforce_limits=True, null_gain=1.0)):
        assert s.default_limit_avoidance(arm, task) is None
    # no null space: nothing added (and no error: the user gave no objective)
    assert Scheme("inverse", enforce_limits=True).default_limit_avoidance(
        presets.puma560_arm(), task) is None


@numba.njit
def _liegeois(q, out):
    # JointLimitAvoidance's gradient written by a user, the Panda's bounds as constants
    lo = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
    hi = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    for i in range(q.shape[0]):
        span = hi[i] - lo[i]
        out[i] = -(q[i] - 0.5 * (lo[i] + hi[i])) / (7.0 * span * span)


def test_a_compiled_custom_gradient_runs_in_the_loop_like_the_objective_it_reproduces():
    arm, ref = _panda_line()
    lo, hi = arm.limits.lower, arm.limits.upper

    def criterion(q):
        return -np.sum(((q - (lo + hi) / 2) / (hi - lo)) ** 2) / 14.0

    custom = CustomGradient(_liegeois, 500.0)
    q = PANDA_Q0 + 0.1
    fd = np.array([(criterion(q + 1e-6 * e) - criterion(q - 1e-6 * e)) / 2e-6
                   for e in np.eye(7)])
    np.testing.assert_allclose(custom.gradient(arm, q), fd, atol=1e-9)
    runs = {}
    for label, obj in (("custom", custom), ("built-in", JointLimitAvoidance(500.0))):
        runs[label] = track(arm, ref, Scheme("inverse", inverse="pinv", enforce_limits=True,
                                             objectives=[obj]),
                            q0=PANDA_Q0, dt=0.002, task=Task.position_only())
    np.testing.assert_allclose(runs["custom"].q, runs["built-in"].q, atol=1e-9)
    assert runs["custom"].error_norm.max() < 1e-4
    # and without limits: the task untouched, the null space spent on the user's objective
    free = track(arm, ref, Scheme("inverse", inverse="pinv", objectives=[custom]),
                 q0=PANDA_Q0, dt=0.002, task=Task.position_only())
    plain = track(arm, ref, Scheme("inverse", inverse="pinv"), q0=PANDA_Q0, dt=0.002,
                  task=Task.position_only())
    assert free.error_norm.max() < 1e-4
    assert free.limit_slack.min() > plain.limit_slack.min() + 0.1


def _assert_inside(traj, arm, dt, rk4=False):
    lim = arm.limits
    vmax, amax = lim.rate_bounds()
    assert traj.limit_slack.min() >= 0.0
    assert np.all(np.abs(traj.qd) <= vmax * (1 + 1e-9))
    # RK4: the stages' mean moves q, (q[n+1] - q[n]) / dt, and carries the limits
    qd = np.diff(traj.q, axis=0) / dt if rk4 else traj.qd
    assert np.all(np.abs(qd) <= vmax * (1 + 1e-6))
    acc = np.diff(qd, axis=0) / dt
    assert np.all(np.abs(acc) <= amax * (1 + 1e-6) + 1e-6)


def _assert_inside_rk4_held(traj, arm, dt):
    # a second-order law under RK4 holds qdd over each step: the sampled accelerations
    lim = arm.limits
    vmax, amax = lim.rate_bounds()
    assert traj.limit_slack.min() >= 0.0
    assert np.all(np.abs(traj.qd) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(traj.qdd) <= amax * (1 + 1e-9))
    # q moved as the held acceleration says, exactly
    pred = traj.q[:-1] + dt * traj.qd[:-1] + 0.5 * dt * dt * traj.qdd[:-1]
    np.testing.assert_allclose(traj.q[1:], pred, atol=1e-12)


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(seed=st.integers(0, 2**16), second=st.booleans(), rk4=st.booleans(),
       default=st.booleans())
def test_limits_hold_at_every_sample_of_random_redundant_moves(seed, second, rk4, default):
    rng = np.random.default_rng(seed)
    arm = presets.panda()
    lim = arm.limits
    q0 = rng.uniform(lim.lower + 0.3, lim.upper - 0.3)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    arm, ref = _panda_line(rng.uniform(0.1, 0.5), 0.6, direction, q0)
    law = "resolved-acceleration" if second else "inverse"
    # (None: the limit avoidance enforce_limits adds)
    objectives = None if default else [JointLimitAvoidance(float(rng.uniform(0.0, 20.0)))]
    traj = track(arm, ref, Scheme(law, inverse="pinv", objectives=objectives,
                                  enforce_limits=True), q0=q0, dt=0.002,
                 task=Task.position_only(), integrator="rk4" if rk4 else "euler")
    assert traj.status != "diverged"
    if rk4 and second:
        _assert_inside_rk4_held(traj, arm, 0.002)
    else:
        _assert_inside(traj, arm, 0.002, rk4=rk4)


def _coupled_panda():
    arm = presets.panda()
    lim = arm.limits
    c = np.zeros(7)
    c[1], c[3] = 1.0, 1.0  # shoulder + elbow
    coupled = JointLimits(lim.lower, lim.upper, lim.names,
                          (LinearLimit("shoulder+elbow", c, -4.0, 0.0),),
                          velocity=lim.velocity, acceleration=lim.acceleration)
    return dataclasses.replace(arm, limits=coupled)


def test_enforce_limits_refuses_coupled_linear_limits_and_says_what_it_keeps():
    arm = _coupled_panda()
    _, ref = _panda_line(length=0.1)
    with pytest.raises(InvalidScheme, match=r"scheme\.enforce_limits: SNS keeps per-joint "
                       r"bounds.*shoulder\+elbow"):
        track(arm, ref, Scheme("inverse", inverse="pinv", enforce_limits=True), q0=PANDA_Q0,
              dt=0.002, task=Task.position_only())
    # without enforcement the coupled row is reported, as before
    traj = track(arm, ref, Scheme("inverse", inverse="pinv"), q0=PANDA_Q0, dt=0.002,
                 task=Task.position_only())
    assert traj.limit_slack.shape[1] == 8


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(seed=st.integers(0, 2**16))
def test_random_coupled_rows_are_refused_by_sns_and_their_slack_reported(seed):
    # SNS keeps per-joint bounds only: any coupled row is refused by name; without
    # enforcement its slack is min(c.q - lower, upper - c.q) at every sample
    rng = np.random.default_rng(seed)
    arm = presets.panda()
    lim = arm.limits
    c = rng.normal(size=7)
    v0 = float(c @ PANDA_Q0)
    row = LinearLimit("coupled", c, v0 - rng.uniform(0.05, 1.0), v0 + rng.uniform(0.05, 1.0))
    coupled = dataclasses.replace(arm, limits=JointLimits(
        lim.lower, lim.upper, lim.names, (row,), velocity=lim.velocity,
        acceleration=lim.acceleration))
    _, ref = _panda_line(0.1, 0.5)
    with pytest.raises(InvalidScheme, match=r"scheme\.enforce_limits.*\(coupled\)"):
        track(coupled, ref, Scheme("inverse", inverse="pinv", enforce_limits=True,
                                   objectives=[]), q0=PANDA_Q0, dt=0.002,
              task=Task.position_only())
    traj = track(coupled, ref, Scheme("inverse", inverse="pinv"), q0=PANDA_Q0, dt=0.002,
                 task=Task.position_only())
    v = traj.q @ c
    np.testing.assert_allclose(traj.limit_slack[:, 7], np.minimum(v - row.lower, row.upper - v),
                               atol=1e-12)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("law", ["inverse", "resolved-acceleration"])
def test_the_online_tracker_enforces_limits_bitwise_as_track(integrator, law):
    arm, ref = _panda_line()
    scheme = Scheme(law, inverse="pinv", enforce_limits=True)
    offline = track(arm, ref, scheme, q0=PANDA_Q0, dt=0.002, task=Task.position_only(),
                    integrator=integrator)
    sampled = sample_reference(ref, Task.position_only(), 0.002, None, None, integrator)
    tracker = Tracker(arm, scheme, q0=PANDA_Q0, dt=0.002, task=Task.position_only(),
                      integrator=integrator)
    step = 2 if integrator == "rk4" else 1
    last = sampled.ref.x.shape[0] - 1
    q = []
    for k in range(len(offline.t)):
        idx = [min(step * k + i, last) for i in range(3 if step == 2 else 1)]
        rows = [a[idx] if step == 2 else a[idx[0]]
                for a in (sampled.ref.x, sampled.ref.xd, sampled.ref.xdd)]
        q.append(tracker.step(*rows)[0])
    np.testing.assert_array_equal(np.array(q), offline.q)
    online = tracker.trajectory()
    np.testing.assert_array_equal(online.qd, offline.qd)
    np.testing.assert_array_equal(online.task_scale, offline.task_scale)
    assert online.limit_slack.min() >= 0.0
    with pytest.raises(OutsideLimits, match="panda_joint4.*solve_ik"):
        Tracker(arm, scheme, q0=np.r_[PANDA_Q0[:3], 0.1, PANDA_Q0[4:]], dt=0.002,
                task=Task.position_only())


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
    with pytest.raises(InvalidScheme, match="scheme.inverse: 'exact' needs a square task "
                       "Jacobian.*generalised inverse.*'pinv', 'dls' or 'dls-adaptive'"):
        track(arm, ref, Scheme("inverse"), q0=PANDA_Q0, dt=0.002, task=Task.position_only())
    with pytest.raises(InvalidScheme, match="objectives.*no null space"):
        Scheme("inverse", objectives=[JointLimitAvoidance(1.0)]).redundancy(
            presets.puma560_arm(), Task.position_only())
    with pytest.raises(InvalidScheme, match="gain"):
        Scheme("inverse", inverse="pinv", objectives=[JointLimitAvoidance(-1.0)])
    with pytest.raises(InvalidScheme, match="CustomGradient.fn: is a plain Python callable"):
        Scheme("inverse", inverse="pinv", objectives=[CustomGradient(lambda q, out: None)])
    with pytest.raises(InvalidScheme, match="transpose"):
        Scheme("transpose", objectives=[JointLimitAvoidance(1.0)])
    with pytest.raises(InvalidScheme, match="null_damping"):
        Scheme("eq11", inverse="pinv", null_damping=-1.0)


def test_a_start_outside_the_limits_or_unable_to_brake_is_named():
    arm, ref = _panda_line(length=0.1)
    q_out = PANDA_Q0.copy()
    q_out[3] = 0.1  # panda_joint4's upper bound is -0.0698
    with pytest.raises(OutsideLimits, match="panda_joint4.*solve_ik"):
        track(arm, ref, Scheme("inverse", inverse="pinv", enforce_limits=True), q0=q_out,
              dt=0.002, task=Task.position_only())
    near = PANDA_Q0.copy()
    near[5] = arm.limits.upper[5] - 1e-3
    for integrator in ("euler", "rk4"):
        with pytest.raises(InvalidInput, match="qd0.*panda_joint6 cannot stop"):
            track(arm, ref, Scheme("eq11", inverse="pinv", enforce_limits=True), q0=near,
                  qd0=np.eye(7)[5] * 2.0, dt=0.002, task=Task.position_only(),
                  tolerances=_loose(), integrator=integrator)
        with pytest.raises(InvalidInput, match="qd0.*panda_joint6 starts at 3"):
            track(arm, ref, Scheme("eq11", inverse="pinv", enforce_limits=True),
                  q0=PANDA_Q0, qd0=np.eye(7)[5] * 3.0, dt=0.002, task=Task.position_only(),
                  tolerances=_loose(), integrator=integrator)
    # a start that can brake is accepted: v^2 <= 2 a d at the joint's 20 rad/s^2
    ok = PANDA_Q0.copy()
    ok[5] = arm.limits.upper[5] - 0.2
    traj = track(arm, ref, Scheme("eq11", inverse="pinv", enforce_limits=True), q0=ok,
                 qd0=np.eye(7)[5] * 2.0, dt=0.002, task=Task.position_only(),
                 tolerances=_loose(), integrator="rk4")
    assert traj.limit_slack.min() >= 0.0 and np.isfinite(traj.q).all()


def _loose():
    return Tolerances(start=1.0, allow_start_error=True)
