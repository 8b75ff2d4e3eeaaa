"""The IRb-6 normal form (docs/theory.md §3) against independent truth.

Truth used here: a DH product written in this file, central finite differences, sympy
derivatives of a joint path chosen in advance, the closed forms (2)-(4) and the worked
example (27) with the numbers of the paper. The joint limits are the chain preset's
(``presets.irb6_on_track().limits``), checked here against the paper's table (1).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import sympy as sp

from trajik import presets
from trajik.exceptions import InadmissibleCrossing, InvalidReference, SingularityError
from trajik.models import JointLimits, LinearLimit
from trajik.singular import _jets as jets
from trajik.singular import irb6

DEG = np.pi / 180
G = irb6.IRB6
# limits (1) of the paper, in the paper's units (q1 in m, the rest in degrees)
LIMITS_DEG = {"q1": (0, 1.5), "q2": (-170, 170), "q3": (50, 130), "q4": (-40, 25),
              "q5": (-90, 90), "q6": (-180, 180), "q3-q4": (65, 130)}  # fmt: skip


def random_configurations(n: int = 400, seed: int = 7) -> np.ndarray:
    """Uniform inside the limits (1), with x2 = q2 in X1 = (-90°, 170°) and the coupled limit."""
    rng = np.random.default_rng(seed)
    lo = np.array([0.0, -90 * DEG, 50 * DEG, -40 * DEG, -90 * DEG, -180 * DEG])
    hi = np.array([1.5, 170 * DEG, 130 * DEG, 25 * DEG, 90 * DEG, 180 * DEG])
    q = rng.uniform(lo, hi, size=(3 * n, 6))
    gap = (q[:, 2] - q[:, 3]) / DEG
    q = q[(gap > 65) & (gap < 130)][:n]
    assert len(q) == n
    return q


def within_limits(q: np.ndarray) -> bool:
    v = {f"q{i + 1}": q[:, i] / (1 if i == 0 else DEG) for i in range(6)}
    v["q3-q4"] = (q[:, 2] - q[:, 3]) / DEG
    return all(np.all((v[k] > lo) & (v[k] < hi)) for k, (lo, hi) in LIMITS_DEG.items())


# --- independent forward kinematics: the DH product of docs/theory.md §3 -------------------------
def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _trans(x: float = 0.0, z: float = 0.0) -> np.ndarray:
    m = np.eye(4)
    m[0, 3], m[2, 3] = x, z
    return m


def dh_fk(q: np.ndarray) -> np.ndarray:
    theta = [0, q[1], q[2], q[3] - q[2], q[4] - q[3], q[5]]
    d = [q[0], 0.7, 0, 0, 0, 0.095]
    a = [0, 0, 0.45, 0.67, 0, 0]
    alpha = np.array([90, 90, 0, 0, 90, -90]) * DEG
    m = np.eye(4)
    for i in range(6):
        m = m @ _rz(theta[i]) @ _trans(z=d[i]) @ _trans(x=a[i]) @ _rx(alpha[i])
    return m


def ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rotation_2(q: np.ndarray) -> np.ndarray:
    """R of (2), as in docs/theory.md (two signs restored relative to the OCR)."""
    s, c = np.sin(q), np.cos(q)
    c2, s2, c5, s5, c6, s6 = c[1], s[1], c[4], s[4], c[5], s[5]
    return np.array([
        [c2 * c5 * c6 + s2 * s6, -c2 * s5, s2 * c6 - c2 * c5 * s6],
        [-c6 * s5, -c5, s5 * s6],
        [s2 * c5 * c6 - c2 * s6, -s2 * s5, -c2 * c6 - s2 * c5 * s6],
    ])  # fmt: skip


def test_chart_position_and_rotation_match_the_dh_product() -> None:
    for q in random_configurations(200):
        m = dh_fk(q)
        y = irb6.chart(q)
        np.testing.assert_allclose(y[:3], m[:3, 3], atol=1e-12)
        np.testing.assert_allclose(rotation_2(q), m[:3, :3], atol=1e-12)
        # (3): the chart's angles are YZY Euler angles of R
        euler = ry(y[3]) @ _rz(y[4])[:3, :3] @ ry(y[5])
        np.testing.assert_allclose(euler, m[:3, :3], atol=1e-12)


def test_chain_preset_and_chart_task_are_the_closed_forms() -> None:
    """The model layer (chain preset + chart task) against (2)-(4): one geometry, one Jacobian."""
    chain, task = presets.irb6_on_track(), presets.irb6_chart()
    g = irb6.IRB6
    assert (g.d1, g.a2, g.a3, g.d6) == (presets.IRB6_D1, presets.IRB6_A2, presets.IRB6_A3,
                                        presets.IRB6_D6) == (0.7, 0.45, 0.67, 0.095)
    q = random_configurations(200, seed=3)
    np.testing.assert_allclose(task.value(chain, q), irb6.chart(q), atol=1e-12)
    jac = task.jacobian(chain, q)
    h = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        fd = (irb6.chart(q + dq) - irb6.chart(q - dq)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, j], fd, atol=1e-9)
    closed = -0.45 * 0.67 * np.cos(q[:, 1]) * np.sin(q[:, 2] - q[:, 3])  # (4)
    np.testing.assert_allclose(np.linalg.det(jac), closed, atol=1e-13)


def test_default_limits_are_the_chain_presets_and_the_paper_table() -> None:
    limits = irb6.default_limits()
    assert limits.limit_names == ("q1", "q2", "q3", "q4", "q5", "q6", "q3-q4")
    scale = np.array([1.0, DEG, DEG, DEG, DEG, DEG])
    for i, name in enumerate(limits.names):
        lo, hi = LIMITS_DEG[name]
        assert (limits.lower[i], limits.upper[i]) == pytest.approx((lo * scale[i], hi * scale[i]))
    (coupled,) = limits.linear
    np.testing.assert_array_equal(coupled.coefficients, [0, 0, 1, -1, 0, 0])
    assert (coupled.lower, coupled.upper) == pytest.approx((65 * DEG, 130 * DEG))


# --- equivalence transformations ---------------------------------------------------------------
@pytest.fixture(scope="module")
def configs() -> np.ndarray:
    return random_configurations(400, seed=11)


def test_transformation_pairs_round_trip(configs: np.ndarray) -> None:
    q = configs
    x = irb6.x_from_q(q)
    np.testing.assert_array_equal(x[:, [2, 1, 0, 3, 4, 5]], q)
    np.testing.assert_array_equal(irb6.q_from_x(x), q)
    xi = irb6.xi_from_x(x)
    np.testing.assert_allclose(irb6.x_from_xi(xi), x, atol=1e-12)
    zeta = irb6.zeta_from_xi(xi)
    np.testing.assert_allclose(irb6.xi_from_zeta(zeta, branch=+1), xi, atol=1e-12)
    np.testing.assert_allclose(irb6.zeta_from_xi(irb6.xi_from_zeta(zeta, +1)), zeta, atol=1e-12)
    y = irb6.chart(q)
    yt = irb6.ytilde_from_y(y)
    np.testing.assert_allclose(yt[:, 3], y[:, 3] + np.pi / 2, atol=1e-15)
    np.testing.assert_allclose(irb6.y_from_ytilde(yt), y, atol=1e-15)
    eta = irb6.eta_from_ytilde(yt)
    np.testing.assert_allclose(irb6.ytilde_from_eta(eta), yt, atol=1e-15)
    np.testing.assert_allclose(irb6.zeta_from_eta(irb6.normal_form(zeta)), zeta, atol=1e-12)
    np.testing.assert_allclose(irb6.normal_form(irb6.zeta_from_eta(eta)), eta, atol=1e-12)


def test_normal_form_commutes_with_the_chart(configs: np.ndarray) -> None:
    """h ∘ Φ = ψ ∘ k, with Φ = (19) ∘ (12) ∘ (6) and ψ = (23) ∘ (7)."""
    lhs = irb6.normal_form(irb6.zeta_from_xi(irb6.xi_from_x(irb6.x_from_q(configs))))
    rhs = irb6.eta_from_ytilde(irb6.ytilde_from_y(irb6.chart(configs)))
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    # (16): r(ξ) is the first shifted task coordinate
    xi = irb6.xi_from_x(irb6.x_from_q(configs))
    np.testing.assert_allclose(irb6.r_of_xi(xi), irb6.chart(configs)[:, 0], atol=1e-12)


def test_route_7_23_25_20_13_6_inverts_the_chart(configs: np.ndarray) -> None:
    y = irb6.chart(configs)
    eta = irb6.eta_from_ytilde(irb6.ytilde_from_y(y))
    zeta = irb6.zeta_from_eta(eta)
    q_plus = irb6.q_from_x(irb6.x_from_xi(irb6.xi_from_zeta(zeta, +1)))
    np.testing.assert_allclose(q_plus, configs, atol=1e-11)
    # the other elbow also solves the chart where it is real, mirrored through the arm's line
    # The other elbow of (20) solves the chart where its forearm points outwards,
    # a3 cos q4 = reach - a2 cos q3 > 0: there the arcsin of (13) is right. Elsewhere (13)
    # returns the wrong q4, so the solver checks every branch against the chart.
    q_minus = irb6.q_from_x(irb6.x_from_xi(irb6.xi_from_zeta(zeta, -1)))
    reach = 0.45 * np.cos(configs[:, 2]) + 0.67 * np.cos(configs[:, 3])
    outwards = reach - 0.45 * np.cos(q_minus[:, 2]) > 1e-9
    assert 50 < outwards.sum() < len(configs)
    np.testing.assert_allclose(irb6.chart(q_minus[outwards]), y[outwards], atol=1e-11)
    assert np.all(q_minus[:, 2] - q_minus[:, 3] < 0)  # so the coupled limit (1) rejects it
    inwards = reach - 0.45 * np.cos(q_minus[:, 2]) < -1e-6
    assert np.all(np.abs(irb6.chart(q_minus[inwards]) - y[inwards]).max(axis=1) > 1e-9)


def test_jets_match_sympy_derivatives() -> None:
    t = sp.symbols("t")
    arg = sp.Rational(1, 5) + sp.Rational(4, 5) * t + t**2 / 3
    cases = {
        "sin": (sp.sin(arg), lambda x: jets.sin(x)),
        "sqrt": (sp.sqrt(arg + 2), lambda x: jets.sqrt(x + 2.0)),
        "arcsin": (sp.asin(arg / 3), lambda x: jets.arcsin(x / 3.0)),
        "x/sin x": (arg / sp.sin(arg), lambda x: jets.x_over_sin(x)),
        "quotient": (sp.cos(arg) / (2 + arg**2), lambda x: jets.cos(x) / (2.0 + x * x)),
        "arctan2": (sp.atan2(sp.sin(arg) + t, sp.cos(arg) - 1), None),
    }
    tt = np.linspace(-0.9, 1.2, 9)  # arg passes 0 and 0.7, the switch of x / sin x
    x = jets.Jet.from_derivatives(
        0.2 + 0.8 * tt + tt**2 / 3, 0.8 + 2 * tt / 3, 2 / 3 + 0 * tt, 0 * tt
    )
    tj = jets.Jet.from_derivatives(tt, 1 + 0 * tt, 0 * tt, 0 * tt)
    for name, (expr, fn) in cases.items():
        jet = jets.arctan2(jets.sin(x) + tj, jets.cos(x) - 1.0) if fn is None else fn(x)
        for k in range(4):
            exact = sp.lambdify(t, sp.diff(expr, t, k), "mpmath")
            ref = np.array([float(exact(v)) for v in tt])
            np.testing.assert_allclose(jet.derivative(k), ref, rtol=1e-12, atol=1e-12, err_msg=name)


# --- worked example (27) ------------------------------------------------------------------------
def grid(dt: float, offset: float = 0.0) -> np.ndarray:
    n = round(6.0 / dt)
    t = np.arange(n + 1) * dt + offset
    return t[t <= 6.0]


@pytest.fixture(scope="module", params=[(1e-3, 0.0), (2e-3, 0.0), (1e-3, 0.5e-3), (2e-3, 1e-3)])
def example(request: pytest.FixtureRequest) -> tuple[np.ndarray, tuple, irb6.NormalFormSolution]:
    dt, offset = request.param
    t = grid(dt, offset)
    ref = irb6.example27_reference(t)
    return t, ref, irb6.solve_normal_form(t, *ref)


def test_example27_reference_is_the_paper_formula() -> None:
    t = np.linspace(0, 6, 61)
    y = irb6.example27_reference(t)[0]
    paper = np.stack([0.7 * np.sin(0.5 * t - 1.5), -0.8 + 0 * t, 1.5 - 0.4 * np.cos(0.5 * t - 1.5),
                      (-165 + 25 * t) * DEG, np.pi + 0 * t, np.pi + 0 * t], axis=1)  # fmt: skip
    np.testing.assert_allclose(y, paper, atol=1e-15)
    h = 1e-5
    f = irb6.example27_reference
    plus, minus = f(t + h), f(t - h)
    for k in range(3):  # each derivative against central differences of the previous one
        np.testing.assert_allclose((plus[k] - minus[k]) / (2 * h), f(t)[k + 1], atol=1e-10)


def test_example27_reproduces_the_reference_within_limits(example) -> None:
    _, (y, yd, _, _), sol = example
    assert sol.task_error_max < 1e-12
    np.testing.assert_allclose(irb6.chart(sol.q), y, atol=1e-12)
    assert within_limits(sol.q)
    assert sol.violations == ()
    np.testing.assert_array_equal(sol.q[:, 4:], 0.0)  # q5 = q6 = 0 throughout
    jac = presets.irb6_chart().jacobian(presets.irb6_on_track(), sol.q)
    jqd = np.einsum("nij,nj->ni", jac, sol.qd)
    np.testing.assert_allclose(jqd, yd, atol=1e-10)
    np.testing.assert_allclose(sol.singular_times, [3.0], atol=1e-12)
    np.testing.assert_allclose(sol.admissibility, [0.0], atol=1e-12)


def test_example27_branch_choice_and_rejection(example) -> None:
    t, _, sol = example
    assert sol.branch == 1
    rejected = sol.rejected
    assert rejected.branch == -1 and rejected.defined and not rejected.feasible
    worst = rejected.violations[0]
    assert worst.violation.name == "q3-q4" and worst.side == "lower" and not worst.metres
    assert worst.violation.amount / DEG == pytest.approx(163.66, abs=0.01)
    names = {v.violation.name for v in rejected.violations}
    assert names == {"q3-q4", "q3", "q4"}
    # the chain's own check agrees at the worst sample
    i = int(np.argmin(np.abs(t - worst.time)))
    assert worst.violation in presets.irb6_on_track().limits.check(
        irb6.solve_normal_form(t[i:i + 1], *(a[i:i + 1] for a in irb6.example27_reference(t)),
                               branch=-1).q[0])


def test_example27_passes_q2_90_at_t0(example) -> None:
    t, _, sol = example
    q2 = sol.q[:, 1]
    np.testing.assert_allclose(q2, (165 - 25 * t) * DEG, atol=1e-13)
    assert np.all(q2[t < 3] > np.pi / 2) and np.all(q2[t > 3] < np.pi / 2)


def test_example27_velocities_bounded_and_continuous(example) -> None:
    t, _, sol = example
    dt = t[1] - t[0]
    assert np.abs(sol.qd).max() < 1.0 and np.abs(sol.qdd).max() < 1.0
    # smooth through t0: the sample-to-sample steps there are no larger than 0.2-0.5 s away
    mid = t[:-1] + dt / 2
    near, away = np.abs(mid - 3.0) < 5 * dt, (np.abs(mid - 3.0) > 0.2) & (np.abs(mid - 3.0) < 0.5)
    for arr in (sol.q, sol.qd, sol.qdd):
        steps = np.abs(np.diff(arr, axis=0))
        assert np.all(steps[near].max(axis=0) <= 1.5 * steps[away].max(axis=0) + 1e-12)
    # and no kink or spike: second differences of qdd are O(dt²) everywhere
    second = np.abs(np.diff(sol.qdd, 2, axis=0))
    assert second.max() < 1e-6 * (dt / 1e-3) ** 2


def test_example27_derivatives_against_finite_differences() -> None:
    t = np.linspace(0.05, 5.95, 60)
    t = t[np.abs(t - 3.0) > 0.05]  # away from t0 = 3 s
    h = 1e-5
    sols = [irb6.solve_normal_form(t + d, *irb6.example27_reference(t + d)) for d in (-h, 0.0, h)]
    fd_qd = (sols[2].q - sols[0].q) / (2 * h)
    fd_qdd = (sols[2].qd - sols[0].qd) / (2 * h)
    scale_qd = np.abs(sols[1].qd).max(axis=0) + 1e-300
    scale_qdd = np.abs(sols[1].qdd).max(axis=0) + 1e-300
    assert np.all(np.abs(fd_qd - sols[1].qd) <= 1e-7 * scale_qd)
    assert np.all(np.abs(fd_qdd - sols[1].qdd) <= 1e-7 * scale_qdd)


def test_example27_limit_at_t0_from_both_sides() -> None:
    at = irb6.solve_normal_form(np.array([3.0]), *irb6.example27_reference([3.0]))
    for eps in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        t = np.array([3.0 - eps, 3.0 + eps])
        side = irb6.solve_normal_form(t, *irb6.example27_reference(t))
        for a, b in ((side.qd, at.qd), (side.qdd, at.qdd)):
            assert np.abs(a - b).max() < 1.0 * eps  # the jets are smooth: O(eps) differences


def test_example27_literal_formula_with_rounding_noise() -> None:
    """The paper's formula evaluated literally: η1, η2 carry absolute rounding noise near t0."""
    t = grid(1e-3, 0.37e-3)
    phi = 0.5 * t - 1.5
    y = np.stack([0.7 * np.sin(phi), -0.8 + 0 * t, 1.5 - 0.4 * np.cos(phi),
                  (-165 + 25 * t) * DEG, np.pi + 0 * t, np.pi + 0 * t], axis=1)  # fmt: skip
    _, yd, ydd, yddd = irb6.example27_reference(t)
    sol = irb6.solve_normal_form(t, y, yd, ydd, yddd)
    exact = irb6.solve_normal_form(t, *irb6.example27_reference(t))
    assert sol.task_error_max < 1e-12
    np.testing.assert_allclose(sol.q, exact.q, atol=1e-11)
    np.testing.assert_allclose(sol.qd, exact.qd, atol=1e-8)
    np.testing.assert_allclose(sol.qdd, exact.qdd, atol=1e-7)


