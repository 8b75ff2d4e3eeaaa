"""Segments played one after another, and waypoint moves, against their parts and FD."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trajik import presets, track
from trajik.exceptions import InvalidReference
from trajik.references import (
    Arc,
    Hold,
    Line,
    PathReference,
    PoseSegments,
    Quintic,
    Segments,
    Sinusoidal,
    waypoints,
)

from ._support import fd_check

UP = PathReference(Line([0.5, 0.0, 0.1], [0.5, 0.0, 0.3]), Sinusoidal(), duration=0.6)
TURN = PathReference(Arc([0.4, 0.0, 0.3], [0.5, 0.0, 0.3], [0, 0, 1], np.pi / 2), Quintic(),
                     duration=1.0, t_start=7.0)  # its own clock: Segments re-times it


def test_each_segment_plays_on_its_own_clock_and_the_end_holds():
    move = Segments([UP, TURN], t_start=1.0)
    assert (move.t_start, move.t_end, move.duration, move.dim) == (1.0, 2.6, 1.6, 3)
    t = np.array([0.0, 1.0, 1.3, 1.6, 2.1, 2.6, 5.0])
    s = move.sample(t)
    want = [UP.sample([-1.0]), UP.sample([0.0]), UP.sample([0.3]), TURN.sample([7.0]),
            TURN.sample([7.5]), TURN.sample([8.0]), TURN.sample([10.4])]
    for k, w in enumerate(want):
        for name in ("x", "xd", "xdd", "xddd"):
            # (the shifted clock rounds: 1.3 - 1.0 = 0.30000000000000004)
            np.testing.assert_allclose(getattr(s, name)[k], getattr(w, name)[0], rtol=1e-12,
                                       atol=1e-12)
    np.testing.assert_array_equal(s.t, t)


def test_derivatives_match_finite_differences_across_the_move():
    move = waypoints([[0.5, 0.0, 0.1], [0.5, 0.0, 0.3], [0.3, 0.3, 0.3], [0.3, 0.3, 0.1]],
                     [0.6, 1.0, 0.6])
    t = np.concatenate([np.linspace(0.01, 0.59, 15), np.linspace(0.61, 1.59, 15),
                        np.linspace(1.61, 2.19, 15)])
    fd_check(move.sample, t, h=1e-6, rtol=1e-6)
    # rest to rest: at rest at every waypoint, and the velocity is continuous across a join
    s = move.sample(np.array([0.0, 0.6, 1.6, 2.2]))
    np.testing.assert_allclose(s.xd, 0.0, atol=1e-15)
    np.testing.assert_allclose(s.x, [[0.5, 0, 0.1], [0.5, 0, 0.3], [0.3, 0.3, 0.3],
                                     [0.3, 0.3, 0.1]], atol=1e-15)


def test_a_repeated_waypoint_is_a_dwell():
    move = waypoints([[0, 0, 0], [0, 0, 0.2], [0, 0, 0.2], [0.1, 0, 0.2]], [0.5, 0.3, 0.5],
                     profile=Quintic())
    s = move.sample(np.linspace(0.5, 0.8, 7))
    np.testing.assert_array_equal(s.x, np.broadcast_to([0, 0, 0.2], (7, 3)))
    np.testing.assert_array_equal(s.xd, 0.0)
    assert move.t_end == pytest.approx(1.3)


def test_pose_waypoints_turn_through_the_rotations():
    R = Rotation.from_euler("xyz", [[0, 0, 0], [0, 0, 60], [30, 0, 60]], degrees=True)
    move = waypoints([[0.4, 0, 0.3], [0.4, 0.2, 0.3], [0.4, 0.2, 0.3]], 1.0,
                     rotations=R.as_matrix())
    assert isinstance(move, PoseSegments) and move.t_end == 2.0
    s = move.sample(np.array([0.0, 1.0, 2.0]))
    np.testing.assert_allclose(s.R, R.as_matrix(), atol=1e-12)
    # the angular velocity against a central difference of the rotation
    t = np.array([0.3, 0.7, 1.2, 1.8])
    h = 1e-6
    Rp, Rm = move.sample(t + h).R, move.sample(t - h).R
    w_fd = Rotation.from_matrix(Rp @ np.swapaxes(Rm, 1, 2)).as_rotvec() / (2 * h)
    np.testing.assert_allclose(move.sample(t).w, w_fd, atol=1e-7)
    fd_check(move.sample, t, h=1e-6, rtol=1e-6, pairs=(("p", "v"), ("v", "a"), ("w", "wd")))


def test_bad_segments_are_named():
    with pytest.raises(InvalidReference, match=r"segments\[1\]: does not start where"):
        Segments([UP, PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), 1.0)])
    with pytest.raises(InvalidReference, match="segments: must be a non-empty list"):
        Segments([])
    with pytest.raises(InvalidReference, match=r"segments\[0\]: must be a VectorReference"):
        Segments(["line"])
    with pytest.raises(InvalidReference, match=r"durations\[1\]: must be a positive time"):
        waypoints([[0, 0, 0], [0, 0, 1], [0, 1, 1]], [1.0, 0.0])
    with pytest.raises(InvalidReference, match="points: needs at least two waypoints"):
        waypoints([[0, 0, 0]], 1.0)
    with pytest.raises(InvalidReference, match="durations: has the wrong shape"):
        waypoints([[0, 0, 0], [0, 0, 1], [0, 1, 1]], [1.0, 2.0, 3.0])


def test_a_pick_and_place_move_is_tracked():
    arm = presets.puma560_arm()
    q0 = np.array([0.0, -0.3, 0.4])
    p0 = arm.fk(q0)[:3, 3]
    lift, over = np.array([0.0, 0.0, 0.15]), np.array([0.1, 0.2, 0.0])
    move = waypoints([p0, p0 + lift, p0 + lift, p0 + lift + over, p0 + over],
                     [0.5, 0.2, 0.8, 0.5])
    traj = track(arm, Hold(move, until=2.5), q0=q0, dt=0.002, integrator="rk4")
    assert traj.status == "ok"
    assert traj.error_norm.max() < 1e-6
    np.testing.assert_allclose(arm.fk(traj.q[-1])[:3, 3], p0 + over, atol=1e-8)
