"""Input validation: one policy for every number, array, rotation, gain and time in trajik.

The policy, applied at every edge of the library:

- a *number* is a real number: ``int``, ``float`` or a NumPy integer/float scalar (or 0-d
  array). Booleans are refused (``dt=True`` is a mistake, not 1 s), so are strings (a quoted
  number is reported, not converted) and complex values (the imaginary part would be dropped);
- an *array* has exactly the shape asked for, a real numeric dtype (no object, string, bool or
  complex arrays, no ragged nesting) and, unless allowed, finite entries;
- a *time* step or span is large enough for double precision to resolve it
  (:data:`MIN_STEP_S`), and a run allocates no more than :data:`MAX_SAMPLE_BYTES`.

Every failure raises :class:`~trajik.exceptions.InvalidInput` (or the subclass the caller names
with ``error=``) naming the Python parameter (``dt``); the scenario layer renames it to its own
key (``run.dt``). This module sits below the models in the import graph: it imports only NumPy
and :mod:`trajik.exceptions`.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik.exceptions import InvalidInput

__all__ = [
    "MAX_SAMPLE_BYTES",
    "MAX_SPAN_S",
    "MIN_STEP_S",
    "ROTATION_TOL",
    "array",
    "flag",
    "gain",
    "guard_samples",
    "real",
    "rotation",
    "shape_text",
    "time_step",
    "times",
    "transform",
]

#: Tolerance on ``max |R^T R - I|`` and ``|det R - 1|`` for a matrix to count as a rotation.
ROTATION_TOL = 1e-9

#: Smallest time step or span (s) per unit of the largest time magnitude (at least 1 s): below
#: it ``t + dt`` keeps fewer than ~7 significant digits of ``dt`` and the reference kernels'
#: ``1 / T**3`` terms approach overflow.
MIN_STEP_S = 1e-9

#: Longest time step or span (s): over 30 years is a unit mistake, and the reference kernels'
#: ``T**3`` terms overflow from about 5e102 s.
MAX_SPAN_S = 1e9

#: Largest memory (bytes) a run's sample arrays may take before trajik refuses to allocate.
MAX_SAMPLE_BYTES = 4 * 2**30

_F64 = np.dtype(np.float64)
_REAL_KINDS = "iuf"


def shape_text(shape: tuple[int | None, ...]) -> str:
    """A shape as error messages show it; ``None`` is any length.

    Examples
    --------
    >>> shape_text((3,)), shape_text((None, 6))
    ('(3,)', '(n, 6)')
    """
    dims = ", ".join("n" if s is None else str(s) for s in shape)
    return f"({dims},)" if len(shape) == 1 else f"({dims})"


def _is_real_scalar(value: Any) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in _REAL_KINDS
    return isinstance(value, numbers.Real)


def _kind_text(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "a bool"
    if isinstance(value, (str, bytes)):
        return "a string"
    if isinstance(value, (complex, np.complexfloating)):
        return "a complex number"
    if isinstance(value, numbers.Real):
        return "a number"
    return type(value).__name__


def flag(value: Any, name: str, *, error: type[InvalidInput] = InvalidInput) -> bool:
    """``value`` as a bool: ``True``/``False`` (or a NumPy bool), nothing merely truthy.

    ``overwrite="no"`` is a non-empty string, so truthy: taken as it stands it would replace
    the file the caller meant to keep.

    Examples
    --------
    >>> flag(np.bool_(True), "overwrite")
    True
    >>> flag("no", "overwrite")
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: overwrite: must be True or False, not a string (got 'no')
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise error(name, f"must be True or False, not {_kind_text(value)}", got=value)