def test_inadmissible_ellipse_shifted_by_1cm_raises() -> None:
    t = grid(2e-3)
    y, yd, ydd, yddd = irb6.example27_reference(t)
    y = y.copy()
    y[:, 0] += 0.01
    np.testing.assert_allclose(irb6.admissibility_residual(y[t == 3.0]), [0.01], atol=1e-15)
    with pytest.raises(InadmissibleCrossing) as info:
        irb6.solve_normal_form(t, y, yd, ydd, yddd)
    numbers = [float(v) for v in re.findall(r"[-+]?\d+\.?\d*(?:e[-+]?\d+)?", str(info.value))]
    assert any(abs(v - 3.0) < 1e-6 for v in numbers), str(info.value)
    assert any(abs(v - 0.01) < 1e-9 for v in numbers), str(info.value)
    assert " m " in str(info.value) and "t = " in str(info.value)


def test_forced_branch_and_errors() -> None:
    t = grid(0.05)
    ref = irb6.example27_reference(t)
    forced = irb6.solve_normal_form(t, *ref, branch=-1)
    assert forced.branch == -1 and forced.violations and forced.rejected.feasible
    assert forced.task_error_max < 1e-12  # a solution of the chart, outside the limits
    same = irb6.solve_normal_form(t, *ref, branch=1)
    np.testing.assert_array_equal(same.q, irb6.solve_normal_form(t, *ref).q)
    with pytest.raises(InvalidReference):
        irb6.solve_normal_form(t, ref[0][:, :5], *ref[1:])
    with pytest.raises(InvalidReference):
        irb6.solve_normal_form(t[::-1], *ref)
    y = ref[0].copy()
    y[:, 3] = 95 * DEG  # q2 = -95°: beyond the singular set q2 = -90°, outside X1
    with pytest.raises(SingularityError, match="X1"):
        irb6.solve_normal_form(t, y, *ref[1:])


