"""The one validation policy: numbers, arrays, rotations, gains, times and the size guard."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajik import validation
from trajik.exceptions import InvalidInput, InvalidReference, ScenarioError
from trajik.references.so3 import exp_so3

# -- real ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("value", [3, 2.5, np.float32(0.25), np.int64(7), np.array(1.5),
                                   Fraction(1, 4)])
def test_real_accepts_every_real_number_type(value):
    assert validation.real(value, "x") == float(value)
    assert type(validation.real(value, "x")) is float


@pytest.mark.parametrize(("value", "kind"), [
    (True, "a bool"), (np.bool_(False), "a bool"), ("0.002", "a string"), (b"1", "a string"),
    (1 + 0j, "a complex number"), (np.complex128(2), "a complex number"), (None, "NoneType"),
    ([1.0], "list"), (np.array([1.0]), "ndarray"),
])
def test_real_refuses_what_is_not_a_real_number_and_says_what_it_got(value, kind):
    with pytest.raises(InvalidInput, match=f"^dt: must be a (real )?number, not {kind}"):
        validation.real(value, "dt")


def test_real_nan_inf_and_sign_policies():
    with pytest.raises(InvalidInput, match="must be finite.*not NaN"):
        validation.real(math.nan, "tol")
    assert math.isnan(validation.real(math.nan, "tol", allow_nan=True))
    with pytest.raises(InvalidInput, match="must be finite"):
        validation.real(-math.inf, "x")
    assert validation.real(math.inf, "x", finite=False) == math.inf
    with pytest.raises(InvalidInput, match="must be positive"):
        validation.real(0.0, "dt", positive=True)
    assert validation.real(0.0, "x", nonnegative=True) == 0.0
    with pytest.raises(InvalidInput, match="must not be negative"):
        validation.real(-1e-300, "x", nonnegative=True)
    with pytest.raises(InvalidInput, match="whole number"):
        validation.real(2.5, "n", integer=True)
    assert validation.real(np.int32(4), "n", integer=True) == 4.0
    with pytest.raises(InvalidInput, match="too large"):
        validation.real(10**400, "x")


def test_errors_are_raised_in_the_callers_domain():
    with pytest.raises(InvalidReference) as info:
        validation.real("1", "duration", error=InvalidReference)
    assert info.value.field == "duration"


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_real_returns_every_finite_float_unchanged(x):
    assert validation.real(x, "x") == x


# -- array --------------------------------------------------------------------------------------


def test_array_aliasing_rule():
    a = np.array([1.0, 2.0, 3.0])
    assert validation.array(a, "q", shape=(3,)) is a  # no copy of a valid float64 array
    b = validation.array(a, "q", shape=(3,), copy=True)
    assert b is not a and not np.shares_memory(a, b) and not b.flags.writeable
    a[0] = 9.0
    assert b[0] == 1.0
    c = validation.array([1, 2, 3], "q", shape=(3,))  # converted: a new float64 array
    assert c.dtype == np.float64 and c.tolist() == [1.0, 2.0, 3.0]
    d = validation.array(np.arange(3, dtype=np.int32), "q", shape=(3,), copy=True)
    assert d.dtype == np.float64 and not d.flags.writeable


@pytest.mark.parametrize(("value", "problem"), [
    ([1 + 1j, 0.0, 0.0], "not complex"),
    (np.array([1.0, 2.0, 3.0]) + 0j, "not complex"),
    ([[0.0, 1.0], [2.0]], "rectangular"),
    (["0.1", "0.2", "0.3"], "not strings"),
    ("0.1", "not a string"),
    ([True, False, True], "not bools"),
    ([None, 1.0, 2.0], "mixed or nested objects"),
    ({"a": 1}, "mixed or nested objects"),
])
def test_array_refuses_non_real_arrays(value, problem):
    with pytest.raises(InvalidInput, match=f"^q0: .*{problem}"):
        validation.array(value, "q0", shape=(3,))


@pytest.mark.parametrize("value", [[[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]],
                                   [0.0, 0.0], 0.0])
def test_array_shapes_are_exact(value):
    # a (2, 3) q0 must not be read as its first row, a (1, 3) not squeezed, a scalar not broadcast
    with pytest.raises(InvalidInput, match="wrong shape"):
        validation.array(value, "q0", shape=(3,))


def test_array_names_the_first_non_finite_entry():
    with pytest.raises(InvalidInput, match=r"^x\[1\]\[2\]: must be finite"):
        validation.array([[0.0, 0.0, 0.0], [0.0, 0.0, np.nan]], "x", shape=(None, 3))
    out = validation.array([np.inf, 0.0], "x", shape=(2,), finite=False)
    assert out[0] == np.inf


# -- rotation, transform ------------------------------------------------------------------------


@given(st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3))
@settings(max_examples=50)
def test_rotation_accepts_every_exponential_of_a_rotation_vector(w):
    R = exp_so3(np.array(w))
    assert np.array_equal(validation.rotation(R, "R"), R)


def test_rotation_tolerance_is_the_stated_one():
    R = exp_so3(np.array([0.3, -0.2, 0.1]))
    just_in = R * (1.0 + 0.25 * validation.ROTATION_TOL)
    validation.rotation(just_in, "R")
    out = R * (1.0 + 10 * validation.ROTATION_TOL)
    with pytest.raises(InvalidInput, match="orthonormal"):
        validation.rotation(out, "R")
    with pytest.raises(InvalidInput, match="proper rotation"):
        validation.rotation(-R, "R")


def test_transform_checks_its_block_and_last_row():
    T = np.eye(4)
    T[:3, :3] = exp_so3(np.array([0.0, 0.0, 1.0]))
    assert validation.transform(T, "tool") is T
    T2 = T.copy()
    T2[3, 0] = 1e-3
    with pytest.raises(InvalidInput, match="last row"):
        validation.transform(T2, "tool")
    T3 = T.copy()
    T3[0, 0] += 1e-6
    with pytest.raises(InvalidInput, match="rotation block"):
        validation.transform(T3, "tool")


# -- gain ---------------------------------------------------------------------------------------


def test_gain_broadcasts_a_scalar_and_owns_its_result():
    vec = np.array([1.0, 2.0, 3.0])
    out = validation.gain(vec, 3, "K")
    assert out.tolist() == [1.0, 2.0, 3.0] and out is not vec
    assert validation.gain(5, 2, "K").tolist() == [5.0, 5.0]
    assert validation.gain([1.0, 2.0], None, "K").shape == (2,)


@pytest.mark.parametrize(("value", "allow_zero", "message"), [
    ("20", False, r"^Kd: must be a number or a list of numbers, not a string"),
    (True, False, r"^Kd: must be a number or a list of numbers, not a bool"),
    ([1.0, 2.0], False, r"^Kd: has the wrong length \(got 2;"),
    (-1, False, r"^Kd: gains must be positive \(got -1;"),
    (0.0, False, r"^Kd: gains must be positive"),
    ([1.0, 0.0, 1.0], True, None),
    ([1.0, -0.0, -1.0], True, r"^Kd\[2\]: gains must be non-negative"),
    ([1.0, np.nan, 1.0], False, r"^Kd\[1\]: gains must be finite"),
    (math.inf, False, r"^Kd: gains must be finite"),
    ([1.0, 1j, 1.0], False, "not complex"),
    ([[0.0, 0.0], [0.0, 0.0, 0.0]], False, "rectangular"),
    ([[1.0, 1.0, 1.0]], False, "wrong shape"),
])
def test_gain_policy(value, allow_zero, message):
    if message is None:
        assert validation.gain(value, 3, "Kd", allow_zero=allow_zero).shape == (3,)
        return
    with pytest.raises(ScenarioError, match=message):
        validation.gain(value, 3, "Kd", allow_zero=allow_zero, error=ScenarioError)


# -- times --------------------------------------------------------------------------------------


def test_time_step_floor_follows_the_largest_time():
    assert validation.time_step(1e-9, "dt") == 1e-9
    with pytest.raises(InvalidInput, match="too small"):
        validation.time_step(1e-10, "dt")
    # beside t = 1e6 s a double resolves ~1e-10 s; the floor keeps ~7 digits of dt
    with pytest.raises(InvalidInput, match="too small"):
        validation.time_step(1e-4, "dt", largest_time=1e6)
    t, dt = 1e6, validation.time_step(1e-2, "dt", largest_time=1e6)
    assert abs(((t + dt) - t) - dt) < 1e-7 * dt
    with pytest.raises(InvalidInput, match="must be a number, not a bool"):
        validation.time_step(True, "dt")
    with pytest.raises(InvalidInput, match="too long"):
        validation.time_step(1e300, "duration")
    assert validation.time_step(validation.MAX_SPAN_S, "duration") == 1e9


def test_times_scalar_shape_and_order():
    assert validation.times(np.float64(2.0)).shape == (1,)
    with pytest.raises(InvalidInput, match="wrong shape"):
        validation.times([[0.0, 1.0]])
    with pytest.raises(InvalidInput, match=r"^t\[2\]: is earlier"):
        validation.times([0.0, 1.0, 0.5], increasing=True)
    with pytest.raises(InvalidInput, match=r"^t\[1\]: is too close"):
        validation.times([0.0, 1e-300, 1.0], increasing=True)
    assert validation.times([0.0, 1.0, 0.5]).tolist() == [0.0, 1.0, 0.5]  # order not asked


# -- guard_samples ------------------------------------------------------------------------------


def test_guard_samples_states_the_memory_it_would_need():
    validation.guard_samples(10**6, 1000, "dt")  # 1 GB: allowed
    with pytest.raises(InvalidInput) as info:
        validation.guard_samples(10**8, 200, "dt")
    assert info.value.field == "dt"
    assert "would need 20 GB of memory" in str(info.value)
    with pytest.raises(InvalidInput, match=r"gives 1e\+300 samples, which would need 1e\+294 GB"):
        validation.guard_samples(10**300, 1000, "t_end")


@pytest.mark.parametrize("value, kind", [("no", "a string"), (1, "a number"),
                                         (0.0, "a number"), (None, "NoneType")])
def test_flag_takes_only_true_or_false(value, kind):
    assert validation.flag(np.bool_(False), "overwrite") is False
    with pytest.raises(InvalidInput) as info:
        validation.flag(value, "overwrite")
    assert info.value.field == "overwrite"
    assert info.value.problem == f"must be True or False, not {kind}"
