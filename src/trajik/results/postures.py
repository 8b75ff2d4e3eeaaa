"""Postures of a chain along a joint trajectory, projected on a plane (Muszyński & Tchoń's Fig. 4).

Each drawn posture is the polyline through the chain's joint-frame origins and its tool point,
from :meth:`trajik.models.Chain.frames`; prismatic joints are drawn as the guide they slide along
(the track of the IRb-6), over their limits where those are finite. Lengths in metres.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik.exceptions import InvalidInput
from trajik.results.plots import TITLE_Y, new_figure, save_figure
from trajik.results.trajectory import JointTrajectory

if TYPE_CHECKING:  # (annotations only: a chain brings its kernels, and drawing loads none)
    from trajik.models import Chain

__all__ = ["PostureGeometry", "draw_postures", "plot_postures", "posture_geometry",
           "posture_points"]

_AXIS_NAMES = "xyz"


def posture_points(chain: Chain, q: ArrayLike) -> NDArray[np.float64]:
    """World positions of the joint-frame origins and the tool point [m].

    Parameters
    ----------
    chain : Chain
    q : array_like, shape (dof,) or (N, dof)

    Returns
    -------
    ndarray, shape (n_joints + 1, 3) or (N, n_joints + 1, 3)
        Base-to-tool polyline of each configuration.

    Examples
    --------
    >>> from trajik import presets
    >>> posture_points(presets.planar2r(), [0.0, 0.0]).round(3).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.7, 0.0, 0.0]]
    """
    return np.asarray(chain.frames(q))[..., :3, 3]


def _guides(chain: Chain, q: NDArray[np.float64]) -> list[tuple[str, NDArray[np.float64]]]:
    """Segment (2, 3) along which each prismatic joint slides, in the first configuration."""
    assert chain.coupling is not None and chain.offset is not None and chain.limits is not None
    frames = chain.frames(q[0])
    theta = q @ chain.coupling.T + chain.offset
    out = []
    for j, joint in enumerate(chain.joints):
        if joint.kind != "prismatic":
            continue
        lo, hi = float(theta[:, j].min()), float(theta[:, j].max())
        (cols,) = np.nonzero(chain.coupling[j])
        if cols.size == 1:  # one coordinate drives it: extend the guide to that one's limits
            c = int(cols[0])
            ends = chain.coupling[j, c] * np.array([chain.limits.lower[c], chain.limits.upper[c]])
            ends = ends[np.isfinite(ends)] + chain.offset[j]
            lo, hi = min(lo, *ends), max(hi, *ends)
        origin, axis = frames[j, :3, 3], frames[j, :3, :3] @ joint.axis
        out.append((joint.name, origin + np.outer([lo, hi], axis)))
    return out


class PostureGeometry(NamedTuple):
    """What :func:`draw_postures` draws: a chain's postures along a trajectory, in the world.

    The kinematics of :func:`plot_postures`, apart from its drawing (``trajik demo`` computes
    this where the kernels are loaded, and draws in another process). Lengths in metres.
    """

    name: str  # the chain's
    t: NDArray[np.float64]  # (N,) the trajectory's times (s)
    idx: NDArray[np.int64]  # (k,) the samples drawn
    step: int  # every step-th sample (and the last)
    points: NDArray[np.float64]  # (k, n_joints + 1, 3) each drawn posture's polyline
    tool: NDArray[np.float64]  # (N, 3) the tool path
    guides: list[tuple[str, NDArray[np.float64]]]  # each prismatic joint's guide (2, 3)


def posture_geometry(chain: Chain, traj: JointTrajectory,
                     every: int | None = None) -> PostureGeometry:
    """The postures of ``chain`` along ``traj``: every ``every``-th sample (and the last).

    About 12 postures by default. See :func:`plot_postures`.
    """
    n = len(traj.t)
    step = max(1, n // 12) if every is None else int(every)
    if step < 1:
        raise InvalidInput("every", "must be a positive number of samples", got=every)
    idx = np.unique(np.append(np.arange(0, n, step), n - 1))
    return PostureGeometry(chain.name, traj.t, idx, step, posture_points(chain, traj.q[idx]),
                           np.asarray(chain.fk(traj.q))[:, :3, 3], _guides(chain, traj.q))


def plot_postures(
    chain: Chain,
    traj: JointTrajectory,
    path: str | Path,
    *,
    every: int | None = None,
    plane: tuple[int, int] = (0, 2),
    target: ArrayLike | None = None,
    overwrite: bool = False,
    title: str | None = None,
) -> Path:
    """Draw the chain's postures along ``traj`` projected on a world plane, to ``path``.

    Parameters
    ----------
    chain : Chain
        The chain that ``traj`` moves.
    traj : JointTrajectory
    path : str or Path
        Image file; an existing one is refused unless ``overwrite``.
    every : int, optional
        Draw every ``every``-th sample (and the last); about 12 postures by default.
    plane : (int, int)
        World axes of the drawing, ``(0, 2)`` = the x–z plane (for the IRb-6 the ``y1 y3`` plane
        of the task, with the track along z).
    target : array_like, shape (M, 3), optional
        The desired tool path (world positions, m), drawn dashed.
    overwrite : bool
    title : str, optional

    Returns
    -------
    Path
    """
    _check_plane(plane)
    return draw_postures(posture_geometry(chain, traj, every), path, plane=plane, target=target,
                         overwrite=overwrite, title=title)


def _check_plane(plane: tuple[int, int]) -> None:
    if len(plane) != 2 or plane[0] == plane[1] or not set(plane) <= {0, 1, 2}:
        raise InvalidInput("plane", "must be two distinct world axes", got=plane,
                           expected="e.g. (0, 2) for x-z")


def draw_postures(geometry: PostureGeometry, path: str | Path, *, plane: tuple[int, int] = (0, 2),
                  target: ArrayLike | None = None, overwrite: bool = False,
                  title: str | None = None) -> Path:
    """Draw :func:`posture_geometry`'s postures, to ``path`` (as :func:`plot_postures`)."""
    _check_plane(plane)
    a, b = plane
    t, idx, pts, tool = geometry.t, geometry.idx, geometry.points, geometry.tool
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    fig = new_figure(7.5, 6)
    ax = fig.subplots()
    for name, seg in geometry.guides:
        ax.plot(seg[:, a], seg[:, b], color="0.6", lw=6, solid_capstyle="butt", zorder=0,
                label=f"guide of {name} (prismatic)")
    cmap = colormaps["viridis"]
    span = max(float(t[-1] - t[0]), 1e-300)
    for k, i in enumerate(idx):
        colour = cmap(float(t[i] - t[0]) / span)
        ax.plot(pts[k, :, a], pts[k, :, b], "-o", color=colour, lw=1.4, ms=3.0, zorder=2)
    ax.plot(tool[:, a], tool[:, b], color="k", lw=1.0, zorder=3, label="tool path")
    if target is not None:
        tgt = validation.array(target, "target", shape=(None, 3), finite=False)  # (NaN: a gap)
        ax.plot(tgt[:, a], tgt[:, b], "--", color="tab:red", lw=1.2, zorder=4,
                label="task path")
    mappable = ScalarMappable(cmap=cmap, norm=Normalize(t[0], t[-1]))
    fig.colorbar(mappable, ax=ax, label="t [s]")
    ax.set_xlabel(f"{_AXIS_NAMES[a]} [m]")
    ax.set_ylabel(f"{_AXIS_NAMES[b]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or f"{geometry.name}: postures every {geometry.step} samples",
                 y=TITLE_Y)
    return save_figure(fig, path, overwrite)
