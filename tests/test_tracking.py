"""The CLIK laws against their error dynamics, integrator orders, and the solution's identities."""

import numpy as np
import pytest

from trajik import PassageSettings, Tolerances, presets
from trajik.exceptions import (
    InvalidInput,
    InvalidModel,
    InvalidReference,
    InvalidScheme,
    SingularityError,
    StartMismatch,
)
from trajik.kinematics import Task
from trajik.references import Hold, Line, PathReference, Sinusoidal
from trajik.schemes import Scheme
from trajik.tracking import time_grid, track


def puma_line(t_end=1.0):
    arm = presets.puma560_arm()
    start = arm.fk(np.zeros(3))[:3, 3]
    line = Line(start, start + 0.5 * np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0))
    return arm, Hold(PathReference(line, Sinusoidal(), duration=0.5), until=t_end)


Q_OFF = np.array([0.02, -0.03, 0.025])  # a start configuration off the reference


def test_resolved_acceleration_error_follows_its_closed_form():
    # (12): edd + Kd edot + Kp e = 0. Kp = 100, Kd = 20 is critically damped (double root -10):
    # e(t) = (e0 + (edot0 + 10 e0) t) exp(-10 t), per component.
    arm, ref = puma_line()
    traj = track(arm, ref, Scheme("resolved-acceleration", Kp=100.0, Kd=20.0), q0=Q_OFF,
                 dt=0.001, integrator="rk4", tolerances=Tolerances(allow_start_error=True))
    e0, ed0 = traj.e[0], traj.edot[0]
    t = traj.t[:, None]
    expected = (e0 + (ed0 + 10.0 * e0) * t) * np.exp(-10.0 * t)
    assert np.abs(e0).max() > 1e-3  # the test would be empty without an initial error
    np.testing.assert_allclose(traj.e, expected, atol=1e-8)
    assert traj.events_of("start-error")


def test_first_order_inverse_error_decays_exponentially():
    # (6): edot + K e = 0 -> e(t) = e0 exp(-K t)
    arm, ref = puma_line()
    K = 50.0
    traj = track(arm, ref, Scheme("inverse", K=K), q0=Q_OFF, dt=0.001, integrator="rk4",
                 tolerances=Tolerances(allow_start_error=True))
    expected = traj.e[0] * np.exp(-K * traj.t)[:, None]
    np.testing.assert_allclose(traj.e, expected, atol=1e-8)


@pytest.mark.parametrize("integrator, order", [("euler", 1), ("rk4", 4)])
def test_convergence_order(integrator, order):
    arm, ref = puma_line()
    errs = []
    for dt in (0.004, 0.002, 0.001):
        traj = track(arm, ref, Scheme("resolved-acceleration", Kp=100.0, Kd=20.0), q0=np.zeros(3),
                     dt=dt, integrator=integrator)
        errs.append(traj.error_norm.max())
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    np.testing.assert_allclose(np.log2(ratios), order, atol=0.25)


def test_paper_example_error_small_and_null_at_rest():
    arm, ref = puma_line()
    traj = track(arm, ref, Scheme("resolved-acceleration", Kp=100.0, Kd=20.0), q0=np.zeros(3),
                 dt=0.002)
    en = traj.error_norm
    assert traj.status == "ok"
    assert 1e-4 < en.max() < 5e-3  # small, due only to the discrete implementation
    assert en[-1] < 1e-2 * en.max()  # null positional error once the motion has ended
    assert np.all(np.diff(en[traj.t > 0.7]) < 0)  # decaying monotonically while holding


