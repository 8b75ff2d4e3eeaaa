"""The ``[task]`` table: which task coordinates the tool follows, and the preset charts."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from trajik import presets
from trajik.exceptions import ScenarioError
from trajik.kinematics.tasks import Task
from trajik.scenarios._doc import Table, library_errors

__all__ = ["CHARTS", "TASK_KEYS", "TASK_TYPES", "build_task"]

TASK_TYPES = ("position", "pose", "euler", "chart")
TASK_KEYS = {
    "position": ("type", "axes"),
    "pose": ("type", "axes"),
    "euler": ("type", "axes", "sequence"),
    "chart": ("type", "axes", "chart", "rows", "offset", "degrees"),
}


#: Preset charts by name (``[task] type = "chart", chart = "irb6"``).
CHARTS: dict[str, Callable[[], Task]] = {"irb6": presets.irb6_chart}


def build_task(task: Table, dof: int, default_type: str) -> Task:
    """Build the task a ``[task]`` table describes.

    Parameters
    ----------
    task : Table
        The ``[task]`` table (may be empty).
    dof : int
        Number of coordinates of the chain (columns of a chart's ``rows``).
    default_type : str
        Type when ``task.type`` is absent (``"pose"`` for a reference with an orientation).

    Returns
    -------
    Task
    """
    kind = task.string("type", default_type, choices=TASK_TYPES)
    task.allow(TASK_KEYS[kind], f"a {kind!r} task")
    axes = task.string("axes", "xyz")
    if not axes.strip():  # (the library would say "task: has no coordinates", naming no key)
        raise ScenarioError(task.key("axes"), "names no axis", got=axes,
                            expected="letters of 'xyz', e.g. 'xy' (or leave it out: 'xyz')")
    with library_errors("task", "task", _AXES_KEY):
        if kind == "position":
            return Task.position_only(axes)
        if kind == "pose":
            return Task.pose() if axes == "xyz" else Task(position=axes, orientation="matrix",
                                                          name=f"pose {axes}")
        if kind == "euler":
            return Task.euler(task.string("sequence"), position=axes)
    return _chart(task, axes, dof)


# Task's field is ``position``; the scenario's key for it is ``task.axes``
_AXES_KEY = {"task.position": "axes"}


def _chart(task: Table, axes: str, dof: int) -> Task:
    if "chart" in task:
        for key in ("rows", "offset", "degrees"):
            if key in task:
                raise ScenarioError(task.key(key), "cannot be combined with a preset chart",
                                    got=task.get(key), expected=f"either chart = "
                                    f"{task.get('chart')!r} or rows/offset")
        name = task.string("chart", choices=tuple(CHARTS))
        chart = CHARTS[name]()
        if axes != chart.position:
            assert chart.joint_rows is not None
            with library_errors("task", aliases=_AXES_KEY):
                chart = Task.chart(axes, chart.joint_rows, chart.joint_offset, name=chart.name)
        return chart
    rows = task.matrix("rows", (None, dof))
    offset = task.vector("offset", rows.shape[0]) if "offset" in task else np.zeros(
        rows.shape[0])
    if task.boolean("degrees", False):
        offset = np.deg2rad(offset)
    with library_errors("task", aliases=_AXES_KEY):
        return Task.chart(axes, rows, offset, name="chart")
