"""ROS 2 export: YAML a YAML 1.1 reader reads back to the bit, the goal's structure as
control_msgs defines it, resampling against the fine trajectory, a bag read back by rosbags."""

import re

import numpy as np
import pytest

import trajik
from trajik.exceptions import InvalidInput
from trajik.references import Hold, Line, PathReference, Sinusoidal
from trajik.results.resample import hermite5
from trajik.results.ros2 import _float

yaml = pytest.importorskip("yaml")  # the test extra

# control_msgs/action/FollowJointTrajectory.action (ros2_control, humble), the goal part, and
# control_msgs/msg/JointTolerance.msg, as published: the fields a goal may have.
GOAL_DEFINITION = """
trajectory_msgs/JointTrajectory trajectory
trajectory_msgs/MultiDOFJointTrajectory multi_dof_trajectory
JointTolerance[] path_tolerance
JointTolerance[] component_path_tolerance
JointTolerance[] goal_tolerance
JointTolerance[] component_goal_tolerance
builtin_interfaces/Duration goal_time_tolerance
"""
JOINT_TOLERANCE = "string name\nfloat64 position\nfloat64 velocity\nfloat64 acceleration\n"
# trajectory_msgs/msg/JointTrajectory and JointTrajectoryPoint
TRAJECTORY = "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points\n"
POINT = ("float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\n"
         "float64[] effort\nbuiltin_interfaces/Duration time_from_start\n")


def _fields(definition):
    return [line.split()[1] for line in definition.strip().splitlines()]


@pytest.fixture(scope="module")
def traj():
    arm = trajik.presets.puma560_arm()
    p0 = arm.fk(np.zeros(3))[:3, 3]
    line = Line(p0, p0 + 0.5 * np.array([0, 1, -1]) / np.sqrt(2))
    ref = Hold(PathReference(line, Sinusoidal(), duration=0.5), until=1.0)
    return trajik.track(arm, ref, q0=np.zeros(3), dt=0.002, integrator="rk4")


def test_trajectory_yaml_reads_back_to_the_bit(traj, tmp_path):
    doc = yaml.safe_load(traj.to_ros2_yaml(tmp_path / "t.yaml").read_text())
    assert list(doc) == _fields(TRAJECTORY)
    assert doc["joint_names"] == list(traj.coordinates)
    assert doc["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
    points = doc["points"]
    assert len(points) == len(traj.t)
    for k in (0, 1, 250, len(points) - 1):
        assert list(points[k]) == _fields(POINT)
        assert points[k]["positions"] == traj.q[k].tolist()  # floats, bit for bit
        assert points[k]["velocities"] == traj.qd[k].tolist()
        assert points[k]["accelerations"] == traj.qdd[k].tolist()
    stamps = [(p["time_from_start"]["sec"], p["time_from_start"]["nanosec"]) for p in points]
    assert all(isinstance(s, int) and isinstance(n, int) and 0 <= n < 10**9 for s, n in stamps)
    ns = np.array([s * 10**9 + n for s, n in stamps])
    assert np.all(np.diff(ns) > 0)
    np.testing.assert_array_equal(ns, np.rint((traj.t - traj.t[0]) * 1e9).astype(int))
    assert stamps[-1] == (1, 0)


def test_goal_has_the_fields_of_follow_joint_trajectory(traj, tmp_path):
    path = traj.to_ros2_yaml(tmp_path / "goal.yaml", goal=True, dt=0.1, drop_start=True,
                             path_tolerance=0.05, goal_tolerance=[0.01, 0.02, 0.03],
                             goal_time_tolerance=0.5)
    doc = yaml.safe_load(path.read_text())
    assert set(doc) <= set(_fields(GOAL_DEFINITION))
    assert {"trajectory", "path_tolerance", "goal_tolerance", "goal_time_tolerance"} == set(doc)
    assert list(doc["trajectory"]) == _fields(TRAJECTORY)
    for key, want in (("path_tolerance", [0.05] * 3), ("goal_tolerance", [0.01, 0.02, 0.03])):
        assert [list(tol) for tol in doc[key]] == [_fields(JOINT_TOLERANCE)] * 3
        assert [tol["name"] for tol in doc[key]] == list(traj.coordinates)
        assert [tol["position"] for tol in doc[key]] == want
    assert doc["goal_time_tolerance"] == {"sec": 0, "nanosec": 500_000_000}
    first = doc["trajectory"]["points"][0]["time_from_start"]
    assert (first["sec"], first["nanosec"]) == (0, 100_000_000)  # t = 0 left out


def test_a_coarse_rate_plays_back_as_the_fine_trajectory(traj, tmp_path):
    """The controller's quintic between the 50 Hz points gives the 500 Hz samples back."""
    doc = yaml.safe_load(traj.to_ros2_yaml(tmp_path / "c.yaml", dt=0.02).read_text())
    pts = doc["points"]
    t = np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"]
                  for p in pts])
    np.testing.assert_allclose(t, np.linspace(0.0, 1.0, 51), atol=1e-12)
    q, qd, qdd = (np.array([p[k] for p in pts]) for k in ("positions", "velocities",
                                                           "accelerations"))
    back = hermite5(t, q, qd, qdd, traj.t - traj.t[0])
    scale = [np.abs(a).max() for a in (traj.q, traj.qd, traj.qdd)]
    errors = [np.abs(b - a).max() / s for b, a, s in zip(back, (traj.q, traj.qd, traj.qdd),
                                                         scale, strict=True)]
    # quintic interpolation error ~ h^6 q^(6): small against each quantity's own range
    assert errors[0] < 5e-8 and errors[1] < 2e-6 and errors[2] < 1e-4, errors


