"""The generic passage on drawn crossings with a known answer (see _known_answers.py).

Every drawn case must pass: the analysis calls the crossing admissible and places it within
1e-9 s of the path's own crossing, the run passes it once on the path's branch, and the joint
trajectory meets ``q*(t)``. A fixed sample runs by default; the slow tier draws 208 cases.
"""

import itertools

import numpy as np
import pytest

from trajik.schemes import Scheme
from trajik.singular.analysis import analyze
from trajik.tracking import track

from . import _known_answers as ka

# Bounds ~2x the worst errors measured over the slow tier's 208 cases (RK4, 1 ms): 2.0e-8 rad and
# 9.7e-6 rad/s (median ~2e-6 rad/s), at the band's edges; the goal was 1e-6 rad and 1e-5 rad/s.
Q_TOL = 5e-8  # rad
QD_TOL = 2e-5  # rad/s


def _check(case):
    q0 = case.ref.joints([0.0])[0][0]
    report = analyze(case.chain, case.ref, case.task, q0=q0, dt=0.005, t_start=0.0,
                     t_end=case.t_end)
    (c,) = report.crossings
    assert c.admissible and c.converged, c
    assert abs(c.t - case.t0) < 1e-9 and c.t_uncertainty < 1e-9
    assert c.margin < 1e-3  # far from the verdict's edge: rho_p is round-off
    assert c.kind == ("kernel-tangent" if case.family == "PUMA wrist" else "fold")
    traj = track(case.chain, case.ref, Scheme("inverse", K=50.0), q0=q0, dt=ka.DT,
                 task=case.task, integrator="rk4", passage=True)
    q_star, qd_star, _ = case.ref.joints(traj.t)
    assert not traj.events_of("inadmissible-crossing") and not traj.events_of("missed-crossing")
    (crossing,) = traj.events_of("singular-crossing")
    assert crossing.value == pytest.approx(case.t0, abs=2e-3)
    assert np.abs(traj.q - q_star).max() < Q_TOL
    assert np.abs(traj.qd - qd_star).max() < QD_TOL


SAMPLE = [(7, fam, speed, grid) for fam, (speed, grid) in zip(
    ka.FAMILIES, [("slow", "hits"), ("slow", "straddles"), ("fast", "hits"),
                  ("slow", "straddles")], strict=True)]


@pytest.mark.parametrize("seed,family,speed,grid", SAMPLE)
def test_drawn_crossing_sample(seed, family, speed, grid):
    _check(ka.draw(seed, family, speed, grid))


ALL = list(itertools.product(range(13), ka.FAMILIES, ka.SPEEDS, ka.GRIDS))


@pytest.mark.slow
@pytest.mark.parametrize("seed,family,speed,grid", ALL)
def test_drawn_crossings(seed, family, speed, grid):
    _check(ka.draw(seed, family, speed, grid))


def test_the_generator_draws_what_it_says():
    case = ka.draw(3, "3R", "slow", "straddles")
    lo, hi = ka.SPEEDS["slow"]
    assert lo <= case.crossing_speed <= hi
    assert case.t0 / ka.DT % 1.0 > 0.1  # between grid points
    _, qd, _ = case.ref.joints([case.t0])
    assert np.linalg.norm(qd[0]) == pytest.approx(case.crossing_speed)
    sigma = np.linalg.svd(case.task.jacobian(case.chain, case.ref.joints([case.t0])[0][0]),
                          compute_uv=False)[-1]
    assert sigma < 1e-12
