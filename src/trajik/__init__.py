"""trajik: task-space trajectories to joint trajectories, exactly and through singularities."""

from __future__ import annotations

from trajik import presets
from trajik._version import __version__
from trajik.batch import JobResult, track_many
from trajik.exceptions import TrajikError
from trajik.integration import Tolerances
from trajik.kinematics import Task
from trajik.models import Chain, Joint, JointLimits, LinearLimit, dh_chain
from trajik.online import Tracker
from trajik.results import JointTrajectory
from trajik.schemes import Scheme, solve_ik
from trajik.singular import PassageSettings
from trajik.tracking import track

__all__ = ["Chain", "JobResult", "Joint", "JointLimits", "JointTrajectory", "LinearLimit",
           "PassageSettings", "Scheme", "Task", "Tolerances", "Tracker", "TrajikError",
           "__version__", "dh_chain", "presets", "solve_ik", "track", "track_many"]
