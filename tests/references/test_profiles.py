import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import quad

from trajik.exceptions import InvalidReference
from trajik.references import (
    PROFILES,
    HalfSine,
    Line,
    Linear,
    PathReference,
    Quintic,
    Sinusoidal,
    Trapezoidal,
    profile_from_name,
)

from ._support import fd_check, interior_times

REST_TO_REST = [
    Sinusoidal(),
    HalfSine(),
    Quintic(),
    Trapezoidal(),
    Trapezoidal(0.1),
    Trapezoidal(0.5),
]
ALL = [*REST_TO_REST, Linear()]


@pytest.mark.parametrize("profile", ALL, ids=repr)
def test_end_values(profile):
    g = profile.law([0.0, 1.0])
    np.testing.assert_allclose(g.s, [0.0, 1.0], atol=1e-15)


@pytest.mark.parametrize("profile", REST_TO_REST, ids=repr)
def test_rest_at_both_ends(profile):
    g = profile.law([0.0, 1.0])
    np.testing.assert_allclose(g.sd, [0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("profile", ALL, ids=repr)
def test_holds_outside(profile):
    g = profile.timing([-1.0, 2.5, 3.0, 10.0], duration=0.5, t_start=2.0)
    np.testing.assert_array_equal(g.s, [0.0, 1.0, 1.0, 1.0])
    for d in (g.sd, g.sdd, g.sddd):
        np.testing.assert_array_equal(d[[0, 2, 3]], 0.0)


@pytest.mark.parametrize("profile", ALL, ids=repr)
def test_speed_integrates_to_one(profile):
    T, t0 = 0.7, -0.3
    total, _ = quad(
        lambda t: float(profile.timing([t], T, t0).sd[0]),
        t0,
        t0 + T,
        points=[t0 + T * b for b in profile.breakpoints] or None,
        epsabs=1e-13,
    )
    assert total == pytest.approx(1.0, abs=1e-10)


@pytest.mark.parametrize("profile", ALL, ids=repr)
def test_derivatives_against_finite_differences(profile):
    T, t0 = 0.8, 0.25
    t = interior_times(t0, t0 + T, profile.breakpoints, seed=1)

    def sample(times):
        g = profile.timing(times, T, t0)
        return SimpleNamespace(x=g.s, xd=g.sd, xdd=g.sdd, xddd=g.sddd)

    fd_check(sample, t)


@pytest.mark.parametrize("profile", ALL, ids=repr)
def test_peak_rate(profile):
    g = profile.law(np.linspace(0.0, 1.0, 20001))
    assert float(np.max(g.sd)) == pytest.approx(profile.peak_rate, rel=1e-7)


def test_closed_forms():
    tau = np.random.default_rng(2).uniform(0, 1, 50)
    np.testing.assert_allclose(Sinusoidal().law(tau).s, tau - np.sin(2 * np.pi * tau) / (2 * np.pi))
    np.testing.assert_allclose(HalfSine().law(tau).sd, 0.5 * np.pi * np.sin(np.pi * tau))
    np.testing.assert_allclose(Quintic().law(tau).s, 10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    np.testing.assert_allclose(Linear().law(tau).s, tau)


def test_trapezoid_phases():
    f = 0.2
    prof = Trapezoidal(f)
    acc = 1.0 / (f * (1.0 - f))
    g = prof.law([0.1, 0.5, 0.9])
    np.testing.assert_allclose(g.sdd, [acc, 0.0, -acc])
    np.testing.assert_allclose(g.sd[1], 1.0 / (1.0 - f))
    np.testing.assert_array_equal(g.sddd, 0.0)
    assert prof.breakpoints == (0.2, 0.8)
    # Position is continuous across both corners.
    eps = 1e-12
    lo, hi = prof.law([f - eps, f + eps]).s
    assert hi - lo == pytest.approx(0.0, abs=1e-10)


def test_seed001_sinusoidal_line():
    """theory.md §2: L = 0.5 m in T = 0.5 s, sdot = (L/T)(1 - cos 2πt/T), peak 2L/T at T/2."""
    L, T = 0.5, 0.5
    direction = np.array([0.0, 1.0, -1.0]) / math.sqrt(2.0)
    start = np.array([0.4521, -0.15005, 0.4318])
    ref = PathReference(Line(start, start + L * direction), Sinusoidal(), T)
    t = np.linspace(0.0, T, 5001)
    speed = np.linalg.norm(ref.sample(t).xd, axis=1)
    np.testing.assert_allclose(speed, (L / T) * (1.0 - np.cos(2 * np.pi * t / T)), atol=1e-12)
    assert t[np.argmax(speed)] == pytest.approx(T / 2)
    assert float(np.max(speed)) == pytest.approx(2.0, rel=1e-12)
    s = ref.sample([0.0, T])
    np.testing.assert_allclose(s.xd, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.xdd, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.x[1], start + L * direction, atol=1e-15)


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_registry_names(name):
    assert profile_from_name(name).name == name
    assert isinstance(profile_from_name(name.upper().replace("-", "_")), PROFILES[name])


def test_registry_parameters():
    assert profile_from_name("trapezoidal", accel_fraction=0.1) == Trapezoidal(0.1)


def test_registry_unknown_name_lists_the_valid_ones():
    with pytest.raises(InvalidReference, match="profile") as info:
        profile_from_name("cubic")
    for name in PROFILES:
        assert name in str(info.value)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: profile_from_name("quintic", accel_fraction=0.1), "profile.quintic"),
        (lambda: profile_from_name(3), "profile"),
        (lambda: Trapezoidal(0.0), "accel_fraction"),
        (lambda: Trapezoidal(0.6), "accel_fraction"),
        (lambda: Trapezoidal(float("nan")), "accel_fraction"),
        (lambda: Sinusoidal().timing([0.0], duration=-1.0), "duration"),
        (lambda: Sinusoidal().timing([0.0], duration=0.0), "duration"),
        (lambda: Sinusoidal().timing([0.0], duration=True), "duration"),
        (lambda: Sinusoidal().timing([0.0, np.inf], duration=1.0), "t[1]"),
        (lambda: Sinusoidal().law([[0.0]]), "tau"),
    ],
)
def test_bad_input(call, field):
    with pytest.raises(InvalidReference) as info:
        call()
    assert str(info.value).startswith(field)
