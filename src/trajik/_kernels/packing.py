"""The flat argument bundles the compiled kernels take: one named tuple per concept.

Python objects pack themselves into these once (a :class:`~trajik.models.Chain` its
:class:`ChainArrays`, a :class:`~trajik.kinematics.Task` its :class:`TaskArrays`, a
:class:`~trajik.schemes.Scheme` its :class:`SchemeArrays`); the loop receives the bundles
instead of dozens of positional arguments. Numba types a named tuple by its fields, so each
field keeps one type (int, bool, float64 or a C-contiguous array) for every caller: a field of
another type would compile the loop again.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["BandArrays", "ChainArrays", "LimitArrays", "Outputs", "RedundancyArrays",
           "SchemeArrays", "TaskArrays"]


class ChainArrays(NamedTuple):
    """A chain's arrays (see :mod:`trajik._kernels.chain`)."""

    fixed: NDArray[np.float64]  # (nj + 1, 4, 4) fixed transforms, each joint about its z
    axis: NDArray[np.float64]  # (nj, 3)
    kind: NDArray[np.int64]  # (nj,) revolute or prismatic
    coupling: NDArray[np.float64]  # (nj, dof) theta = C q + offset
    offset: NDArray[np.float64]  # (nj,)


class TaskArrays(NamedTuple):
    """A task map's arrays (see :mod:`trajik._kernels.tasks`)."""

    pos_rows: NDArray[np.int64]
    orient: int
    iseq: NDArray[np.int64] | None  # (3,) the Euler sequence; None without Euler rows
    rev: bool
    A: NDArray[np.float64]
    b: NDArray[np.float64]


class RedundancyArrays(NamedTuple):
    """Objectives, weights, task priority and hard limits (see :mod:`trajik._kernels.sns`)."""

    on: bool  # the law's output goes through trajik._kernels.sns.redundancy_into
    enforce: bool  # keep the bounds below at every sample (SNS)
    winv: NDArray[np.float64]  # (dof,) inverse joint weights W^-1
    kinds: NDArray[np.int64]  # (K,) objective codes (trajik._kernels.objectives)
    params: NDArray[np.float64]  # (P,) their gains and parameters
    rows: NDArray[np.int64]  # geometric Jacobian rows of the manipulability's task
    A: NDArray[np.float64]  # (r, dof) its constant rows
    Kn: float  # 1/s, second-order laws: damping of the null-space velocity
    lower: NDArray[np.float64]  # (dof,) position limits (rad, m)
    upper: NDArray[np.float64]  # (dof,)
    amax: NDArray[np.float64]  # (dof,) acceleration limits (inf: none)
    vmax: NDArray[np.float64]  # (dof,) velocity limits (inf: none)
    n_primary: int  # task priority: the first n_primary rows are primary (0: no priority)
    # None, or a user's compiled gradient grad(q, out) (trajik._kernels.objectives.CUSTOM_
    # SIGNATURE, a first-class function: one compiled loop for every such function)
    custom: object = None


class SchemeArrays(NamedTuple):
    """A scheme packed for a task of ``m`` coordinates and ``dof`` joints.

    See :mod:`trajik._kernels.laws`; gains a law does not read are zeros.
    """

    law: int  # the law's code (trajik.schemes.laws.LAWS)
    inv: int  # the generalised inverse's code (trajik._kernels.linalg)
    second: bool  # the law outputs joint accelerations
    transpose: bool  # the law applies J^T instead of a generalised inverse
    K: NDArray[np.float64]  # (m,) 1/s
    Kp: NDArray[np.float64]  # (m,) 1/s^2
    Kd: NDArray[np.float64]  # (m,) 1/s
    Kv: NDArray[np.float64]  # (dof,) 1/s
    lam_max: float  # damping
    eps: float  # smallest-singular-value threshold
    vmax: NDArray[np.float64]  # (dof,) velocity limits (inf: none)
    redundancy: RedundancyArrays


class LimitArrays(NamedTuple):
    """Bounds of the joints, then of the linear limits with coefficient rows ``C``."""

    lower: NDArray[np.float64]  # (n_limits,)
    upper: NDArray[np.float64]  # (n_limits,)
    C: NDArray[np.float64]  # (n_limits - dof, dof)


class BandArrays(NamedTuple):
    """The singular passage's band: half-width in steps (0: off), gain, predicted crossings."""

    steps: float
    K: NDArray[np.float64]  # (m,) first-order gain inside the band (1/s)
    crossings: NDArray[np.float64]  # (n, 2) intervals [start, end] the band covers (s)
    mode: int = 0  # passage.PASSAGE or REDUCED (the reduced task)


class Outputs(NamedTuple):
    """The loop's float outputs over N samples (written in place)."""

    Q: NDArray[np.float64]  # (N, dof)
    QD: NDArray[np.float64]  # (N, dof)
    QDD: NDArray[np.float64]  # (N, dof)
    X: NDArray[np.float64]  # (N, nx)
    E: NDArray[np.float64]  # (N, m)
    ED: NDArray[np.float64]  # (N, m)
    SIG: NDArray[np.float64]  # (N,)
    MAN: NDArray[np.float64]  # (N,)
    SIGNED: NDArray[np.float64]  # (N,) with the passage on, else (0,)
    ALPHA: NDArray[np.float64]  # (N, 2) with the passage on, else (0, 2)
    SLACK: NDArray[np.float64]  # (N, n_limits)
    SCALE: NDArray[np.float64]  # (N,) task scale of the hard limits when enforced, else (0,)
    SATURATED: NDArray[np.int64]  # (N,) bit j: joint j saturated (enforced limits), else (0,)
    STOP: NDArray[np.float64]  # (1,)
