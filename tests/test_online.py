"""The online tracker against track(): the same compiled loop, one step at a time."""

import numpy as np
import pytest

from trajik import Tolerances, Tracker, presets, track
from trajik.exceptions import InvalidInput, InvalidScheme, InvalidTask, SingularityError
from trajik.integration import sample_reference
from trajik.kinematics import Task
from trajik.references import Hold, HoldPose, Line, PathReference, PoseFromParts, Sinusoidal, Slerp
from trajik.schemes import Scheme


def puma_line():
    arm = presets.puma560_arm()
    start = arm.fk(np.zeros(3))[:3, 3]
    line = Line(start, start + 0.5 * np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0))
    return arm, Hold(PathReference(line, Sinusoidal(), duration=0.5), until=0.7)


def _rows(sampled, k, step):
    last = sampled.ref.x.shape[0] - 1  # a reference at rest stops at its first resting row
    idx = [min(step * k + i, last) for i in range(step + 1 if step == 2 else 1)]
    return sampled.ref.x[idx], sampled.ref.xd[idx], sampled.ref.xdd[idx]


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("scheme", [Scheme("resolved-acceleration"), Scheme("inverse", K=50.0),
                                    Scheme("transpose", K=500.0),
                                    Scheme("inverse", inverse="dls-adaptive", damping=0.05)])
def test_fed_the_samples_of_a_reference_it_reproduces_track_bitwise(integrator, scheme):
    arm, ref = puma_line()
    q0 = np.array([0.01, -0.02, 0.015])  # off the start: the loop closes the gap
    offline = track(arm, ref, scheme, q0=q0, dt=0.002, integrator=integrator,
                    tolerances=Tolerances(allow_start_error=True))
    sampled = sample_reference(ref, None, 0.002, None, None, integrator)
    tracker = Tracker(arm, scheme, q0=q0, dt=0.002, integrator=integrator)
    step = 2 if integrator == "rk4" else 1
    q, qd, qdd = [], [], []
    for k in range(len(offline.t)):
        x, v, a = _rows(sampled, k, step)
        squeeze = integrator == "euler"
        out = tracker.step(x[0] if squeeze else x, v[0] if squeeze else v,
                           a[0] if squeeze else a)
        for store, value in zip((q, qd, qdd), out, strict=True):
            store.append(value)
    np.testing.assert_array_equal(np.array(q), offline.q)
    np.testing.assert_array_equal(np.array(qd), offline.qd)
    if scheme.is_second_order:  # a first-order law's qdd is finite-differenced by track
        np.testing.assert_array_equal(np.array(qdd), offline.qdd)
    online = tracker.trajectory()
    np.testing.assert_array_equal(online.sigma, offline.sigma)
    np.testing.assert_array_equal(online.e, offline.e)
    assert online.status == offline.status
    assert [ev.kind for ev in online.events] == [ev.kind for ev in offline.events
                                                 if ev.kind != "start-error"]


def test_a_pose_task_takes_a_homogeneous_transform():
    arm = presets.puma560()
    q0 = np.array([0.1, -0.6, 0.4, 0.2, 0.5, -0.3])
    T0 = arm.fk(q0)
    line = Line(T0[:3, 3], T0[:3, 3] + [0.0, 0.1, 0.05])
    pose = HoldPose(PoseFromParts(PathReference(line, Sinusoidal(), 0.4),
                                  Slerp(T0[:3, :3], T0[:3, :3] @ _rz(0.3), Sinusoidal(), 0.4)),
                    until=0.5)
    offline = track(arm, pose, q0=q0, dt=0.002)
    samples = pose.sample(offline.t)
    tracker = Tracker(arm, q0=q0, dt=0.002, task=Task.pose())
    for k in range(len(offline.t)):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = samples.R[k], samples.p[k]
        q, _, _ = tracker.step(T, np.r_[samples.v[k], samples.w[k]],
                               np.r_[samples.a[k], samples.wd[k]])
        np.testing.assert_array_equal(q, offline.q[k])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_reset_starts_again_and_the_history_grows_past_its_first_capacity():
    arm, _ = puma_line()
    tracker = Tracker(arm, q0=np.zeros(3), dt=0.001)
    x0 = arm.fk(np.zeros(3))[:3, 3]
    for _ in range(1500):  # beyond the first 1024 rows of history
        tracker.step(x0, np.zeros(3))
    assert tracker.trajectory().t.shape == (1500,)
    assert tracker.t == pytest.approx(1.5)
    np.testing.assert_allclose(tracker.q, 0.0, atol=1e-12)  # at rest on its reference
    tracker.reset(np.array([0.1, 0.0, 0.0]))
    assert tracker.t == 0.0
    q, _, _ = tracker.step(x0, np.zeros(3))
    np.testing.assert_array_equal(q, [0.1, 0.0, 0.0])