def _track_only_limits(q1_max: float) -> JointLimits:
    """Only the track and q2 limited (the other joints free)."""
    inf = np.inf
    names = tuple(f"q{i + 1}" for i in range(6))
    return JointLimits(np.array([0.0, -170 * DEG, -inf, -inf, -inf, -inf]),
                       np.array([q1_max, 170 * DEG, inf, inf, inf, inf]), names)


def test_branch_choice_when_both_or_neither_branch_is_feasible() -> None:
    t = grid(0.05)
    ref = irb6.example27_reference(t)
    both = irb6.solve_normal_form(t, *ref, limits=_track_only_limits(1.5))
    assert both.rejected.feasible and "also inside" in both.rejected.reason
    assert irb6.solve_normal_form(t, *ref, limits=_track_only_limits(1.5),
                                  branch=-both.branch).rejected.feasible
    with pytest.raises(SingularityError, match=r"q1 = 1\.28461m beyond its upper limit 1m"):
        irb6.solve_normal_form(t, *ref, limits=_track_only_limits(1.0))
    # a coupled limit involving the track is reported in metres
    coupled = JointLimits(*(getattr(_track_only_limits(1.5), k) for k in ("lower", "upper",
                                                                          "names")),
                          linear=(LinearLimit("q1+q3", np.array([1.0, 0, 1, 0, 0, 0]), 0, 1),))
    with pytest.raises(SingularityError, match=r"q1\+q3 = [\d.]+m beyond its upper limit 1m"):
        irb6.solve_normal_form(t, *ref, limits=coupled)


