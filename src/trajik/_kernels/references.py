"""The built-in task references, compiled: timing laws, paths, slerp, constants and holds.

A reference that can be compiled describes itself by a flat float64 *spec* (built by the
``*_spec`` helpers below, read by the kernels); one spec per part:

* a **vector part** ``[kind, dim, ...]``: a path timed by a profile (``VECTOR_PATH``, dim 3) or a
  constant (``VECTOR_CONSTANT``);
* a **rotation part** ``[kind, ...]``: a slerp timed by a profile (``ROTATION_SLERP``) or a
  constant rotation (``ROTATION_CONSTANT``).

Every part carries its *hold*: from ``hold_end`` on its value is the one at ``hold_end`` and its
derivatives are zero (``inf``: no hold). These kernels are the only implementation of the
built-in references: ``sample()`` of :class:`~trajik.references.PathReference`,
:class:`~trajik.references.Slerp` and the profiles call them, and :func:`sample_task` fills a
run's task arrays with them directly (one call instead of dozens of small array operations).

No ``fastmath`` here: the expressions are evaluated as written, in the order the reference
modules document them (an FMA would move the result by an ulp against the formulas).
"""

from __future__ import annotations

import math

import numpy as np

from trajik._kernels.jit import kernel

# -- codes ----------------------------------------------------------------------------------------
SINUSOIDAL = 1
HALF_SINE = 2
QUINTIC = 3
LINEAR = 4
TRAPEZOIDAL = 5

LINE = 1
TRIG = 2  # c + cos(th) U + sin(th) V, th = th0 + k s: circular arcs and ellipses

VECTOR_PATH = 1
VECTOR_CONSTANT = 2
ROTATION_SLERP = 1
ROTATION_CONSTANT = 2

# -- layouts --------------------------------------------------------------------------------------
# profile block: code, parameter, t0, T, T**2, T**3, hold_end, s(hold_end)
PROFILE_SIZE = 8
_HOLD = 6
# vector part: kind, dim, then (path) profile block + path block, or (constant) the value
VECTOR_PROFILE = 2
VECTOR_PATH_BLOCK = VECTOR_PROFILE + PROFILE_SIZE
# path blocks: LINE: code, start (3), d (3); TRIG: code, c (3), U (3), V (3), th0, k, k**2, k**3
# rotation part: kind, then (slerp) profile block, th, R0 (9), A = R0 K (9), B = R0 K^2 (9),
# R0 phi (3), R1 (9), or (constant) R (9)
ROTATION_PROFILE = 1
_SLERP = ROTATION_PROFILE + PROFILE_SIZE  # th, then:
_SLERP_R0 = _SLERP + 1
_SLERP_A = _SLERP_R0 + 9
_SLERP_B = _SLERP_A + 9
_SLERP_AXIS = _SLERP_B + 9
_SLERP_R1 = _SLERP_AXIS + 3

_TWO_PI = 2.0 * math.pi
_TWO_PI_SQ = _TWO_PI**2
_HALF_PI = 0.5 * math.pi
_HALF_PI_SQ = 0.5 * math.pi**2
_HALF_PI_CUBE = 0.5 * math.pi**3


# -- spec builders (Python) -----------------------------------------------------------------------
def profile_block(code: int, parameter: float, t0: float, T: float,
                  hold_end: float = math.inf) -> np.ndarray:
    """The profile block of a spec: law ``code`` over ``[t0, t0 + T]``, held from ``hold_end``."""
    block = np.array([code, parameter, t0, T, T**2, T**3, math.inf, math.nan])
    return _held_block(block, hold_end)


def _held_block(block: np.ndarray, hold_end: float) -> np.ndarray:
    # the block held from hold_end (if earlier than its hold), with the progress held there
    if hold_end < block[_HOLD]:
        block = block.copy()
        block[_HOLD] = math.inf
        at = np.empty((4, 1))
        timing_into(block, np.array([hold_end]), at)
        block[_HOLD] = hold_end
        block[_HOLD + 1] = at[0, 0]
    return block


