"""Null-space objectives: gradients against central finite differences, packing, bad input."""

import numba
import numpy as np
import pytest

from tests.conftest import random_q
from trajik import presets
from trajik._kernels import objectives as ko
from trajik.exceptions import InvalidScheme
from trajik.kinematics import Task
from trajik.models import JointLimits, dh_chain
from trajik.objectives import (
    CustomGradient,
    JointLimitAvoidance,
    Manipulability,
    Posture,
    pack_objectives,
)

H = 1e-6


@numba.njit
def _minus_two_q(q, out):
    for i in range(q.shape[0]):
        out[i] = -2.0 * q[i]


def _negative(q, out):  # (a plain Python function: refused)
    out[:] = -q
TASKS = {"position": Task(), "pose": Task.pose(), "xy": Task(position="xy")}


def _central(f, q):
    return np.array([(f(q + H * e) - f(q - H * e)) / (2 * H) for e in np.eye(q.size)])


def _w(chain, task, q):
    # Yoshikawa's measure from trajik's Jacobian rows, independently of the gradient kernel
    rows = ["xyz".index(c) for c in task.position] + ([3, 4, 5] if task.orientation != "none"
                                                      else [])
    J = chain.jacobian(q)[rows]
    return np.sqrt(np.linalg.det(J @ J.T))


@pytest.mark.parametrize("robot", ["puma560", "panda", "iiwa14", "ur5e", "irb6"])
@pytest.mark.parametrize("task", ["position", "pose", "xy"])
def test_manipulability_gradient_is_the_derivative_of_w(robot, task, rng):
    chain = presets.get(robot)
    t = TASKS[task]
    m = Manipulability(1.0)
    for q in random_q(chain, rng, 4):
        w = _w(chain, t, q)
        assert m.value(chain, q, t) == pytest.approx(w, rel=1e-12)
        fd = _central(lambda qq: _w(chain, t, qq), q)
        np.testing.assert_allclose(m.gradient(chain, q, t), fd, atol=1e-8 * max(1.0, w))


def test_manipulability_of_a_planar_arm_follows_its_closed_form(rng):
    # planar 2R: w = |det J| = l1 l2 |sin q2|, so dw/dq = (0, l1 l2 cos q2 sign(sin q2))
    chain = presets.planar2r(1.0, 0.7)
    for q in rng.uniform(0.2, 2.9, size=(5, 2)):
        g = Manipulability().gradient(chain, q, Task(position="xy"))
        np.testing.assert_allclose(g, [0.0, 0.7 * np.cos(q[1])], atol=1e-12)


def test_manipulability_gradient_is_zero_where_w_is_not_differentiable():
    chain = presets.planar2r()
    assert Manipulability().value(chain, [0.3, 0.0], Task(position="xy")) == 0.0
    np.testing.assert_array_equal(Manipulability().gradient(chain, [0.3, 0.0],
                                                            Task(position="xy")), [0.0, 0.0])


def test_manipulability_includes_constant_chart_rows(rng):
    # the IRb-6 chart adds rows affine in q: they enter J_task but not its derivative
    chain = presets.irb6_on_track()
    rows = np.zeros((2, 6))
    rows[0, 0] = rows[1, 5] = 1.0
    task = Task.chart("xz", rows)
    for q in random_q(chain, rng, 3):
        def w(qq):
            J = task.jacobian(chain, qq)
            return np.sqrt(np.linalg.det(J @ J.T))
        np.testing.assert_allclose(Manipulability().gradient(chain, q, task), _central(w, q),
                                   atol=1e-8)


@pytest.mark.parametrize("robot", ["panda", "iiwa14", "puma560"])
def test_joint_limit_avoidance_is_the_gradient_of_liegeois_criterion(robot, rng):
    chain = presets.get(robot)
    lo, hi = chain.limits.lower, chain.limits.upper
    mid, span = (lo + hi) / 2, hi - lo

    def criterion(q):
        return -np.sum(((q - mid) / span) ** 2) / (2 * chain.dof)

    for q in random_q(chain, rng, 4):
        np.testing.assert_allclose(JointLimitAvoidance(3.0).gradient(chain, q),
                                   _central(criterion, q), atol=1e-9)