def real(value: Any, name: str, *, positive: bool = False, nonnegative: bool = False,
         finite: bool = True, allow_nan: bool = False, integer: bool = False,
         error: type[InvalidInput] = InvalidInput) -> float:
    """``value`` as a Python float, checked against the number policy.

    Parameters
    ----------
    value : int, float or NumPy real scalar
        Not a bool, string or complex number.
    name : str
        The parameter's name, shown in the error (``"dt"``).
    positive, nonnegative : bool
        Require ``value > 0`` or ``value >= 0``.
    finite : bool
        Refuse ``±inf`` (default); NaN is refused unless ``allow_nan``.
    allow_nan : bool
        Accept NaN (a documented "not set" marker, never a tolerance).
    integer : bool
        Require an integral value (``3`` or ``3.0``).
    error : type of InvalidInput
        The error class raised (the caller's domain).

    Returns
    -------
    float

    Raises
    ------
    InvalidInput
        (``error``) naming ``name``.

    Examples
    --------
    >>> real(np.float32(0.5), "dt", positive=True)
    0.5
    >>> real(True, "dt")
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: dt: must be a number, not a bool (got True)
    >>> real("0.002", "dt")
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: dt: must be a number, not a string (got '0.002')
    """
    if not _is_real_scalar(value):
        kind = _kind_text(value)
        raise error(name, f"must be a {'real ' if 'complex' in kind else ''}number, not {kind}",
                    got=value)
    try:
        out = float(value)
    except OverflowError:
        raise error(name, "is too large", got=value, expected="a float-sized number") from None
    if math.isnan(out):
        if allow_nan:
            return out
        raise error(name, "must be finite", got=value, expected="a number, not NaN")
    if finite and math.isinf(out):
        raise error(name, "must be finite", got=value)
    if positive and not out > 0.0:
        raise error(name, "must be positive", got=value, expected="a number > 0")
    if nonnegative and not out >= 0.0:
        raise error(name, "must not be negative", got=value, expected="a number >= 0")
    if integer and not out.is_integer():
        raise error(name, "must be a whole number", got=value, expected="an integer")
    return out


def array(value: Any, name: str, *, shape: tuple[int | None, ...] | None = None,
          copy: bool = False, finite: bool = True,
          error: type[InvalidInput] = InvalidInput) -> NDArray[np.float64]:
    """``value`` as a float64 array of exactly ``shape``, checked against the array policy.

    Aliasing rule: with ``copy=False`` a float64 ``ndarray`` that passes is returned *itself*
    (the caller must not write to it; other inputs are converted into a new array); with
    ``copy=True`` the result is always a private, read-only copy, for frozen objects that must
    not see later edits of the caller's array.

    Parameters
    ----------
    value : array_like
        Real numbers: no bool, string, complex or object entries, no ragged nesting.
    name : str
        The parameter's name, shown in the error.
    shape : tuple of int or None, optional
        The exact shape (``None`` in a position: any length there; omitted: any shape).
    copy : bool
        See the aliasing rule above.
    finite : bool
        Refuse NaN and inf entries (default).
    error : type of InvalidInput
        The error class raised.

    Returns
    -------
    ndarray of float64, shape ``shape``

    Raises
    ------
    InvalidInput
        (``error``) naming ``name``, and the first bad index for a non-finite entry.

    Examples
    --------
    >>> array([0.1, 0.2, 0.3], "q0", shape=(3,))
    array([0.1, 0.2, 0.3])
    >>> array([[0.1, 0.2, 0.3]], "q0", shape=(3,))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: q0: has the wrong shape (got 'shape (1, 3)'; ...)
    >>> array([1 + 2j, 0, 0], "q0", shape=(3,))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: q0: must be real numbers, not complex ...
    """
    if type(value) is np.ndarray and value.dtype is _F64 and not copy:
        arr = value
    else:
        if isinstance(value, (str, bytes)):
            raise error(name, "must be numeric, not a string", got=value,
                        expected=_expected(shape))
        try:
            raw = np.array(value) if copy else np.asarray(value)
        except (TypeError, ValueError):
            raise error(name, "must be a rectangular array of numbers (rows of equal length)",
                        got=value, expected=_expected(shape)) from None
        kind = raw.dtype.kind
        if kind == "c":
            raise error(name, "must be real numbers, not complex", got=value,
                        expected=_expected(shape))
        if kind not in _REAL_KINDS:
            what = {"b": "bools", "U": "strings", "S": "strings", "O": "mixed or nested objects"}
            raise error(name, f"must be numeric, not {what.get(kind, raw.dtype.name)}",
                        got=value, expected=_expected(shape))
        arr = raw.astype(np.float64, copy=False) if not copy else raw.astype(np.float64)
    if shape is not None and (arr.ndim != len(shape) or any(
            want is not None and have != want
            for have, want in zip(arr.shape, shape, strict=False))):
        raise error(name, "has the wrong shape", got=f"shape {arr.shape}",
                    expected=f"shape {shape_text(shape)}")
    if finite and not _all_finite(arr):
        bad = np.unravel_index(int(np.flatnonzero(~np.isfinite(arr))[0]), arr.shape)
        where = "".join(f"[{int(i)}]" for i in bad)
        raise error(f"{name}{where}", "must be finite (no NaN or inf)", got=float(arr[bad]))
    if copy:
        arr.setflags(write=False)
    return arr