def test_solution_identities():
    # On the RK4 solution of (11): J qd = xd_d - edot and J qdd + Jdot qd = xdd_d + Kd edot + Kp e.
    arm, ref = puma_line()
    traj = track(arm, ref, Scheme("resolved-acceleration", Kp=100.0, Kd=20.0), q0=np.zeros(3),
                 dt=0.001, integrator="rk4")
    s = ref.sample(traj.t)
    J = arm.jacobian(traj.q)[:, :3]
    drift = arm.jdot_qdot(traj.q, traj.qd)[:, :3]
    np.testing.assert_allclose(np.einsum("nij,nj->ni", J, traj.qd), s.xd - traj.edot, atol=1e-12)
    lhs = np.einsum("nij,nj->ni", J, traj.qdd) + drift
    np.testing.assert_allclose(lhs, s.xdd + 20.0 * traj.edot + 100.0 * traj.e, atol=1e-9)
    # and the reported x is the forward kinematics of q
    np.testing.assert_allclose(traj.x, arm.fk(traj.q)[:, :3, 3], atol=1e-15)


def test_first_order_qdd_is_derivative_of_qd():
    arm, ref = puma_line()
    traj = track(arm, ref, Scheme("inverse", K=100.0), q0=np.zeros(3), dt=0.0005,
                 integrator="rk4")
    fd = np.gradient(traj.qd, traj.t, axis=0)
    inner = slice(5, -5)
    np.testing.assert_allclose(traj.qdd[inner], fd[inner], atol=2e-3 * np.abs(fd).max())


def test_transpose_laws_reach_null_positional_error():
    arm, ref = puma_line(t_end=2.0)
    first = track(arm, ref, Scheme("transpose", K=1000.0), q0=np.zeros(3), dt=0.001)
    second = track(arm, ref, Scheme("second-order-transpose", Kp=2000.0, Kd=100.0, Kv=20.0),
                   q0=np.zeros(3), dt=0.001, integrator="rk4")
    for traj in (first, second):
        # bounded tracking error (well below the 0.5 m path) ...
        assert traj.error_norm.max() < 0.25
        # ... and a null positional error once the reference is at rest
        assert traj.error_norm[-1] < 1e-4 * traj.error_norm.max()


def test_redundant_pinv_minimum_norm_and_null_space():
    # The 6R PUMA tracking only the position (m = 3 < n = 6).
    chain = presets.puma560()
    q0 = np.array([0.1, -0.4, 0.3, 0.2, 0.5, 0.1])
    start = chain.fk(q0)[:3, 3]
    end = start + np.array([0.1, 0.05, -0.05])
    ref = Hold(PathReference(Line(start, end), Sinusoidal(), 0.5), 0.6)
    plain = track(chain, ref, Scheme("inverse", inverse="pinv", K=50.0), q0=q0, dt=0.001,
                  task=Task.position_only(), integrator="rk4")
    J = chain.jacobian(plain.q)[:, :3]
    # minimum norm: qd lies in the row space of J
    for Jk, qdk in zip(J[::50], plain.qd[::50], strict=True):
        coef, *_ = np.linalg.lstsq(Jk.T, qdk, rcond=None)
        np.testing.assert_allclose(Jk.T @ coef, qdk, atol=1e-10)
    rest = np.zeros(6)
    nulls = track(chain, ref, Scheme("inverse", inverse="pinv", K=50.0, null_gain=2.0,
                                     q_rest=rest), q0=q0, dt=0.001, task=Task.position_only(),
                  integrator="rk4")
    # the null-space term does not disturb the task ...
    np.testing.assert_allclose(nulls.e, plain.e, atol=1e-7)
    # ... and moves the posture towards q_rest
    assert np.linalg.norm(nulls.q[-1] - rest) < np.linalg.norm(plain.q[-1] - rest) - 0.05


def test_bad_time_steps_are_named():
    with pytest.raises(InvalidScheme, match="^dt: must be positive"):
        time_grid(0.0, 1.0, -0.1)
    with pytest.raises(InvalidScheme, match="dt: does not divide"):
        time_grid(0.0, 1.0, 0.3)