def line_block(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """``p = start + s (end - start)``."""
    return np.concatenate([[LINE], start, end - start])


def trig_block(center: np.ndarray, U: np.ndarray, V: np.ndarray, th0: float,
               k: float) -> np.ndarray:
    """``p = center + cos(th) U + sin(th) V``, ``th = th0 + k s``."""
    return np.concatenate([[TRIG], center, U, V, [th0, k, k**2, k**3]])


def vector_path_spec(profile: np.ndarray, path: np.ndarray) -> np.ndarray:
    """A 3-vector part: ``path`` run by the timing ``profile``."""
    return _spec_array(np.concatenate([[VECTOR_PATH, 3], profile, path]))


def vector_constant_spec(value: np.ndarray) -> np.ndarray:
    """A constant vector part (no hold needed: it never moves)."""
    return _spec_array(np.concatenate([[VECTOR_CONSTANT, value.size], value]))


def slerp_spec(profile: np.ndarray | None, R0: np.ndarray, R1: np.ndarray, phi: np.ndarray,
               K: np.ndarray) -> np.ndarray:
    """A rotation part turning ``R0`` by ``s phi`` (``K``: the hat of the unit axis).

    ``profile`` None: a law of the user's own, whose progress :func:`slerp_progress_into`
    takes.
    """
    th = float(np.linalg.norm(phi))
    A, B = R0 @ K, R0 @ (K @ K)
    block = np.full(PROFILE_SIZE, np.nan) if profile is None else profile
    return _spec_array(np.concatenate([[ROTATION_SLERP], block, [th], R0.ravel(), A.ravel(),
                                       B.ravel(), R0 @ phi, R1.ravel()]))


def rotation_constant_spec(R: np.ndarray) -> np.ndarray:
    """A constant rotation part."""
    return _spec_array(np.concatenate([[ROTATION_CONSTANT], R.ravel()]))


def held(spec: np.ndarray, hold_end: float, rotation: bool) -> np.ndarray:
    """``spec`` held from ``hold_end`` on (or earlier, if it already was)."""
    kind = int(spec[0])
    if (rotation and kind == ROTATION_CONSTANT) or (not rotation and kind == VECTOR_CONSTANT):
        return spec
    at = ROTATION_PROFILE if rotation else VECTOR_PROFILE
    out = spec.copy()
    out[at:at + PROFILE_SIZE] = _held_block(spec[at:at + PROFILE_SIZE], hold_end)
    return _spec_array(out)


def rest_time(spec: np.ndarray, rotation: bool) -> float:
    """The time after which the part's samples are all the same row (``inf``: none).

    A held part is at rest after ``hold_end`` (its progress then stops at the value there, and
    its rates are zero: the samples are identical, not merely close); a constant always is.
    """
    kind = int(spec[0])
    if (rotation and kind == ROTATION_CONSTANT) or (not rotation and kind == VECTOR_CONSTANT):
        return -math.inf
    return float(spec[(ROTATION_PROFILE if rotation else VECTOR_PROFILE) + _HOLD])


def _spec_array(a: np.ndarray) -> np.ndarray:
    # C-contiguous float64 and writeable (though never written): the one array type the kernels
    # are compiled for (a read-only spec would compile each of them once more)
    return np.ascontiguousarray(a, dtype=np.float64)


# -- kernels --------------------------------------------------------------------------------------
@kernel(inline="always")
def law(code, f, tau):
    """``s, s', s'', s'''`` of the normalised law ``code`` (parameter ``f``) at ``tau``.

    ``s = 0`` before ``tau = 0``, ``s = 1`` after ``tau = 1``, derivatives zero outside.
    """
    if tau < 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if tau > 1.0:
        return 1.0, 0.0, 0.0, 0.0
    if code == SINUSOIDAL:
        a = _TWO_PI * tau
        sn, cs = np.sin(a), np.cos(a)
        return tau - sn / _TWO_PI, 1.0 - cs, _TWO_PI * sn, _TWO_PI_SQ * cs
    if code == HALF_SINE:
        a = math.pi * tau
        sn, cs = np.sin(a), np.cos(a)
        return 0.5 * (1.0 - cs), _HALF_PI * sn, _HALF_PI_SQ * cs, -_HALF_PI_CUBE * sn
    if code == QUINTIC:
        t2 = tau * tau
        return (t2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)),
                t2 * (30.0 + tau * (-60.0 + 30.0 * tau)),
                tau * (60.0 + tau * (-180.0 + 120.0 * tau)),
                60.0 + tau * (-360.0 + 360.0 * tau))
    if code == LINEAR:
        return tau, 1.0, 0.0, 0.0
    # TRAPEZOIDAL, f the acceleration fraction
    v = 1.0 / (1.0 - f)
    acc = v / f
    rest = 1.0 - tau
    if tau < f:
        return 0.5 * acc * (tau * tau), acc * tau, acc, 0.0
    if tau > 1.0 - f:
        return 1.0 - 0.5 * acc * (rest * rest), acc * rest, -acc, 0.0
    return 0.5 * acc * (f * f) + v * (tau - f), v, 0.0, 0.0


@kernel(inline="always")
def timing_at(spec, at, t):
    """Progress and its time derivatives at ``t`` from the profile block at ``spec[at:]``.

    After the hold's start, the progress there (kept in the block) at rest.
    """
    if t > spec[at + _HOLD]:
        return spec[at + _HOLD + 1], 0.0, 0.0, 0.0
    s, sd, sdd, sddd = law(int(spec[at]), spec[at + 1], (t - spec[at + 2]) / spec[at + 3])
    return s, sd / spec[at + 3], sdd / spec[at + 4], sddd / spec[at + 5]