def _expected(shape: tuple[int | None, ...] | None) -> str:
    return "an array of numbers" if shape is None else f"an array of shape {shape_text(shape)}"


def _all_finite(arr: NDArray[np.float64]) -> bool:
    # the coordinate vectors and transforms of most calls are small: Python's isfinite over a
    # list is several times faster than np.isfinite(...).all() for them
    if arr.size <= 16:
        return all(map(math.isfinite, arr.ravel().tolist()))
    return bool(np.isfinite(arr).all())


def rotation(value: Any, name: str, *,
             error: type[InvalidInput] = InvalidInput) -> NDArray[np.float64]:
    """A 3x3 proper rotation matrix: orthonormal and ``det R = +1`` within :data:`ROTATION_TOL`.

    Returns a private read-only copy (see :func:`array`).

    Examples
    --------
    >>> rotation(np.eye(3), "R0").flags.writeable
    False
    >>> rotation(np.diag([1.0, 1.0, -1.0]), "R0")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: R0: must be a proper rotation (got 'det = -1'; ...)
    """
    R = array(value, name, shape=(3, 3), copy=True, error=error)
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > ROTATION_TOL:
        raise error(name, "must be an orthonormal matrix", got=f"max |R^T R - I| = {err:.3g}",
                    expected=f"<= {ROTATION_TOL:g}")
    det = float(np.linalg.det(R))
    if abs(det - 1.0) > ROTATION_TOL:
        raise error(name, "must be a proper rotation", got=f"det = {det:.6g}",
                    expected="det = +1")
    return R


def transform(value: Any, name: str, *,
              error: type[InvalidInput] = InvalidInput) -> NDArray[np.float64]:
    """A 4x4 homogeneous transform: a proper rotation block and a last row ``(0, 0, 0, 1)``.

    Aliasing as :func:`array` with ``copy=False``.

    Examples
    --------
    >>> transform(np.eye(4), "tool")[3]
    array([0., 0., 0., 1.])
    """
    T = array(value, name, shape=(4, 4), error=error)
    R = T[:3, :3]
    if float(np.max(np.abs(R @ R.T - np.eye(3)))) > ROTATION_TOL or np.linalg.det(R) < 0:
        raise error(name, "rotation block must be orthonormal with det +1", got=T.tolist())
    if T[3].tolist() != [0.0, 0.0, 0.0, 1.0]:
        raise error(name, "last row must be (0, 0, 0, 1)", got=T[3].tolist())
    return T


def gain(value: Any, n: int | None, name: str, *, allow_zero: bool = False,
         error: type[InvalidInput] = InvalidInput) -> NDArray[np.float64]:
    """A diagonal gain: a scalar for every axis or ``n`` values, each finite and > 0 (>= 0).

    Parameters
    ----------
    value : float or array_like, shape (n,)
    n : int or None
        Number of axes; ``None`` accepts any length (a scalar then gives one value).
    name : str
    allow_zero : bool
        Accept zero entries (a damping that may be switched off).
    error : type of InvalidInput

    Returns
    -------
    ndarray of float64, shape (n,)
        A new array the caller owns.

    Examples
    --------
    >>> gain(50.0, 3, "K")
    array([50., 50., 50.])
    >>> gain([1.0, -2.0], 2, "K")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: K[1]: gains must be positive (got -2.0; ...)
    """
    expected = (f"a number {'>=' if allow_zero else '>'} 0"
                + (f" or {n} values" if n is not None else " or a vector of them"))
    if isinstance(value, (list, tuple, np.ndarray)) and np.ndim(np.asarray(value, object)) != 0:
        arr = array(value, name, finite=False, error=error)
        if n is not None and arr.ndim == 1 and arr.size != n:
            raise error(name, "has the wrong length", got=arr.size, expected=expected)
        arr = array(arr, name, shape=(n,), finite=False, error=error).copy()
        where = [f"{name}[{i}]" for i in range(arr.size)]
        shown = arr.tolist()
    else:
        if not _is_real_scalar(value):
            raise error(name, f"must be a number or a list of numbers, not {_kind_text(value)}",
                        got=value, expected=expected)
        arr = np.full(1 if n is None else n, real(value, name, finite=False, error=error))
        where = [name] * arr.size
        shown = [value] * arr.size
    for i, v in enumerate(arr.tolist()):
        if not math.isfinite(v):
            raise error(where[i], "gains must be finite", got=shown[i], expected=expected)
        if v < 0.0 or (v == 0.0 and not allow_zero):
            raise error(where[i], f"gains must be {'non-negative' if allow_zero else 'positive'}",
                        got=shown[i], expected=expected)
    return arr


