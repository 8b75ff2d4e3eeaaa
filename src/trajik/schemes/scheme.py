"""CLIK schemes: the law, the generalised inverse and the gains.

The laws are tabled in :mod:`trajik.schemes.laws` and compiled in :mod:`trajik._kernels.laws`; a
:class:`Scheme` validates the user's choice and packs it for the loop.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import linalg as _la
from trajik._kernels.packing import SchemeArrays
from trajik.exceptions import InvalidScheme
from trajik.schemes.laws import LAWS, Law, law_named

__all__ = ["INVERSES", "LAWS", "Scheme"]


INVERSES: dict[str, int] = {"exact": _la.EXACT, "pinv": _la.PINV, "dls": _la.DLS,
                            "dls-adaptive": _la.DLS_ADAPTIVE}


# a diagonal gain, its errors of the scheme's class
_gain = functools.partial(validation.gain, error=InvalidScheme)


@dataclass(frozen=True)
class Scheme:
    """A closed-loop inverse kinematics scheme.

    Parameters
    ----------
    law : str
        One of :data:`~trajik.schemes.laws.LAWS` or its aliases (``eq5``, ``eq6``, ``eq9``,
        ``eq10``, ``eq11``, ``clik1``, ``clik2``).
    inverse : {"exact", "pinv", "dls", "dls-adaptive"}
        Generalised inverse ``J^#``: exact solve (square ``J``), Moore–Penrose, damped least
        squares with constant damping ``damping``, or damping that grows as the smallest singular
        value falls below ``threshold``: ``lambda^2 = damping^2 (1 − (sigma/threshold)^2)``.
    K : float or array_like, shape (m,)
        First-order gain (1/s).
    Kp, Kd : float or array_like, shape (m,)
        Second-order gains (1/s², 1/s).
    Kv : float or array_like, shape (dof,)
        Joint damping of the transpose second-order law (1/s).
    damping : float
        DLS damping ``lambda`` (units of the task Jacobian's singular values).
    threshold : float
        Smallest-singular-value threshold: adaptive damping starts, and samples are flagged
        near-singular, below it.
    null_gain : float
        Redundant chains: gain (1/s) of the null-space motion towards ``q_rest``; 0 disables.
    q_rest : array_like, shape (dof,), optional
        Rest posture of the null-space term (zero when omitted).

    Examples
    --------
    >>> s = Scheme("resolved-acceleration", Kp=100.0, Kd=20.0)
    >>> s.is_second_order
    True
    """

    law: str = "resolved-acceleration"
    inverse: str = "exact"
    K: Any = 100.0
    Kp: Any = 100.0
    Kd: Any = 20.0
    Kv: Any = 0.0
    damping: float = 0.0
    threshold: float = 1e-3
    null_gain: float = 0.0
    q_rest: Any = None
    label: str = field(default="")

    def __post_init__(self) -> None:
        law = law_named(self.law, "scheme.law")
        object.__setattr__(self, "law", law.name)
        if self.inverse not in INVERSES:
            raise InvalidScheme("scheme.inverse", "unknown generalised inverse",
                                got=self.inverse, expected="one of " + ", ".join(INVERSES))
        for name in ("damping", "threshold", "null_gain"):
            object.__setattr__(self, name, validation.real(
                getattr(self, name), f"scheme.{name}", nonnegative=True, error=InvalidScheme))
        for name in law.gains:
            _gain(getattr(self, name), None, f"scheme.{name}", allow_zero=name == "Kv")
        if "Kv" not in law.gains:
            _gain(self.Kv, None, "scheme.Kv", allow_zero=True)
        if self.inverse in ("dls", "dls-adaptive") and self.damping <= 0:
            raise InvalidScheme("scheme.damping", f"inverse '{self.inverse}' needs a positive "
                                "damping", got=self.damping, expected="e.g. 0.05")
        if self.inverse == "dls-adaptive" and self.threshold <= 0:
            raise InvalidScheme("scheme.threshold", "adaptive damping needs a positive "
                                "threshold", got=self.threshold)
        for name in ("K", "Kp", "Kd", "Kv", "q_rest"):
            # a private, read-only copy of a vector: the caller's later edits cannot reach the
            # scheme (nor the packing it keeps)
            v = getattr(self, name)
            if v is not None and np.ndim(v) > 0:
                try:
                    arr = np.array(v, dtype=float)
                except (TypeError, ValueError):
                    continue  # not numeric: packing names it
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)

    @property
    def law_spec(self) -> Law:
        """The law's entry in :data:`~trajik.schemes.laws.LAWS`."""
        return LAWS[self.law]

    @property
    def is_second_order(self) -> bool:
        """True when the law outputs joint accelerations."""
        return LAWS[self.law].is_second_order

    @property
    def equation(self) -> str:
        """The law as text."""
        return LAWS[self.law].equation

    def error_gain(self, m: int) -> NDArray[np.float64]:
        """The first-order gain (1/s, shape (m,)) with the law's error time constant.

        ``K`` for a first-order law, ``Kp / Kd`` for a second-order one (the slow pole of
        ``edd + Kd edot + Kp e = 0`` for ``Kd^2 >> Kp``); zero for the open loop.
        """
        gains = LAWS[self.law].gains
        if "K" in gains:
            return _gain(self.K, m, "scheme.K")
        if "Kp" in gains:
            return _gain(self.Kp, m, "scheme.Kp") / _gain(self.Kd, m, "scheme.Kd")
        return np.zeros(m)

    def packed(self, m: int, dof: int, velocity_limits: ArrayLike | None = None) -> SchemeArrays:
        """Validate the gains against the task size ``m`` and pack them for the loop.

        The packing of a given ``(m, dof, velocity_limits)`` is kept: the scheme is frozen, and
        the loop never writes its arrays.
        """
        vmax = (np.full(dof, np.inf) if velocity_limits is None
                else np.array(velocity_limits, dtype=float))  # a copy the loop may take
        key = (m, dof, vmax.tobytes())
        cache = self.__dict__.setdefault("_packed", {})  # (a frozen dataclass has a __dict__)
        if key not in cache:
            cache[key] = self._pack(m, dof, vmax)
        return cache[key]

    def _pack(self, m: int, dof: int, vmax: NDArray[np.float64]) -> SchemeArrays:
        law = LAWS[self.law]
        # gains the law does not read are zeros (the kernel may read them all)
        K = _gain(self.K, m, "scheme.K") if "K" in law.gains else np.zeros(m)
        Kp = _gain(self.Kp, m, "scheme.Kp") if "Kp" in law.gains else np.zeros(m)
        Kd = _gain(self.Kd, m, "scheme.Kd") if "Kd" in law.gains else np.zeros(m)
        Kv = (_gain(self.Kv, dof, "scheme.Kv", allow_zero=True) if "Kv" in law.gains
              else np.zeros(dof))
        if self.inverse == "exact" and m != dof and law.inverts:
            raise InvalidScheme("scheme.inverse", f"'exact' needs a square task Jacobian but "
                                f"the task has {m} coordinates for {dof} joints",
                                expected="'pinv', 'dls' or 'dls-adaptive'")
        if self.q_rest is None:
            q_rest = np.zeros(dof)
        else:
            q_rest = np.asarray(self.q_rest, dtype=float)
            if q_rest.shape != (dof,) or not np.all(np.isfinite(q_rest)):
                raise InvalidScheme("scheme.q_rest", "one finite value per coordinate",
                                    got=self.q_rest, expected=f"({dof},)")
        return SchemeArrays(law.code, INVERSES[self.inverse], law.is_second_order,
                            not law.inverts, K, Kp, Kd, Kv, float(self.damping),
                            float(self.threshold), float(self.null_gain), q_rest, vmax)

    def describe(self) -> dict[str, Any]:
        """JSON-friendly description (gains as given)."""
        def plain(v: Any) -> Any:
            return np.asarray(v).tolist() if v is not None else None
        return {"law": self.law, "equation": self.equation, "inverse": self.inverse,
                "K": plain(self.K), "Kp": plain(self.Kp), "Kd": plain(self.Kd),
                "Kv": plain(self.Kv), "damping": self.damping, "threshold": self.threshold,
                "null_gain": self.null_gain, "q_rest": plain(self.q_rest)}