@kernel()
def timing_into(spec, t, out):
    """``out[:, i] = s, ṡ, s̈, s⃛`` at ``t[i]`` for the profile block ``spec`` (4, N)."""
    for i in range(t.shape[0]):
        s, sd, sdd, sddd = timing_at(spec, 0, t[i])
        out[0, i] = s
        out[1, i] = sd
        out[2, i] = sdd
        out[3, i] = sddd


@kernel(inline="always")
def path_at(spec, at, s, pts):
    """``pts[0:4] = p, p', p'', p'''`` (4, 3) of the path block at ``spec[at:]`` at ``s``."""
    if int(spec[at]) == LINE:
        for i in range(3):
            d = spec[at + 4 + i]
            pts[0, i] = spec[at + 1 + i] + s * d
            pts[1, i] = d
            pts[2, i] = 0.0
            pts[3, i] = 0.0
        return
    th = spec[at + 10] + spec[at + 11] * s
    k, k2, k3 = spec[at + 11], spec[at + 12], spec[at + 13]
    cs, sn = np.cos(th), np.sin(th)
    for i in range(3):
        U, V = spec[at + 4 + i], spec[at + 7 + i]
        cos_part = cs * U + sn * V
        sin_part = -sn * U + cs * V
        pts[0, i] = spec[at + 1 + i] + cos_part
        pts[1, i] = k * sin_part
        pts[2, i] = -k2 * cos_part
        pts[3, i] = -k3 * sin_part


@kernel()
def path_into(spec, s, out):
    """``out[:, i] = p, p', p'', p'''`` at ``s[i]`` for the path block ``spec`` (4, N, 3)."""
    pts = np.empty((4, 3))
    for i in range(s.shape[0]):
        path_at(spec, 0, s[i], pts)
        for d in range(4):
            for c in range(3):
                out[d, i, c] = pts[d, c]


@kernel(inline="always")
def chain_rule(line, pts, sd, sdd, sddd, out):
    """``out[0:4] = x, ẋ, ẍ, x⃛`` of a path point ``pts`` (4, 3) moving at ``s`` rates."""
    sd2 = sd * sd
    sd3 = sd2 * sd
    for i in range(3):
        p, dp, ddp, dddp = pts[0, i], pts[1, i], pts[2, i], pts[3, i]
        out[0, i] = p
        out[1, i] = dp * sd
        if line:  # no curvature: the chain rule's other terms vanish
            out[2, i] = dp * sdd
            out[3, i] = dp * sddd
        else:
            out[2, i] = ddp * sd2 + dp * sdd
            out[3, i] = dddp * sd3 + 3.0 * ddp * sd * sdd + dp * sddd


@kernel()
def chain_rule_into(line, points, timing, out):
    """The chain rule over samples: ``points`` (4, N, 3), ``timing`` (4, N), ``out`` (4, N, 3)."""
    pts = np.empty((4, 3))
    row = np.empty((4, 3))
    for i in range(timing.shape[1]):
        for d in range(4):
            for c in range(3):
                pts[d, c] = points[d, i, c]
        chain_rule(line, pts, timing[1, i], timing[2, i], timing[3, i], row)
        for d in range(4):
            for c in range(3):
                out[d, i, c] = row[d, c]


@kernel()
def vector_columns(spec, t, rows, V0, V1, V2, V3):
    """Sample a vector part at ``t`` (N,): ``Vd[k, c]`` = derivative ``d`` of component ``rows[c]``.

    ``V3`` (the jerk) is written when it has ``N`` rows (pass an empty array to skip it). The
    path is evaluated once per distinct progress (a part at rest: once), and the progress is
    carried in a scalar: a store to an array the output stores might alias would cost every
    sample a reload. Returns the first sample whose value, rate or acceleration is not finite
    (or, rarely, overflows their sum: the caller checks), -1 if none.
    """
    n_cols = rows.shape[0]
    jerk = V3.shape[0] == t.shape[0]
    if int(spec[0]) == VECTOR_CONSTANT:
        for k in range(t.shape[0]):
            for c in range(n_cols):
                V0[k, c] = spec[2 + rows[c]]
                V1[k, c] = 0.0
                V2[k, c] = 0.0
                if jerk:
                    V3[k, c] = 0.0
        return -1
    bad = -1
    line = int(spec[VECTOR_PATH_BLOCK]) == LINE
    pts = np.empty((4, 3))
    row = np.empty((4, 3))
    last = np.nan
    for k in range(t.shape[0]):
        s, sd, sdd, sddd = timing_at(spec, VECTOR_PROFILE, t[k])
        if not s == last:
            path_at(spec, VECTOR_PATH_BLOCK, s, pts)
            last = s
        chain_rule(line, pts, sd, sdd, sddd, row)
        total = 0.0
        for c in range(n_cols):
            i = rows[c]
            V0[k, c] = row[0, i]
            V1[k, c] = row[1, i]
            V2[k, c] = row[2, i]
            total += row[0, i] + row[1, i] + row[2, i]
            if jerk:
                V3[k, c] = row[3, i]
        if bad < 0 and not np.isfinite(total):
            bad = k
    return bad


