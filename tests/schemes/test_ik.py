"""solve_ik: the unconstrained descent as before, starts inside the limits, and bad settings."""

import dataclasses

import numpy as np
import pytest

from trajik import presets
from trajik.exceptions import InvalidInput, NoSolution
from trajik.kinematics import Task
from trajik.models import JointLimits
from trajik.schemes import solve_ik

Q0_ISSUE = np.array([0, -0.3, 0, -2.2, 0, 2.0, 0.785])


def test_unconstrained_descent_reaches_a_reachable_target():
    arm = presets.puma560_arm()
    target = arm.fk(np.array([0.3, -0.4, 0.5]))[:3, 3]
    sol = solve_ik(arm, Task(), target, np.zeros(3))
    assert sol.success and sol.residual < 1e-12
    np.testing.assert_allclose(arm.fk(sol.q)[:3, 3], target, atol=1e-12)


def test_within_limits_returns_a_solution_inside_them_closest_to_the_guess():
    panda = presets.panda()
    target = panda.fk(Q0_ISSUE)[:3, 3] + np.array([-0.3, 0.1, -0.1])
    sol = solve_ik(panda, Task(), target, Q0_ISSUE, within_limits=True, seeds=8)
    assert sol.success and panda.limits.contains(sol.q)
    np.testing.assert_allclose(panda.fk(sol.q)[:3, 3], target, atol=1e-10)
    # the starts include the guess itself (seeds=0): more seeds can only bring a closer one
    alone = solve_ik(panda, Task(), target, Q0_ISSUE, within_limits=True, seeds=0)
    assert np.linalg.norm(sol.q - Q0_ISSUE) <= np.linalg.norm(alone.q - Q0_ISSUE)
    again = solve_ik(panda, Task(), target, Q0_ISSUE, within_limits=True, seeds=8)
    np.testing.assert_array_equal(again.q, sol.q)  # deterministic


def test_within_limits_keeps_the_joints_in_range_where_the_plain_descent_leaves_them():
    # the Panda's elbow stretched: from a guess beyond joint 4's upper bound the plain descent
    # stays outside, the constrained one finds a configuration inside
    panda = presets.panda()
    guess = Q0_ISSUE.copy()
    guess[3] = 0.3  # 0.37 rad beyond panda_joint4's upper limit
    target = panda.fk(Q0_ISSUE)[:3, 3]
    plain = solve_ik(panda, Task(), target, guess)
    assert plain.success and not panda.limits.contains(plain.q)
    inside = solve_ik(panda, Task(), target, guess, within_limits=True)
    assert inside.success and panda.limits.contains(inside.q)


def test_an_unreachable_target_inside_the_limits_says_so_with_the_residual():
    panda = presets.panda()
    with pytest.raises(NoSolution, match=r"x_target: no configuration inside the joint limits "
                       r"reaches it from 5 starts: the smallest task error reached is [\d.]+"):
        solve_ik(panda, Task(), np.array([2.0, 0.0, 0.5]), Q0_ISSUE, within_limits=True,
                 seeds=4)


def test_limits_that_bind_are_named():
    # a planar 2R whose elbow may not bend: a point at 1.2 m needs q2 != 0 beyond its bound
    arm = dataclasses.replace(presets.planar2r(),
                              limits=JointLimits([-np.pi, -0.1], [np.pi, 0.1], ("q1", "q2")))
    with pytest.raises(NoSolution, match=r"with q2 at its bound"):
        solve_ik(arm, Task(position="xy"), np.array([1.2, 0.0]), np.zeros(2), within_limits=True,
                 seeds=3)


def test_zero_damping_on_a_redundant_arm_converges_instead_of_a_numpy_error():
    panda = presets.panda()
    target = panda.fk(Q0_ISSUE)[:3, 3] + 0.05
    sol = solve_ik(panda, Task(), target, Q0_ISSUE, damping=0.0)
    assert sol.success
    np.testing.assert_allclose(panda.fk(sol.q)[:3, 3], target, atol=1e-11)


@pytest.mark.parametrize(("key", "value"), [("damping", -1.0), ("damping", np.nan),
                                            ("damping", "small"), ("tol", 0.0),
                                            ("max_iterations", 0), ("seeds", -1)])
def test_bad_settings_name_themselves(key, value):
    arm = presets.puma560_arm()
    with pytest.raises(InvalidInput, match=rf"^{key}: "):
        solve_ik(arm, Task(), np.array([0.4, 0.0, 0.4]), np.zeros(3), **{key: value})


def test_a_bad_guess_names_q_guess():
    with pytest.raises(InvalidInput, match="q_guess"):
        solve_ik(presets.panda(), Task(), np.zeros(3), np.zeros(6))


@pytest.mark.parametrize("target", [[True, True, ""], ["0.4", "0", "0.4"], [0.4, 0.0],
                                    [0.4, np.nan, 0.4], [[0.4, 0.0, 0.4]], None])
def test_a_bad_target_names_x_target(target):
    # found by the fuzz suite's slow tier: a string cell ended in numpy's ValueError
    with pytest.raises(InvalidInput, match=r"^x_target(\[\d+\])?: "):
        solve_ik(presets.puma560_arm(), Task.position_only(), target, np.zeros(3))
