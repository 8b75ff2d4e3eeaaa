"""Small dense linear algebra for the integration loop (k <= ~10), allocation-free.

A hand-written partially pivoted LU beats ``np.linalg.solve`` inside Numba for 3x3–6x6 by about
2x (docs/theory.md) and lets the loop reuse one factorisation for a solve, a determinant and the
inverse iteration that tracks the smallest singular value: for a square ``J``,
:func:`square_singular` iterates on ``G = J J^T`` through the factors of ``J`` itself (two
triangular solves with ``J``, two with ``J^T``), without forming ``G``. The factorisation and
the solves multiply by reciprocal pivots: a division whose operand does not wait for the
running sum leaves the chain of dependent operations that sets the integration loop's cost
(round-off: within an ulp of dividing).

The kernels the loop calls per step are ``forceinline``: inlined by LLVM into the loop, so that
their array arguments are not passed through a call.
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.extending import overload

from trajik._kernels.internal import internal
from trajik._kernels.jit import kernel

EXACT = 0
PINV = 1
DLS = 2
DLS_ADAPTIVE = 3

TINY = 1e-300
RELATIVE_PIVOT = 1e-14


@internal(fastmath={"contract"}, forceinline=True)
def _pivot_tolerance(A, k):
    # the pivot below which the leading k x k block of A counts as singular (see lu_factor)
    scale = 0.0
    for r in range(k):
        for c in range(k):
            scale = max(scale, abs(A[r, c]))
    return max(RELATIVE_PIVOT * scale, TINY)


@internal(fastmath={"contract"}, forceinline=True)
def _eliminate(A, k, piv, c, tol, det):
    # Column c of lu_factor: pick its pivot (into piv[c]), swap it up, eliminate below it.
    # Returns (det times the pivot, with the swap's sign; False when the pivot is below tol).
    best = c
    big = abs(A[c, c])
    for r in range(c + 1, k):
        if abs(A[r, c]) > big:
            big = abs(A[r, c])
            best = r
    piv[c] = best
    if best != c:
        det = -det
        for j in range(k):
            tmp = A[c, j]
            A[c, j] = A[best, j]
            A[best, j] = tmp
    d = A[c, c]
    det *= d
    if abs(d) < tol:
        return det, False
    rd = 1.0 / d  # one division per column, not one per row
    for r in range(c + 1, k):
        f = A[r, c] * rd
        A[r, c] = f
        for j in range(c + 1, k):
            A[r, j] -= f * A[c, j]
    return det, True


@kernel(fastmath={"contract"}, forceinline=True)
def lu_factor(A, k, piv):
    """LU-factor the leading k x k block of ``A`` in place; return its determinant (0 if singular).

    A pivot below ``1e-14`` times the largest entry counts as zero: the solve would only
    amplify round-off.
    """
    tol = _pivot_tolerance(A, k)
    det = 1.0
    for c in range(k):
        det, ok = _eliminate(A, k, piv, c, tol, det)
        if not ok:
            return 0.0
    return det


def lu_factor_unrolled(A, k, piv):
    """:func:`lu_factor` (the same factors and determinant) with its columns written out.

    For the integration loop's 3x3 and 6x6 copies, where ``k`` is a literal: each column
    written out has its index and the size constant, so its pivot search and elimination
    loops have constant trip counts and unroll into straight-line code. Left in a loop over
    the column, they stay loops of 1 to 5 trips, vectorised behind run-time alias checks
    (measured: most of the 6x6 factorisation's time). Any other ``k`` takes :func:`lu_factor`.
    (This plain function is the NUMBA_DISABLE_JIT path; compiled code takes the overload.)
    """
    return lu_factor(A, k, piv)


def _lu3(A, k, piv):
    # lu_factor_unrolled for k = 3: lu_factor's column loop written out (literal columns)
    tol = _pivot_tolerance(A, k)
    det, ok = _eliminate(A, k, piv, 0, tol, 1.0)
    if ok:
        det, ok = _eliminate(A, k, piv, 1, tol, det)
    if ok:
        det, ok = _eliminate(A, k, piv, 2, tol, det)
    return det if ok else 0.0


def _lu6(A, k, piv):
    # lu_factor_unrolled for k = 6, as _lu3
    tol = _pivot_tolerance(A, k)
    det, ok = _eliminate(A, k, piv, 0, tol, 1.0)
    if ok:
        det, ok = _eliminate(A, k, piv, 1, tol, det)
    if ok:
        det, ok = _eliminate(A, k, piv, 2, tol, det)
    if ok:
        det, ok = _eliminate(A, k, piv, 3, tol, det)
    if ok:
        det, ok = _eliminate(A, k, piv, 4, tol, det)
    if ok:
        det, ok = _eliminate(A, k, piv, 5, tol, det)
    return det if ok else 0.0


def _lu_loop(A, k, piv):
    # lu_factor_unrolled for any other k
    return lu_factor(A, k, piv)


@overload(lu_factor_unrolled, prefer_literal=True,
          jit_options={"fastmath": {"contract"}, "forceinline": True})
def _lu_factor_unrolled_impl(A, k, piv):
    # Chosen by the literal size, so that only the columns a size has are compiled (one
    # _eliminate per literal column and size: a copy per size for every column would add
    # seconds of cold compile).
    size = k.literal_value if isinstance(k, types.IntegerLiteral) else None
    if size == 3:
        return _lu3
    if size == 6:
        return _lu6
    return _lu_loop


@internal(fastmath={"contract"}, forceinline=True)
def lu_solve(LU, k, piv, b):
    """Solve with a factorisation from :func:`lu_factor`, overwriting ``b`` (k,)."""
    for c in range(k):
        p = piv[c]
        if p != c:
            tmp = b[c]
            b[c] = b[p]
            b[p] = tmp
    for r in range(k):
        s = b[r]
        for j in range(r):
            s -= LU[r, j] * b[j]
        b[r] = s
    for r in range(k - 1, -1, -1):
        s = b[r]
        for j in range(r + 1, k):
            s -= LU[r, j] * b[j]
        # times the reciprocal: the division does not wait for s, so it leaves the
        # substitution's chain of dependent operations (the loop's critical path)
        b[r] = s * (1.0 / LU[r, r])


@internal(fastmath={"contract"}, forceinline=True)
def gram_into(J, m, n, G):
    """``G = J J^T`` (m x m) when m <= n, else ``J^T J`` (n x n); return its size."""
    if m <= n:
        for a in range(m):
            for b in range(a, m):
                s = 0.0
                for j in range(n):
                    s += J[a, j] * J[b, j]
                G[a, b] = s
                G[b, a] = s
        return m
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for i in range(m):
                s += J[i, a] * J[i, b]
            G[a, b] = s
            G[b, a] = s
    return n


@internal(fastmath={"contract"}, forceinline=False)
def _eigvec_start(G, k, v):
    # v = the eigenvector of the smallest eigenvalue of G (k x k) unless v already holds a vector
    nv = 0.0
    for a in range(k):
        nv += v[a] * v[a]
    if nv < 0.5:
        vecs = np.linalg.eigh(G[:k, :k].copy())[1]
        for a in range(k):
            v[a] = vecs[a, 0]


@internal(fastmath={"contract"}, forceinline=False)
def init_singular_vector(J, m, n, G, v):
    """Start ``v`` at the smallest eigenvector of J's Gram matrix (into ``G``) unless it holds one.

    Inverse iteration tracks the vector from there, so the first estimates are already right (a
    rate of sigma is taken from them). Allocates (``eigh``) on the first call only.
    """
    nv = 0.0
    for a in range(min(m, n)):
        nv += v[a] * v[a]
    if nv < 0.5:
        _eigvec_start(G, gram_into(J, m, n, G), v)


# Warm-started inverse-iteration steps per sample, at most. Each step shrinks the vector's
# error by rho = (sigma_min / sigma_2)^2. Started from the previous sample's vector, one step
# left sigma off by up to ~1e-4 relative on the PUMA runs and the passage tests, two by ~3e-7;
# started from the vector extrapolated linearly from the two previous samples (Euler: samples
# equally spaced), one step is already better than that (<1e-10 on the PUMA runs), and the
# second is taken only when the first moved the vector by more than SETTLED_CHANGE.
INVERSE_STEPS = 2
# Squared change of the unit vector in a step below which the iteration stops: sigma's
# relative error is then about rho |change|^2 / (2 (1 - rho)), below 1e-14 unless sigma_min and
# sigma_2 agree to 1e-2 (when sigma hardly depends on the vector).
SETTLED_CHANGE = 1e-16


@internal(fastmath={"contract"}, forceinline=True)
def _start_vector(v, vp, k, predict):
    # With predict, v <- 2 v - vp (the linear extrapolation from the two previous samples) and
    # vp <- the old v. An unstarted vp (zeros) gives 2 v, the same direction.
    if predict:
        for a in range(k):
            t = 2.0 * v[a] - vp[a]
            vp[a] = v[a]
            v[a] = t


@internal(fastmath={"contract"}, forceinline=True)
def _normalise_change(y, k, v):
    # v = y / |y|; returns |y / |y| - v|^2 (v before), or -1 when y vanished or overflowed
    ny = 0.0
    for a in range(k):
        ny += y[a] * y[a]
    ny = np.sqrt(ny)
    if ny < TINY or not np.isfinite(ny):
        return -1.0
    inv = 1.0 / ny
    d2 = 0.0
    for a in range(k):
        u = y[a] * inv
        d2 += (u - v[a]) * (u - v[a])
        v[a] = u
    return d2


@internal(fastmath={"contract"}, forceinline=True)
def _lu_apply_inverse_transposed(LU, k, piv, rdiag, b):
    # b <- A^-T b for P A = L U (A^T = U^T L^T P), with rdiag = 1 / diag(U), as lu_solve
    for r in range(k):
        s = b[r]
        for j in range(r):
            s -= LU[j, r] * b[j]
        b[r] = s * rdiag[r]
    for r in range(k - 1, -1, -1):
        s = b[r]
        for j in range(r + 1, k):
            s -= LU[j, r] * b[j]
        b[r] = s
    for c in range(k - 1, -1, -1):
        p = piv[c]
        if p != c:
            tmp = b[c]
            b[c] = b[p]
            b[p] = tmp


@internal(fastmath={"contract"}, forceinline=True)
def _inverse_iteration(LU, k, piv, v, vp, y, rdiag, predict, square):
    # Up to INVERSE_STEPS steps on v with the factors in LU: of G itself, or (square) of J,
    # applying G^-1 = J^-T J^-1. False when the iterate vanished or overflowed.
    for a in range(k):
        rdiag[a] = 1.0 / LU[a, a]
    _start_vector(v, vp, k, predict)
    for _ in range(INVERSE_STEPS):
        for a in range(k):
            y[a] = v[a]
        lu_solve(LU, k, piv, y)  # (its reciprocal pivots are rdiag's values)
        if square:
            _lu_apply_inverse_transposed(LU, k, piv, rdiag, y)
        change = _normalise_change(y, k, v)
        if change < 0.0:
            return False
        if change <= SETTLED_CHANGE:
            break
    return True


@internal(fastmath={"contract"}, forceinline=True)
def gram_singular(G, k, LU, piv, v, vp, y, rdiag, predict):
    """Smallest singular value of J from ``LU`` = :func:`lu_factor` of its Gram matrix ``G``.

    Up to :data:`INVERSE_STEPS` warm-started inverse-iteration steps update ``v`` (k,), the
    previous estimate of the singular vector, then the Rayleigh quotient gives
    ``sqrt(lambda_min(G))``. With ``predict`` (samples equally spaced) the iteration starts
    from the extrapolation of ``v`` and ``vp`` (k,), the vector of the sample before, and
    ``vp`` is updated. ``rdiag`` (k,) is scratch.
    """
    if not _inverse_iteration(LU, k, piv, v, vp, y, rdiag, predict, False):
        return 0.0
    lam = 0.0
    for a in range(k):
        s = 0.0
        for b in range(k):
            s += G[a, b] * v[b]
        lam += v[a] * s
    return np.sqrt(max(lam, 0.0))


@internal(fastmath={"contract"}, forceinline=True)
def square_singular(J, k, LU, piv, v, vp, y, rdiag, predict):
    """Smallest singular value of a square ``J`` from ``LU`` = :func:`lu_factor` of ``J`` itself.

    The same warm-started inverse iteration on ``G = J J^T`` as :func:`gram_singular`, with
    ``G^-1 = J^-T J^-1`` applied by two triangular solves each, and the Rayleigh quotient as
    ``|J^T v|^2``: no Gram matrix, and ``sigma`` accurate to round-off relative to ``|J|`` rather
    than to its square root. ``vp``, ``predict`` and ``rdiag`` as for :func:`gram_singular`.
    """
    if not _inverse_iteration(LU, k, piv, v, vp, y, rdiag, predict, True):
        return 0.0
    lam = 0.0
    for j in range(k):
        s = 0.0
        for a in range(k):
            s += J[a, j] * v[a]
        lam += s * s
    return np.sqrt(lam)


@internal(fastmath={"contract"}, forceinline=False)
def smallest_singular(G, k, v, LU, piv, y):
    """Smallest singular value of J from its Gram matrix ``G`` by one warm-started inverse step.

    ``v`` (k,) holds the previous estimate of the singular vector and is updated; the return value
    is ``sqrt(lambda_min(G))`` and ``sqrt(det G)`` (manipulability) as a pair.
    """
    for a in range(k):
        for b in range(k):
            LU[a, b] = G[a, b]
    det = lu_factor(LU, k, piv)
    manip = np.sqrt(abs(det))
    if det == 0.0:
        return 0.0, 0.0
    _eigvec_start(G, k, v)
    return gram_singular(G, k, LU, piv, v, v, y, np.empty(k), False), manip


@internal(fastmath={"contract"}, forceinline=True)
def gram_solve(J, m, n, LU, piv, y, rhs, out):
    """``out (n,) = J^# rhs`` from ``LU``, the factors of ``J J^T (+ lam2 I)`` or ``J^T J (+ ...)``.

    The Moore–Penrose and damped inverses of :func:`apply_inverse`: ``J J^T`` (m x m) for
    m <= n, ``J^T J`` (n x n) for m > n.
    """
    if m <= n:
        for a in range(m):
            y[a] = rhs[a]
        lu_solve(LU, m, piv, y)
        for j in range(n):
            s = 0.0
            for a in range(m):
                s += J[a, j] * y[a]
            out[j] = s
    else:
        for j in range(n):
            s = 0.0
            for a in range(m):
                s += J[a, j] * rhs[a]
            out[j] = s
        lu_solve(LU, n, piv, out)


@internal(fastmath={"contract"}, forceinline=True)
def factor_gram(G, k, damp, LU, piv):
    """``LU`` = :func:`lu_factor` of ``G + damp I`` (k x k); returns the determinant."""
    for a in range(k):
        for b in range(k):
            LU[a, b] = G[a, b]
        LU[a, a] += damp
    return lu_factor(LU, k, piv)


@internal(fastmath={"contract"}, forceinline=False)
def apply_inverse(J, m, n, mode, lam2, rhs, out, G, LU, piv, y):
    """``out (n,) = J^# rhs`` for the generalised inverse ``mode``; return False when singular.

    EXACT needs m == n; PINV is Moore–Penrose (right inverse for m <= n, left for m > n);
    DLS and DLS_ADAPTIVE are ``J^T (J J^T + lam2 I)^-1`` (damping ``lam2`` in the units of
    ``J J^T``).
    """
    if mode == EXACT:
        for a in range(n):
            out[a] = rhs[a]
            for b in range(n):
                LU[a, b] = J[a, b]
        if lu_factor(LU, n, piv) == 0.0:
            return False
        lu_solve(LU, n, piv, out)
        return True
    damp = lam2 if mode != PINV else 0.0
    k = gram_into(J, m, n, G)
    if factor_gram(G, k, damp, LU, piv) == 0.0:
        return False
    gram_solve(J, m, n, LU, piv, y, rhs, out)
    return True