@pytest.mark.parametrize("zone", [0.1, 0.25])
def test_joint_limit_avoidance_near_the_bounds_is_the_gradient_of_its_criterion(zone, rng):
    chain = presets.panda()
    lo, hi = chain.limits.lower, chain.limits.upper
    span = hi - lo

    def criterion(q):
        # the depth into the band within zone * span of either bound, zero in the middle
        d = np.minimum(q - (lo + zone * span), 0.0) + np.maximum(q - (hi - zone * span), 0.0)
        return -np.sum((d / span) ** 2) / (2 * chain.dof)

    near = lo + rng.uniform(0.0, 0.5 * zone, size=7) * span  # every joint inside its band
    middle = 0.5 * (lo + hi) + rng.uniform(-0.4, 0.4, size=7) * (0.5 - zone) * span
    for q in (near, hi - (near - lo), middle, *random_q(chain, rng, 3)):
        g = JointLimitAvoidance(3.0, zone).gradient(chain, q)
        np.testing.assert_allclose(g, _central(criterion, q), atol=1e-8)
    assert np.all(JointLimitAvoidance(1.0, zone).gradient(chain, middle) == 0.0)
    assert np.all(JointLimitAvoidance(1.0, zone).gradient(chain, near) > 0.0)


def test_joint_limit_avoidance_ignores_unbounded_coordinates():
    limited = JointLimits([-1.0, -np.inf, 0.0], [1.0, np.inf, 4.0], ("a", "b", "c"))
    chain = dh_chain(a=(1.0, 1.0, 1.0), d=(0, 0, 0), alpha=(0, 0, 0), names=("a", "b", "c"),
                     limits=limited)
    g = JointLimitAvoidance().gradient(chain, [0.5, 7.0, 3.0])
    # n = 2 bounded coordinates: -(q - mid) / (n span^2)
    np.testing.assert_allclose(g, [-0.5 / (2 * 4.0), 0.0, -1.0 / (2 * 16.0)])


def test_posture_and_custom_gradients():
    chain = presets.panda()
    q = np.linspace(-0.5, 0.5, 7)
    np.testing.assert_allclose(Posture(np.ones(7), 2.0).gradient(chain, q), 1.0 - q)
    np.testing.assert_allclose(CustomGradient(_minus_two_q).gradient(chain, q), -2 * q)


def test_packed_objectives_reproduce_the_weighted_sum_through_the_kernel(rng):
    chain, task = presets.panda(), Task()
    objs = [Posture(np.zeros(7), 0.5), JointLimitAvoidance(2.0), Manipulability(0.3)]
    P = pack_objectives(objs, chain, task)
    C = chain.packed
    for q in random_q(chain, rng, 3):
        out = np.empty(7)
        ok, w = ko.objective_gradient(C.fixed, C.axis, C.kind, C.coupling, C.offset, q,
                                      P.rows, P.A, P.kinds, P.params, out)
        assert ok and w == pytest.approx(_w(chain, task, q), rel=1e-12)
        want = sum(o.gain * o.gradient(chain, q, task) for o in objs)
        np.testing.assert_allclose(out, want, atol=1e-14)


def test_a_custom_gradient_travels_as_one_first_class_function_type():
    # every compiled grad(q, out) has the one Numba type: the loop compiles once for all
    P = pack_objectives([CustomGradient(_minus_two_q, 0.5)], presets.panda(), Task())
    assert P.kinds.tolist() == [3] and P.params.tolist() == [0.5]

    @numba.njit
    def other(q, out):
        out[:] = q

    assert numba.typeof(P.custom) == numba.typeof(CustomGradient(other).compiled)
    assert isinstance(numba.typeof(P.custom), numba.types.FunctionType)
    with pytest.raises(InvalidScheme, match="2 CustomGradient objectives: the loop takes one"):
        pack_objectives([CustomGradient(other), CustomGradient(_minus_two_q)], presets.panda(),
                        Task())


