"""trajik.results.postures: the postures' kinematics against closed forms, and their drawing."""

import numpy as np
import pytest

from trajik import presets
from trajik.exceptions import InvalidInput
from trajik.results.postures import draw_postures, plot_postures, posture_geometry
from trajik.results.trajectory import JointTrajectory


def _trajectory(chain, q):
    # a JointTrajectory of the joint samples q (N, dof) only: what the postures read
    n, dof = q.shape
    t = np.linspace(0.0, 1.0, n)
    zeros = np.zeros((n, dof))
    return JointTrajectory(
        t=t, q=q, qd=zeros, qdd=zeros, x=np.zeros((n, 3)), e=np.zeros((n, 3)),
        edot=np.zeros((n, 3)), sigma=np.ones(n), manipulability=np.ones(n),
        limit_slack=np.ones((n, len(chain.limits.limit_names))),
        flags=np.zeros(n, dtype=np.int64), coordinates=tuple(chain.coordinates),
        prismatic=tuple(bool(b) for b in chain.is_prismatic),
        task_coordinates=("x", "y", "z"), limit_names=chain.limits.limit_names, status="ok")


def test_the_geometry_of_a_planar_arm_is_its_closed_form():
    l1, l2 = 1.0, 0.7
    arm = presets.planar2r(l1, l2)
    q = np.column_stack([np.linspace(0.0, 1.0, 31), np.linspace(0.5, -0.5, 31)])
    g = posture_geometry(arm, _trajectory(arm, q), every=7)
    assert g.idx.tolist() == [0, 7, 14, 21, 28, 30]  # every 7th, and the last
    c1, s1 = np.cos(q[g.idx, 0]), np.sin(q[g.idx, 0])
    c12, s12 = np.cos(q[g.idx].sum(axis=1)), np.sin(q[g.idx].sum(axis=1))
    np.testing.assert_allclose(g.points[:, 1, :2], np.column_stack([l1 * c1, l1 * s1]),
                               atol=1e-14)
    np.testing.assert_allclose(g.points[:, 2, :2],
                               np.column_stack([l1 * c1 + l2 * c12, l1 * s1 + l2 * s12]),
                               atol=1e-14)
    tool = np.column_stack([l1 * np.cos(q[:, 0]) + l2 * np.cos(q.sum(axis=1)),
                            l1 * np.sin(q[:, 0]) + l2 * np.sin(q.sum(axis=1))])
    np.testing.assert_allclose(g.tool[:, :2], tool, atol=1e-14)
    assert g.guides == [] and g.step == 7


def test_a_track_is_drawn_as_its_guide_over_its_limits():
    robot = presets.irb6_on_track()
    q = np.zeros((5, robot.dof))
    q[:, 0] = np.linspace(0.1, 0.4, 5)  # along the track
    g = posture_geometry(robot, _trajectory(robot, q))
    ((name, segment),) = g.guides
    assert name == robot.joints[0].name and segment.shape == (2, 3)
    # along the track's axis, from its lower to its upper limit (the samples lie inside)
    lo, hi = robot.limits.lower[0], robot.limits.upper[0]
    axis = segment[1] - segment[0]
    assert np.linalg.norm(axis) == pytest.approx(hi - lo)
    travel = g.points[-1, 1] - g.points[0, 1]  # the first joint's frame moves with the track
    np.testing.assert_allclose(np.cross(axis, travel), 0.0, atol=1e-12)


def test_drawing_a_computed_geometry_is_the_same_figure(tmp_path):
    arm = presets.planar2r()
    q = np.column_stack([np.linspace(0.0, 1.0, 40), np.linspace(0.5, -0.5, 40)])
    traj = _trajectory(arm, q)
    a = plot_postures(arm, traj, tmp_path / "a.png", every=5, plane=(0, 1), title="t")
    b = draw_postures(posture_geometry(arm, traj, every=5), tmp_path / "b.png", plane=(0, 1),
                      title="t")
    assert a.read_bytes() == b.read_bytes()
    with pytest.raises(InvalidInput, match="already exists|exists"):
        draw_postures(posture_geometry(arm, traj), b)


def test_bad_planes_and_strides_are_named(tmp_path):
    arm = presets.planar2r()
    traj = _trajectory(arm, np.zeros((4, 2)))
    with pytest.raises(InvalidInput, match="plane: must be two distinct world axes"):
        plot_postures(arm, traj, tmp_path / "p.png", plane=(1, 1))
    with pytest.raises(InvalidInput, match="plane"):
        draw_postures(posture_geometry(arm, traj), tmp_path / "p.png", plane=(0, 3))
    with pytest.raises(InvalidInput, match="every: must be a positive number of samples"):
        posture_geometry(arm, traj, every=0)
    assert not (tmp_path / "p.png").exists()
