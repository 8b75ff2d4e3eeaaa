r"""Null-space objectives of a redundant chain: what the spare joints should do meanwhile.

A redundant task (fewer task coordinates than joints) leaves joint motions that do not move the
task; the CLIK loop spends them on gradient ascent of objectives ``H_k(q)``, with

.. math:: \dot q_0 = \sum_k g_k \nabla H_k(q)

projected onto the null space of the task Jacobian, ``(I - J^\# J) \dot q_0`` (Liégeois'
gradient projection). Each objective is a small frozen dataclass, validated at construction:

* :class:`Posture` — ``H = -|q - q_rest|^2 / 2``: towards a rest posture (``g`` in 1/s);
* :class:`JointLimitAvoidance` — ``H = -(1/2n) sum_i ((q_i - mid_i) / (upper_i - lower_i))^2``
  over the ``n`` coordinates with finite bounds (Liégeois 1977): towards the middle of each
  range, pulling harder on the narrow ones (``g`` in rad²/s);
* :class:`Manipulability` — ``H = w = sqrt(det(J_task J_task^T))`` (Yoshikawa): away from
  singular configurations; its exact gradient comes from the Jacobian's derivatives
  (:mod:`trajik._kernels.objectives`);
* :class:`CustomGradient` — a user's own ``grad H(q)``, a Numba-compiled ``grad(q, out)``
  called from the compiled loop (no Python per sample).

:func:`pack_objectives` checks a list of them against a chain and a task (a task with no null
space is refused) and packs them into the flat arrays the compiled loop takes.

Examples
--------
>>> import numpy as np
>>> from trajik import presets
>>> from trajik.kinematics import Task
>>> arm = presets.panda()
>>> q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
>>> Posture(np.zeros(7), gain=2.0).gradient(arm, q).round(3).tolist()
[0.0, 0.3, 0.0, 2.2, 0.0, -2.0, -0.785]
>>> packed = pack_objectives([JointLimitAvoidance(0.5), Manipulability(0.1)], arm,
...                          Task())
>>> packed.kinds.tolist(), packed.params.shape
([1, 2], (17,))
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple, Protocol

import numba
import numpy as np
from numba.core.types import WrapperAddressProtocol
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._kernels import objectives as _ko
from trajik.exceptions import InvalidScheme
from trajik.kinematics.tasks import Task
from trajik.models import Chain

__all__ = ["CustomGradient", "JointLimitAvoidance", "Manipulability", "Objective",
           "PackedObjectives", "Posture", "pack_objectives"]



class Objective(Protocol):
    """What an objective offers: a gain, its kind code, its gradient and its parameters."""

    kind: ClassVar[int]

    @property
    def gain(self) -> float:
        """``g >= 0``, the objective's weight in ``qd_0``."""
        ...

    def gradient(self, chain: Chain, q: ArrayLike, task: Task | None = None
                 ) -> NDArray[np.float64]:
        """``grad H(q)``, shape (dof,), without the gain."""
        ...

    def parameters(self, chain: Chain) -> NDArray[np.float64]:
        """The parameters after the gain in the packed layout."""
        ...


class PackedObjectives(NamedTuple):
    """Objectives as the compiled loop takes them (see :mod:`trajik._kernels.objectives`).

    ``kinds`` (K,), ``params`` (P,) (each objective's gain, then its parameters), the task's
    geometric Jacobian ``rows`` and constant rows ``A`` (r, dof) for the manipulability, and
    ``custom``: None, or the :class:`CustomGradient`'s function as the loop calls it.
    """

    kinds: NDArray[np.int64]
    params: NDArray[np.float64]
    rows: NDArray[np.int64]
    A: NDArray[np.float64]
    custom: Any = None


def _gain(value: Any, owner: str) -> float:
    # 0 switches an objective off; a negative gain would descend it instead
    return validation.real(value, f"objectives.{owner}.gain", nonnegative=True,
                           error=InvalidScheme)


def _q(chain: Chain, q: ArrayLike) -> NDArray[np.float64]:
    return chain.check_q(q)


