"""The degree flags of reference constructors; every failure is an InvalidReference."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from trajik.exceptions import InvalidReference


def degree_mask(degrees: bool | Sequence[bool], m: int, item: str) -> tuple[bool, ...]:
    """Which of ``m`` components are in degrees: one flag for all, or one per ``item``."""
    if isinstance(degrees, (bool, np.bool_)):
        return (bool(degrees),) * m
    if isinstance(degrees, str) or not isinstance(degrees, Sequence):
        raise InvalidReference("degrees", "must be a bool or a sequence of bools", got=degrees)
    if len(degrees) != m:
        raise InvalidReference(
            "degrees", f"needs one flag per {item}", got=len(degrees), expected=str(m)
        )
    for i, flag in enumerate(degrees):
        if not isinstance(flag, (bool, np.bool_)):
            raise InvalidReference(f"degrees[{i}]", "must be a bool", got=flag)
    return tuple(bool(f) for f in degrees)