def test_a_failing_step_raises_and_leaves_the_state():
    chain = presets.planar2r()
    q0 = np.array([0.3, 0.0])  # stretched: singular for the exact inverse
    tracker = Tracker(chain, Scheme("inverse"), q0=q0, dt=0.001, task=Task.position_only("xy"))
    with pytest.raises(SingularityError, match="generalised inverse failed"):
        tracker.step(chain.fk(q0)[:2, 3], np.zeros(2))
    np.testing.assert_array_equal(tracker.q, q0)
    assert tracker.t == 0.0


def test_a_step_to_a_diverged_speed_raises_before_its_acceleration_is_handed_out():
    # a finite but absurd reference: the law's acceleration is ~1e302, whose integral the loop
    # calls diverged at the next sample; online, this step must fail (state unchanged)
    arm = presets.puma560_arm()
    tracker = Tracker(arm, q0=np.zeros(3), dt=0.002)
    x0 = arm.fk(np.zeros(3))[:3, 3]
    q, _, _ = tracker.step(x0, np.zeros(3))
    with pytest.raises(SingularityError, match="joint speeds exceeded 1e\\+06"):
        tracker.step(x0 + 1e300, np.zeros(3))
    assert tracker.t == pytest.approx(0.002)
    np.testing.assert_array_equal(tracker.q, q)  # (at rest: the state of the first step)
    q2, _, qdd2 = tracker.step(x0, np.zeros(3))  # and it goes on from there
    np.testing.assert_array_equal(q2, q)
    assert np.all(np.abs(qdd2) < 1e-6)


def test_bad_input_is_named():
    arm, _ = puma_line()
    tracker = Tracker(arm, q0=np.zeros(3), dt=0.002)
    with pytest.raises(InvalidInput, match="^x_d: has the wrong shape"):
        tracker.step(np.zeros(5), np.zeros(3))
    with pytest.raises(InvalidInput, match="^xd_d: is not finite"):
        tracker.step(np.zeros(3), [0.0, np.nan, 0.0])
    with pytest.raises(InvalidInput, match="^x_d: must be real numbers"):
        tracker.step(np.zeros(3, dtype=complex), np.zeros(3))
    with pytest.raises(InvalidInput, match=r"^x_d: must be a rectangular array"):
        tracker.step([[0.0], [0.0, 0.0]], np.zeros(3))  # ragged: was numpy's ValueError
    with pytest.raises(InvalidInput, match=r"^xd_d: must be numeric, not bools"):
        tracker.step(np.zeros(3), np.zeros(3, dtype=bool))
    with pytest.raises(InvalidTask, match=r"^task: is not a Task"):
        Tracker(arm, q0=np.zeros(3), dt=0.002, task="position")  # was an AttributeError
    with pytest.raises(InvalidScheme, match="^dt: must be a number, not a bool"):
        Tracker(arm, q0=np.zeros(3), dt=True)
    with pytest.raises(InvalidScheme, match="^integrator: unknown"):
        Tracker(arm, q0=np.zeros(3), dt=0.002, integrator="rk45")
    with pytest.raises(InvalidInput, match="^trajectory: no step was taken"):
        tracker.trajectory()
