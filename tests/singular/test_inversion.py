"""The inversion algorithm (steps 1-7): glued resolved-rate and normal-form pieces vs global."""

from __future__ import annotations

import re

import numpy as np
import pytest

from trajik import presets
from trajik.demos.irb6 import Example27
from trajik.exceptions import InadmissibleCrossing, InvalidInput, InvalidModel, InvalidReference
from trajik.references import Samples
from trajik.schemes import Scheme
from trajik.singular import irb6
from trajik.singular.inversion import invert_irb6, normal_form_trajectory

CHAIN = presets.irb6_on_track()


def grid(offset: float, dt: float = 1e-3) -> np.ndarray:
    n = int(np.floor((6.0 - offset) / dt + 1e-9))
    return offset + dt * np.arange(n + 1)


@pytest.fixture(scope="module", params=[0.0, 0.5e-3, 0.37e-3], ids=["hits-t0", "straddles",
                                                                     "off-grid"])
def glued(request: pytest.FixtureRequest):
    t = grid(request.param)
    return t, invert_irb6(Example27(), t), normal_form_trajectory(Example27(), t)


def test_glued_solution_equals_the_global_normal_form(glued) -> None:
    t, inv, exact = glued
    traj = inv.trajectory
    np.testing.assert_array_equal(traj.t, t)
    assert np.abs(traj.q - exact.q).max() < 1e-9  # measured 2.4e-13
    assert np.abs(traj.qd - exact.qd).max() < 1e-9  # measured 7e-13
    assert np.abs(traj.qdd - exact.qdd).max() < 1e-8  # measured 4e-12
    y = Example27().sample(t).x
    assert np.abs(irb6.chart(traj.q) - y).max() < 1e-12
    assert np.abs(traj.e).max() < 1e-12 and np.abs(traj.edot).max() < 1e-11
    assert np.all(traj.limit_slack > 0)


def test_pieces_cover_the_grid_and_switch_where_sigma_is_small(glued) -> None:
    t, inv, _ = glued
    kinds = [p.kind for p in inv.pieces]
    assert kinds == ["regular", "normal-form", "regular"]
    assert inv.pieces[0].index_start == 0 and inv.pieces[-1].index_end == len(t) - 1
    for left, right in zip(inv.pieces, inv.pieces[1:], strict=False):
        assert right.index_start == left.index_end + 1
    nf = inv.pieces[1]
    assert nf.t_start < 3.0 < nf.t_end
    sigma, thr = inv.trajectory.sigma, inv.trajectory.info["sigma_threshold"]
    assert np.all(sigma[: nf.index_start] >= thr) and sigma[nf.index_start] < thr
    assert np.all(sigma[nf.index_end + 1:] >= thr)
    assert sigma[nf.index_start: nf.index_end + 1].min() < 1e-3  # it does pass the singular set
    assert "sigma" in inv.pieces[0].reason
    (sol,) = inv.solutions
    assert sol.branch == 1 and sol.rejected.branch == -1 and not sol.rejected.feasible
    np.testing.assert_allclose(sol.singular_times, [3.0], atol=1e-12)
    np.testing.assert_allclose(sol.admissibility, [0.0], atol=1e-12)


def test_seams_are_continuous(glued) -> None:
    _, inv, _ = glued
    enter, leave = inv.seams
    assert (enter.kind, leave.kind) == ("enter", "leave")
    assert enter.sample == inv.pieces[1].index_start and leave.sample == inv.pieces[2].index_start
    # entering: the resolved-rate integration error; leaving: the regular piece starts there
    assert enter.dq < 1e-10 and enter.dqd < 1e-10 and enter.dqdd < 1e-9  # measured 2e-13..4e-12
    assert leave.dq == 0.0 and leave.dqd < 1e-13 and leave.dqdd < 1e-12
    assert max(inv.max_seam_jump) < 1e-10
    # no visible step in the samples either: increments at the seams as elsewhere
    q = inv.trajectory.q
    inc = np.abs(np.diff(q, axis=0)).max(axis=1)
    for s in inv.seams:
        assert inc[s.sample - 1] <= 1.01 * inc[max(s.sample - 30, 0): s.sample + 30].max()
    assert inv.trajectory.info["seams"][0]["t"] == enter.t