# -- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize("gain", [-1.0, np.nan, np.inf, "fast", True])
@pytest.mark.parametrize("make", [lambda g: Manipulability(g), lambda g: JointLimitAvoidance(g),
                                  lambda g: Posture(np.zeros(7), g),
                                  lambda g: CustomGradient(_minus_two_q, g)])
def test_bad_gains_are_named(make, gain):
    with pytest.raises(InvalidScheme, match=r"objectives\.\w+\.gain"):
        make(gain)


def test_objectives_on_a_task_with_no_null_space_are_refused():
    with pytest.raises(InvalidScheme, match="6 coordinates for 6 joints: no null space"):
        pack_objectives([Manipulability()], presets.puma560(), Task.pose())
    assert pack_objectives([], presets.puma560(), Task.pose()).kinds.size == 0


def test_a_rest_posture_of_the_wrong_length_is_named():
    with pytest.raises(InvalidScheme, match=r"objectives\.Posture\.q_rest: needs one value"):
        pack_objectives([Posture(np.zeros(6))], presets.panda(), Task())
    with pytest.raises(InvalidScheme, match=r"objectives\.Posture\.q_rest"):
        Posture([0.0, np.nan])


def test_a_custom_gradient_must_be_compiled_and_write_finite_numbers():
    with pytest.raises(InvalidScheme, match=r"CustomGradient\.fn: must be callable"):
        CustomGradient("grad")
    with pytest.raises(InvalidScheme, match=r"CustomGradient\.fn: is a plain Python callable"
                       r".*decorate it with @numba\.njit.*def grad\(q, out\)"):
        CustomGradient(_negative)

    @numba.njit
    def two_args_wrong(q):
        return -q

    with pytest.raises(InvalidScheme, match=r"CustomGradient\.fn: does not compile as "
                       r"grad\(q, out\)"):
        CustomGradient(two_args_wrong)

    @numba.njit
    def nan(q, out):
        out[:] = np.nan

    with pytest.raises(InvalidScheme, match=r"CustomGradient\.fn\(q, out\)"):
        CustomGradient(nan).gradient(presets.panda(), np.zeros(7))


@pytest.mark.parametrize("zone", [0.0, -0.1, 0.6, np.nan])
def test_a_joint_limit_zone_outside_its_range_is_named(zone):
    with pytest.raises(InvalidScheme, match=r"objectives\.JointLimitAvoidance\.zone"):
        JointLimitAvoidance(1.0, zone)


def test_joint_limit_avoidance_needs_limits_and_entries_must_be_objectives():
    with pytest.raises(InvalidScheme, match="no coordinate with finite position limits"):
        pack_objectives([JointLimitAvoidance()], presets.planar2r(), Task(position="x"))
    with pytest.raises(InvalidScheme, match=r"objectives\[0\]: is not an objective"):
        pack_objectives(["posture"], presets.panda(), Task())


@pytest.mark.parametrize("robot", ["panda", "irb6", "ur5e"])
def test_jacobian_derivatives_match_finite_differences_of_the_jacobian(robot, rng):
    # the loop-facing kernel, from the frames the loop computes (coupled, prismatic irb6 too)
    from trajik._kernels import chain as kc

    chain = presets.get(robot)
    C = chain.packed
    nj, dof = C.coupling.shape
    rows = np.arange(6, dtype=np.int64)
    A = np.zeros((0, dof))
    work = ko.workspace(nj, dof, 6)
    dJt, J, dJ = work[0], work[1], work[2]
    for q in random_q(chain, rng, 3):
        theta, z, o = np.empty(nj), np.empty((nj, 3)), np.empty((nj, 3))
        R, p, Jt = np.empty((3, 3)), np.empty(3), np.empty((6, nj))
        kc.joint_values(C.coupling, C.offset, q, theta)
        kc.frames_into(C.fixed, C.axis, C.kind, theta, z, o, R, p)
        kc.jacobian_theta_into(C.kind, z, o, p, Jt)
        ko.task_jacobian_derivatives_into(C.kind, z, o, p, Jt, C.coupling, rows, A, dJt, J, dJ)
        np.testing.assert_allclose(J, chain.jacobian(q), atol=1e-14)
        fd = _central(chain.jacobian, q)
        np.testing.assert_allclose(dJ, fd, atol=1e-8)