def time_step(dt: Any, name: str = "dt", *, largest_time: float = 0.0,
              error: type[InvalidInput] = InvalidInput) -> float:
    """A positive time step or span (s) that double precision resolves beside ``largest_time``.

    At most :data:`MAX_SPAN_S`.

    Parameters
    ----------
    dt : float
        The step or span (s).
    name : str
    largest_time : float
        The largest time magnitude (s) the step is added to; the step must be at least
        ``MIN_STEP_S * max(1, largest_time)``.
    error : type of InvalidInput

    Examples
    --------
    >>> time_step(0.002, "dt")
    0.002
    >>> time_step(1e-300, "duration")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: duration: is too small for double precision to resolve ...
    """
    out = real(dt, name, positive=True, error=error)
    floor = MIN_STEP_S * max(1.0, abs(largest_time))
    if out < floor:
        raise error(name, "is too small for double precision to resolve", got=out,
                    expected=f"a time >= {floor:.3g} s")
    if out > MAX_SPAN_S:
        raise error(name, "is too long (over 30 years: a unit mistake?)", got=out,
                    expected=f"a time <= {MAX_SPAN_S:g} s")
    return out


def times(value: Any, name: str = "t", *, increasing: bool = False,
          error: type[InvalidInput] = InvalidInput) -> NDArray[np.float64]:
    """Sample times (s) as a finite 1-D float64 array; a scalar becomes shape (1,).

    Parameters
    ----------
    value : float or array_like, shape (N,)
    name : str
    increasing : bool
        Require strictly increasing times, each step resolvable (see :func:`time_step`).
    error : type of InvalidInput

    Examples
    --------
    >>> times(0.5)
    array([0.5])
    >>> times([0.0, 0.1, 0.1], "t", increasing=True)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: t[2]: duplicates the previous time (got 0.1; ...)
    """
    if _is_real_scalar(value):
        value = [value]
    arr = array(value, name, shape=(None,), error=error)
    if increasing and arr.size > 1:
        steps = np.diff(arr)
        floors = MIN_STEP_S * np.maximum(1.0, np.abs(arr[1:]))
        bad = np.flatnonzero(steps < floors)
        if bad.size:
            i = int(bad[0]) + 1
            step = float(steps[i - 1])
            problem = ("duplicates the previous time" if step == 0.0 else
                       "is earlier than the previous time" if step < 0.0 else
                       "is too close to the previous time for double precision")
            raise error(f"{name}[{i}]", problem, got=float(arr[i]),
                        expected=f"a time > {float(arr[i - 1])!r}")
    return arr


def guard_samples(n: int, per_sample_bytes: int, name: str, *,
                  limit_bytes: int = MAX_SAMPLE_BYTES,
                  error: type[InvalidInput] = InvalidInput) -> None:
    """Refuse ``n`` samples of ``per_sample_bytes`` each when they exceed ``limit_bytes``.

    The message states the memory the request would need, so the fix (a larger ``dt``, a
    shorter horizon) is clear before anything is allocated.

    Examples
    --------
    >>> guard_samples(1000, 800, "dt")
    >>> guard_samples(10**8, 800, "dt")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    trajik.exceptions.InvalidInput: dt: gives 100000000 samples, which would need 80 GB ...
    """
    need = float(n) * float(per_sample_bytes)
    if need > limit_bytes:
        count = str(n) if n < 10**12 else f"{float(n):.3g}"
        raise error(name, f"gives {count} samples, which would need {need / 1e9:.3g} GB of memory",
                    expected=f"at most {limit_bytes / 1e9:.3g} GB: a larger time step or a "
                    "shorter horizon")
