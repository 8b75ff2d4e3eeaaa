"""Generic singular passage (docs/theory.md §4.1) against known answers: x_d = f(q*(t))."""

import dataclasses

import numpy as np
import pytest
import scipy.optimize as so

from trajik import presets
from trajik.kinematics import Task
from trajik.schemes import Scheme
from trajik.singular.generated import JointPathReference, polynomial_path
from trajik.tracking import track


def _puma_elbow_q3():
    arm = presets.puma560_arm()
    return so.brentq(lambda q3: np.linalg.det(arm.jacobian([0.2, -0.3, q3])[:3]), -1.7, -1.2)


def _cases():
    # Joint paths with a quadratic term (Euler would integrate a linear one exactly), each
    # crossing its singular set transversally at t = 0.5 s.
    q3s = _puma_elbow_q3()
    return {
        "2R fold": (presets.planar2r(), Task.position_only("xy"),
                    [[0.3, 0.7], [0.2, -1.0], [0.4, -0.8]]),
        "PUMA elbow fold": (presets.puma560_arm(), Task.position_only(),
                            [[0.2, -0.3, q3s - 0.2], [0.3, 0.2, 0.2], [-0.3, 0.5, 0.4]]),
        "PUMA wrist": (presets.puma560(), Task.euler("ZYX"),
                       [[0.1, -0.5, 0.4, 0.3, -0.25, 0.2], [0.2, 0.3, -0.2, 0.4, 0.2, -0.3],
                        [0.3, -0.2, 0.3, -0.5, 0.6, 0.4]]),
    }


CASES = _cases()


def _solve(name, scheme, dt, offset, integrator="rk4", **kw):
    chain, task, coef = CASES[name]
    ref = JointPathReference(chain, task, polynomial_path(coef), 1.0)
    ts = offset * dt
    q0, qd0, _ = (a[0] for a in ref.joints([ts]))
    te = 1.0 - dt + ts if offset else 1.0
    traj = track(chain, ref, scheme, q0=q0, qd0=qd0, dt=dt, task=task, integrator=integrator,
                 t_start=ts, t_end=te, **kw)
    return traj, ref.joints(traj.t)[0]


def test_the_generated_paths_do_cross_a_singularity():
    for chain, task, coef in CASES.values():
        q = polynomial_path(coef)(np.array([0.4, 0.6]))[0]
        dets = [np.linalg.det(task.jacobian(chain, qk)) for qk in q]
        assert dets[0] * dets[1] < 0


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("offset", [0.0, 0.5], ids=["grid-hits", "grid-straddles"])
@pytest.mark.parametrize("scheme", [Scheme("inverse", K=50.0),
                                    Scheme("resolved-acceleration", Kp=100.0, Kd=20.0)],
                         ids=["first-order", "second-order"])
def test_passage_reproduces_known_answer_rk4(name, offset, scheme):
    traj, q_star = _solve(name, scheme, 0.001, offset, passage=True)
    qd_star = polynomial_path(CASES[name][2])(traj.t)[1]
    assert np.abs(traj.q - q_star).max() < 3e-8  # measured <= 7.6e-9 rad
    assert np.abs(traj.qd - qd_star).max() < 1e-5  # measured <= 2.9e-6 rad/s
    (crossing,) = traj.events_of("singular-crossing")
    assert crossing.value == pytest.approx(0.5, abs=2e-3)
    assert "crossed sigma = 0" in crossing.message


@pytest.mark.parametrize("name", list(CASES))
def test_passage_first_order_euler(name):
    traj, q_star = _solve(name, Scheme("inverse", K=50.0), 0.001, 0.5, integrator="euler",
                          passage=True)
    assert np.abs(traj.q - q_star).max() < 1e-3


def _dls_and_passage(name):
    dls, q_star = _solve(name, Scheme("inverse", inverse="dls-adaptive", K=50.0, damping=0.05,
                                      threshold=0.05), 0.001, 0.5)
    passage, _ = _solve(name, Scheme("inverse", K=50.0), 0.001, 0.5, passage=True)
    return dls, passage, q_star


def test_dls_bounces_at_the_2r_fold_where_the_passage_crosses():
    dls, passage, q_star = _dls_and_passage("2R fold")
    chain, task, _ = CASES["2R fold"]
    det_star = np.linalg.det(task.jacobian(chain, q_star[-1]))
    assert np.sign(np.linalg.det(task.jacobian(chain, passage.q[-1]))) == np.sign(det_star)
    assert np.sign(np.linalg.det(task.jacobian(chain, dls.q[-1]))) != np.sign(det_star)
    assert np.abs(dls.q - q_star).max() > 1e-1


@pytest.mark.parametrize("name", list(CASES))
def test_passage_beats_dls_by_orders_of_magnitude(name):
    dls, passage, q_star = _dls_and_passage(name)
    assert np.abs(passage.q - q_star).max() * 1e3 < np.abs(dls.q - q_star).max()


def test_fold_reports_the_other_root():
    traj, _ = _solve("2R fold", Scheme("inverse", K=50.0), 0.001, 0.5, passage=True)
    (crossing,) = traj.events_of("singular-crossing")
    assert "other root" in crossing.message and "velocity-reversing" in crossing.message


