import os
from pathlib import Path

import numpy as np
import pytest

from trajik import presets

SRC = Path(__file__).resolve().parents[1] / "src"


def source_env(**extra):
    """``os.environ`` for a subprocess that imports these sources (``src/``) first.

    Not an installed copy: its kernels are cached apart, and would all compile again.
    """
    path = os.pathsep.join(filter(None, [str(SRC), os.environ.get("PYTHONPATH")]))
    return {**os.environ, "PYTHONPATH": path, **extra}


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