def test_unreachable_reference_is_reported() -> None:
    t = grid(0.05)
    y, yd, ydd, yddd = irb6.example27_reference(t)
    y = y.copy()
    y[:, 1] = -3.0  # 2.2 m below the shoulder: beyond a2 + a3
    with pytest.raises(SingularityError, match="not real"):
        irb6.solve_normal_form(t, y, yd, ydd, yddd)
    with pytest.raises(SingularityError, match="not real"):
        irb6.solve_normal_form(t, y, yd, ydd, yddd, branch=1)


def test_singular_times_refinement() -> None:
    t = np.linspace(0, 6, 13)
    eta2 = irb6.example27_reference(t)[0][:, 3] + np.pi / 2
    assert jets.sampled_roots(t, eta2)[0] == pytest.approx(3.0, abs=1e-12)
    t = np.linspace(0, 4, 9)
    f = np.sin(t - 2.3)
    assert jets.sampled_roots(t, f)[0] == pytest.approx(2.3, abs=0.05)
    assert jets.sampled_roots(t, f, np.cos(t - 2.3))[0] == pytest.approx(2.3, abs=1e-3)
    fn = lambda tt: float(np.sin(tt - 2.3))  # noqa: E731
    assert jets.sampled_roots(t, f, f_fn=fn)[0] == pytest.approx(2.3, abs=1e-14)


