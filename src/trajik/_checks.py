"""The one array check every constructor uses: right shape, numeric, finite — or a named error."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik.exceptions import InvalidInput


def shape_text(shape: tuple[int | None, ...]) -> str:
    """``(3,)``, ``(n, 6)``: a shape as an error message shows it (``None`` is any length)."""
    dims = ", ".join("n" if s is None else str(s) for s in shape)
    return f"({dims},)" if len(shape) == 1 else f"({dims})"


def as_array(
    value: Any,
    field: str,
    shape: tuple[int | None, ...],
    error: type[InvalidInput] = InvalidInput,
    *,
    readonly: bool = False,
) -> NDArray[np.float64]:
    """``value`` as a finite float64 array of ``shape`` (``None`` = any length).

    Parameters
    ----------
    value : array_like
    field : str
        Dotted name shown in the error.
    shape : tuple of int or None
    error : type of InvalidInput
        The error class to raise (the caller's domain: model, reference, ...).
    readonly : bool
        Return a private, read-only copy (for frozen objects that must not see later edits of
        the caller's array).

    Raises
    ------
    InvalidInput
        (the given subclass) naming ``field`` when the value is not numeric, has the wrong
        shape, or holds NaN/inf.
    """
    try:
        arr = np.array(value, dtype=np.float64) if readonly else np.asarray(value,
                                                                              dtype=np.float64)
    except (TypeError, ValueError):
        raise error(field, "must be numeric", got=value,
                    expected=f"an array of shape {shape_text(shape)}") from None
    if arr.ndim != len(shape) or any(
        want is not None and have != want for have, want in zip(arr.shape, shape, strict=False)
    ):
        raise error(field, "has the wrong shape", got=f"shape {arr.shape}",
                    expected=f"shape {shape_text(shape)}")
    if not np.isfinite(arr).all():
        raise error(field, "must be finite (no NaN or inf)", got=value)
    if readonly:
        arr.setflags(write=False)
    return arr