def test_bad_gains_are_named():
    arm, ref = puma_line()
    with pytest.raises(InvalidScheme, match="scheme.Kp"):
        track(arm, ref, Scheme("resolved-acceleration", Kp=-1.0), q0=np.zeros(3), dt=0.002)
    with pytest.raises(InvalidScheme, match="scheme.K: has the wrong length"):
        track(arm, ref, Scheme("inverse", K=[1.0, 2.0]), q0=np.zeros(3), dt=0.002)
    with pytest.raises(InvalidScheme, match="scheme.law: unknown law"):
        Scheme("fastest")
    with pytest.raises(InvalidScheme, match="scheme.damping"):
        Scheme("inverse", inverse="dls")


def test_gains_are_checked_when_the_scheme_is_made():
    with pytest.raises(InvalidScheme, match=r"scheme.Kd\[1\]: gains must be positive"):
        Scheme("resolved-acceleration", Kd=[20.0, 0.0, 20.0])
    with pytest.raises(InvalidScheme, match="scheme.K: must be a number"):
        Scheme("inverse", K="fast")
    Scheme("inverse", K=10.0, Kp=0.0)  # a gain the law does not use is not checked


def test_settings_of_the_wrong_type_are_named():
    arm, ref = puma_line()
    with pytest.raises(InvalidScheme, match="^dt: must be a number"):
        track(arm, ref, q0=np.zeros(3), dt="2 ms")
    with pytest.raises(InvalidScheme, match="^t_end: must be a number"):
        track(arm, ref, q0=np.zeros(3), dt=0.002, t_end="end")
    with pytest.raises(InvalidReference, match="reference: is not a reference"):
        track(arm, np.zeros((10, 3)), q0=np.zeros(3), dt=0.002)
    with pytest.raises(InvalidScheme, match="tolerances.task_error"):
        Tolerances(task_error=0.0)
    with pytest.raises(InvalidScheme, match="tolerances.task_error: must be a number, not a str"):
        Tolerances(task_error="1 cm")
    with pytest.raises(InvalidScheme, match="tolerances.start: must be finite"):
        Tolerances(start=float("nan"))  # NaN would switch the start check off
    with pytest.raises(InvalidScheme, match="passage.admissibility_tolerance"):
        PassageSettings(admissibility_tolerance=float("nan"))
    with pytest.raises(InvalidScheme, match="^scheme: is not a Scheme"):
        track(arm, ref, "eq11", q0=np.zeros(3), dt=0.002)
    with pytest.raises(InvalidInput, match="^chain: is not a Chain"):
        track(None, ref, q0=np.zeros(3), dt=0.002)
    with pytest.raises(InvalidModel, match="^q0: has the wrong shape"):
        track(arm, ref, q0=np.zeros((2, 3)), dt=0.002)
    with pytest.raises(InvalidScheme, match="^passage: must be True, False or a PassageSettings"):
        track(arm, ref, q0=np.zeros(3), dt=0.002, passage="yes")


def test_inputs_that_used_to_run_silently_are_refused():
    arm, ref = puma_line()
    with pytest.raises(InvalidScheme, match="^dt: must be a number, not a bool"):
        track(arm, ref, q0=np.zeros(3), dt=True)  # it used to run with a 1 s step
    with pytest.raises(InvalidModel, match="^q0: "):
        track(arm, ref, q0=np.array([0.0, 0.0, 0.0j]), dt=0.002)  # it used its real part
    with pytest.raises(InvalidModel, match="^q0: "):
        track(arm, ref, q0=[0.0, [0.0], 0.0], dt=0.002)  # ragged
    with pytest.raises(InvalidScheme, match="^dt: gives .* samples, which would need .* GB"):
        track(arm, ref, q0=np.zeros(3), dt=1.0, t_end=1e8)  # before allocating anything
    with pytest.raises(InvalidScheme, match="^dt: is too small for double precision"):
        track(arm, ref, q0=np.zeros(3), dt=0.002, t_end=1e300)
    with pytest.raises(InvalidScheme, match="^dt: is too small for double precision"):
        track(arm, ref, q0=np.zeros(3), dt=1e-300)


