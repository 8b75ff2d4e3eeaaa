"""trajik.demos.solved: the demos' figure layouts, as their files draw them."""

import pytest

from trajik import demos
from trajik.demos.solved import FIGURE_GRIDS
from trajik.results import plots


@pytest.mark.parametrize("name", sorted(FIGURE_GRIDS))
def test_each_demos_figures_take_the_grids_built_for_them(tmp_path, name):
    # trajik demo's writer builds FIGURE_GRIDS[name] ahead: the demo's figures must take every
    # one of them (a layout changed in the demo but not here would be built for nothing)
    if name == "puma":
        traj, files = demos.solve(demos.puma_line()), demos.puma_files
    else:
        traj, files = demos.solve_example27("normal-form"), demos.irb6_files
    plots.prepare(FIGURE_GRIDS[name])
    assert all(plots._BUILT[g] for g in FIGURE_GRIDS[name])
    for part in files(traj, tmp_path).parts:
        part()
    assert all(plots._BUILT[g] == [] for g in FIGURE_GRIDS[name])
    assert {p.suffix for p in tmp_path.iterdir()} >= {".png", ".csv", ".npz"}
