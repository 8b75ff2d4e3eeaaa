"""Figures of a joint trajectory, as the papers show them (matplotlib, imported lazily).

* :func:`plot_errors` — the CLIK paper's Fig. 2: ``||e(t)||`` and ``||edot(t)||``;
* :func:`plot_joints` — Muszyński & Tchoń's Fig. 3: positions, velocities, accelerations per joint;
* :func:`plot_sigma` — the smallest singular value of the task Jacobian;
* :func:`plot_limits` — joint positions inside their limit bands, and the task scale of a run
  with hard limits.

Angles are drawn in degrees (a display edge); lengths in metres.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from trajik import validation
from trajik._files import atomic_open
from trajik.results.trajectory import JointTrajectory

__all__ = ["ERRORS_GRID", "TITLE_Y", "Grid", "joints_grid", "margins", "new_figure",
           "plot_errors", "plot_joints", "plot_limits", "plot_sigma", "prepare", "preparing",
           "save_figure"]

#: Height of every axes title (fraction of the axes, just above its top edge). A fixed height:
#: matplotlib's automatic one measures the axes' tick labels once more per title to lift it over
#: any on top (measured: 0.9 s of the demo's four figures), and these figures have none there.
TITLE_Y = 1.0


def new_figure(width: float, height: float) -> Any:
    """A matplotlib ``Figure`` of ``width`` x ``height`` inches, drawn to PNG by Agg.

    Outside ``pyplot``: no backend is chosen or changed for the caller, no global registry
    holds the figure (nothing to close; safe in a worker's threads), and ``pyplot`` itself is
    never imported. matplotlib is imported on first use.

    >>> fig = new_figure(2.0, 1.0)
    >>> [float(v) for v in fig.get_size_inches()]
    [2.0, 1.0]
    """
    from matplotlib.backends import backend_agg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    backend_agg.FigureCanvasAgg(fig)
    return fig


def prepare(grids: Iterable[Grid] = ()) -> None:
    """Import matplotlib and draw a titled line once, to memory: what a first figure pays.

    About 0.35 s here (the import, Agg's font loading and its text layout; on a machine where
    matplotlib never ran, its font list is built too), spent while there is nothing else to do:
    a worker's start, or ``trajik demo`` waiting for its kernels (or, warm, for its imports).
    The figure is drawn to a buffer and dropped.

    Each of ``grids`` is then built ahead (:meth:`Grid.build`, with its first ticks), for the
    next figure of that layout to take: a third of such a figure's time (measured: the IRb-6
    demo's 12-panel joints figure 0.30 s after a grid built ahead, 0.45 s from nothing; the
    building 0.19 s). Worth it where the figure's data comes later; in a process forked
    afterwards (``trajik demo``'s writer), each fork takes its own copy.
    """
    for _ in preparing(grids):
        pass


def preparing(grids: Iterable[Grid] = ()) -> Iterator[None]:
    """:func:`prepare` a step at a time: the first figure, then one grid per step.

    For a process with other work to watch for between the steps (``trajik demo``'s writer,
    :class:`trajik._writer.Writer`).
    """
    import io

    fig = new_figure(1.0, 1.0)
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0])
    ax.set_title("t", y=TITLE_Y)
    ax.set_xlabel("t [s]")
    fig.savefig(io.BytesIO(), format="png", dpi=20)
    for grid in grids:
        yield
        built = grid.build()
        for ax in built[0].axes:
            # (drawing creates each tick the locator asks for, and most of a panel's time is
            # there: these are taken as they are, more made if a figure's data needs more)
            ax.xaxis.get_major_ticks(_TICKS_AHEAD)
            ax.yaxis.get_major_ticks(_TICKS_AHEAD)
        _BUILT.setdefault(grid, []).append(built)


_TICKS_AHEAD = 6  # per axis (the demos' panels draw 5-9)
_BUILT: dict[Grid, list[tuple[Any, Any]]] = {}  # the grids prepare() built, not taken yet


@dataclass(frozen=True)
class Grid:
    """A figure's layout: ``rows`` x ``cols`` axes sharing x, each gridded.

    Sizes and margins in inches, gaps as fractions of an axes (as :func:`margins` takes them).

    Examples
    --------
    >>> fig, axes = joints_grid(2).take()
    >>> axes.shape, [float(v) for v in fig.get_size_inches()]
    ((3, 2), [6.2, 6.5])
    """

    width: float
    height: float
    rows: int
    cols: int
    left: float = 0.75
    right: float = 0.2
    bottom: float = 0.55
    top: float = 0.6
    wspace: float = 0.3
    hspace: float = 0.45
    which: str = "major"  # the ticks the grid lines follow

    def build(self) -> tuple[Any, Any]:
        """A new figure in this layout and its axes, ``(rows, cols)``."""
        fig = new_figure(self.width, self.height)
        axes = fig.subplots(self.rows, self.cols, squeeze=False, sharex=True)
        for ax in axes.flat:
            ax.grid(True, which=self.which, alpha=0.3)
        margins(fig, left=self.left, right=self.right, bottom=self.bottom, top=self.top,
                wspace=self.wspace, hspace=self.hspace)
        return fig, axes

    def take(self) -> tuple[Any, Any]:
        """One built ahead by :func:`prepare` if one is left, else :meth:`build`."""
        ready = _BUILT.get(self)
        return ready.pop() if ready else self.build()


def joints_grid(n: int) -> Grid:
    """The layout of :func:`plot_joints` for ``n`` joints: a column each."""
    return Grid(2.6 * n + 1, 6.5, 3, n, left=0.6, top=0.65, wspace=0.35, hspace=0.35)


#: The layout of :func:`plot_errors`.
ERRORS_GRID = Grid(7, 5.5, 2, 1, left=0.85, top=0.75, hspace=0.2, which="both")


def margins(fig: Any, left: float = 0.75, right: float = 0.2, bottom: float = 0.55,
            top: float = 0.6, wspace: float = 0.3, hspace: float = 0.45) -> None:
    """Fixed margins (inches) and gaps (fractions of an axes) around ``fig``'s axes.

    Instead of ``tight_layout`` or ``bbox_inches="tight"``, each of which draws the whole
    figure once more to measure it (measured: a 12-panel joint figure in half the time).
    """
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1.0 - right / w, bottom=bottom / h,
                        top=1.0 - top / h, wspace=wspace, hspace=hspace)


def save_figure(fig: Any, path: str | Path, overwrite: bool) -> Path:
    """Save ``fig`` to ``path`` as PNG, atomically (a file there needs ``overwrite``).

    The layout is the figure's own (see :func:`margins`): saving draws it once.
    """
    p = Path(path)
    with atomic_open(p, "wb", overwrite=overwrite) as fh:
        fig.savefig(fh, format="png", dpi=110)
    return p


def plot_errors(traj: JointTrajectory, path: str | Path, overwrite: bool = False,
                title: str | None = None) -> Path:
    """Task error norms ``||e||`` and ``||edot||`` against time, to ``path``."""
    fig, panels = ERRORS_GRID.take()
    axes = panels[:, 0]
    for ax, values, label in ((axes[0], traj.error_norm, "||e||"),
                              (axes[1], traj.error_rate_norm, "||edot||")):
        ax.plot(traj.t, values, lw=1.2)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
        ax.set_ylabel(label)
    axes[0].set_title(title or "Task errors: a) position, b) velocity", y=TITLE_Y)
    axes[1].set_xlabel("t [s]")
    return save_figure(fig, path, overwrite)


def plot_joints(traj: JointTrajectory, path: str | Path, joints: Sequence[int] | None = None,
                overwrite: bool = False, title: str | None = None) -> Path:
    """Positions, velocities and accelerations of ``joints`` (indices; all by default)."""
    idx = list(range(traj.dof)) if joints is None else list(joints)
    fig, axes = joints_grid(len(idx)).take()
    rows = ((traj.q, ""), (traj.qd, "'"), (traj.qdd, "''"))
    for c, j in enumerate(idx):
        name = traj.coordinates[j]
        prism = traj.prismatic[j]
        scale = 1.0 if prism else 180.0 / np.pi
        units = ("m", "m/s", "m/s²") if prism else ("deg", "deg/s", "deg/s²")
        for r, (arr, tick) in enumerate(rows):
            ax = axes[r][c]
            ax.plot(traj.t, arr[:, j] * scale, lw=1.2)
            ax.set_title(f"{name}{tick} [{units[r]}]", fontsize=9, y=TITLE_Y)
            if r == 2:
                ax.set_xlabel("t [s]")
    fig.suptitle(title or "Joint a) positions, b) velocities, c) accelerations")
    return save_figure(fig, path, overwrite)


def plot_sigma(traj: JointTrajectory, path: str | Path, overwrite: bool = False) -> Path:
    """Smallest singular value of the task Jacobian against time."""
    fig = new_figure(7, 3)
    ax = fig.subplots()
    ax.plot(traj.t, traj.sigma, lw=1.2)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("sigma_min(J)")
    ax.grid(True, alpha=0.3)
    margins(fig, top=0.25)
    return save_figure(fig, path, overwrite)


def plot_limits(traj: JointTrajectory, lower: ArrayLike, upper: ArrayLike,
                path: str | Path, overwrite: bool = False, title: str | None = None) -> Path:
    """Each joint's position against its limit band (shaded outside), then the task scale.

    ``lower``, ``upper`` (dof,): the position limits (rad, m; infinite: no band). The last panel,
    drawn when the run enforced its limits (``traj.task_scale``), is the factor the task was
    scaled by over time (1: whole).
    """
    n = traj.dof
    lower = validation.array(lower, "lower", shape=(n,), finite=False)  # (infinite: no band)
    upper = validation.array(upper, "upper", shape=(n,), finite=False)
    panels = n + (1 if traj.task_scale is not None else 0)
    cols = min(4, panels)
    rows = -(-panels // cols)
    fig = new_figure(3.0 * cols + 1, 2.4 * rows)
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    flat = [ax for row in axes for ax in row]
    for j in range(n):
        ax = flat[j]
        scale = 1.0 if traj.prismatic[j] else 180.0 / np.pi
        ax.plot(traj.t, traj.q[:, j] * scale, lw=1.2)
        for bound, side in ((lower[j], -1), (upper[j], 1)):
            if np.isfinite(bound):
                b = bound * scale
                ax.axhline(b, color="k", lw=0.8)
                span = max(np.ptp(traj.q[:, j] * scale), 1.0)
                ax.axhspan(b, b + side * 0.2 * span, color="r", alpha=0.15)
        unit = "m" if traj.prismatic[j] else "deg"
        ax.set_title(f"{traj.coordinates[j]} [{unit}]", fontsize=9, y=TITLE_Y)
        ax.grid(True, alpha=0.3)
    if traj.task_scale is not None:
        ax = flat[n]
        ax.plot(traj.t, traj.task_scale, lw=1.2, color="C3")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title("task scale", fontsize=9, y=TITLE_Y)
        ax.grid(True, alpha=0.3)
    for ax in flat[panels:]:
        ax.set_visible(False)
    for ax in flat[:panels]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title or "Joint positions and their limits")
    margins(fig, left=0.7, top=0.65, wspace=0.35, hspace=0.55)
    return save_figure(fig, path, overwrite)
