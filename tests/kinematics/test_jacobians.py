"""The geometric Jacobian and the exact drift against central finite differences."""

import numpy as np
import pytest

from tests.conftest import ALL_PRESETS, random_q
from trajik import presets

H = 1e-6


def _fd_jacobian(chain, q):
    n = chain.dof
    J = np.zeros((6, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = H
        Tp, Tm = chain.fk(q + e), chain.fk(q - e)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * H)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * H)
        W = dR @ chain.fk(q)[:3, :3].T  # skew(omega)
        J[3:, i] = [W[2, 1], W[0, 2], W[1, 0]]
    return J


@pytest.mark.parametrize("name", ALL_PRESETS)
def test_jacobian_against_finite_differences(name, rng):
    chain = presets.get(name)
    for _ in range(10):
        q = random_q(chain, rng)
        np.testing.assert_allclose(chain.jacobian(q), _fd_jacobian(chain, q), atol=1e-8)


@pytest.mark.parametrize("name", ALL_PRESETS)
def test_drift_against_finite_differences(name, rng):
    chain = presets.get(name)
    for _ in range(10):
        q = random_q(chain, rng)
        qd = rng.uniform(-2, 2, chain.dof)
        jdot_fd = (chain.jacobian(q + H * qd) - chain.jacobian(q - H * qd)) / (2 * H)
        np.testing.assert_allclose(chain.jdot(q, qd), jdot_fd, atol=1e-7)
        np.testing.assert_allclose(chain.jdot_qdot(q, qd), jdot_fd @ qd, atol=1e-7)


@pytest.mark.parametrize("name", ALL_PRESETS)
def test_drift_is_tool_acceleration_at_zero_qdd(name, rng):
    # xdd = J qdd + Jdot qd: along q(t) = q0 + t qd (qdd = 0) the tool point's acceleration is the
    # drift's linear part; check against a second difference of the position.
    chain = presets.get(name)
    q = random_q(chain, rng)
    qd = rng.uniform(-1, 1, chain.dof)
    h = 1e-4
    p = [chain.fk(q + k * h * qd)[:3, 3] for k in (-1, 0, 1)]
    acc = (p[0] - 2 * p[1] + p[2]) / h**2
    np.testing.assert_allclose(chain.jdot_qdot(q, qd)[:3], acc, atol=1e-6)
