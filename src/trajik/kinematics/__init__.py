"""Task maps and kinematic measures on top of the chains' compiled kinematics."""

from __future__ import annotations

from trajik.kinematics.measures import (
    condition_number,
    manipulability,
    sigma_and_manipulability,
    smallest_singular_value,
)
from trajik.kinematics.tasks import EULER_SEQUENCES, Task, TaskReference, TaskState

__all__ = ["EULER_SEQUENCES", "Task", "TaskReference", "TaskState",
           "condition_number", "manipulability", "sigma_and_manipulability",
           "smallest_singular_value"]
