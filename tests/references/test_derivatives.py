"""Every vector reference: xd, xdd, xddd against central differences of the derivative below."""

import numpy as np
import pytest

from trajik.references import (
    Arc,
    ConstantVector,
    Ellipse,
    FormulaReference,
    HalfSine,
    Hold,
    Line,
    Linear,
    PathReference,
    Quintic,
    SampledReference,
    Sinusoidal,
    Trapezoidal,
)

from ._support import fd_check, interior_times

PROFILES = [Sinusoidal(), HalfSine(), Trapezoidal(), Trapezoidal(0.4), Quintic(), Linear()]
PATHS = [
    Line([0.4521, -0.15005, 0.4318], [0.4521, 0.2035, 0.0782]),
    Arc([0.0, 0.5, 0.3], [0.3, 0.5, 0.3], [0.0, 1.0, 1.0], 4.0),
    Ellipse([0.0, 0.0, 1.5], [0.7, 0.0, 0.0], [0.0, 0.0, 0.4], -1.5, 1.5),
]
PAPER_27 = [
    "0.7*sin(0.5*t - 1.5)",
    "-0.8",
    "1.5 - 0.4*cos(0.5*t - 1.5)",
    "-165 + 25*t",
    "180",
    "180",
]


def _path_cases():
    for path in PATHS:
        for profile in PROFILES:
            ref = PathReference(path, profile, duration=0.5, t_start=0.2)
            yield pytest.param(ref, profile.breakpoints, id=f"{type(path).__name__}-{profile!r}")


def _sampled_cases():
    t = np.linspace(0.0, 2.0, 41)
    x = np.column_stack([np.sin(2 * t), np.exp(-t), t**3])
    yield pytest.param(SampledReference.from_arrays(t, x), (), id="quintic-spline")
    # A cubic's jerk jumps at the knots (the data times): keep the stencils off them.
    knots = tuple(t[1:-1] / 2.0)
    yield pytest.param(SampledReference.from_arrays(t, x, degree=3), knots, id="cubic-spline")
    yield pytest.param(SampledReference.from_arrays(t, x, smoothing=1e-4), knots, id="smoothing")


CASES = [
    *_path_cases(),
    *_sampled_cases(),
    pytest.param(
        FormulaReference(PAPER_27, t_end=6.0, degrees=[False] * 3 + [True] * 3), (), id="paper-27"
    ),
    pytest.param(
        FormulaReference(["exp(-t)*sin(3*t)", "t^3 - 2*t", "atan2(t, 2) + sqrt(1 + t**2)"], 2.0),
        (),
        id="formula",
    ),
    pytest.param(Hold(FormulaReference(["cos(t)", "t**4"], 1.0), until=2.0), (), id="hold"),
    pytest.param(ConstantVector([1.0, -2.0]), (), id="constant"),
]


@pytest.mark.parametrize(("ref", "breakpoints"), CASES)
def test_derivatives(ref, breakpoints):
    span = ref.duration if ref.duration > 0 else 1.0
    t = interior_times(ref.t_start, ref.t_start + span, breakpoints, seed=3)
    fd_check(ref.sample, t)


@pytest.mark.parametrize(("ref", "breakpoints"), CASES)
def test_shapes_and_rest_after_the_end(ref, breakpoints):
    s = ref.sample(np.array([ref.t_start, 0.5 * (ref.t_start + ref.t_end), ref.t_end + 1.0]))
    for arr in (s.x, s.xd, s.xdd, s.xddd):
        assert arr.shape == (3, ref.dim)
    if not isinstance(ref, FormulaReference):
        end = ref.sample([ref.t_end])
        np.testing.assert_allclose(s.x[2], end.x[0], atol=1e-14)
        for arr in (s.xd, s.xdd, s.xddd):
            np.testing.assert_array_equal(arr[2], 0.0)


def test_empty_and_scalar_times():
    ref = PathReference(PATHS[0], Sinusoidal(), 1.0)
    assert ref.sample([]).x.shape == (0, 3)
    assert ref.sample(0.3).x.shape == (1, 3)
