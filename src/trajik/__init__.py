"""trajik: task-space trajectories to joint trajectories, exactly and through singularities."""

from __future__ import annotations

from trajik import presets
from trajik.exceptions import TrajikError
from trajik.models import Chain, Joint, JointLimits, LinearLimit, dh_chain

__version__ = "0.1.0"

__all__ = ["Chain", "Joint", "JointLimits", "LinearLimit", "TrajikError", "__version__",
           "dh_chain", "presets"]
