"""trajik.results.plots: each figure written whole, at its size, and outside pyplot."""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from tests.conftest import source_env
from trajik import presets
from trajik.exceptions import InvalidInput
from trajik.references import Line, PathReference, Sinusoidal
from trajik.results import plots
from trajik.results.plots import (
    ERRORS_GRID,
    joints_grid,
    plot_errors,
    plot_joints,
    plot_limits,
    plot_sigma,
    prepare,
)
from trajik.schemes import Scheme
from trajik.tracking import track

DPI = 110  # save_figure's


@pytest.fixture(scope="module")
def traj():
    arm = presets.puma560_arm()
    p0 = arm.fk(np.zeros(3))[:3, 3]
    ref = PathReference(Line(p0, p0 + np.array([0.0, 0.1, -0.1])), Sinusoidal(), duration=0.2)
    return arm, track(arm, ref, Scheme("resolved-acceleration", Kp=100.0, Kd=20.0),
                      q0=np.zeros(3), dt=0.005)


def test_each_figure_is_a_png_of_its_size_and_never_overwrites(tmp_path, traj):
    arm, run = traj
    sizes = {  # inches, as each function lays its panels out
        "errors": ((7, 5.5), lambda p: plot_errors(run, p)),
        "joints": ((2.6 * 2 + 1, 6.5), lambda p: plot_joints(run, p, joints=[0, 2])),
        "sigma": ((7, 3), lambda p: plot_sigma(run, p)),
        "limits": ((3.0 * 3 + 1, 2.4), lambda p: plot_limits(run, arm.limits.lower,
                                                             arm.limits.upper, p)),
    }
    for name, ((w, h), draw) in sizes.items():
        path = draw(tmp_path / f"{name}.png")
        with Image.open(path) as im:
            assert im.format == "PNG" and im.size == (round(w * DPI), round(h * DPI)), name
            pixels = np.asarray(im.convert("L"))
        assert pixels.min() < 100 < pixels.max(), name  # something dark drawn on white
        before = path.read_bytes()
        with pytest.raises(InvalidInput, match="exists and would be overwritten"):
            draw(path)
        assert path.read_bytes() == before, name


def test_drawing_never_imports_pyplot_or_picks_a_backend(tmp_path):
    # a library must not touch the caller's pyplot state: no figure registered, no backend set
    code = f"""
import sys, numpy as np
from trajik import presets
from trajik.references import ConstantVector
from trajik.tracking import track
from trajik.results.plots import plot_errors
arm = presets.puma560_arm()
run = track(arm, ConstantVector(arm.fk(np.zeros(3))[:3, 3], t_end=0.01), q0=np.zeros(3),
            dt=0.005)
plot_errors(run, {str(tmp_path / "e.png")!r})
from trajik.results.plots import prepare, joints_grid
prepare([joints_grid(2)])  # (as trajik demo's writer runs it, while this process loads)
import matplotlib
print("matplotlib.pyplot" in sys.modules, matplotlib.rcParams._get_backend_or_none())
"""
    env = source_env()
    env.pop("MPLBACKEND", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=300, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split() == ["False", "None"]
    assert (tmp_path / "e.png").stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.png"]  # prepare() wrote nothing


def test_bad_limit_bands_are_named(tmp_path, traj):
    arm, run = traj
    for lower, field in ((["a", 0.0, 0.0], "lower"), (np.zeros(2), "lower")):
        with pytest.raises(InvalidInput, match=rf"^{field}: "):
            plot_limits(run, lower, arm.limits.upper, tmp_path / "limits.png")
    assert not (tmp_path / "limits.png").exists()


def test_a_figure_on_a_grid_built_ahead_is_the_same_picture(tmp_path, traj):
    # prepare() builds a figure's axes and first ticks before its data comes: the figure
    # drawn on them must be the one drawn from nothing, pixel for pixel (these panels draw
    # 5 to 11 ticks an axis: fewer than were built ahead, and more)
    _, run = traj
    for name, grid, draw in (("joints", joints_grid(3), lambda p: plot_joints(run, p)),
                             ("errors", ERRORS_GRID, lambda p: plot_errors(run, p)),
                             ("two", joints_grid(2), lambda p: plot_joints(run, p, [2, 0]))):
        fresh = draw(tmp_path / f"{name}-fresh.png")
        prepare([grid, grid])
        assert len(plots._BUILT[grid]) == 2, name
        ahead = [draw(tmp_path / f"{name}-ahead-{k}.png") for k in range(2)]
        assert plots._BUILT[grid] == [], name  # both taken
        with Image.open(fresh) as im:
            expected = np.asarray(im)
        for path in ahead:
            with Image.open(path) as im:
                assert np.array_equal(np.asarray(im), expected), path.name
