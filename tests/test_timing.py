"""Re-timing under joint limits: every sample within the limits, one of them reached, the path
kept (tool and joints), derivatives consistent, errors recomputed, infeasible limits refused."""

import numpy as np
import pytest

import trajik
from trajik.exceptions import InvalidInput
from trajik.references import Hold, Line, PathReference, Sinusoidal

pytest.importorskip("toppra")  # the timing extra
pytestmark = pytest.mark.timing

from trajik.timing import retime  # noqa: E402

ARM = trajik.presets.puma560_arm()
P0 = ARM.fk(np.zeros(3))[:3, 3]
REF = Hold(PathReference(Line(P0, P0 + 0.5 * np.array([0, 1, -1]) / np.sqrt(2)), Sinusoidal(),
                         duration=0.5), until=0.8)


@pytest.fixture(scope="module")
def fast():
    return trajik.track(ARM, REF, q0=np.zeros(3), dt=0.002, integrator="rk4")


@pytest.fixture(scope="module")
def limits(fast):
    return 0.5 * np.abs(fast.qd).max(axis=0), 0.3 * np.abs(fast.qdd).max(axis=0)


@pytest.fixture(scope="module")
def slow(fast, limits):
    return retime(fast, ARM, REF, velocity=limits[0], acceleration=limits[1])


def _distance_to_polyline(points, vertices):
    """Smallest distance from each point to the polyline through ``vertices`` (brute force)."""
    p0, d = vertices[:-1], np.diff(vertices, axis=0)
    rel = points[:, None, :] - p0[None]
    lam = np.clip(np.einsum("nkj,kj->nk", rel, d) / np.einsum("kj,kj->k", d, d).clip(1e-300),
                  0.0, 1.0)
    return np.linalg.norm(rel - lam[..., None] * d[None], axis=2).min(axis=1)


def test_every_sample_is_within_the_limits_and_one_limit_is_reached(slow, limits):
    ratio_v = np.abs(slow.qd).max(axis=0) / limits[0]
    ratio_a = np.abs(slow.qdd).max(axis=0) / limits[1]
    assert ratio_v.max() <= 1.0 and ratio_a.max() <= 1.0
    # time-optimal: the binding limit is reached, to 0.1 %
    assert max(ratio_v.max(), ratio_a.max()) >= 0.999
    np.testing.assert_allclose(slow.info["retime"]["max_velocity_ratio"], ratio_v)


def test_the_tool_and_joint_paths_are_kept(fast, slow):
    tool_old = ARM.fk(fast.q)[:, :3, 3]
    tool_new = ARM.fk(slow.q)[:, :3, 3]
    assert _distance_to_polyline(tool_new, tool_old).max() < 1e-5
    assert _distance_to_polyline(slow.q, fast.q).max() < 1e-5
    # from the start of the path to its end, the same points
    np.testing.assert_allclose(slow.q[0], fast.q[0], atol=1e-12)
    np.testing.assert_allclose(slow.q[-1], fast.q[-1], atol=1e-9)
    assert slow.info["retime"]["path_deviation_m"] < 1e-5


def test_velocities_and_accelerations_are_the_derivatives(slow):
    dt = slow.t[1] - slow.t[0]
    q, qd, qdd = slow.q[:-1], slow.qd[:-1], slow.qdd[:-1]  # the uniform steps
    fd_v = (q[2:] - q[:-2]) / (2 * dt)
    # |(q(t+h) - q(t-h)) / 2h - q'(t)| <= h max|q''| for any C1 q with bounded q''
    assert np.abs(fd_v - qd[1:-1]).max() <= dt * np.abs(qdd).max()
    assert np.median(np.abs(fd_v - qd[1:-1])) < 1e-5  # and far less where qdd is smooth
    # qdd is piecewise continuous: the path acceleration is constant between TOPP-RA's grid
    # points and jumps at them, so the differences agree to a fraction of its range only
    fd_a = (qd[2:] - qd[:-2]) / (2 * dt)
    diff = np.abs(fd_a - qdd[1:-1]).max(axis=1)
    assert np.median(diff) < 1e-2 * np.abs(qdd).max()


