import numpy as np
import pytest

from trajik.exceptions import InvalidReference
from trajik.kinematics import Task
from trajik.references import (
    ConstantOrientation,
    FormulaReference,
    Hold,
    HoldPose,
    Line,
    PathReference,
    PoseFromParts,
    SampledReference,
    Sinusoidal,
    Slerp,
)


def test_hold_freezes_a_formula_after_its_end():
    ref = FormulaReference(["sin(t)", "t**2"], t_end=1.0, t_start=0.5)
    held = Hold(ref, until=3.0)
    assert (held.t_start, held.t_end, held.duration, held.dim) == (0.5, 3.0, 2.5, 2)
    t = np.array([0.0, 0.7, 1.0, 2.0, 3.0, 4.0])
    s, raw = held.sample(t), ref.sample(t)
    for name in ("x", "xd", "xdd", "xddd"):
        np.testing.assert_array_equal(getattr(s, name)[:3], getattr(raw, name)[:3])
    np.testing.assert_array_equal(s.x[3:], np.broadcast_to(raw.x[2], (3, 2)))
    for arr in (s.xd, s.xdd, s.xddd):
        np.testing.assert_array_equal(arr[3:], 0.0)
    np.testing.assert_array_equal(s.t, t)


def test_hold_of_a_path_reference_only_extends_the_span():
    ref = PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), 0.5)
    held = Hold(ref, 2.0)
    t = np.linspace(-1.0, 3.0, 41)
    for a, b in zip(held.sample(t), ref.sample(t), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: Hold(FormulaReference(["t"], 1.0), until=0.5), "until"),
        (lambda: Hold(FormulaReference(["t"], 1.0), until=np.inf), "until"),
        (lambda: Hold("ref", until=2.0), "reference"),
        (
            lambda: Hold(
                PoseFromParts(
                    PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), 0.5),
                    ConstantOrientation(np.eye(3)),
                ),
                until=2.0,
            ),
            "reference",
        ),
    ],
)
def test_bad_input(call, field):
    with pytest.raises(InvalidReference) as info:
        call()
    assert str(info.value).startswith(field)


def test_sampled_reference_holds_both_ends_for_unsorted_times():
    # The hold evaluates only the times inside the span: every sample must still be the
    # reference at clip(t), one time at a time, derivatives zero outside.
    knots = np.linspace(0.0, 2.0, 21)
    ref = SampledReference(knots, np.column_stack([np.sin(knots), knots**3]))
    t = np.array([2.5, -1.0, 0.3, 2.0, -0.5, 1.7, 0.0, 3.0])
    s = ref.sample(t)
    for k, tk in enumerate(t):
        one = ref.sample([min(max(tk, 0.0), 2.0)])
        inside = 0.0 <= tk <= 2.0
        np.testing.assert_allclose(s.x[k], one.x[0], rtol=0, atol=1e-15)
        for name in ("xd", "xdd"):
            want = getattr(one, name)[0] if inside else 0.0
            np.testing.assert_allclose(getattr(s, name)[k], want, rtol=0, atol=1e-15)


def test_hold_pose_holds_position_and_rotation_with_rates_zero():
    turn = Slerp(np.eye(3), np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
                 Sinusoidal(), duration=1.0)
    pose = PoseFromParts(PathReference(Line([0, 0, 0], [0.3, 0.1, 0]), Sinusoidal(), 1.0), turn)
    held = HoldPose(pose, until=4.0)
    t = np.linspace(0.0, 4.0, 401)
    s = held.sample(t)
    raw = pose.sample(np.minimum(t, 1.0))
    moving = t <= 1.0
    np.testing.assert_allclose(s.p, raw.p, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.R, raw.R, rtol=0, atol=1e-15)
    for name in ("v", "a", "w", "wd"):
        got, want = getattr(s, name), getattr(raw, name)
        np.testing.assert_allclose(got[moving], want[moving], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(got[~moving], 0.0)
    np.testing.assert_allclose(s.R[-1], turn.R1, atol=1e-15)


@pytest.mark.parametrize("task", [Task.position_only(), Task.position_only("xz"), Task.pose(),
                                  Task.euler("ZYX")], ids=lambda task: task.name)
def test_sample_adapted_equals_adapting_the_samples(task):
    # the hold applied after the task's adapt (what track does) gives the very same rows
    line = PathReference(Line([0.4, 0.0, 0.3], [0.5, 0.1, 0.2]), Sinusoidal(), 1.0)
    turn = Slerp(np.eye(3), np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
                 Sinusoidal(), duration=1.0)
    ref = HoldPose(PoseFromParts(line, turn), until=3.0) if task.orientation != "none" else \
        Hold(line, until=3.0)
    t = np.linspace(0.0, 3.0, 301)
    got, want = ref.sample_adapted(t, task.adapt), task.adapt(ref.sample(t))
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a, b)
