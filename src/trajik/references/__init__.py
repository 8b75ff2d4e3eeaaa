"""Task-space references with exact time derivatives.

A reference gives, for a batch of times, the desired value of the task coordinates and its first
three time derivatives (SI units: m, rad, s):

- paths × timing laws: :class:`PathReference` over a :class:`Line`, :class:`Arc` or
  :class:`Ellipse`, timed by :class:`Sinusoidal`, :class:`HalfSine`, :class:`Trapezoidal`,
  :class:`Quintic` or :class:`Linear` (or :func:`profile_from_name`);
- orientation: :class:`Slerp`, :class:`ConstantOrientation`; poses: :class:`PoseFromParts`;
- data: :class:`SampledReference` (splines through arrays or a CSV file);
- formulas in ``t``: :class:`FormulaReference` (SymPy, imported only when used);
- extension past the end: :class:`Hold`, :class:`HoldPose`; :class:`ConstantVector`;
- one after another: :class:`Segments`, :class:`PoseSegments`, and :func:`waypoints` (rest to
  rest along lines through points, optionally turning through rotations, with dwells).

The built-in paths, timing laws, slerp, constants, poses from parts and holds are compiled: each
describes itself as a flat spec that one Numba kernel samples (:mod:`trajik._kernels.references`),
and :func:`trajik.track` fills the run's task arrays with it directly. A :class:`Path` or
:class:`Profile` of your own (implement ``_points`` or ``_inside`` in numpy) works everywhere
too, through numpy, as do the sampled, formula and segment references.

Examples
--------
The CLIK paper's line: 0.5 m in 0.5 s with a sinusoidal velocity, peak speed ``2 L / T``:

>>> import numpy as np
>>> from trajik.references import Line, PathReference, Sinusoidal
>>> start = np.array([0.4521, -0.15005, 0.4318])
>>> line = Line(start, start + 0.5 * np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0))
>>> ref = PathReference(line, Sinusoidal(), duration=0.5)
>>> round(float(np.linalg.norm(ref.sample([0.25]).xd)), 12)
2.0
"""

from trajik.references.base import (
    OrientationReference,
    OrientationSamples,
    PoseReference,
    PoseSamples,
    Samples,
    VectorReference,
)
from trajik.references.constant import ConstantVector
from trajik.references.formula import FormulaReference
from trajik.references.hold import Hold, HoldPose
from trajik.references.orientation import ConstantOrientation, PoseFromParts, Slerp
from trajik.references.path_reference import PathReference
from trajik.references.paths import Arc, Ellipse, Line, Path, PathPoints
from trajik.references.profiles import (
    PROFILES,
    HalfSine,
    Linear,
    Profile,
    Quintic,
    Sinusoidal,
    Timing,
    Trapezoidal,
    profile_from_name,
)
from trajik.references.sampled import SampledReference
from trajik.references.segments import PoseSegments, Segments, waypoints

__all__ = [
    "PROFILES",
    "Arc",
    "ConstantOrientation",
    "ConstantVector",
    "Ellipse",
    "FormulaReference",
    "HalfSine",
    "Hold",
    "HoldPose",
    "Line",
    "Linear",
    "OrientationReference",
    "OrientationSamples",
    "Path",
    "PathPoints",
    "PathReference",
    "PoseFromParts",
    "PoseReference",
    "PoseSamples",
    "PoseSegments",
    "Profile",
    "Quintic",
    "SampledReference",
    "Samples",
    "Segments",
    "Sinusoidal",
    "Slerp",
    "Timing",
    "Trapezoidal",
    "VectorReference",
    "profile_from_name",
    "waypoints",
]
