"""CLIK schemes: the law, the generalised inverse and the gains.

The laws are tabled in :mod:`trajik.schemes.laws` and compiled in :mod:`trajik._kernels.laws`; a
:class:`Scheme` validates the user's choice and packs it for the loop.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import linalg as _la
from trajik._kernels.packing import RedundancyArrays, SchemeArrays
from trajik.exceptions import InvalidScheme
from trajik.objectives import JointLimitAvoidance, Objective, Posture, pack_objectives
from trajik.schemes.laws import LAWS, Law, law_named

if TYPE_CHECKING:
    from trajik.kinematics.tasks import Task
    from trajik.models import Chain

__all__ = ["INVERSES", "LAWS", "Scheme"]


INVERSES: dict[str, int] = {"exact": _la.EXACT, "pinv": _la.PINV, "dls": _la.DLS,
                            "dls-adaptive": _la.DLS_ADAPTIVE}


# the band of each range, from either bound, where the limit avoidance enforce_limits adds
# acts (benchmarks/redundancy.py, 80 random Panda lines and the issue's: the whole range, 0.5,
# loses up to a quarter of the moves SNS alone tracks; 0.2 loses none and tracks the issue's
# line from half the rule's gain to the rule's; 0.1 loses the issue's line)
_DEFAULT_ZONE = 0.2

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
        Shorthand for ``objectives=[Posture(q_rest, null_gain)]`` (first order; second order:
        ``Posture(q_rest, null_gain**2)`` with ``null_damping = 2 null_gain``); 0 disables.
    q_rest : array_like, shape (dof,), optional
        Rest posture of ``null_gain`` (zero when omitted).
    objectives : sequence of objectives, optional
        Null-space objectives of :mod:`trajik.objectives` (``Posture``,
        ``JointLimitAvoidance``, ``Manipulability``, ``CustomGradient``), summed:
        ``u_0 = sum_k g_k grad H_k`` enters the law as ``qd = J^# r + N u_0`` (second order
        ``qdd = J^# r + N (u_0 - Kn qd)``) with ``N = I - J^# J``. Needs a redundant task and
        an inverse law. None (the default): none, except with ``enforce_limits`` (below);
        ``[]``: none at all.
    null_damping : float, optional
        ``Kn`` (1/s): second-order inverse laws on a redundant task damp the self-motion by
        ``-N Kn qd``, so that it stays bounded; the mean of ``Kd`` when omitted.
    weights : array_like, shape (dof,), optional
        Joint weights ``W`` (positive) of the weighted inverse ``W^-1 J^T (J W^-1 J^T +
        lambda^2 I)^-1``: a heavier joint moves less. Equal weights when omitted.
    enforce_limits : bool
        Keep the chain's position, velocity and acceleration limits at every sample by
        saturation in the null space (SNS, Flacco, De Luca and Khatib 2015): a joint that would
        leave its bounds is held at the bound and the task solved again with the others; the
        task is scaled down only when that is infeasible (``task-scaled`` events, the result's
        ``task_scale``). Transpose laws are kept in bounds by saturation. With RK4 every
        stage of a first-order law is kept in its sample's bounds (so is the step's velocity
        ``(q[n+1] - q[n]) / dt``, their mean, which the acceleration limit then bounds; ``qd``
        stays the law's velocity at the sample); a second-order law holds its sample's
        acceleration over the step (integrated exactly).
        SNS is local: on a redundant task with ``objectives`` left None (and no ``null_gain``)
        the scheme adds :meth:`default_limit_avoidance`, a ``JointLimitAvoidance`` that steers
        the spare joints away from the bounds before SNS has to stop them (the run's
        ``info["scheme"]["added_objectives"]`` says so); pass ``objectives=[]`` for SNS alone.
        Per-joint bounds only: a chain with coupled linear limits is refused.
    primary_rows : int, optional
        Task priority (Chiaverini 1997, singularity-robust): the task's first ``primary_rows``
        coordinates are the primary task, the rest the secondary, solved in the primary's null
        space, ``qd = J1^# r1 + N1 J2^# r2`` (e.g. ``Task.pose()`` with ``primary_rows=3``:
        position first, orientation best effort). None: one task.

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
    objectives: Sequence[Objective] | None = None
    null_damping: float | None = None
    weights: Any = None
    enforce_limits: bool = False
    primary_rows: int | None = None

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
        self._check_redundancy(law)
        for name in ("K", "Kp", "Kd", "Kv", "q_rest", "weights"):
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

    def _check_redundancy(self, law: Law) -> None:
        # the redundancy settings on their own (packing checks them against chain and task)
        if self.objectives is not None:
            if isinstance(self.objectives, (str, bytes)) or not isinstance(self.objectives,
                                                                           Sequence):
                raise InvalidScheme("scheme.objectives", "must be a list of objectives",
                                    got=self.objectives,
                                    expected="e.g. [JointLimitAvoidance(1.0)]")
            object.__setattr__(self, "objectives", tuple(self.objectives))
        if (self.objectives or self.null_gain > 0) and not law.inverts:
            raise InvalidScheme("scheme.objectives", f"the {law.name!r} law applies J^T: it "
                                "has no null-space projector for objectives",
                                expected="an inverse law, e.g. 'inverse' or "
                                "'resolved-acceleration' with inverse='pinv'")
        if self.null_damping is not None:
            v = self.null_damping
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) \
                    or v < 0:
                raise InvalidScheme("scheme.null_damping", "must be a finite number >= 0 (1/s)",
                                    got=v)
        if not isinstance(self.enforce_limits, (bool, np.bool_)):
            raise InvalidScheme("scheme.enforce_limits", "must be True or False",
                                got=self.enforce_limits)
        if self.weights is not None:
            w = _gain(self.weights, None, "scheme.weights")
            object.__setattr__(self, "weights", w)
        if self.primary_rows is not None:
            n = self.primary_rows
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
                raise InvalidScheme("scheme.primary_rows", "must be a positive number of task "
                                    "coordinates", got=n, expected="e.g. 3 (position first)")
            if not law.inverts:
                raise InvalidScheme("scheme.primary_rows", f"the {law.name!r} law applies J^T: "
                                    "task priority needs an inverse law", got=n)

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

    def packed(self, m: int, dof: int, velocity_limits: ArrayLike | None = None,
               redundancy: RedundancyArrays | None = None) -> SchemeArrays:
        """Validate the gains against the task size ``m`` and pack them for the loop.

        ``redundancy``: from :meth:`redundancy` (None: off). The packing of a given ``(m, dof,
        velocity_limits)`` without redundancy is kept: the scheme is frozen, and the loop never
        writes its arrays.
        """
        vmax = (np.full(dof, np.inf) if velocity_limits is None
                else np.array(velocity_limits, dtype=float))  # a copy the loop may take
        if redundancy is not None and redundancy.on:
            return self._pack(m, dof, vmax)._replace(redundancy=redundancy)
        key = (m, dof, vmax.tobytes())
        cache = self.__dict__.setdefault("_packed", {})  # (a frozen dataclass has a __dict__)
        if key not in cache:
            cache[key] = self._pack(m, dof, vmax)
        return cache[key]

    def all_objectives(self, dof: int) -> tuple[Objective, ...]:
        """``objectives`` with the ``null_gain`` shorthand as a :class:`Posture` (first)."""
        given = tuple(self.objectives or ())
        if self.null_gain <= 0:
            return given
        rest = np.zeros(dof) if self.q_rest is None else self.q_rest
        gain = self.null_gain ** 2 if self.is_second_order else self.null_gain
        try:
            posture = Posture(rest, gain)
        except InvalidScheme as exc:
            raise InvalidScheme("scheme.q_rest", "one finite value per coordinate",
                                got=self.q_rest, expected=f"({dof},)") from exc
        return (posture, *given)

    def default_limit_avoidance(self, chain: Chain, task: Task) -> JointLimitAvoidance | None:
        """The objective ``enforce_limits`` adds when none is given, or None.

        SNS (saturation in the null space) is local: it stops a joint at its bound, and the
        joints left may then be unable to carry the task (on the Panda line of
        ``benchmarks/redundancy.py`` the task is lost at 1.4 s). So on a redundant task with an
        inverse law, ``objectives`` None and no ``null_gain``, the scheme adds
        ``JointLimitAvoidance(g, zone=0.2)``: it acts only within 20 % of each range from its
        bounds (the middle 60 % is left to the minimum-norm solution), with a gain that gives
        the narrowest range (span ``s``) of the ``n`` limited coordinates a null-space time
        constant 2.5 times the task error's: ``g = 2 n s^2 K / 5``; second-order laws a
        self-motion spring ``Kn^2`` on that range (damping ratio 1/2 with the null-space
        damping ``Kn``): ``g = n s^2 Kn^2``. (On the Panda line of the issue these track
        inside the limits: law (6) from half this gain to twice it, law (11) at Kd = 20, 40
        and 100, where a quarter of it loses the move; on 80 random Panda lines they lose no
        move that SNS alone tracks: ``benchmarks/redundancy.py``.)
        """
        law = LAWS[self.law]
        lim = chain.limits
        if not (self.enforce_limits and self.objectives is None and self.null_gain <= 0
                and law.inverts and task.m < chain.dof and lim is not None):
            return None
        finite = np.isfinite(lim.lower) & np.isfinite(lim.upper)
        if not np.any(finite):
            return None
        n = int(np.count_nonzero(finite))
        span2 = float(np.min(lim.upper[finite] - lim.lower[finite])) ** 2
        if law.is_second_order:
            rate2 = self.null_damping_for(task.m) ** 2
        else:
            rate2 = 0.4 * float(np.mean(self.error_gain(task.m)))
        if rate2 <= 0:
            return None
        return JointLimitAvoidance(n * span2 * rate2, zone=_DEFAULT_ZONE)

    def null_damping_for(self, m: int) -> float:
        """``Kn`` (1/s) of a second-order law on a task of ``m`` coordinates."""
        law = LAWS[self.law]
        if self.null_damping is not None:
            return float(self.null_damping)
        if self.null_gain > 0 and self.is_second_order:
            return 2.0 * self.null_gain
        return float(np.mean(_gain(self.Kd, m, "scheme.Kd"))) if "Kd" in law.gains else 0.0

    def redundancy(self, chain: Chain, task: Task) -> RedundancyArrays:
        """Objectives, weights, priority and limits checked against ``chain`` and ``task``.

        Raises
        ------
        InvalidScheme
            Objectives on a task with no null space, weights or ``primary_rows`` of the wrong
            size, ``q_rest`` of the wrong length, ``enforce_limits`` on a chain with coupled
            linear limits.
        """
        dof, m = chain.dof, task.m
        law = LAWS[self.law]
        lim = chain.limits
        assert lim is not None
        if self.enforce_limits and lim.linear:
            names = ", ".join(c.name for c in lim.linear)
            raise InvalidScheme("scheme.enforce_limits", f"SNS keeps per-joint bounds; chain "
                                f"{chain.name!r} has coupled linear limits ({names}) that it "
                                "cannot keep", got=True,
                                expected="enforce_limits=False (the coupled limits are then "
                                "reported: limit events, limit_slack), or a chain with "
                                "per-joint limits only")
        objs = self.all_objectives(dof)
        added = self.default_limit_avoidance(chain, task)
        if added is not None:
            objs = (*objs, added)
        packed = pack_objectives(objs, chain, task)
        winv = np.ones(dof)
        if self.weights is not None:
            winv = 1.0 / _gain(self.weights, dof, "scheme.weights")
        n1 = 0
        if self.primary_rows is not None:
            if self.primary_rows >= m:
                raise InvalidScheme("scheme.primary_rows", f"the task has {m} coordinates: "
                                    "the primary must leave some for the secondary",
                                    got=self.primary_rows, expected=f"1..{m - 1}")
            n1 = int(self.primary_rows)
        Kn = self.null_damping_for(m)
        second_redundant = law.is_second_order and law.inverts and m < dof and Kn > 0
        on = bool(objs) or self.enforce_limits or self.weights is not None or n1 > 0 or \
            second_redundant
        vmax, amax = lim.rate_bounds()
        return RedundancyArrays(on, bool(self.enforce_limits), winv, packed.kinds,
                                packed.params, packed.rows, packed.A, float(Kn),
                                np.array(lim.lower), np.array(lim.upper), amax, vmax, n1,
                                packed.custom)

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
                                f"the task has {m} coordinates for {dof} joints (a redundant "
                                "task needs a generalised inverse)",
                                expected="'pinv', 'dls' or 'dls-adaptive'")
        off = RedundancyArrays(False, False, np.ones(dof), np.zeros(0, dtype=np.int64),
                               np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros((0, dof)),
                               0.0, np.full(dof, -np.inf), np.full(dof, np.inf),
                               np.full(dof, np.inf), vmax, 0, None)
        return SchemeArrays(law.code, INVERSES[self.inverse], law.is_second_order,
                            not law.inverts, K, Kp, Kd, Kv, float(self.damping),
                            float(self.threshold), vmax, off)

    def describe(self, chain: Chain | None = None, task: Task | None = None
                 ) -> dict[str, Any]:
        """JSON-friendly description (gains as given).

        With ``chain`` and ``task``, ``added_objectives`` lists what the scheme adds on its
        own (:meth:`default_limit_avoidance`), with gains.
        """
        def plain(v: Any) -> Any:
            return np.asarray(v).tolist() if v is not None else None
        out = {"law": self.law, "equation": self.equation, "inverse": self.inverse,
               "K": plain(self.K), "Kp": plain(self.Kp), "Kd": plain(self.Kd),
               "Kv": plain(self.Kv), "damping": self.damping, "threshold": self.threshold,
               "null_gain": self.null_gain, "q_rest": plain(self.q_rest),
               "objectives": [type(o).__name__ for o in self.objectives or ()],
               "null_damping": self.null_damping, "weights": plain(self.weights),
               "enforce_limits": bool(self.enforce_limits), "primary_rows": self.primary_rows}
        if chain is not None and task is not None:
            added = self.default_limit_avoidance(chain, task)
            out["added_objectives"] = [] if added is None else [
                f"JointLimitAvoidance(gain={added.gain:.4g}, zone={added.zone:g}) "
                "(enforce_limits, objectives not given)"]
        return out
