"""JointLimits: acceleration limits, validation naming the joint, and the start-inside check."""

import numpy as np
import pytest

from trajik import presets
from trajik.exceptions import InvalidModel, OutsideLimits
from trajik.models import JointLimits, LinearLimit

NAMES = ("a", "b", "c")


def test_acceleration_limits_are_kept_read_only_and_packed_with_speeds():
    given = np.array([10.0, np.inf, 2.5])
    lim = JointLimits(np.full(3, -1.0), np.full(3, 1.0), NAMES, velocity=[1.0, 2.0, 3.0],
                      acceleration=given)
    given[0] = 99.0  # the caller's later edit does not reach the limits
    vmax, amax = lim.rate_bounds()
    np.testing.assert_array_equal(vmax, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(amax, [10.0, np.inf, 2.5])
    assert not lim.acceleration.flags.writeable


def test_no_rate_limits_pack_as_infinite():
    vmax, amax = JointLimits.unlimited(NAMES).rate_bounds()
    assert np.all(np.isinf(vmax)) and np.all(np.isinf(amax))


@pytest.mark.parametrize("label", ["velocity", "acceleration"])
@pytest.mark.parametrize("bad", [0.0, -3.0, np.nan])
def test_a_non_positive_rate_limit_names_its_joint(label, bad):
    values = [1.0, bad, 1.0]
    with pytest.raises(InvalidModel, match=rf"limits\.{label}\[b\]: must be positive"):
        JointLimits(np.full(3, -1.0), np.full(3, 1.0), NAMES, **{label: values})


def test_a_rate_limit_of_the_wrong_length_says_how_many():
    with pytest.raises(InvalidModel, match=r"limits\.acceleration: has the wrong shape"):
        JointLimits(np.full(3, -1.0), np.full(3, 1.0), NAMES, acceleration=[1.0, 2.0])


def test_lower_above_upper_names_the_joint():
    with pytest.raises(InvalidModel, match=r"limits\[c\]: lower bound exceeds upper bound"):
        JointLimits([-1.0, -1.0, 2.0], [1.0, 1.0, 1.0], NAMES)


def test_check_inside_lists_every_joint_outside_and_by_how_much():
    lim = JointLimits([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], NAMES)
    lim.check_inside([0.0, 1.0, -1.0])  # on the bounds is inside
    with pytest.raises(OutsideLimits) as info:
        lim.check_inside([1.25, 0.0, -1.5], name="run.q0")
    err = info.value
    assert [v.name for v in err.violations] == ["a", "c"]
    np.testing.assert_allclose([v.amount for v in err.violations], [0.25, 0.5])
    text = str(err)
    assert text.startswith("run.q0: outside the joint limits: a = 1.25")
    assert "by 0.25" in text and "by 0.5" in text and "solve_ik" in text


def test_the_issues_panda_start_is_inside_and_a_stretched_elbow_is_not():
    panda = presets.panda()
    panda.limits.check_inside([0, -0.3, 0, -2.2, 0, 2.0, 0.785])
    with pytest.raises(OutsideLimits, match=r"panda_joint4 = 0.0702 outside .* by 0\.14"):
        panda.limits.check_inside([0, -0.3, 0, 0.0702, 0, 2.0, 0.785])


def test_check_inside_names_a_malformed_configuration():
    with pytest.raises(InvalidModel, match="q0"):
        JointLimits.unlimited(NAMES).check_inside([0.0, 1.0])


@pytest.mark.parametrize("lower, upper, field, problem", [
    (["0.5", -1.0, -1.0], [1.0] * 3, "limits.lower", "must be numeric, not strings"),
    ([-1.0] * 3, [1j, 1.0, 1.0], "limits.upper", "must be real numbers, not complex"),
    ([True, False, False], [1.0] * 3, "limits.lower", "must be numeric, not bools"),
    ([np.inf, -1.0, -1.0], [np.inf, 1.0, 1.0], "limits[a]", "an infinite bound must be"),
    ([-1.0, -np.inf, -1.0], [1.0, -np.inf, 1.0], "limits[b]", "an infinite bound must be"),
])
def test_malformed_bounds_are_named_not_a_numpy_error(lower, upper, field, problem):
    with pytest.raises(InvalidModel) as info:
        JointLimits(lower, upper, NAMES)
    assert info.value.field == field and problem in info.value.problem


def test_names_must_be_distinct_strings_and_linear_limits_linear_limits():
    with pytest.raises(InvalidModel, match=r"limits\.names: must be a sequence of strings"):
        JointLimits([-1.0], [1.0], "a")  # not the letters of a string
    with pytest.raises(InvalidModel, match=r"limits\.names: are not distinct.*got 'a'"):
        JointLimits([-1.0, -1.0], [1.0, 1.0], ("a", "a"))
    with pytest.raises(InvalidModel, match=r"limits\.linear\[0\]: must be a LinearLimit"):
        JointLimits([-1.0], [1.0], ("a",), linear=[(1.0, 0.0, 1.0)])


def test_a_linear_limit_needs_a_name_of_its_own():
    # limit_names name the slack columns and the events: two limits of one name are ambiguous
    with pytest.raises(InvalidModel, match=r"^limits\.linear\[b\]: has the name of another"):
        JointLimits([-1.0] * 3, [1.0] * 3, NAMES, (LinearLimit("b", [1.0, 1.0, 0.0], -1, 1),))
    twice = (LinearLimit("s", [1.0, 1.0, 0.0], -1, 1), LinearLimit("s", [0.0, 1.0, 1.0], -1, 1))
    with pytest.raises(InvalidModel, match=r"^limits\.linear\[s\]: has the name of another"):
        JointLimits([-1.0] * 3, [1.0] * 3, NAMES, twice)


@pytest.mark.parametrize("lower, field, problem", [
    ("0.1", "limits.linear[q1-q2].lower", "must be a number, not a string"),
    (1j, "limits.linear[q1-q2].lower", "must be a real number"),
    (np.inf, "limits.linear[q1-q2]", "an infinite bound must be"),
])
def test_a_linear_limits_bounds_are_numbers(lower, field, problem):
    with pytest.raises(InvalidModel) as info:
        LinearLimit("q1-q2", np.array([1.0, -1.0]), lower, np.inf)
    assert info.value.field == field and problem in info.value.problem
