"""Figures of a joint trajectory, as the papers show them (matplotlib, imported lazily).

* :func:`plot_errors` — the CLIK paper's Fig. 2: ``||e(t)||`` and ``||edot(t)||``;
* :func:`plot_joints` — Muszyński & Tchoń's Fig. 3: positions, velocities, accelerations per joint;
* :func:`plot_sigma` — the smallest singular value of the task Jacobian.

Angles are drawn in degrees (a display edge); lengths in metres.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trajik.results.trajectory import JointTrajectory, guard_path

__all__ = ["plot_errors", "plot_joints", "plot_sigma", "pyplot", "save_figure"]


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path, overwrite: bool) -> Path:
    """Save ``fig`` to ``path`` (refusing to replace a file unless ``overwrite``) and close it."""
    p = guard_path(path, overwrite)
    fig.savefig(p, dpi=110, bbox_inches="tight")
    pyplot().close(fig)
    return p


def plot_errors(traj: JointTrajectory, path: str | Path, overwrite: bool = False,
                title: str | None = None) -> Path:
    """Task error norms ``||e||`` and ``||edot||`` against time, to ``path``."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for ax, values, label in ((axes[0], traj.error_norm, "||e||"),
                              (axes[1], traj.error_rate_norm, "||edot||")):
        ax.plot(traj.t, values, lw=1.2)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_title(title or "Task errors: a) position, b) velocity")
    axes[1].set_xlabel("t [s]")
    return save_figure(fig, path, overwrite)


def plot_joints(traj: JointTrajectory, path: str | Path, joints: Sequence[int] | None = None,
                overwrite: bool = False, title: str | None = None) -> Path:
    """Positions, velocities and accelerations of ``joints`` (indices; all by default)."""
    plt = pyplot()
    idx = list(range(traj.dof)) if joints is None else list(joints)
    fig, axes = plt.subplots(3, len(idx), figsize=(2.6 * len(idx) + 1, 6.5), squeeze=False,
                             sharex=True)
    rows = ((traj.q, ""), (traj.qd, "'"), (traj.qdd, "''"))
    for c, j in enumerate(idx):
        name = traj.coordinates[j]
        prism = traj.prismatic[j]
        scale = 1.0 if prism else 180.0 / np.pi
        units = ("m", "m/s", "m/s²") if prism else ("deg", "deg/s", "deg/s²")
        for r, (arr, tick) in enumerate(rows):
            ax = axes[r][c]
            ax.plot(traj.t, arr[:, j] * scale, lw=1.2)
            ax.set_title(f"{name}{tick} [{units[r]}]", fontsize=9)
            ax.grid(True, alpha=0.3)
            if r == 2:
                ax.set_xlabel("t [s]")
    fig.suptitle(title or "Joint a) positions, b) velocities, c) accelerations")
    fig.tight_layout()
    return save_figure(fig, path, overwrite)


def plot_sigma(traj: JointTrajectory, path: str | Path, overwrite: bool = False) -> Path:
    """Smallest singular value of the task Jacobian against time."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(traj.t, traj.sigma, lw=1.2)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("sigma_min(J)")
    ax.grid(True, alpha=0.3)
    return save_figure(fig, path, overwrite)