@kernel(inline="always")
def slerp_rotation(spec, s, R):
    """The slerp part's rotation at progress ``s`` into ``R`` (9,), row-major."""
    th = spec[_SLERP]
    R0, A, B, R1 = _SLERP_R0, _SLERP_A, _SLERP_B, _SLERP_R1
    if s == 1.0:  # Exp(phi) reproduces R1 only to round-off; the hold must be R1 itself
        for a in range(9):
            R[a] = spec[R1 + a]
    elif th == 0.0:
        for a in range(9):
            R[a] = spec[R0 + a]
    else:
        # Rodrigues about the fixed unit axis, premultiplied by R0
        angle = s * th
        sn, c1 = np.sin(angle), 1.0 - np.cos(angle)
        for a in range(9):
            R[a] = spec[R0 + a] + sn * spec[A + a] + c1 * spec[B + a]


@kernel()
def rotation_columns(spec, t, col, X, XD, XDD):
    """Sample a rotation part at ``t`` (N,) into columns from ``col`` on.

    ``X[k, col:col + 9]`` receives ``R`` row-major, ``XD[k, col:col + 3]`` the world angular
    velocity and ``XDD[k, col:col + 3]`` its rate. The rotation is evaluated once per distinct
    progress. Returns the first sample that is not finite, as :func:`vector_columns` does.
    """
    if int(spec[0]) == ROTATION_CONSTANT:
        for k in range(t.shape[0]):
            for a in range(9):
                X[k, col + a] = spec[1 + a]
            for a in range(3):
                XD[k, col + a] = 0.0
                XDD[k, col + a] = 0.0
        return -1
    bad = -1
    axis = _SLERP_AXIS  # R0 phi, the world axis times the angle
    w0, w1, w2 = spec[axis], spec[axis + 1], spec[axis + 2]
    R = np.empty(9)
    last = np.nan
    for k in range(t.shape[0]):
        s, sd, sdd, _ = timing_at(spec, ROTATION_PROFILE, t[k])
        if not s == last:
            slerp_rotation(spec, s, R)
            last = s
        for a in range(9):
            X[k, col + a] = R[a]
        XD[k, col] = sd * w0
        XD[k, col + 1] = sd * w1
        XD[k, col + 2] = sd * w2
        XDD[k, col] = sdd * w0
        XDD[k, col + 1] = sdd * w1
        XDD[k, col + 2] = sdd * w2
        if bad < 0 and not np.isfinite(R[0] + R[4] + R[8] + sd + sdd):
            bad = k  # (R is a rotation wherever its progress is finite)
    return bad


@kernel()
def slerp_progress_into(spec, timing, R, w, wd):
    """The slerp part at given progress ``timing`` (4, N) (a profile of the user's own).

    ``R`` (N, 9) receives the rotations row-major, ``w``, ``wd`` (N, 3) the world angular
    velocity and acceleration.
    """
    axis = _SLERP_AXIS
    for k in range(timing.shape[1]):
        slerp_rotation(spec, timing[0, k], R[k])
        for a in range(3):
            w[k, a] = timing[1, k] * spec[axis + a]
            wd[k, a] = timing[2, k] * spec[axis + a]


@kernel()
def sample_task(position, rotation, rows, t, X, XD, XDD):
    """Fill a run's task reference: rows ``k`` of ``X, XD, XDD`` at ``t[k]``.

    The columns are the vector part's components ``rows`` (value, rate, acceleration), then,
    when ``rotation`` is not None, the nine entries of ``R`` (row-major) in ``X`` and ``w``,
    ``wd`` in ``XD``, ``XDD``: the layout of :meth:`trajik.Task.adapt`. Returns the first row
    that is not finite, or -1. (``rotation`` None: Numba compiles the sampler without it.)
    """
    bad = vector_columns(position, t, rows, X, XD, XDD, np.empty((0, 0)))
    if rotation is not None:
        bad_rotation = rotation_columns(rotation, t, rows.shape[0], X, XD, XDD)
        if bad_rotation >= 0 and (bad < 0 or bad_rotation < bad):
            bad = bad_rotation
    return bad
