"""trajik: task-space trajectories to joint trajectories, exactly and through singularities."""

from __future__ import annotations

from typing import TYPE_CHECKING

from trajik import presets
from trajik._lazy import lazy_attributes
from trajik._version import __version__
from trajik.exceptions import TrajikError
from trajik.integration import Tolerances
from trajik.kinematics import Task
from trajik.models import Chain, Joint, JointLimits, LinearLimit, dh_chain
from trajik.results import JointTrajectory
from trajik.schemes import Scheme, solve_ik
from trajik.singular import PassageSettings
from trajik.tracking import track

if TYPE_CHECKING:
    from trajik.batch import JobResult, track_many
    from trajik.online import Tracker

# the batch runner and the online tracker, imported on first use (see trajik._lazy)
__getattr__, __dir__ = lazy_attributes(globals(), {
    "JobResult": "trajik.batch", "track_many": "trajik.batch", "Tracker": "trajik.online"})

__all__ = ["Chain", "JobResult", "Joint", "JointLimits", "JointTrajectory", "LinearLimit",
           "PassageSettings", "Scheme", "Task", "Tolerances", "Tracker", "TrajikError",
           "__version__", "dh_chain", "presets", "solve_ik", "track", "track_many"]
