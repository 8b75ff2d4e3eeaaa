"""Singular crossings: detection, type, admissibility; inadmissible crossings are never forced."""

from types import SimpleNamespace

import numpy as np
import pytest
import scipy.optimize as so

from trajik import Scheme, presets, solve_ik, track
from trajik.kinematics import Task
from trajik.references import Samples
from trajik.singular import JointPathReference, irb6, polynomial_path
from trajik.singular.analysis import analyze


class Ellipse27:
    """The paper's reference (27), optionally shifted in y1 (m)."""

    t_start, t_end = 0.0, 6.0

    def __init__(self, shift=0.0):
        self.shift = shift

    def sample(self, t):
        y, yd, ydd, yddd = irb6.example27_reference(np.atleast_1d(t))
        y = y.copy()
        y[:, 0] += self.shift
        return Samples(np.atleast_1d(t), y, yd, ydd, yddd)


CHAIN = presets.irb6_on_track()
CHART = presets.irb6_chart()


def _start(ref):
    t = np.array([0.0, 0.001])
    q_nf = irb6.solve_normal_form(t, *irb6.example27_reference(t)).q[0]
    return solve_ik(CHAIN, CHART, ref.sample(np.array([0.0])).x[0], q_nf).q


def test_irb6_ellipse_crossing_is_kernel_tangent_and_admissible():
    ref = Ellipse27()
    report = analyze(CHAIN, ref, CHART, q0=_start(ref), dt=0.01)
    (c,) = report.crossings
    assert c.kind == "kernel-tangent" and c.admissible and c.converged
    assert c.t == pytest.approx(3.0, abs=1e-9)
    assert c.q[1] == pytest.approx(np.pi / 2, abs=1e-9)  # q2 = 90 deg
    assert abs(c.rho_p) < 1e-12
    assert c.corank == 1
    J = CHART.jacobian(CHAIN, c.q)
    np.testing.assert_allclose(J @ c.v, 0.0, atol=1e-12)
    np.testing.assert_allclose(c.u @ J, 0.0, atol=1e-12)


def test_shifted_ellipse_is_inadmissible_position_level():
    # The 1 cm shift leaves the reference velocity unchanged: only a position-level test sees it.
    ref = Ellipse27(0.01)
    report = analyze(CHAIN, ref, CHART, q0=_start(ref), dt=0.01)
    (c,) = report.crossings
    assert c.kind == "kernel-tangent" and not c.admissible
    assert c.t == pytest.approx(3.0, abs=0.05)
    assert 0.005 < abs(c.rho_p) <= 0.0101  # the 1 cm seen through u
    assert not report.admissible


def test_inadmissible_crossing_is_not_forced():
    ref = Ellipse27(0.01)
    traj = track(CHAIN, ref, Scheme("inverse", K=50.0), q0=_start(ref), dt=0.001, task=CHART,
                 integrator="rk4", passage=True)
    (ev,) = traj.events_of("inadmissible-crossing")
    assert ev.t_start == pytest.approx(3.0, abs=0.05)
    assert "fell back to damped least squares" in ev.message
    assert not traj.events_of("singular-crossing")
    # bounded joints (no winding through hundreds of degrees) and an honest task error
    assert np.abs(traj.qd).max() < 2.0
    assert 1e-3 < traj.error_norm.max() < 0.05
    assert traj.status == "events"
    assert traj.info["singularities"]["admissible"] is False


def test_fold_crossing_of_a_known_path_is_admissible():
    chain = presets.planar2r()
    task = Task.position_only("xy")
    ref = JointPathReference(chain, task, polynomial_path([[0.3, 0.7], [0.2, -1.0], [0.4, -0.8]]),
                             1.0)
    report = analyze(chain, ref, task, q0=ref.joints([0.0])[0][0], dt=0.005)
    (c,) = report.crossings
    assert c.kind == "fold" and c.admissible
    assert c.t == pytest.approx(0.5, abs=1e-3)


def test_puma_elbow_fold_contact_is_found_where_the_path_crosses():
    # x_d = f(q*(t)) with q3* crossing the elbow singularity at t = 0.5 s: the reference touches
    # the fold's image tangentially (a double root of the contact equations).
    arm = presets.puma560_arm()
    task = Task.position_only()
    q3s = so.brentq(lambda q3: np.linalg.det(arm.jacobian([0.2, -0.3, q3])[:3]), -1.7, -1.2)
    path = polynomial_path([[0.2, -0.3, q3s - 0.2], [0.3, 0.2, 0.2], [-0.3, 0.5, 0.4]])
    ref = JointPathReference(arm, task, path, 1.0)
    report = analyze(arm, ref, task, q0=ref.joints([0.0])[0][0], dt=0.005)
    (c,) = report.crossings
    assert c.kind == "fold" and c.converged and c.admissible
    assert c.t == pytest.approx(0.5, abs=1e-9)
    np.testing.assert_allclose(c.q, path(np.array([0.5]))[0][0], atol=1e-7)


def test_fold_reference_inside_the_image_turns_back():
    # q2* = 0.7 - 1.4 t + t^2 stays above 0.21: near the fold, never on it.
    chain = presets.planar2r()
    task = Task.position_only("xy")
    ref = JointPathReference(chain, task, polynomial_path([[0.3, 0.7], [0.2, -1.4], [0.0, 1.0]]),
                             1.0)
    report = analyze(chain, ref, task, q0=ref.joints([0.0])[0][0], dt=0.005,
                     sigma_threshold=0.5)
    assert report.admissible
    assert all(not c.converged or c.admissible for c in report.crossings)


