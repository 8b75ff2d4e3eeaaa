import os
from pathlib import Path

import numpy as np
import pytest

from trajik import presets

SRC = Path(__file__).resolve().parents[1] / "src"

#: The scenario most CLI and batch tests run: the CLIK paper's PUMA line, short (0.2 m in 0.2 s,
#: 41 samples), by scheme (11), drawing the errors figure. A test varies it by replacing a line
#: (``length = 0.2``, ``Kp = 100``, ...) or by appending keys to its last table, ``[output]``.
SMALL_SCENARIO = """
[robot]
preset = "puma560_arm"
[reference]
type = "line"
start = [0.4521, -0.15005, 0.4318]
direction = [0, 1, -1]
length = 0.2
duration = 0.2
[scheme]
law = "resolved-acceleration"
Kp = 100
Kd = 20
[run]
dt = 0.005
q0 = [0, 0, 0]
[output]
figures = ["errors"]
"""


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
