"""The papers' worked examples as ready-made runs (``trajik demo``).

* ``puma`` — seed 001 (:mod:`trajik.demos.puma`);
* ``irb6`` — seed 000 (:mod:`trajik.demos.irb6`), when available.
"""

from __future__ import annotations

from trajik.demos.puma import PUMA_COMPARISON, DemoRun, puma_line, run_puma, solve

__all__ = ["PUMA_COMPARISON", "DemoRun", "puma_line", "run_puma", "solve"]

try:  # the IRb-6 demo lives in its own module
    from trajik.demos.irb6 import run_irb6

    __all__ += ["run_irb6"]
except ImportError:  # pragma: no cover - until the module exists
    pass
