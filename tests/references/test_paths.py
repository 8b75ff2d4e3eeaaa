from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import quad

from trajik.exceptions import InvalidReference
from trajik.references import Arc, Ellipse, Line

from ._support import fd_check

RNG = np.random.default_rng(7)


def _unit(v):
    return v / np.linalg.norm(v)


def _arc(seed):
    rng = np.random.default_rng(seed)
    c = rng.normal(size=3)
    n = _unit(rng.normal(size=3))
    r = np.cross(n, rng.normal(size=3))
    return Arc(c, c + r, n, rng.uniform(-5.0, 5.0))


PATHS = [
    Line([0.1, -0.2, 0.3], [0.6, 0.4, -0.5]),
    _arc(1),
    _arc(2),
    Arc.through([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.5]),
    Ellipse([0.0, 0.0, 1.5], [0.7, 0.0, 0.0], [0.0, 0.0, 0.4], -1.5, 1.5),
    Ellipse([0.1, 0.2, 0.3], [1.0, 0.5, 0.0], [0.2, 0.1, 0.9], 2.0, -4.0),
]


@pytest.mark.parametrize("path", PATHS, ids=lambda p: type(p).__name__)
def test_sigma_derivatives_against_finite_differences(path):
    sigma = RNG.uniform(-0.1, 1.1, 50)

    def sample(s):
        pts = path.evaluate(s)
        return SimpleNamespace(x=pts.p, xd=pts.dp, xdd=pts.ddp, xddd=pts.dddp)

    fd_check(sample, sigma)


@pytest.mark.parametrize("path", PATHS, ids=lambda p: type(p).__name__)
def test_length_against_quadrature(path):
    speed = lambda s: float(np.linalg.norm(path.evaluate([s]).dp[0]))  # noqa: E731
    expected, _ = quad(speed, 0.0, 1.0, epsabs=1e-13, epsrel=1e-13, limit=200)
    assert path.length == pytest.approx(expected, rel=1e-11)


def test_line_length_and_ends():
    line = Line([1.0, 2.0, 3.0], [2.0, 4.0, 5.0])
    assert line.length == 3.0
    np.testing.assert_array_equal(line.start_point, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(line.end_point, [2.0, 4.0, 5.0])


def test_arc_length_is_radius_times_angle():
    arc = Arc([0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0], -2.5)
    assert arc.radius == 2.0
    assert arc.length == pytest.approx(5.0)
    pts = arc.evaluate(np.linspace(0, 1, 11)).p
    np.testing.assert_allclose(np.linalg.norm(pts, axis=1), 2.0)
    np.testing.assert_allclose(pts[:, 2], 0.0, atol=1e-15)
    # Positive angle turns positively about the axis: from +y towards -x.
    quarter = Arc([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2).end_point
    np.testing.assert_allclose(quarter, [-1.0, 0.0, 0.0], atol=1e-15)


def test_circular_ellipse_is_a_circle():
    e = Ellipse([0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.0, 0.3], 0.0, 2 * np.pi)
    assert e.length == pytest.approx(2 * np.pi * 0.3, rel=1e-14)


@pytest.mark.parametrize("seed", range(8))
def test_arc_through_three_points(seed):
    rng = np.random.default_rng(seed)
    c, n = rng.normal(size=3), _unit(rng.normal(size=3))
    e1 = _unit(np.cross(n, rng.normal(size=3)))
    e2 = np.cross(n, e1)
    r = rng.uniform(0.1, 2.0)
    angles = np.sort(rng.uniform(0.0, 2 * np.pi, 3))
    angles -= angles[0]  # start at 0; the sweep may exceed π (a major arc)
    p0, pm, p1 = (c + r * (np.cos(a) * e1 + np.sin(a) * e2) for a in angles)
    arc = Arc.through(p0, pm, p1)
    np.testing.assert_allclose(arc.center, c, atol=1e-9)
    assert arc.radius == pytest.approx(r, rel=1e-9)
    assert arc.angle == pytest.approx(angles[2], rel=1e-9)
    np.testing.assert_allclose(arc.start_point, p0, atol=1e-12)
    np.testing.assert_allclose(arc.end_point, p1, atol=1e-9)
    # The middle point is on the swept part, not on the complementary arc.
    sigma = np.linspace(0.0, 1.0, 200001)
    gap = np.min(np.linalg.norm(arc.evaluate(sigma).p - pm, axis=1))
    assert gap < 1e-4 * r


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: Line([np.nan, 0, 0], [1, 0, 0]), "Line.start"),
        (lambda: Line([0, 0], [1, 0, 0]), "Line.start"),
        (lambda: Line([0, 0, 0], [1, 0, 0, 0]), "Line.end"),
        (lambda: Line([0, 0, 0], "abc"), "Line.end"),
        (lambda: Line([1, 2, 3], [1, 2, 3]), "Line.end"),
        (lambda: Arc([0, 0, 0], [1, 0, 0], [0, 0, 0], 1.0), "Arc.axis"),
        (lambda: Arc([0, 0, 0], [0, 0, 0], [0, 0, 1], 1.0), "Arc.start"),
        (lambda: Arc([0, 0, 0], [1, 0, 0.1], [0, 0, 1], 1.0), "Arc.start"),
        (lambda: Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], 0.0), "Arc.angle"),
        (lambda: Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], np.inf), "Arc.angle"),
        (lambda: Arc.through([0, 0, 0], [1, 1, 1], [2, 2, 2]), "Arc.through"),
        (lambda: Arc.through([0, 0, 0], [0, 0, 0], [1, 0, 0]), "Arc.through"),
        (lambda: Arc.through([0, 0, 0], [1, 0, 0], [0, np.nan, 0]), "Arc.through.p1"),
        (lambda: Ellipse([0, 0, 0], [0, 0, 0], [0, 1, 0], 0, 1), "Ellipse.axis_u"),
        (lambda: Ellipse([0, 0, 0], [1, 0, 0], [2, 0, 0], 0, 1), "Ellipse.axis_v"),
        (lambda: Ellipse([0, 0, 0], [1, 0, 0], [0, 1, 0], 1, 1), "Ellipse.angle_end"),
        (lambda: Ellipse([0, 0], [1, 0, 0], [0, 1, 0], 0, 1), "Ellipse.center"),
        (lambda: Line([0, 0, 0], [1, 0, 0]).evaluate([0.5, np.nan]), "sigma[1]"),
    ],
)
def test_bad_input(call, field):
    with pytest.raises(InvalidReference) as info:
        call()
    assert str(info.value).startswith(field)


def test_paths_are_immutable():
    line = Line([0, 0, 0], [1, 0, 0])
    with pytest.raises(AttributeError):
        line.start = np.ones(3)
    with pytest.raises(ValueError):
        line.start[0] = 5.0
