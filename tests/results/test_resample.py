"""The quintic Hermite interpolant: exact on quintics, scipy's BPoly as oracle, checked input."""

import numpy as np
import pytest
from scipy.interpolate import BPoly

from trajik.exceptions import InvalidInput
from trajik.results.resample import coarse_times, hermite5


def _quintic(t, c):
    powers = np.arange(6)
    q = (t[:, None] ** powers) @ c
    qd = (t[:, None] ** np.clip(powers - 1, 0, None) * powers) @ c
    qdd = (t[:, None] ** np.clip(powers - 2, 0, None) * powers * np.clip(powers - 1, 0, None)) @ c
    return q, qd, qdd


def test_a_quintic_is_reproduced_exactly(rng):
    c = rng.normal(size=(6, 2))
    knots = np.sort(rng.uniform(-1.0, 2.0, size=7))
    t_new = np.linspace(knots[0], knots[-1], 101)
    got = hermite5(knots, *_quintic(knots, c), t_new)
    for have, want in zip(got, _quintic(t_new, c), strict=True):
        np.testing.assert_allclose(have, want, rtol=1e-9, atol=1e-9)


def test_matches_scipy_bpoly_from_derivatives(rng):
    t = np.cumsum(rng.uniform(0.1, 0.5, size=9))
    q, qd, qdd = rng.normal(size=(3, 9, 3))
    t_new = np.sort(rng.uniform(t[0], t[-1], size=200))
    got = hermite5(t, q, qd, qdd, t_new)
    for j in range(3):
        poly = BPoly.from_derivatives(t, np.stack([q[:, j], qd[:, j], qdd[:, j]], axis=1))
        for order in range(3):
            np.testing.assert_allclose(got[order][:, j], poly(t_new, order), rtol=1e-10,
                                       atol=1e-10)


def test_the_samples_themselves_come_back(rng):
    t = np.linspace(0.0, 1.0, 11)
    q, qd, qdd = rng.normal(size=(3, 11, 4))
    got = hermite5(t, q, qd, qdd, t)
    for have, want in zip(got, (q, qd, qdd), strict=True):
        np.testing.assert_allclose(have, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("t", "t_new", "field"), [
    ([0.0, 0.0, 1.0], [0.5], "t"),
    ([0.0, 1.0, 2.0], [2.5], "t_new"),
    ([0.0], [0.0], "t"),
])
def test_bad_input_is_named(t, t_new, field):
    n = len(t)
    with pytest.raises(InvalidInput, match=field):
        hermite5(t, np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2)), t_new)


def test_coarse_times_keep_the_end():
    t = np.linspace(0.0, 1.0, 501)
    np.testing.assert_allclose(coarse_times(t, 0.3), [0.0, 0.3, 0.6, 0.9, 1.0])
    np.testing.assert_allclose(coarse_times(t, 0.25), [0.0, 0.25, 0.5, 0.75, 1.0])
    with pytest.raises(InvalidInput, match="dt"):
        coarse_times(t, 0.0)


@pytest.mark.parametrize(("args", "field"), [
    ((["a", 1.0], None, None), "t"),
    (([0.0, 1.0], np.array([[np.nan], [0.0]]), None), r"q\[0\]\[0\]"),
    (([0.0, 1.0], None, [np.inf]), r"t_new\[0\]"),
])
def test_non_numbers_and_non_finite_samples_are_named(args, field):
    t, q, t_new = args
    zeros = np.zeros((2, 1))
    with pytest.raises(InvalidInput, match=rf"^{field}: "):
        hermite5(t, zeros if q is None else q, zeros, zeros, [0.5] if t_new is None else t_new)


@pytest.mark.parametrize(("dt", "problem"), [
    ("0.01", "must be a number, not a string"),  # was converted
    (True, "must be a number, not a bool"),  # was 1 s
    (1e-12, "is too small for double precision"),  # was a MemoryError in np.arange
])
def test_coarse_times_refuse_what_is_no_time_step(dt, problem):
    with pytest.raises(InvalidInput) as info:
        coarse_times(np.array([0.0, 1.0]), dt)
    assert info.value.field == "dt" and info.value.problem.startswith(problem)


def test_coarse_times_refuse_a_grid_memory_does_not_hold():
    with pytest.raises(InvalidInput, match=r"^dt: gives \d+ samples, which would need .* GB"):
        coarse_times(np.array([0.0, 1e3]), 1e-5, dof=6)


def test_shapes_that_would_broadcast_are_refused():
    t, q = [0.0, 1.0], np.zeros((2, 1))
    with pytest.raises(InvalidInput, match=r"^qd: must have the shape of q \(got \(2, 2\)"):
        hermite5(t, q, np.zeros((2, 2)), q, [0.5])
    with pytest.raises(InvalidInput, match=r"^t_new: must be a time or a 1-D array"):
        hermite5(t, q, q, q, [[0.5]])
