"""trajik: task-space trajectories to joint trajectories, exactly and through singularities."""

from __future__ import annotations

from typing import TYPE_CHECKING

from trajik._lazy import lazy_attributes
from trajik._version import __version__
from trajik.exceptions import TrajikError

if TYPE_CHECKING:
    from trajik import presets
    from trajik.batch import JobResult, track_many
    from trajik.integration import Tolerances
    from trajik.kinematics import Task
    from trajik.models import Chain, Joint, JointLimits, LinearLimit, dh_chain
    from trajik.online import Tracker
    from trajik.results import JointTrajectory
    from trajik.schemes import Scheme, solve_ik
    from trajik.singular import PassageSettings
    from trajik.tracking import track

# Everything but the errors and the version is imported on first use (see trajik._lazy): the
# solver loads Numba and the kernels (0.3 s), which reading, plotting and writing results
# never need (``trajik demo``'s writer process draws its figures without them).
__getattr__, __dir__ = lazy_attributes(globals(), {
    "Chain": "trajik.models", "JobResult": "trajik.batch", "Joint": "trajik.models",
    "JointLimits": "trajik.models", "JointTrajectory": "trajik.results",
    "LinearLimit": "trajik.models", "PassageSettings": "trajik.singular",
    "Scheme": "trajik.schemes", "Task": "trajik.kinematics", "Tolerances": "trajik.integration",
    "Tracker": "trajik.online", "dh_chain": "trajik.models", "presets": "trajik.presets",
    "solve_ik": "trajik.schemes", "track": "trajik.tracking", "track_many": "trajik.batch"})

__all__ = ["Chain", "JobResult", "Joint", "JointLimits", "JointTrajectory", "LinearLimit",
           "PassageSettings", "Scheme", "Task", "Tolerances", "Tracker", "TrajikError",
           "__version__", "dh_chain", "presets", "solve_ik", "track", "track_many"]