def test_analysis_needs_a_square_task():
    chain = presets.puma560()
    ref = SimpleNamespace(t_start=0.0, t_end=1.0)
    with pytest.raises(Exception, match="square task Jacobian"):
        analyze(chain, ref, Task.position_only(), q0=np.zeros(6))


def test_irb6_pose_task_reports_the_wrist_singularity():
    # Tracking the SE(3) pose instead of the chart (3): at q5 = 0 the geometric Jacobian loses
    # rank (only q6 - q2 is fixed) and trajik says so instead of inverting it.
    from trajik.exceptions import SingularityError
    from trajik.references import ConstantOrientation, ConstantVector, PoseFromParts

    q = np.array([0.5, 0.3, np.deg2rad(80), np.deg2rad(-10), 0.0, 0.0])
    T = CHAIN.fk(q)
    ref = PoseFromParts(ConstantVector(T[:3, 3], t_end=1.0), ConstantOrientation(T[:3, :3]))
    assert np.linalg.matrix_rank(CHAIN.jacobian(q), tol=1e-9) == 5
    with pytest.raises(SingularityError, match="q0: the task Jacobian is singular"):
        track(CHAIN, ref, Scheme("inverse"), q0=q, dt=0.01, task=Task.pose())
    # the chart is regular there
    assert abs(np.linalg.det(CHART.jacobian(CHAIN, q))) > 1e-3


@pytest.mark.parametrize("t_start", [0.0, 0.0005], ids=["grid-hits-t0", "grid-straddles-t0"])
def test_plain_resolved_rate_fails_at_the_crossing_and_says_so(t_start):
    # On the straddling grid an RK4 stage lands on t0 = 3 s and throws q within one step while
    # the sampled velocities stay moderate: the failure must still be reported, with its time.
    from trajik.demos import solve_example27

    traj = solve_example27("resolved-rate", t_start=t_start, t_end=t_start + 5.999)
    assert traj.status == "diverged"
    (ev,) = traj.events_of("diverged")
    assert ev.t_start == pytest.approx(3.0, abs=1e-3)
    assert traj.t[-1] < 3.0 and np.all(np.isfinite(traj.q))


class Shifted:
    """A reference moved by a constant vector (its velocity unchanged)."""

    def __init__(self, ref, offset):
        self.ref, self.offset = ref, np.asarray(offset, float)
        self.t_start, self.t_end = ref.t_start, ref.t_end

    def sample(self, t):
        s = self.ref.sample(t)
        return Samples(s.t, s.x + self.offset, s.xd, s.xdd, None)


def _stretched_2r():
    # q2* crosses 0 (the arm stretched: the image's boundary is the circle of radius 1.7 m)
    chain = presets.planar2r()
    task = Task.position_only("xy")
    ref = JointPathReference(chain, task, polynomial_path([[0.3, 0.15], [0.2, -0.5],
                                                            [0.4, 0.2]]), 1.0)
    t0 = float(so.brentq(lambda t: ref.joints([t])[0][0, 1], 0.1, 0.9))
    return chain, task, ref, t0


@pytest.mark.parametrize("delta", [1e-3, 1e-4, 1e-5])
def test_a_fold_reference_outside_the_image_is_caught(delta):
    chain, task, ref, t0 = _stretched_2r()
    x0 = ref.sample(np.array([t0])).x[0]
    out = Shifted(ref, delta * x0 / np.linalg.norm(x0))  # radially outward: out of reach
    report = analyze(chain, out, task, q0=_reach(chain, task, out), dt=0.005)
    (c,) = report.crossings
    assert c.kind == "fold" and not c.admissible and c.converged
    assert abs(c.rho_p) == pytest.approx(delta, rel=0.05)  # the distance seen through u
    assert c.margin > 10  # not a close call
    # it enters the singular image before the tangency: rho_v is the speed it leaves at
    assert c.t < t0 and abs(c.rho_v) > c.resolution_v
    assert "leaves the image" in c.note and "times" in c.note


def test_a_fold_reference_just_inside_the_image_turns_back():
    chain, task, ref, t0 = _stretched_2r()
    x0 = ref.sample(np.array([t0])).x[0]
    inside = Shifted(ref, -1e-4 * x0 / np.linalg.norm(x0))
    report = analyze(chain, inside, task, q0=_reach(chain, task, inside), dt=0.005)
    (c,) = report.crossings
    assert c.admissible and not c.converged and "turns back" in c.note
    assert c.t == pytest.approx(t0, abs=1e-6)  # the tangency


def _reach(chain, task, ref):
    from trajik.schemes import solve_ik

    return solve_ik(chain, task, ref.sample(np.array([0.0])).x[0], np.array([0.3, 0.15])).q


@pytest.mark.parametrize("shift", [1e-3, 3e-3])
def test_small_shifts_of_the_ellipse_are_still_inadmissible(shift):
    ref = Ellipse27(shift)
    report = analyze(CHAIN, ref, CHART, q0=_start(ref), dt=0.005)
    (c,) = report.crossings
    assert c.kind == "kernel-tangent" and not c.admissible
    assert c.margin > 100
    assert f"{c.margin:.3g} times" in c.note


def test_the_admissible_ellipse_is_far_from_the_verdicts_edge():
    ref = Ellipse27()
    (c,) = analyze(CHAIN, ref, CHART, q0=_start(ref), dt=0.005).crossings
    assert c.admissible and c.margin < 1e-3 and c.t_uncertainty < 1e-9
