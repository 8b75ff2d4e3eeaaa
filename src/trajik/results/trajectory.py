"""The result of a tracking run: a joint trajectory with per-sample diagnostics and its status."""

from __future__ import annotations

import csv
import io
import json
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._files import atomic_open, check_target, read_bytes
from trajik.exceptions import InvalidInput
from trajik.results.events import Event

__all__ = ["JointTrajectory", "guard_path"]


def guard_path(path: str | Path, overwrite: bool) -> Path:
    """``path`` as a Path, refusing an existing file unless ``overwrite``, a link or a directory.

    The checks of :func:`trajik._files.check_target`, the route every writer takes.
    """
    return check_target(path, overwrite)


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Joint positions, velocities and accelerations with task errors and diagnostics.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times (s).
    q, qd, qdd : ndarray, shape (N, dof)
        Joint positions (rad or m), velocities, accelerations.
    x : ndarray, shape (N, nx)
        Task value ``f(q)`` at each sample.
    e, edot : ndarray, shape (N, m)
        Task error ``x_d − f(q)`` and its rate ``xd_d − J qd``.
    sigma : ndarray, shape (N,)
        Smallest singular value of the task Jacobian.
    manipulability : ndarray, shape (N,)
        ``sqrt(det(J J^T))`` of the task Jacobian.
    limit_slack : ndarray, shape (N, n_limits)
        Distance to the nearer bound of each joint limit (negative when violated).
    flags : ndarray of int64, shape (N,)
        Per-sample condition bits (``trajik._kernels.clik.FLAG_*``: singular, near-singular,
        gimbal lock, velocity scaled, passage band, no real root, limit violated, speed over its
        limit, task error over the tolerance); the events summarise them.
    status : str
        ``"ok"``, ``"events"`` (solved, with events to see), ``"diverged"`` or ``"failed"``.
    events : tuple of Event
    info : dict
        Chain, task, scheme, integrator, dt, timings: everything to reproduce the run.
    task_scale : ndarray, shape (N,), optional
        With hard limits (``Scheme(enforce_limits=True)``): the factor (0..1) the task's
        velocity (or acceleration) was scaled by at each sample, 1 where it was whole; None
        otherwise.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    x: NDArray[np.float64]
    e: NDArray[np.float64]
    edot: NDArray[np.float64]
    sigma: NDArray[np.float64]
    manipulability: NDArray[np.float64]
    limit_slack: NDArray[np.float64]
    flags: NDArray[np.int64]
    coordinates: tuple[str, ...]
    prismatic: tuple[bool, ...]
    task_coordinates: tuple[str, ...]
    limit_names: tuple[str, ...]
    status: str
    events: tuple[Event, ...] = ()
    info: dict[str, Any] = field(default_factory=dict)
    task_scale: NDArray[np.float64] | None = None

    @property
    def dof(self) -> int:
        """Number of joint coordinates."""
        return int(self.q.shape[1])

    @property
    def ok(self) -> bool:
        """True when the run finished without any event."""
        return self.status == "ok"

    @property
    def error_norm(self) -> NDArray[np.float64]:
        """``||e(t)||`` per sample (mixed units for pose tasks: m and rad)."""
        return np.linalg.norm(self.e, axis=1)

    @property
    def error_rate_norm(self) -> NDArray[np.float64]:
        """``||edot(t)||`` per sample."""
        return np.linalg.norm(self.edot, axis=1)

    def events_of(self, kind: str) -> list[Event]:
        """The events of one kind."""
        return [ev for ev in self.events if ev.kind == kind]

    # -- export ---------------------------------------------------------------------------
    def csv_header(self, degrees: bool = False) -> list[str]:
        """``t, q1..qn, qd1..qdn, qdd1..qddn`` (SI units).

        With ``degrees`` the revolute coordinates' columns are named ``q1_deg``, ``qd1_deg``,
        ``qdd1_deg`` (deg, deg/s, deg/s²), so that a file in degrees cannot pass for SI.
        """
        n = self.dof
        unit = ["_deg" if degrees and not self.prismatic[i] else "" for i in range(n)]
        return (["t"] + [f"q{i + 1}{unit[i]}" for i in range(n)]
                + [f"qd{i + 1}{unit[i]}" for i in range(n)]
                + [f"qdd{i + 1}{unit[i]}" for i in range(n)])

    def to_csv(self, path: str | Path, overwrite: bool = False, degrees: bool = False) -> Path:
        """Write ``t, q, qd, qdd`` as CSV (header :meth:`csv_header`, full precision).

        SI units (s, rad, m); with ``degrees``, revolute coordinates in deg, deg/s, deg/s².
        """
        degrees = validation.flag(degrees, "degrees")
        p = Path(path)
        scale = np.where(np.asarray(self.prismatic, dtype=bool), 1.0,
                         np.rad2deg(1.0) if degrees else 1.0)
        data = np.column_stack([self.t, self.q * scale, self.qd * scale, self.qdd * scale])
        with atomic_open(p, "w", overwrite=overwrite, newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.csv_header(degrees))
            w.writerows(data.tolist())  # (the csv module writes a float as its repr)
        return p

    def to_npz(self, path: str | Path, overwrite: bool = False) -> Path:
        """Write every per-sample array to a compressed ``.npz``.

        ``.npz`` is appended to a name without it (as :func:`numpy.savez` does), and the path
        returned is the file written.
        """
        p = Path(path)
        if p.suffix != ".npz":
            p = p.with_name(p.name + ".npz")
        with atomic_open(p, "wb", overwrite=overwrite) as fh:
            self._savez(fh)
        return p

    def _savez(self, fh: Any) -> None:
        np.savez_compressed(
            fh, t=self.t, q=self.q, qd=self.qd, qdd=self.qdd, x=self.x, e=self.e,
            edot=self.edot, sigma=self.sigma, manipulability=self.manipulability,
            limit_slack=self.limit_slack, flags=self.flags,
            coordinates=np.array(self.coordinates), prismatic=np.array(self.prismatic),
            task_coordinates=np.array(self.task_coordinates),
            limit_names=np.array(self.limit_names), status=np.array(self.status),
            info=np.array(json.dumps({**self.info, "events": [ev.as_dict() for ev in self.events]},
                                     default=_json_default)),
        )

    @classmethod
    def from_npz(cls, path: str | Path) -> JointTrajectory:
        """Read a trajectory written by :meth:`to_npz`.

        Raises
        ------
        InvalidInput
            Naming ``path`` when the file is missing, not a regular file, truncated, or not
            an ``.npz`` that :meth:`to_npz` wrote.
        """
        data = read_bytes(path, "path")
        try:
            return cls._from_npz(io.BytesIO(data))
        except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile,
                zlib.error) as exc:
            raise InvalidInput("path", f"is not a trajectory .npz written by trajik "
                               f"({type(exc).__name__}: {exc})", got=str(path)) from None

    @classmethod
    def _from_npz(cls, source: Any) -> JointTrajectory:
        with np.load(source, allow_pickle=False) as z:
            info = json.loads(str(z["info"]))
            info_events = info.pop("events", [])
            events = tuple(Event(**{**ev, "value": float("nan") if ev["value"] is None
                                    else ev["value"]}) for ev in info_events)
            return cls(
                t=z["t"], q=z["q"], qd=z["qd"], qdd=z["qdd"], x=z["x"], e=z["e"],
                edot=z["edot"], sigma=z["sigma"], manipulability=z["manipulability"],
                limit_slack=z["limit_slack"], flags=z["flags"],
                coordinates=tuple(str(s) for s in z["coordinates"]),
                prismatic=tuple(bool(b) for b in z["prismatic"]),
                task_coordinates=tuple(str(s) for s in z["task_coordinates"]),
                limit_names=tuple(str(s) for s in z["limit_names"]), status=str(z["status"]),
                events=events, info=info,
            )

    def to_ros2_yaml(self, path: str | Path, goal: bool = False, *, dt: float | None = None,
                     drop_start: bool = False, names: Sequence[str] | None = None,
                     path_tolerance: float | ArrayLike = 0.0,
                     goal_tolerance: float | ArrayLike = 0.0, goal_time_tolerance: float = 0.0,
                     overwrite: bool = False) -> Path:
        """Write the trajectory as ROS 2 YAML: a ``trajectory_msgs/msg/JointTrajectory``.

        With ``goal``, a ``control_msgs/action/FollowJointTrajectory`` goal instead
        (``trajectory`` plus the tolerances, :func:`trajik.results.ros2.goal_yaml`), for
        ``ros2 action send_goal <action> control_msgs/action/FollowJointTrajectory
        "$(cat goal.yaml)"``. Positions, velocities, accelerations in SI units;
        ``time_from_start`` from the first sample, whole ``sec``/``nanosec``.

        Parameters
        ----------
        path : str or Path
        goal : bool
        dt : float, optional
            Resample to this controller period (s; quintic Hermite in ``q, qd, qdd``).
        drop_start : bool
            Leave out the point at ``time_from_start = 0``.
        names : sequence of str, optional
            Joint names (default: :attr:`coordinates`, else ``joint1..n``).
        path_tolerance, goal_tolerance : float or array_like, shape (dof,)
            Position tolerances of the goal (0: the controller's default, -1: not checked).
        goal_time_tolerance : float
            Of the goal (s).
        overwrite : bool
        """
        from trajik.results import ros2

        p = Path(path)
        points = self._controller_points(dt, drop_start, names)
        text = (ros2.goal_yaml(points, path_tolerance=path_tolerance,
                               goal_tolerance=goal_tolerance,
                               goal_time_tolerance=goal_time_tolerance)
                if goal else ros2.trajectory_yaml(points))
        with atomic_open(p, "w", overwrite=overwrite) as fh:
            fh.write(text)
        return p

    def to_ros2_bag(self, path: str | Path, *, topic: str | None = None,
                    dt: float | None = None, drop_start: bool = False,
                    names: Sequence[str] | None = None) -> Path:
        """Write a ROS 2 bag (MCAP) holding the trajectory as one ``JointTrajectory`` message.

        Needs ``rosbags`` (``pip install "trajik[ros]"``); ``topic`` defaults to
        ``/joint_trajectory_controller/joint_trajectory``; the other parameters as
        :meth:`to_ros2_yaml`. ``path`` is the bag's directory and must not exist.
        """
        from trajik.results import ros2

        points = self._controller_points(dt, drop_start, names)
        return ros2.write_bag(points, Path(path), topic or ros2.DEFAULT_TOPIC)

    def _controller_points(self, dt: float | None, drop_start: bool,
                           names: Sequence[str] | None) -> Any:
        from trajik.results import ros2

        return ros2.controller_points(self.t, self.q, self.qd, self.qdd,
                                      ros2.joint_names(self.coordinates, self.dof, names),
                                      dt=dt, drop_start=drop_start)

    def summary(self) -> dict[str, Any]:
        """Headline figures: errors, speeds, limit slack, status and events (SI units)."""
        en = self.error_norm
        finite_slack = np.where(np.isfinite(self.limit_slack), self.limit_slack, np.nan)
        with np.errstate(all="ignore"):
            slack_min = {name: _num(np.nanmin(finite_slack[:, i]))
                         for i, name in enumerate(self.limit_names)
                         if np.any(np.isfinite(finite_slack[:, i]))}
        return {
            "status": self.status,
            "samples": len(self.t),
            "t_start": float(self.t[0]),
            "t_end": float(self.t[-1]),
            "max_task_error": _num(en.max()),
            "final_task_error": _num(en[-1]),
            "max_task_error_rate": _num(self.error_rate_norm.max()),
            "max_joint_speed": {c: _num(np.abs(self.qd[:, i]).max())
                                for i, c in enumerate(self.coordinates)},
            "max_joint_acceleration": {c: _num(np.nanmax(np.abs(self.qdd[:, i])))
                                       if np.any(np.isfinite(self.qdd[:, i])) else None
                                       for i, c in enumerate(self.coordinates)},
            "min_sigma": _num(self.sigma.min()),
            "min_limit_slack": slack_min,
            "events": [ev.as_dict() for ev in self.events],
            **self.info,
        }

    def write_summary(self, path: str | Path, overwrite: bool = False,
                      extra: dict[str, Any] | None = None) -> Path:
        """Write :meth:`summary` (plus ``extra``) as JSON."""
        p = Path(path)
        doc = self.summary()
        if extra:
            doc.update(extra)
        text = json.dumps(doc, indent=2, default=_json_default) + "\n"
        with atomic_open(p, "w", overwrite=overwrite) as fh:
            fh.write(text)
        return p


def _num(v: Any) -> float | None:
    f = float(v)
    return f if np.isfinite(f) else None


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
