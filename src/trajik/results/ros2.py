"""A joint trajectory as ROS 2 controllers take it.

``trajectory_msgs/msg/JointTrajectory`` as YAML (what ``ros2 topic pub`` reads), a
``control_msgs/action/FollowJointTrajectory`` goal (what ``ros2 action send_goal`` reads), and
optionally a one-message ROS 2 bag (``rosbags``, the ``ros`` extra). The YAML is written by hand
(a fixed structure): integers stay integers and every float has a ``.`` and a signed exponent
when it has one, so that YAML 1.1 readers (PyYAML, ROS 2's own) read floats back, to the bit.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._files import check_parent
from trajik.exceptions import InvalidInput
from trajik.results.resample import coarse_times, hermite5

__all__ = ["ControllerPoints", "controller_points", "goal_yaml", "joint_names",
           "trajectory_yaml", "write_bag"]

#: Where a one-message bag publishes by default: the topic of ros2_controllers'
#: ``joint_trajectory_controller``.
DEFAULT_TOPIC = "/joint_trajectory_controller/joint_trajectory"


class ControllerPoints(NamedTuple):
    """The points of a message: names, times from the start (s, and whole ``sec, nanosec``)."""

    joint_names: tuple[str, ...]
    time_from_start: NDArray[np.float64]  # (P,) s
    sec: NDArray[np.int64]  # (P,)
    nanosec: NDArray[np.int64]  # (P,) in [0, 1e9)
    positions: NDArray[np.float64]  # (P, dof) rad or m
    velocities: NDArray[np.float64]
    accelerations: NDArray[np.float64]


def controller_points(t: NDArray[np.float64], q: NDArray[np.float64],
                      qd: NDArray[np.float64], qdd: NDArray[np.float64],
                      names: Sequence[str], *, dt: float | None = None,
                      drop_start: bool = False) -> ControllerPoints:
    """A trajectory's points for a controller, optionally resampled to a coarser rate.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times (s).
    q, qd, qdd : ndarray, shape (N, dof)
        Joint positions (rad, m), velocities and accelerations.
    names : sequence of str
        The controller's joint names, one per coordinate.
    dt : float, optional
        Resample every ``dt`` seconds from the first sample (the last sample is always kept):
        the quintic Hermite interpolant of ``q, qd, qdd`` (:func:`~trajik.results.resample.
        hermite5`), which is what the controller plays back between points.
    drop_start : bool
        Leave out the point at ``time_from_start = 0`` (the robot's current state): some
        controllers reject or skip it.

    Raises
    ------
    InvalidInput
        Names of the wrong number or repeated, a non-positive ``dt``, samples that are not
        finite or times that collapse to the same nanosecond.
    """
    dof = q.shape[1]
    chosen = tuple(names)
    if len(chosen) != dof or len(set(chosen)) != dof or not all(
            isinstance(n, str) and n for n in chosen):
        raise InvalidInput("names", f"must be {dof} distinct non-empty joint names",
                           got=list(chosen), expected="the controller's joint names")
    if dt is not None:
        t_new = coarse_times(t, dt, dof=dof)
        q, qd, qdd = hermite5(t, q, qd, qdd, t_new)
        t = t_new
    for label, arr in (("q", q), ("qd", qd), ("qdd", qdd)):
        if not np.all(np.isfinite(arr)):
            raise InvalidInput(f"trajectory.{label}", "is not finite everywhere",
                               expected="a trajectory that did not diverge")
    rel = t - t[0]
    ns = np.rint(rel * 1e9).astype(np.int64)
    if np.any(np.diff(ns) <= 0):
        raise InvalidInput("trajectory.t", "has samples less than a nanosecond apart",
                           expected="dt >= 1e-9 s")
    keep = slice(1, None) if drop_start else slice(None)
    if drop_start and len(t) < 2:
        raise InvalidInput("drop_start", "would leave no point", got=True)
    return ControllerPoints(chosen, rel[keep], ns[keep] // 1_000_000_000,
                            ns[keep] % 1_000_000_000, q[keep], qd[keep], qdd[keep])


def joint_names(coordinates: Sequence[str], dof: int,
                names: Sequence[str] | None = None) -> tuple[str, ...]:
    """``names`` if given, else the chain's coordinate names, else ``joint1..n``."""
    if names is not None:
        if isinstance(names, str):  # tuple("ab") would be the joints 'a' and 'b'
            raise InvalidInput("names", "must be a sequence of joint names, not one string",
                               got=names, expected=f"{dof} names, e.g. {list(coordinates)}")
        return tuple(names)
    return tuple(coordinates) or tuple(f"joint{i + 1}" for i in range(dof))


def _float(v: float) -> str:
    text = repr(float(v))
    if "e" in text and "." not in text.split("e")[0]:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def _floats(values: ArrayLike) -> str:
    return "[" + ", ".join(_float(v) for v in np.asarray(values, dtype=float).ravel()) + "]"


def _string(s: str) -> str:
    return "'" + s.replace("'", "''") + "'"


def _trajectory_lines(p: ControllerPoints, frame_id: str, indent: str) -> list[str]:
    lines = ["header:", "  stamp:", "    sec: 0", "    nanosec: 0",
             f"  frame_id: {_string(frame_id)}",
             "joint_names: [" + ", ".join(_string(n) for n in p.joint_names) + "]", "points:"]
    for k in range(len(p.sec)):
        lines += [f"- positions: {_floats(p.positions[k])}",
                  f"  velocities: {_floats(p.velocities[k])}",
                  f"  accelerations: {_floats(p.accelerations[k])}",
                  "  effort: []",
                  "  time_from_start:",
                  f"    sec: {int(p.sec[k])}",
                  f"    nanosec: {int(p.nanosec[k])}"]
    return [indent + line for line in lines]


def trajectory_yaml(p: ControllerPoints, frame_id: str = "") -> str:
    """``trajectory_msgs/msg/JointTrajectory`` as YAML text (header stamp 0: start now)."""
    return "\n".join(_trajectory_lines(p, frame_id, "")) + "\n"


def _tolerances(value: float | ArrayLike, names: tuple[str, ...], field: str
                ) -> NDArray[np.float64]:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (len(names),)) if np.ndim(
        value) == 0 else np.asarray(value, dtype=float)
    if arr.shape != (len(names),) or not np.all(np.isfinite(arr)):
        raise InvalidInput(field, "must be one finite number, or one per joint", got=value,
                           expected=f"a float or {len(names)} floats (0: the controller's "
                           "default; -1: not checked)")
    return arr