def test_events_report_the_crossing_its_admissibility_and_branch(glued) -> None:
    _, inv, exact = glued
    (ev,) = inv.trajectory.events_of("singular-crossing")
    assert ev.value == pytest.approx(3.0, abs=1e-12)
    assert (ev.index_start, ev.index_end) == (inv.pieces[1].index_start, inv.pieces[1].index_end)
    assert "admissibility residual" in ev.message and "branch +1" in ev.message
    assert "branch -1 rejected" in ev.message and "q3-q4" in ev.message
    # an exact passage is information, not a warning: the run is clean
    assert ev.severity == "info"
    assert inv.trajectory.status == "ok"
    assert inv.trajectory.info["singular_times_s"] == pytest.approx([3.0], abs=1e-12)
    (ev_global,) = exact.events_of("singular-crossing")
    assert ev_global.value == pytest.approx(3.0, abs=1e-12)
    nf = exact.info["normal_form"]
    assert nf["branch"] == 1 and nf["rejected_branch"]["violations"]
    assert nf["admissibility_residual_m"] == pytest.approx([0.0], abs=1e-12)


def test_glue_with_the_closed_loop_first_order_scheme() -> None:
    t = grid(0.0, 2e-3)
    inv = invert_irb6(Example27(), t, scheme=Scheme("inverse", K=50.0))
    exact = normal_form_trajectory(Example27(), t)
    assert [p.kind for p in inv.pieces] == ["regular", "normal-form", "regular"]
    assert np.abs(inv.trajectory.q - exact.q).max() < 1e-9
    dq, dqd = inv.max_seam_jump  # measured 1.1e-10, 5.7e-9: RK4 error at 2 ms, fed back by K e
    assert dq < 1e-9 and dqd < 1e-7


def test_inadmissible_ellipse_is_refused_with_time_and_violation() -> None:
    t = grid(0.0, 2e-3)
    for solve in (invert_irb6, normal_form_trajectory):
        with pytest.raises(InadmissibleCrossing) as info:
            solve(Example27(shift_y1=0.01), t)
        msg = str(info.value)
        numbers = [float(v) for v in re.findall(r"[-+]?\d+\.?\d*(?:e[-+]?\d+)?", msg)]
        assert any(abs(v - 3.0) < 1e-6 for v in numbers) and any(
            abs(v - 0.01) < 1e-9 for v in numbers), msg
    # checkable in advance, on the reference alone
    with pytest.raises(InadmissibleCrossing):
        irb6.crossings(t, *_shifted(t))
    t0s, res = irb6.crossings(t, *irb6.example27_reference(t))
    np.testing.assert_allclose(t0s, [3.0], atol=1e-12)
    np.testing.assert_allclose(res, [0.0], atol=1e-15)


def _shifted(t):
    s = Example27(shift_y1=0.01).sample(t)
    return s.x, s.xd, s.xdd, s.xddd


class NoJerk:
    def sample(self, t):
        s = Example27().sample(t)
        return Samples(s.t, s.x, s.xd, s.xdd, None)


def test_bad_input() -> None:
    t = grid(0.0, 0.01)
    with pytest.raises(InvalidInput, match="uniform"):
        invert_irb6(Example27(), np.r_[t[:10], t[11:]])
    with pytest.raises(InvalidInput, match="sigma_threshold"):
        invert_irb6(Example27(), t, sigma_threshold=0.0)
    with pytest.raises(InvalidReference, match="jerk"):
        invert_irb6(NoJerk(), t)
    with pytest.raises(InvalidModel, match="IRb-6"):
        invert_irb6(Example27(), t, chain=presets.puma560())
    with pytest.raises(InvalidModel, match="IRb-6"):
        normal_form_trajectory(Example27(), t, geometry=irb6.IRb6Geometry(d6=0.1))