def _task_rows(task: Task | None, dof: int) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    # the geometric Jacobian rows of a task's tool coordinates, and its constant joint rows;
    # an Euler task's rows are the angular velocity's (its analytical Jacobian maps them by an
    # invertible T away from gimbal lock)
    if task is None:
        return np.arange(6, dtype=np.int64), np.zeros((0, dof))
    rows = ["xyz".index(c) for c in task.position]
    if task.orientation != "none":
        rows += [3, 4, 5]
    A = (np.zeros((0, dof)) if task.joint_rows is None
         else np.ascontiguousarray(task.joint_rows, dtype=float))
    return np.array(rows, dtype=np.int64), A


@dataclass(frozen=True)
class Posture:
    """Towards a rest posture: ``H = -|q - q_rest|^2 / 2``, ``grad H = q_rest - q``.

    Parameters
    ----------
    q_rest : array_like, shape (dof,)
        Rest configuration (rad, m).
    gain : float
        ``g >= 0`` (1/s): the null-space velocity is ``g (q_rest - q)`` before projection.
    """

    q_rest: Any
    gain: float = 1.0
    kind: ClassVar[int] = _ko.POSTURE

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", _gain(self.gain, "Posture"))
        object.__setattr__(self, "q_rest", validation.array(
            self.q_rest, "objectives.Posture.q_rest", shape=(None,), copy=True,
            error=InvalidScheme))

    def parameters(self, chain: Chain) -> NDArray[np.float64]:
        """``q_rest`` (dof,), checked against the chain."""
        if self.q_rest.shape != (chain.dof,):
            raise InvalidScheme("objectives.Posture.q_rest", "needs one value per coordinate",
                                got=self.q_rest.shape, expected=f"({chain.dof},)")
        return np.asarray(self.q_rest, dtype=float)

    def gradient(self, chain: Chain, q: ArrayLike, task: Task | None = None
                 ) -> NDArray[np.float64]:
        """``q_rest - q``, shape (dof,) (rad, m); ``task`` is not used."""
        return self.parameters(chain) - _q(chain, q)


@dataclass(frozen=True)
class JointLimitAvoidance:
    r"""Towards the middle of the joint ranges (Liégeois' criterion).

    .. math:: H(q) = -\frac{1}{2n} \sum_i \left(\frac{q_i - \bar q_i}{q_{i,max} - q_{i,min}}
              \right)^2, \qquad
              \frac{\partial H}{\partial q_i} = -\frac{q_i - \bar q_i}
              {n (q_{i,max} - q_{i,min})^2}

    over the ``n`` coordinates with finite bounds (the others contribute nothing); ``H`` is
    dimensionless, its gradient in 1/rad (1/m).

    With ``zone < 0.5`` it acts only near the bounds: ``q_i - \bar q_i`` becomes the depth
    ``d_i`` of ``q_i`` into the band within ``zone (q_{i,max} - q_{i,min})`` of either bound
    (zero elsewhere), so that motion in the middle of the ranges is left alone.

    Parameters
    ----------
    gain : float
        ``g >= 0`` (rad²/s): the null-space velocity is ``g grad H`` before projection.
    zone : float
        In (0, 0.5]: the fraction of each range, from either bound, where the term acts
        (0.5: the whole range, Liégeois' criterion).
    """

    gain: float = 1.0
    zone: float = 0.5
    kind: ClassVar[int] = _ko.JOINT_LIMITS

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", _gain(self.gain, "JointLimitAvoidance"))
        zone = validation.real(self.zone, "objectives.JointLimitAvoidance.zone", positive=True,
                               error=InvalidScheme)
        if zone > 0.5:
            raise InvalidScheme("objectives.JointLimitAvoidance.zone", "is a fraction of the "
                                "range from either bound: at most 0.5 (the whole range)",
                                got=zone, expected="in (0, 0.5]")
        object.__setattr__(self, "zone", zone)

    def parameters(self, chain: Chain) -> NDArray[np.float64]:
        """``lower, upper`` (2 dof,) of the chain's position limits, then ``zone``."""
        lim = chain.limits
        assert lim is not None
        if not np.any(np.isfinite(lim.lower) & np.isfinite(lim.upper)):
            raise InvalidScheme("objectives.JointLimitAvoidance", f"chain {chain.name!r} has "
                                "no coordinate with finite position limits: nothing to avoid",
                                expected="a chain with limits, or drop this objective")
        return np.concatenate([lim.lower, lim.upper, [self.zone]])

    def gradient(self, chain: Chain, q: ArrayLike, task: Task | None = None
                 ) -> NDArray[np.float64]:
        """``grad H`` (dof,) at ``q``; ``task`` is not used."""
        return _kernel_gradient(self, chain, _q(chain, q), task)