def goal_yaml(p: ControllerPoints, *, path_tolerance: float | ArrayLike = 0.0,
              goal_tolerance: float | ArrayLike = 0.0, goal_time_tolerance: float = 0.0,
              frame_id: str = "") -> str:
    """A ``control_msgs/action/FollowJointTrajectory`` goal as YAML text.

    ``trajectory`` plus ``path_tolerance`` and ``goal_tolerance`` (``JointTolerance`` per joint:
    ``name``, ``position`` (rad or m), ``velocity``, ``acceleration``; 0 means the
    controller's configured default and -1 no check, as the message defines) and
    ``goal_time_tolerance`` (s, ``builtin_interfaces/Duration``).
    """
    names = p.joint_names
    path_tol = _tolerances(path_tolerance, names, "path_tolerance")
    goal_tol = _tolerances(goal_tolerance, names, "goal_tolerance")
    slack = validation.real(goal_time_tolerance, "goal_time_tolerance")
    if slack < 0:
        raise InvalidInput("goal_time_tolerance", "must be a non-negative time (s)",
                           got=goal_time_tolerance)
    lines = ["trajectory:", *_trajectory_lines(p, frame_id, "  ")]
    for key, tol in (("path_tolerance", path_tol), ("goal_tolerance", goal_tol)):
        lines.append(f"{key}:")
        for name, value in zip(names, tol, strict=True):
            lines += [f"- name: {_string(name)}", f"  position: {_float(value)}",
                      "  velocity: 0.0", "  acceleration: 0.0"]
    ns = round(slack * 1e9)
    lines += ["goal_time_tolerance:", f"  sec: {ns // 1_000_000_000}",
              f"  nanosec: {ns % 1_000_000_000}"]
    return "\n".join(lines) + "\n"


def write_bag(p: ControllerPoints, path: Path, topic: str = DEFAULT_TOPIC,
              frame_id: str = "") -> Path:
    """Write a ROS 2 bag (MCAP storage) with the trajectory as one message on ``topic``.

    Raises
    ------
    InvalidInput
        ``rosbags`` is not installed (``pip install "trajik[ros]"``), or the bag exists.
    """
    try:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise InvalidInput("format", "a ROS 2 bag needs the rosbags package", got="ros2 bag",
                           expected='pip install "trajik[ros]"') from None
    if path.exists() or path.is_symlink():
        raise InvalidInput("path", "exists and would be overwritten", got=str(path),
                           expected="a new bag directory")
    check_parent(path, "path", exists=True)  # (as for a file: named, not an OSError)
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    msg = types["trajectory_msgs/msg/JointTrajectory"](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=frame_id),
        joint_names=list(p.joint_names),
        points=[types["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=np.array(p.positions[k]), velocities=np.array(p.velocities[k]),
            accelerations=np.array(p.accelerations[k]), effort=np.zeros(0),
            time_from_start=types["builtin_interfaces/msg/Duration"](
                sec=int(p.sec[k]), nanosec=int(p.nanosec[k])))
            for k in range(len(p.sec))])
    msgtype = "trajectory_msgs/msg/JointTrajectory"
    # Written into a hidden staging directory beside the bag and renamed at the end: an
    # interrupted write leaves no bag directory that looks whole (and none that blocks the next
    # write as "exists").
    staging = path.parent / f".{path.name}.{os.getpid()}.partial"
    try:
        with Writer(staging, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
            connection = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connection, 0, store.serialize_cdr(msg, msgtype))
        os.rename(staging, path)  # (fails if a non-empty path appeared meanwhile: no merge)
    except BaseException as exc:
        shutil.rmtree(staging, ignore_errors=True)
        if isinstance(exc, OSError):
            raise InvalidInput("path", f"cannot be written ({exc.strerror or exc})",
                               got=str(path)) from None
        raise
    return path