def test_slower_and_the_hold_keeps_its_duration(fast, slow):
    rt = slow.info["retime"]
    assert rt["duration_before_s"] == pytest.approx(0.8)
    assert rt["duration_after_s"] > 0.8
    assert slow.t[-1] == pytest.approx(rt["duration_after_s"])
    np.testing.assert_allclose(np.diff(slow.t)[:-1], 0.002, rtol=1e-9)
    assert 0 < slow.t[-1] - slow.t[-2] <= 0.002 * (1 + 1e-9)

    def at_rest_from(traj):
        moving = np.flatnonzero(np.abs(traj.qd).max(axis=1) > 1e-4)
        return traj.t[-1] - traj.t[moving[-1]]

    assert at_rest_from(slow) == pytest.approx(at_rest_from(fast), abs=0.003)
    [event] = slow.events_of("retimed")
    assert event.severity == "info" and "0.8 s ->" in event.message
    assert slow.status == "ok"


def test_errors_against_the_reference_and_carried_along_agree(fast, slow, limits):
    carried = retime(fast, ARM, velocity=limits[0], acceleration=limits[1])
    np.testing.assert_allclose(carried.q, slow.q, atol=0)
    assert np.abs(carried.e - slow.e).max() < 1e-9
    assert slow.error_norm.max() < 1e-6  # RK4 run on the same path
    # the task value is f(q) at the new samples
    np.testing.assert_allclose(slow.x, ARM.fk(slow.q)[:, :3, 3], atol=1e-14)
    # edot = xd_d(s) sdot - J qd: the reference rate at the new pace
    assert np.abs(slow.edot).max() < 1e-5


def test_the_original_timing_is_never_beaten_by_a_slower_one(fast):
    """The original timing is feasible within its own maxima: the optimum is no longer."""
    motion = fast  # the whole run; the hold keeps its length
    out = retime(motion, ARM, REF, velocity=np.abs(fast.qd).max(axis=0) * 1.0001,
                 acceleration=np.abs(fast.qdd).max(axis=0) * 1.0001)
    assert out.t[-1] <= fast.t[-1] + 0.002


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"velocity": 0.0, "acceleration": 1.0}, "velocity"),
    ({"velocity": -1.0, "acceleration": 1.0}, "velocity"),
    ({"velocity": 1.0, "acceleration": [1.0, np.nan, 1.0]}, "acceleration"),
    ({"velocity": [1.0, 1.0], "acceleration": 1.0}, "velocity"),
    ({"velocity": "fast", "acceleration": 1.0}, "velocity"),
    ({"velocity": 1.0, "acceleration": "robot"}, "acceleration"),  # the PUMA has none
    ({"velocity": "robot", "acceleration": 1.0}, "velocity"),
    ({"velocity": 1.0, "acceleration": 1.0, "dt": 0.0}, "dt"),
    ({"velocity": 1.0, "acceleration": 1.0, "dt": "0.01"}, "dt: must be a number, not a string"),
    ({"velocity": 1.0, "acceleration": 1.0, "dt": 1e-8}, r"dt: gives \d+ samples"),  # MemoryError
])
def test_infeasible_limits_are_refused_by_name(fast, kwargs, field):
    with pytest.raises(InvalidInput, match=f"^{field}"):
        retime(fast, ARM, **kwargs)


def test_a_trajectory_at_rest_is_refused(fast):
    import dataclasses

    still = dataclasses.replace(fast, q=np.zeros_like(fast.q), qd=np.zeros_like(fast.qd),
                                qdd=np.zeros_like(fast.qdd))
    with pytest.raises(InvalidInput, match="does not move"):
        retime(still, ARM, velocity=1.0, acceleration=1.0)
    # rest is relative to the limits, and the message says so: limits of 1e300 make any
    # motion a rest
    with pytest.raises(InvalidInput, match="stay below 1e-06 of the limits"):
        retime(fast, ARM, velocity=1e300, acceleration=1e300)