@dataclass(frozen=True)
class Manipulability:
    """Away from singularities: ascend ``w(q) = sqrt(det(J_task J_task^T))`` (Yoshikawa).

    The gradient is exact, ``dw/dq_k = w tr((J J^T)^-1 J dJ_k^T)`` with ``dJ_k = dJ_task/dq_k``
    from the joint axes (compiled); at a singular configuration ``w`` is not differentiable and
    the gradient is zero.

    Parameters
    ----------
    gain : float
        ``g >= 0`` (rad²/s per unit of ``w``): the null-space velocity is ``g grad w``.
    """

    gain: float = 1.0
    kind: ClassVar[int] = _ko.MANIPULABILITY

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", _gain(self.gain, "Manipulability"))

    def parameters(self, chain: Chain) -> NDArray[np.float64]:
        """None beyond the gain."""
        return np.zeros(0)

    def gradient(self, chain: Chain, q: ArrayLike, task: Task | None = None
                 ) -> NDArray[np.float64]:
        """``grad w`` (dof,) for the rows of ``task`` (all six geometric rows when None)."""
        return _kernel_gradient(self, chain, _q(chain, q), task)

    def value(self, chain: Chain, q: ArrayLike, task: Task | None = None) -> float:
        """``w(q)`` for the rows of ``task`` (0 where more rows than joints)."""
        return _run_kernel(self, chain, _q(chain, q), task)[1]


class _Compiled(WrapperAddressProtocol):
    # A compiled grad(q, out) as a first-class function: Numba types every such object as the
    # one FunctionType of CUSTOM_SIGNATURE, so the loop compiles (and caches) once for all.
    def __init__(self, fn: Any) -> None:
        self.fn = fn

    def __wrapper_address__(self) -> int:
        from numba.experimental.function_type import _get_wrapper_address

        return int(_get_wrapper_address(self.fn, _ko.CUSTOM_SIGNATURE))

    def signature(self) -> Any:
        return _ko.CUSTOM_SIGNATURE


_HOW = ("a Numba-compiled function grad(q, out) writing grad H(q) into out: '@numba.njit' "
        "on 'def grad(q, out): out[:] = -q'")


def _compiled(fn: Any) -> Any:
    # the loop's handle on a user's gradient (the function itself when Numba is disabled)
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
        if not callable(fn):
            raise InvalidScheme("objectives.CustomGradient.fn", "must be callable", got=fn,
                                expected=_HOW)
        return fn
    if not isinstance(fn, numba.core.registry.CPUDispatcher):
        plain = callable(fn)
        raise InvalidScheme("objectives.CustomGradient.fn",
                            "is a plain Python callable: the compiled loop cannot call it per "
                            "sample; decorate it with @numba.njit" if plain else
                            "must be callable", got=fn, expected=_HOW)
    try:
        fn.compile(_ko.CUSTOM_SIGNATURE.args)
    except Exception as exc:  # a typing error of the user's code, whatever its class
        raise InvalidScheme("objectives.CustomGradient.fn", "does not compile as "
                            f"grad(q, out) for float64 arrays: {str(exc).splitlines()[0]}",
                            got=fn, expected=_HOW) from None
    return _Compiled(fn)


