"""The papers' worked examples as ready-made runs (``trajik demo``).

* ``puma`` — the CLIK paper (:mod:`trajik.demos.puma`);
* ``irb6`` — Muszyński & Tchoń (:mod:`trajik.demos.irb6`).

Each is ``run_*`` = ``solve_*`` (the runs, in memory: :class:`Solved`) then ``write_*`` (the
files, report.html last). ``*_files`` gives those files as tasks (:class:`Files`), and
``solve_*(on_trajectory=...)`` hands the run written out over as soon as it is solved:
``trajik demo`` writes the files side by side in forked processes while the comparison's
other runs solve.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from trajik._lazy import lazy_attributes

if TYPE_CHECKING:
    from trajik.demos.irb6 import (
        IRB6_METHODS,
        Example27,
        irb6_files,
        run_irb6,
        solve_example27,
        solve_irb6,
        write_irb6,
    )
    from trajik.demos.puma import (
        PUMA_COMPARISON,
        DemoRun,
        puma_files,
        puma_line,
        run_puma,
        solve,
        solve_puma,
        write_puma,
    )
    from trajik.demos.solved import Files, Solved

# imported on first use (see trajik._lazy): a process that only writes a demo's files
# (trajik.demos.solved) loads no solver
_WHERE = {name: f"trajik.demos.{module}" for module, names in (
    ("irb6", ("IRB6_METHODS", "Example27", "irb6_files", "run_irb6", "solve_example27",
              "solve_irb6", "write_irb6")),
    ("puma", ("PUMA_COMPARISON", "DemoRun", "puma_files", "puma_line", "run_puma", "solve",
              "solve_puma", "write_puma")),
    ("solved", ("Files", "Solved"))) for name in names}
__getattr__, __dir__ = lazy_attributes(globals(), _WHERE)

__all__ = ["IRB6_METHODS", "PUMA_COMPARISON", "DemoRun", "Example27", "Files", "Solved",
           "irb6_files", "puma_files", "puma_line", "run_irb6", "run_puma", "solve",
           "solve_example27", "solve_irb6", "solve_puma", "write_irb6", "write_puma"]
