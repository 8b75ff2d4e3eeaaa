"""trajik.kinematics.measures against their closed forms (eigenvalues of J J^T, determinants)."""

import numpy as np

from trajik.kinematics import (
    condition_number,
    manipulability,
    sigma_and_manipulability,
    smallest_singular_value,
)


def test_measures_of_a_stack_are_the_closed_forms():
    rng = np.random.default_rng(7)
    J = rng.normal(size=(20, 3, 5))  # wide (redundant) Jacobians
    JJt = J @ J.transpose(0, 2, 1)
    np.testing.assert_allclose(manipulability(J), np.sqrt(np.linalg.det(JJt)), rtol=1e-12)
    eig = np.linalg.eigvalsh(JJt)
    np.testing.assert_allclose(smallest_singular_value(J), np.sqrt(eig[:, 0]), rtol=1e-10)
    np.testing.assert_allclose(condition_number(J), np.sqrt(eig[:, -1] / eig[:, 0]), rtol=1e-10)
    sigma, manip = sigma_and_manipulability(J)
    np.testing.assert_array_equal(sigma, smallest_singular_value(J))
    np.testing.assert_array_equal(manip, manipulability(J))


def test_one_jacobian_gives_floats_and_a_singular_one_is_named_by_zero():
    J = np.array([[2.0, 0.0, 0.0], [0.0, 0.5, 0.0]])
    assert sigma_and_manipulability(J) == (0.5, 1.0)
    assert isinstance(smallest_singular_value(J), float)
    singular = np.array([[1.0, 2.0], [2.0, 4.0]])
    assert manipulability(singular) < 1e-15 and condition_number(singular) > 1e15
