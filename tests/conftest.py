import numpy as np
import pytest

from trajik import presets


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def random_q(chain, rng, n=None):
    """Random coordinates inside the chain's limits (or +-pi where unlimited)."""
    lo = np.where(np.isfinite(chain.limits.lower), chain.limits.lower, -np.pi)
    hi = np.where(np.isfinite(chain.limits.upper), chain.limits.upper, np.pi)
    shape = (chain.dof,) if n is None else (n, chain.dof)
    return rng.uniform(lo, hi, size=shape)


ALL_PRESETS = presets.names()
