"""Finite-difference checks and time grids shared by the reference tests."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def fd_check(
    sample: Callable[[np.ndarray], Any],
    t: np.ndarray,
    h: float = 1e-6,
    rtol: float = 1e-6,
    pairs: tuple[tuple[str, str], ...] = (("x", "xd"), ("xd", "xdd"), ("xdd", "xddd")),
) -> None:
    """Each derivative against central differences of the one below it, at times ``t``.

    The tolerance is relative to the largest magnitude of the derivative checked (at least 1),
    so it is scale-free and still fails on any real mistake (a wrong factor or sign).
    """
    mid, plus, minus = sample(t), sample(t + h), sample(t - h)
    for low, high in pairs:
        exact = getattr(mid, high)
        assert exact is not None, f"{high} missing"
        fd = (getattr(plus, low) - getattr(minus, low)) / (2.0 * h)
        scale = max(1.0, float(np.max(np.abs(exact))))
        err = float(np.max(np.abs(fd - exact)))
        assert err <= rtol * scale, f"d/dt {low} vs {high}: error {err:.3g} (scale {scale:.3g})"


def interior_times(
    t_start: float,
    t_end: float,
    breakpoints: tuple[float, ...] = (),
    n: int = 40,
    seed: int = 0,
) -> np.ndarray:
    """Random times inside the span, plus times close to (never at) the normalised breakpoints.

    Every time keeps 1e-4 of the span away from the ends and from the breakpoints, far more
    than the finite-difference step, so no stencil straddles a jump.
    """
    rng = np.random.default_rng(seed)
    span = t_end - t_start
    margin = 1e-4 * span
    tau = rng.uniform(2e-4, 1.0 - 2e-4, n)
    near = [b + d for b in (0.0, *breakpoints, 1.0) for d in (-3e-4, -1e-3, 3e-4, 1e-3)]
    tau = np.concatenate([tau, [x for x in near if 2e-4 < x < 1.0 - 2e-4]])
    for b in breakpoints:
        tau = tau[np.abs(tau - b) * span > margin]
    return t_start + span * tau