@pytest.mark.parametrize("old, new", [
    ("start_tolerance", "Tolerances(start=...)"),
    ("allow_start_error", "Tolerances(allow_start_error=True)"),
    ("error_tolerance", "Tolerances(task_error=...)"),
    ("passage_window", "PassageSettings(window=...)"),
    ("admissibility_tolerance", "PassageSettings(admissibility_tolerance=...)"),
    ("fallback_speed", "PassageSettings(fallback_speed=...)"),
])
def test_keywords_of_earlier_versions_name_their_replacement(old, new):
    arm, ref = puma_line()
    with pytest.raises(InvalidInput, match=f"^{old}: was replaced") as info:
        track(arm, ref, q0=np.zeros(3), dt=0.002, **{old: 1.0})
    assert new in str(info.value)


def test_the_integration_step_checks_its_error_tolerance_too():
    from trajik.integration import integrate, sample_reference

    arm, ref = puma_line()
    sampled = sample_reference(ref, None, 0.002, None, None, "euler")
    with pytest.raises(InvalidScheme, match="^task_error"):
        integrate(arm, Scheme(), sampled, np.zeros(3), np.zeros(3), task_error=float("nan"))


def test_start_far_from_reference_is_reported():
    arm, ref = puma_line()
    with pytest.raises(StartMismatch, match="q0: f\\(q0\\) is 0.0"):
        track(arm, ref, Scheme(), q0=Q_OFF, dt=0.002)


def test_singular_start_is_an_error_not_nans():
    chain = presets.planar2r()
    q0 = np.array([0.3, 0.0])  # fully stretched: singular
    start = chain.fk(q0)[:3, 3]
    end = start - np.array([0.2, 0.1, 0.0])
    ref = Hold(PathReference(Line(start, end), Sinusoidal(), 0.5), 0.5)
    with pytest.raises(SingularityError, match="q0: the task Jacobian is singular"):
        track(chain, ref, Scheme("inverse"), q0=q0, dt=0.001, task=Task.position_only("xy"))


def test_divergence_is_reported_with_time():
    # Resolved rate driving the 2R through its stretched singularity: the run must stop and say
    # where, never write NaN silently.
    chain = presets.planar2r()
    q0 = np.array([0.0, 0.6])
    start = chain.fk(q0)[:3, 3]
    ref = PathReference(Line(start, start + np.array([1.0, 0.0, 0.0])), Sinusoidal(), 1.0)
    traj = track(chain, ref, Scheme("resolved-rate"), q0=q0, dt=0.001,
                 task=Task.position_only("xy"))
    assert traj.status in ("diverged", "events")
    assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.qd))
    if traj.status == "diverged":
        (ev,) = traj.events_of("diverged")
        assert 0.0 < ev.t_start < 1.0


def test_reference_leaving_the_workspace_is_reported():
    # 1.5 m straight out: the PUMA arm reaches about 0.9 m. Whatever the scheme does, the user
    # sees it: diverged with the time, or task-error and near-singular stretches.
    arm = presets.puma560_arm()
    p0 = arm.fk(np.zeros(3))[:3, 3]
    ref = Hold(PathReference(Line(p0, p0 + np.array([1.5, 0.0, 0.0])), Sinusoidal(), 1.0), 1.5)
    exact = track(arm, ref, Scheme(), q0=np.zeros(3), dt=0.002)
    assert exact.status == "diverged" and exact.events_of("diverged")
    dls = track(arm, ref, Scheme("inverse", inverse="dls-adaptive", damping=0.05, threshold=0.05),
                q0=np.zeros(3), dt=0.002)
    assert dls.status == "events"
    (err,) = dls.events_of("task-error")
    assert err.value > 0.3 and 0.2 < err.t_start < 0.6
    assert np.all(np.isfinite(dls.q))
    assert len(dls.events) < 30  # flickering conditions are merged, not listed sample by sample
