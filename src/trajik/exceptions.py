"""Errors raised by trajik.

Every error a user can provoke with bad input is a :class:`TrajikError`. Input errors name the
field, say what was wrong, show the value received and what is allowed, so that a message such as
``reference.duration: must be positive (got -1.0; expected a float > 0)`` is enough to fix the
input without reading a traceback.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "InadmissibleCrossing",
    "InvalidInput",
    "InvalidModel",
    "InvalidReference",
    "InvalidScheme",
    "InvalidTask",
    "NoSolution",
    "OutsideLimits",
    "ScenarioError",
    "SingularityError",
    "StartMismatch",
    "TrajikError",
    "UnknownPreset",
]


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class TrajikError(Exception):
    """Base class of every error trajik raises on purpose."""


class InvalidInput(TrajikError, ValueError):
    """A user-supplied value is malformed or out of range.

    Parameters
    ----------
    field : str
        Dotted name of the offending input, e.g. ``"chain.joints[2].axis"``.
    problem : str
        What is wrong, e.g. ``"must be a unit vector"``.
    got : object, optional
        The value received (shown abbreviated).
    expected : str, optional
        What is allowed.
    """

    _MISSING = object()

    def __init__(
        self, field: str, problem: str, got: Any = _MISSING, expected: str | None = None
    ) -> None:
        self.field = field
        self.problem = problem
        self.got = None if got is InvalidInput._MISSING else got
        self.expected = expected
        detail = []
        if got is not InvalidInput._MISSING:
            detail.append(f"got {_short(got)}")
        if expected is not None:
            detail.append(f"expected {expected}")
        suffix = f" ({'; '.join(detail)})" if detail else ""
        super().__init__(f"{field}: {problem}{suffix}")


class InvalidModel(InvalidInput):
    """A robot model (DH table, URDF, joint, limit, coupling) is inconsistent."""


class UnknownPreset(InvalidInput):
    """A preset robot, scenario or demo name is not known; the message lists the valid names."""


class InvalidTask(InvalidInput):
    """A task map (position, pose, Euler sequence, chart) is malformed."""


class InvalidReference(InvalidInput):
    """A task reference (path, profile, samples, formula) is malformed."""


class InvalidScheme(InvalidInput):
    """A CLIK law, inverse, gain or integration setting is not valid."""


class ScenarioError(InvalidInput):
    """A scenario document is malformed; ``field`` is the dotted TOML key."""


class StartMismatch(TrajikError):
    """The start configuration does not place the tool on the reference's start point."""


class SingularityError(TrajikError):
    """A singular configuration prevents the requested computation."""


class InadmissibleCrossing(SingularityError):
    """A reference crosses the singular set where no bounded joint solution exists."""


class OutsideLimits(InvalidInput):
    """A configuration violates joint limits; ``violations`` lists each, with the amount.

    Parameters
    ----------
    field : str
        The configuration's name, e.g. ``"q0"``.
    violations : list of LimitViolation
        Name, value, bounds and amount (SI units) of every violated limit.
    got : object
        The configuration.
    """

    def __init__(self, field: str, violations: list[Any], got: Any) -> None:
        self.violations = list(violations)
        listing = "; ".join(str(v) for v in self.violations)
        super().__init__(field, f"outside the joint limits: {listing}", got=got,
                         expected="a configuration inside the limits: trajik.solve_ik finds "
                         "one from a guess")


class NoSolution(InvalidInput):
    """No configuration satisfies a request (an IK target inside the joint limits)."""