@pytest.mark.parametrize("v", [1e-05, 1e16, -2.5e-300, 5e-324, 0.1, -0.0, 1.0, 123456789.0,
                               1.7976931348623157e308])
def test_every_float_reads_back_as_that_float(v):
    got = yaml.safe_load(f"x: {_float(v)}")["x"]
    assert isinstance(got, float) and got == v and str(got) == str(v)


def test_names_and_bad_input(traj, tmp_path):
    doc = yaml.safe_load(traj.to_ros2_yaml(tmp_path / "n.yaml", names=["a", "b'c", "d"])
                         .read_text())
    assert doc["joint_names"] == ["a", "b'c", "d"]
    with pytest.raises(InvalidInput, match="names"):
        traj.to_ros2_yaml(tmp_path / "x.yaml", names=["a", "a", "b"])
    with pytest.raises(InvalidInput, match="dt"):
        traj.to_ros2_yaml(tmp_path / "x.yaml", dt=-1.0)
    with pytest.raises(InvalidInput, match="goal_tolerance"):
        traj.to_ros2_yaml(tmp_path / "x.yaml", goal=True, goal_tolerance=[0.1, 0.2])
    with pytest.raises(InvalidInput, match="path"):
        traj.to_ros2_yaml(tmp_path / "n.yaml")  # exists
    with pytest.raises(InvalidInput, match=r"^names: must be a sequence of joint names, not "
                       "one string"):
        traj.to_ros2_yaml(tmp_path / "x.yaml", names="abc")  # was the joints a, b and c
    with pytest.raises(InvalidInput, match=r"^goal_time_tolerance: must be a number, not a "
                       "string"):
        traj.to_ros2_yaml(tmp_path / "x.yaml", goal=True, goal_time_tolerance="1")
    with pytest.raises(InvalidInput, match=r"^dt: is too small for double precision"):
        traj.to_ros2_yaml(tmp_path / "x.yaml", dt=1e-12)  # was a MemoryError
    assert not (tmp_path / "x.yaml").exists()


def test_unnamed_coordinates_are_joint1_to_n(traj, tmp_path):
    import dataclasses

    anonymous = dataclasses.replace(traj, coordinates=())
    text = anonymous.to_ros2_yaml(tmp_path / "a.yaml").read_text()
    assert re.search(r"^joint_names: \['joint1', 'joint2', 'joint3'\]$", text, re.MULTILINE)


@pytest.mark.ros
def test_a_one_message_bag_reads_back(traj, tmp_path):
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag = traj.to_ros2_bag(tmp_path / "bag", dt=0.01)
    store = get_typestore(Stores.ROS2_HUMBLE)
    with Reader(bag) as reader:
        messages = list(reader.messages())
        assert len(messages) == 1
        connection, _, raw = messages[0]
        assert connection.topic == "/joint_trajectory_controller/joint_trajectory"
        msg = store.deserialize_cdr(raw, connection.msgtype)
    assert msg.joint_names == list(traj.coordinates)
    assert len(msg.points) == 101
    np.testing.assert_array_equal(msg.points[-1].positions, traj.q[-1])
    assert (msg.points[50].time_from_start.sec, msg.points[50].time_from_start.nanosec) == (
        0, 500_000_000)
    np.testing.assert_array_equal(msg.points[50].positions, traj.q[250])


@pytest.mark.ros
def test_an_interrupted_bag_leaves_nothing_and_the_next_write_works(traj, tmp_path,
                                                                     monkeypatch):
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import Writer

    real_write = Writer.write

    def cut(self, *args, **kwargs):
        raise KeyboardInterrupt  # (Ctrl-C while the message is written)

    monkeypatch.setattr(Writer, "write", cut)
    with pytest.raises(KeyboardInterrupt):
        traj.to_ros2_bag(tmp_path / "bag", dt=0.01)
    assert list(tmp_path.iterdir()) == []  # no bag, no staging directory
    monkeypatch.setattr(Writer, "write", real_write)
    bag = traj.to_ros2_bag(tmp_path / "bag", dt=0.01)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]
    assert any(p.suffix == ".mcap" for p in bag.iterdir())
    with pytest.raises(InvalidInput, match="^path: exists and would be overwritten"):
        traj.to_ros2_bag(tmp_path / "bag")


@pytest.mark.ros
def test_a_bag_below_a_file_or_in_no_directory_is_named(traj, tmp_path):
    pytest.importorskip("rosbags")
    (tmp_path / "afile").write_text("x")
    with pytest.raises(InvalidInput, match="^path: is below .*afile, which is a file"):
        traj.to_ros2_bag(tmp_path / "afile" / "bag")
    with pytest.raises(InvalidInput, match="^path: is in a directory that does not exist"):
        traj.to_ros2_bag(tmp_path / "missing" / "bag")
