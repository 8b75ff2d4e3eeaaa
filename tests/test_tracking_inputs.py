"""``track`` refuses malformed inputs by the one validation policy (issue 16).

These inputs enter through ``tracking.py`` / ``integration.py`` / ``schemes/scheme.py``; each
case says which :mod:`trajik.validation` call settles it. Every one must raise a
:class:`~trajik.exceptions.TrajikError` naming the parameter, never run with a silently
altered value, never end in NumPy's own error.
"""

import numpy as np
import pytest

from trajik import presets
from trajik.exceptions import InvalidInput, InvalidTask, TrajikError
from trajik.kinematics import Task
from trajik.references import Hold, Line, PathReference, Sinusoidal
from trajik.schemes import Scheme
from trajik.tracking import track


def _line():
    arm = presets.puma560_arm()
    start = arm.fk(np.zeros(3))[:3, 3]
    line = Line(start, start + 0.1 * np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0))
    return arm, Hold(PathReference(line, Sinusoidal(), duration=0.2), until=0.3)


Q0 = np.zeros(3)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"q0": np.array([0.0, 0.0, 0.0]) + 1e-3j}, "q0"),  # not run from its real part
    ({"q0": [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]}, "q0"),  # not row 0
    ({"q0": [[0.0, 0.0], [0.0]]}, "q0"),  # ragged
    ({"q0": ["0", "0", "0"]}, "q0"),
    ({"dt": True}, "dt"),  # not 1 s
    ({"dt": "0.002"}, "dt"),
    ({"dt": 1e-300}, "dt"),
    ({"t_end": 1e300}, "dt"),  # refused before numpy tries to allocate
    ({"dt": 2e-6, "t_end": 1000.0}, "dt"),  # 5e8 samples: the message states the memory
    ({"admissibility_tolerance": float("nan")}, "admissibility_tolerance"),
    ({"start_tolerance": float("nan")}, "start_tolerance"),
    ({"start_tolerance": -1.0}, "start_tolerance"),
    ({"error_tolerance": True}, "error_tolerance"),
])
def test_track_refuses_malformed_arguments_naming_them(kwargs, field):
    arm, ref = _line()
    args = {"q0": Q0, "dt": 0.01, **kwargs}
    with pytest.raises(InvalidInput) as info:
        track(arm, ref, **args)
    assert field in info.value.field
    if kwargs.get("dt") == 2e-6:
        assert "memory" in str(info.value)


@pytest.mark.parametrize(("args", "field"), [
    ({"scheme": "eq11"}, "scheme"),  # a law name where a Scheme goes
    ({"chain": None}, "chain"),
    ({"reference": None}, "reference"),
])
def test_track_refuses_wrong_types_naming_them(args, field):
    arm, ref = _line()
    call = {"chain": arm, "reference": ref, "scheme": None, **args}
    with pytest.raises(TrajikError) as info:
        track(call["chain"], call["reference"], call["scheme"], q0=Q0, dt=0.01)
    assert field in str(info.value).split(":")[0]


@pytest.mark.parametrize("task", ["position", 3, Task])
def test_a_task_must_be_a_task_object(task):
    # a name or the class itself was an AttributeError/TypeError inside the sampling
    arm, ref = _line()
    with pytest.raises(InvalidTask) as info:
        track(arm, ref, task=task, q0=Q0, dt=0.01)
    assert info.value.field == "task" and info.value.problem == "is not a Task"


def test_a_user_reference_must_return_every_row_it_is_asked_for():
    arm, ref = _line()

    class Short:
        t_start, t_end = 0.0, 0.3

        def sample(self, t):
            s = ref.sample(t)
            return type(s)(*(np.asarray(a)[:-1] for a in s))  # one row short

    with pytest.raises(TrajikError, match="reference"):
        track(arm, Short(), q0=Q0, dt=0.01)


def test_gains_follow_the_number_policy():
    with pytest.raises(InvalidInput, match="K"):
        Scheme("inverse", K="50")
    with pytest.raises(InvalidInput, match="K"):
        Scheme("inverse", K=True)