# --- a known answer off the grid: a joint path chosen in advance, derivatives by sympy ---------
@pytest.fixture(scope="module")
def known_path():
    s = sp.symbols("t")
    t0 = sp.Float(2.3)
    q = [0.6 + 0.2 * sp.sin(0.7 * s),
         sp.pi / 2 + 0.6 * sp.sin(0.8 * (s - t0)) + 0.1 * (s - t0) ** 2,  # q2 = 90° at t0
         (80 + 12 * sp.sin(0.9 * s + 1)) * sp.pi / 180,
         (-10 + 9 * sp.cos(1.1 * s)) * sp.pi / 180,
         0.3 * sp.sin(0.5 * s), 0.4 * sp.cos(0.6 * s)]  # fmt: skip
    sn, cs = [sp.sin(v) for v in q], [sp.cos(v) for v in q]
    reach = 0.45 * cs[2] + 0.67 * cs[3] + 0.095 * sn[4]  # (2), checked against DH above
    y = [cs[1] * reach, -0.7 + 0.095 * cs[4] - 0.45 * sn[2] - 0.67 * sn[3], q[0] + sn[1] * reach,
         -q[1], sp.pi - q[4], sp.pi - q[5]]  # fmt: skip
    fy = sp.lambdify(s, [[sp.diff(e, s, k) for e in y] for k in range(4)], cse=True)
    fq = sp.lambdify(s, [[sp.diff(e, s, k) for e in q] for k in range(3)], cse=True)

    def ev(fn, t):
        return [np.stack([np.broadcast_to(np.asarray(v, float), t.shape) for v in row], axis=1)
                for row in fn(t)]  # fmt: skip

    return lambda t: (ev(fy, t), ev(fq, t))


@pytest.mark.parametrize("offset", [0.0, 1e-6, 1e-4, 3.7e-4, 5e-4])
def test_known_path_through_an_off_grid_crossing(known_path, offset: float) -> None:
    t = np.arange(1.0, 3.5, 1e-3) + offset
    ref, truth = known_path(t)
    sol = irb6.solve_normal_form(t, *ref)
    assert sol.branch == 1 and sol.singular_times == pytest.approx([2.3], abs=1e-12)
    assert sol.task_error_max < 1e-12
    np.testing.assert_allclose(sol.q, truth[0], atol=1e-11)
    np.testing.assert_allclose(sol.qd, truth[1], atol=1e-9)
    np.testing.assert_allclose(sol.qdd, truth[2], atol=1e-6)
