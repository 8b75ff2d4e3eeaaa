"""``trajik check``: what can be said about a scenario without solving it.

The start (error, limits), the reachability of the reference at a few instants (warm-started
position-level IK, cheap), and — for a square task, by :func:`trajik.singular.analysis.analyze`
— the singular crossings of the reference and their admissibility.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Literal

import numpy as np

from trajik.exceptions import TrajikError
from trajik.scenarios.core import Scenario
from trajik.schemes import solve_ik

__all__ = ["Finding", "check_scenario"]

Level = Literal["info", "warning", "error"]
_DEG = np.pi / 180.0
#: Instants of the reference checked for reachability.
REACH_POINTS = 11


@dataclass(frozen=True)
class Finding:
    """One line of a check: ``level`` (info, warning, error), ``topic`` and ``message``."""

    level: Level
    topic: str
    message: str

    def __str__(self) -> str:
        mark = {"info": " ", "warning": "!", "error": "x"}[self.level]
        return f"{mark} {self.topic:<10} {self.message}"


def _q_text(scenario: Scenario, q: np.ndarray) -> str:
    coords = scenario.chain.coordinates or ()
    parts = []
    for i, c in enumerate(coords):
        if scenario.chain.is_prismatic[i]:
            parts.append(f"{c} {q[i]:.4g} m")
        else:
            parts.append(f"{c} {q[i] / _DEG:.4g}°")
    return ", ".join(parts)


def check_scenario(scenario: Scenario) -> list[Finding]:
    """Check a validated scenario without solving it.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    list of Finding
        Warnings are problems the run will report as events (exit code 1); errors make the
        scenario unsolvable as given (an inadmissible singular crossing; exit code 2).
    """
    s = scenario
    chain, task, run = s.chain, s.task, s.run
    assert chain.limits is not None
    found = [
        Finding("info", "robot", f"{chain.name}: {chain.dof} coordinates "
                f"({', '.join(chain.coordinates or ())})"),
        Finding("info", "task", f"{task.name or 'task'}: {task.m} coordinates "
                f"({', '.join(task.coordinate_names)})"),
        Finding("info", "reference", f"{type(s.reference).__name__} on {s.t_start:g}.."
                f"{s.t_end:g} s: {s.samples} samples at dt {run.dt:g} s, {run.integrator}"),
        Finding("info", "scheme", "none: the normal form is exact (method normal-form)"
                if run.method == "normal-form" else
                f"{s.scheme.equation}, inverse {s.scheme.inverse}; method {run.method}"),
    ]
    if s.ik_note:
        found.append(Finding("info", "start", s.ik_note))
    found.append(Finding("info", "start", f"q0 = {_q_text(s, s.q0)}; ||x_d(t0) - f(q0)|| = "
                         f"{s.start_error:.3g} (tolerance {run.start_tolerance:g})"))
    if s.start_error > run.start_tolerance:
        found.append(Finding("warning", "start", "the start is off the reference; the loop "
                             "will close the gap (allow_start_error = true)"))
    for v in chain.limits.check(s.q0):
        found.append(Finding("warning", "limits", f"at the start: {v} (trajik.solve_ik(..., "
                             "within_limits=True) finds a start inside the limits)"))
    reach = _reachability(s)
    singular = _singular(s)
    if any(f.topic == "singular" and "crossing at" in f.message for f in singular):
        # the crossing analysis says more than a small sigma at an IK point
        reach = [Finding("info", f.topic, f.message) if f.topic == "singular" else f
                 for f in reach]
    return found + reach + singular


def _reachability(s: Scenario) -> list[Finding]:
    chain, task = s.chain, s.task
    assert chain.limits is not None
    times = np.linspace(s.t_start, s.t_end, REACH_POINTS)
    try:
        targets = task.adapt(s.reference.sample(times)).x
    except TrajikError as exc:
        return [Finding("warning", "reach", f"reference not sampled: {exc}")]
    q = s.q0.copy()
    out: list[Finding] = []
    sigmas = []
    reached = 0
    limit_hits: dict[str, float] = {}
    for t, x in zip(times, targets, strict=True):
        sol = solve_ik(chain, task, x, q, tol=1e-9, max_iterations=100)
        if not sol.success:
            out.append(Finding("warning", "reach", f"t = {t:.4g} s: the reference is not reached"
                               f" by inverse kinematics from the previous point (residual "
                               f"{sol.residual:.3g}): out of reach, or beyond a singularity"))
            continue
        reached += 1
        q = sol.q
        sigmas.append((float(np.linalg.svd(task.jacobian(chain, q), compute_uv=False)[-1]), t))
        for v in chain.limits.check(q):
            limit_hits.setdefault(v.name, float(t))
    sig, t_sig = min(sigmas) if sigmas else (float("nan"), float("nan"))
    out.insert(0, Finding("info", "reach", f"{reached}/{REACH_POINTS} reference instants reached"
                          f" by inverse kinematics; smallest sigma(J) there {sig:.3g} at t = "
                          f"{t_sig:.4g} s"))
    if sigmas and sig < s.scheme.threshold:
        out.append(Finding("warning", "singular", f"near-singular near t = {t_sig:.4g} s "
                           f"(sigma {sig:.3g} < threshold {s.scheme.threshold:g})"))
    for name, t in limit_hits.items():
        out.append(Finding("warning", "limits", f"the nearest IK solution leaves the limit of "
                           f"{name} from t = {t:.4g} s on"))
    return out


def _singular(s: Scenario) -> list[Finding]:
    """Crossings and admissibility from :func:`trajik.singular.analysis.analyze`."""
    try:
        analyze = importlib.import_module("trajik.singular.analysis").analyze
    except (ImportError, AttributeError):  # pragma: no cover - ships with trajik
        return [Finding("info", "singular", "crossing analysis is not available in this "
                        "version of trajik")]
    if s.task.m != s.chain.dof:
        return [Finding("info", "singular", f"crossing analysis needs a square task Jacobian "
                        f"({s.task.m} task coordinates for {s.chain.dof} joints): skipped")]
    try:
        report = analyze(s.chain, s.reference, s.task, q0=s.q0, dt=max(s.run.dt, 0.005),
                         t_start=s.t_start, t_end=s.t_end,
                         tolerance=s.run.admissibility_tolerance)
    except TrajikError as exc:
        return [Finding("warning", "singular", f"crossing analysis failed: {exc}")]
    if not report.crossings:
        return [Finding("info", "singular", "no singular crossing along the reference")]
    out = []
    for c in report.crossings:
        level: Level = "info" if c.admissible else "error"
        out.append(Finding(level, "singular", str(c)))
    return out