@dataclass(frozen=True)
class CustomGradient:
    """A user's own objective gradient, compiled: ``grad(q, out)`` writes ``grad H(q)``.

    The loop calls it at every evaluation as a first-class function (a C call, no Python): it
    must be compiled by Numba, ``@numba.njit`` (with or without the signature
    ``void(float64[::1], float64[::1])``), take the coordinates ``q`` (dof,) and write the
    ascent direction into ``out`` (dof,), without keeping either. One per scheme.

    Parameters
    ----------
    fn : numba.njit function
        ``fn(q, out)``; a plain Python callable is refused (decorate it with ``@numba.njit``).
    gain : float
        ``g >= 0``: the null-space velocity is ``g grad H(q)``.

    Examples
    --------
    >>> import numba
    >>> import numpy as np
    >>> from trajik import presets
    >>> @numba.njit
    ... def towards_zero(q, out):
    ...     for i in range(q.shape[0]):
    ...         out[i] = -q[i]
    >>> CustomGradient(towards_zero, 0.5).gradient(presets.panda(), np.full(7, 0.1)).tolist()
    [-0.1, -0.1, -0.1, -0.1, -0.1, -0.1, -0.1]
    """

    fn: Any
    gain: float = 1.0
    kind: ClassVar[int] = _ko.CUSTOM

    def __post_init__(self) -> None:
        object.__setattr__(self, "_loop_fn", _compiled(self.fn))
        object.__setattr__(self, "gain", _gain(self.gain, "CustomGradient"))

    @property
    def compiled(self) -> Any:
        """The function as the compiled loop calls it (a first-class function)."""
        return self.__dict__["_loop_fn"]

    def parameters(self, chain: Chain) -> NDArray[np.float64]:
        """None beyond the gain (the function travels beside the parameters)."""
        return np.zeros(0)

    def gradient(self, chain: Chain, q: ArrayLike, task: Task | None = None
                 ) -> NDArray[np.float64]:
        """``grad H(q)`` (dof,) from ``fn``, checked finite; ``task`` is not used."""
        qq = np.ascontiguousarray(_q(chain, q), dtype=np.float64).copy()
        out = np.zeros(chain.dof)
        self.fn(qq, out)
        return validation.array(out, "objectives.CustomGradient.fn(q, out)",
                                shape=(chain.dof,), copy=True, error=InvalidScheme)


def _run_kernel(obj: Objective, chain: Chain, q: NDArray[np.float64], task: Task | None
                ) -> tuple[NDArray[np.float64], float]:
    # one objective through the loop's own kernel, gain 1: its gradient and the task's w
    P = chain.packed
    rows, A = _task_rows(task, chain.dof)
    params = np.concatenate([[1.0], obj.parameters(chain)])
    out = np.empty(chain.dof)
    _, w = _ko.objective_gradient(P.fixed, P.axis, P.kind, P.coupling, P.offset, q, rows, A,
                                  np.array([obj.kind], dtype=np.int64), params, out)
    return out, float(w)


def _kernel_gradient(obj: Objective, chain: Chain, q: NDArray[np.float64], task: Task | None
                     ) -> NDArray[np.float64]:
    return _run_kernel(obj, chain, q, task)[0]


def pack_objectives(objectives: Sequence[Objective], chain: Chain, task: Task
                    ) -> PackedObjectives:
    """Check ``objectives`` against ``chain`` and ``task`` and pack them for the loop.

    Raises
    ------
    InvalidScheme
        When an entry is not an objective, a parameter does not fit the chain, or the task
        leaves no null space (``task.m >= chain.dof``): there is then no joint motion to spend
        on objectives.
    """
    items = list(objectives)
    for k, obj in enumerate(items):
        if not isinstance(obj, (Posture, JointLimitAvoidance, Manipulability, CustomGradient)):
            raise InvalidScheme(f"objectives[{k}]", "is not an objective", got=obj,
                                expected="Posture, JointLimitAvoidance, Manipulability or "
                                "CustomGradient from trajik.objectives")
    if items and task.m >= chain.dof:
        raise InvalidScheme("objectives", f"the task has {task.m} coordinates for "
                            f"{chain.dof} joints: no null space to pursue objectives in",
                            got=[type(o).__name__ for o in items],
                            expected="a redundant task (fewer task coordinates than joints), "
                            "or no objectives")
    kinds = np.array([obj.kind for obj in items], dtype=np.int64)
    parts = [np.concatenate([[obj.gain], obj.parameters(chain)]) for obj in items]
    params = np.concatenate(parts) if parts else np.zeros(0)
    rows, A = _task_rows(task, chain.dof)
    custom = [obj for obj in items if isinstance(obj, CustomGradient)]
    if len(custom) > 1:
        raise InvalidScheme("objectives", f"{len(custom)} CustomGradient objectives: the loop "
                            "takes one", got=[type(o).__name__ for o in items],
                            expected="one CustomGradient whose function sums the gradients")
    return PackedObjectives(kinds, params, rows, A, custom[0].compiled if custom else None)


