"""The papers' worked examples as ready-made runs (``trajik demo``).

* ``puma`` — the CLIK paper (:mod:`trajik.demos.puma`);
* ``irb6`` — Muszyński & Tchoń (:mod:`trajik.demos.irb6`).
"""

from __future__ import annotations

from trajik.demos.irb6 import IRB6_METHODS, Example27, run_irb6, solve_example27
from trajik.demos.puma import PUMA_COMPARISON, DemoRun, puma_line, run_puma, solve

__all__ = ["IRB6_METHODS", "PUMA_COMPARISON", "DemoRun", "Example27", "puma_line", "run_irb6",
           "run_puma", "solve", "solve_example27"]