def test_euler_second_order_keeps_the_branch_through_the_puma_elbow_fold():
    # Forward Euler with the second-order law lags the reference by ~1e-4 near the fold, and
    # its sigma turns back short of zero: left to itself it would take the velocity-reversing
    # branch (also exact for the task, 0.5 rad away). The band is held open around the
    # crossing the analysis predicted, so the run keeps the branch, to Euler's accuracy.
    scheme = Scheme("resolved-acceleration", Kp=100.0, Kd=20.0)
    euler, q_star = _solve("PUMA elbow fold", scheme, 0.001, 0.0, integrator="euler",
                           passage=True)
    assert np.abs(euler.q - q_star).max() < 1e-2
    (crossing,) = euler.events_of("singular-crossing")
    assert crossing.value == pytest.approx(0.5, abs=0.02)  # the lagging state crosses late
    assert not euler.events_of("missed-crossing")
    rk4, q_star = _solve("PUMA elbow fold", scheme, 0.001, 0.0, passage=True)
    assert np.abs(rk4.q - q_star).max() < 5e-6 and not rk4.events_of("missed-crossing")


def test_a_crossing_the_run_did_not_pass_is_reported():
    # the safety net behind the band: a predicted crossing with no singular-crossing event of
    # the run near it is a warning that names the fix
    from types import SimpleNamespace

    from trajik.singular.passage import _missed_crossings

    scheme = Scheme("resolved-acceleration", Kp=100.0, Kd=20.0)
    traj, _ = _solve("PUMA elbow fold", scheme, 0.001, 0.0, integrator="euler", passage=True)
    turned_back = dataclasses.replace(traj, events=())
    crossing = SimpleNamespace(t=0.5, kind="fold", admissible=True, converged=True)
    (missed,) = _missed_crossings(turned_back, [crossing], 0.001, "euler", scheme)
    assert missed.kind == "missed-crossing" and missed.t_start == pytest.approx(0.5, abs=1e-3)
    assert "integrator='rk4'" in missed.message
    assert not _missed_crossings(traj, [crossing], 0.001, "euler", scheme)


def _shifted_ellipse(remedy):
    from trajik.demos.irb6 import Example27
    from trajik.schemes import solve_ik
    from trajik.singular import irb6
    from trajik.singular.passage import PassageSettings

    chain, chart = presets.irb6_on_track(), presets.irb6_chart()
    ref = Example27(shift_y1=0.01)
    t = np.array([0.0])
    q0 = solve_ik(chain, chart, ref.sample(t).x[0],
                  irb6.solve_normal_form(t, *irb6.example27_reference(t)).q[0]).q
    return track(chain, ref, Scheme("inverse", K=50.0), q0=q0, dt=0.001, task=chart,
                 integrator="rk4", passage=PassageSettings(remedy=remedy))


def test_the_reduced_task_drops_u_near_an_inadmissible_crossing_and_restores_it():
    traj = _shifted_ellipse("reduce")
    (ev,) = traj.events_of("inadmissible-crossing")
    assert "reduced by its component along u" in ev.message and "restored" in ev.message
    assert ev.t_start < 3.0 < ev.t_end
    assert not traj.events_of("singular-crossing") and traj.status == "events"
    a, _b = traj.info["fallback"]["windows"][0]
    err = traj.error_norm
    # the full task is tracked exactly before the window, and recovered after it
    assert err[traj.t < a].max() < 1e-6
    assert err[-1] < 1e-9
    u = np.asarray(traj.info["singularities"]["crossings"][0]["u"])
    assert np.abs(traj.e @ u).max() == pytest.approx(err.max(), rel=0.2)  # the dropped row
    assert 0.005 < err.max() < 0.05
    assert np.abs(traj.qd).max() < 5.0  # bounded: forced, the elbow winds at kilo-rad/s


def test_an_unknown_remedy_is_named():
    from trajik.exceptions import InvalidScheme
    from trajik.singular.passage import PassageSettings

    with pytest.raises(InvalidScheme, match="passage.remedy"):
        PassageSettings(remedy="bounce")


def test_the_null_acceleration_measured_at_the_band_entry_restores_the_dropped_term():
    # Off the singular set the solvability quadratic misses sigma v.qdd: with that term the
    # regular null component u.r / sigma is its root, so the kernel's beta is that term's factor.
    from trajik._kernels.passage import entry_null_acceleration, solve_null_quadratic

    qa, qb, c, sigma, beta = 0.7, -0.4, 0.05, 2e-4, 3.0
    qd_p = np.array([0.3, -0.2])
    exact, _, _ = solve_null_quadratic(qa, qb, c + sigma * beta, 0.0)
    plain, _, _ = solve_null_quadratic(qa, qb, c, 0.0)
    assert abs(exact - plain) > 1e-4  # the term matters at this sigma
    got = entry_null_acceleration(sigma * exact, sigma, plain, qd_p, qa, qb, c)
    assert got == pytest.approx(beta, rel=1e-9)
    # a state far from the smooth solution (its regular component 20 % off): the plain root
    assert entry_null_acceleration(sigma * (plain + 0.2), sigma, plain, qd_p, qa, qb, c) == 0.0
    assert entry_null_acceleration(0.0, 0.0, plain, qd_p, qa, qb, c) == 0.0
