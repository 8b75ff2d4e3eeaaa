"""One step of the compiled loop from Python at the cost of three array arguments.

:func:`~trajik._kernels.loop._run` takes about a hundred arrays (the bundles of
:mod:`trajik._kernels.packing`, :class:`~trajik._kernels.laws.Work`, the outputs). Numba unboxes
every array argument at every call from Python (a few hundred nanoseconds each): tens of
microseconds for a step whose arithmetic costs one. An online tracker therefore packs every
persistent argument of the loop once, into one float64 and one int64 buffer (:func:`pack`), and
each step passes only those buffers and their layout table to :func:`step`, which carves the
arguments back as views and calls ``_run``.

The layout has one source, the arguments themselves as :func:`trajik.track` passes them (nested
tuples and named tuples of C-contiguous float64/int64 arrays, ints, bools, floats and ``None``):
:func:`pack` walks their values and writes one row of the table per leaf, in walk order, and
Numba's type of the same arguments (the ``spec``, passed to :func:`step` as a type, which costs
nothing to pass) tells the compiled carving the same walk. The views are of exactly the types the
arguments had, so the one compiled ``_run`` serves ``track`` and the tracker alike.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit, typeof, types
from numba.core.errors import TypingError
from numba.core.typing import signature
from numba.extending import intrinsic
from numba.np.arrayobj import populate_array
from numpy.typing import NDArray

from trajik._kernels.flags import DIVERGE_RATE
from trajik._kernels.jit import kernel
from trajik._kernels.loop import _run

__all__ = ["Packed", "StepArgs", "entry_point", "pack", "run_step", "step", "unpack"]

_COLUMNS = 4  # a table row: offset into its buffer, then up to three extents


class StepArgs(NamedTuple):
    """The arguments of :func:`~trajik._kernels.loop._run` a step keeps (see :func:`run_step`).

    All but ``first``, ``stop`` (the step's sample) and ``passage`` (None online), in ``_run``'s
    order and of the types :func:`trajik.track` passes.
    """

    chain: tuple[Any, ...]
    identity: bool
    square: tuple[int, ...] | None
    task: tuple[Any, ...]
    scheme: tuple[Any, ...]
    red: tuple[Any, ...] | None
    general: bool | None  # (trajik._kernels.laws.general_inverse)
    rk4: bool
    t: NDArray[np.float64]  # (at least k + 2,) the time grid (s)
    ref: tuple[NDArray[np.float64], ...]  # (x_d, xd_d, xdd_d) rows of the step
    q: NDArray[np.float64]  # (dof,) the state
    qd: NDArray[np.float64]  # (dof,)
    band_arrays: tuple[Any, ...]
    limits: tuple[NDArray[np.float64], ...]
    err_tol2: float
    outputs: tuple[Any, ...]  # the Outputs' arrays, (k + 2, ...) at least
    FLAGS: NDArray[np.int64]
    work: Any  # trajik._kernels.laws.Work
    sample: tuple[NDArray[np.float64], ...]
    stages: Any  # trajik._kernels.loop.Stages


class Packed(NamedTuple):
    """The loop's arguments packed into two buffers (see :func:`pack`)."""

    floats: NDArray[np.float64]  # every float64 array and float scalar
    ints: NDArray[np.int64]  # every int64 array, int and bool
    table: NDArray[np.int64]  # (leaves, 4): offset into its buffer, extents
    spec: Any  # Numba's type of the arguments: the walk the compiled carving follows
    views: Any  # the arguments again, each array a view into the buffers (a StepArgs)


def _leaves(value: Any) -> list[Any]:
    # the walk both sides follow: depth first, a tuple's members in order
    if isinstance(value, tuple):
        return [leaf for member in value for leaf in _leaves(member)]
    return [value]


def pack(args: tuple[Any, ...], spec: Any = None) -> Packed:
    """Copy the arrays and scalars of ``args`` into two buffers; the views replace them.

    ``args`` : nested tuples (named or not) of C-contiguous float64 or int64 arrays, Python or
    NumPy ints, bools and floats, and ``None``. ``spec``: their Numba type when known (a
    re-packing of arguments of the same types, whose typing would cost milliseconds).
    """
    spec = typeof(args) if spec is None else spec
    leaves = _leaves(args)
    table = np.zeros((len(leaves), _COLUMNS), dtype=np.int64)
    size = {"f": 0, "i": 0}
    kinds = []
    for row, leaf in enumerate(leaves):
        if isinstance(leaf, np.ndarray):
            if leaf.dtype not in (np.float64, np.int64) or not 1 <= leaf.ndim < _COLUMNS:
                raise TypeError(f"cannot pack an array of {leaf.dtype}, {leaf.ndim} dimensions")
            kind, n = ("f" if leaf.dtype == np.float64 else "i"), leaf.size
            table[row, 1:1 + leaf.ndim] = leaf.shape
        elif leaf is None:
            kind, n = "-", 0
        elif isinstance(leaf, (bool, np.bool_, int, np.integer)):
            kind, n = "i", 1
        elif isinstance(leaf, (float, np.floating)):
            kind, n = "f", 1
        else:
            raise TypeError(f"cannot pack a {type(leaf).__name__}")
        if kind != "-":
            table[row, 0] = size[kind]
            size[kind] += n
        kinds.append(kind)
    floats, ints = np.zeros(size["f"]), np.zeros(size["i"], dtype=np.int64)
    for (o, *_), leaf, kind in zip(table.tolist(), leaves, kinds, strict=True):
        buf = floats if kind == "f" else ints
        if isinstance(leaf, np.ndarray):
            buf[o:o + leaf.size] = leaf.reshape(-1)
        elif kind != "-":
            buf[o] = leaf
    return Packed(floats, ints, table, spec, unpack(floats, ints, table, spec))


def unpack(floats: NDArray[np.float64], ints: NDArray[np.int64], table: NDArray[np.int64],
           spec: Any) -> Any:
    """The arguments :func:`pack` packed, each array a view into its buffer.

    What the compiled carving of :func:`step` builds, in Python: the same walk of ``spec``.
    """
    rows = iter(table.tolist())

    def build(ty: Any) -> Any:
        if isinstance(ty, types.BaseTuple):
            members = [build(member) for member in _members(ty)]
            named = getattr(ty, "instance_class", None)  # a named tuple's class
            return tuple(members) if named is None else named(*members)
        o, *extents = next(rows)
        if isinstance(ty, types.NoneType):
            return None
        if isinstance(ty, types.Array):
            shape = tuple(extents[:ty.ndim])
            buf = floats if ty.dtype == types.float64 else ints
            return buf[o:o + math.prod(shape)].reshape(shape)
        if isinstance(ty, types.Boolean):
            return bool(ints[o])
        return float(floats[o]) if ty == types.float64 else int(ints[o])

    return build(spec)


# -- the compiled carving ----------------------------------------------------------------------
_SCALARS = (types.float64, types.int64, types.boolean)


def _members(ty: Any) -> tuple[Any, ...]:
    # a tuple type's member types, in order (a named tuple's too)
    return tuple(ty.types)


def _leaf_types(ty: Any) -> list[Any]:
    if isinstance(ty, types.BaseTuple):
        return [leaf for member in _members(ty) for leaf in _leaf_types(member)]
    return [ty]


@intrinsic
def _carve(typingctx, floats, ints, table, spec):
    # The arguments of type spec.instance_type, each leaf read at its row of the table, in the
    # order of pack's walk. An array leaf is built in place (a pointer into its buffer, the
    # extents of its row, C strides, no reference held: the buffers are the caller's for the
    # whole call), so the carving costs a few loads per leaf.
    target = spec.instance_type
    for ty in _leaf_types(target):
        if not (ty in _SCALARS or isinstance(ty, types.NoneType) or (
                isinstance(ty, types.Array) and ty.dtype in (types.float64, types.int64)
                and ty.layout == "C" and 1 <= ty.ndim < _COLUMNS)):
            raise TypingError(f"cannot carve a {ty}")

    def codegen(context, builder, sig, args):
        buffers = {True: context.make_array(floats)(context, builder, args[0]),
                   False: context.make_array(ints)(context, builder, args[1])}
        rows = context.make_array(table)(context, builder, args[2]).data
        intp = context.get_value_type(types.intp)
        row = [0]

        def cell(column):
            return builder.load(builder.gep(rows, [intp(_COLUMNS * row[0] + column)]))

        def leaf(ty):
            if isinstance(ty, types.NoneType):
                return context.get_dummy_value()
            is_float = (ty.dtype if isinstance(ty, types.Array) else ty) == types.float64
            data = builder.gep(buffers[is_float].data, [cell(0)])
            if not isinstance(ty, types.Array):
                value = builder.load(data)
                if isinstance(ty, types.Boolean):
                    return builder.icmp_signed("!=", value, value.type(0))
                return value
            shape = [cell(1 + d) for d in range(ty.ndim)]
            strides = [intp(8)]
            for extent in shape[:0:-1]:
                strides.insert(0, builder.mul(strides[0], extent))
            ary = context.make_array(ty)(context, builder)
            populate_array(ary, data=data, shape=shape, strides=strides, itemsize=intp(8),
                           meminfo=None)
            return ary._getvalue()

        def build(ty):
            if isinstance(ty, types.BaseTuple):
                return context.make_tuple(builder, ty, [build(member) for member in _members(ty)])
            value = leaf(ty)
            row[0] += 1
            return value

        return build(target)

    return signature(target, floats, ints, table, spec), codegen


@kernel()
def step(floats, ints, table, spec, k):
    """Sample ``k`` of the loop whose arguments :func:`pack` packed (see :func:`run_step`)."""
    return run_step(_carve(floats, ints, table, spec), k)


@njit(inline="always")
def run_step(args, k):
    """Sample ``k`` of :func:`~trajik._kernels.loop._run`, the state integrated past it.

    ``args`` : :class:`StepArgs` (``t`` of at least ``k + 2`` times, ``FLAGS`` of ``k + 2``
    entries); the step runs ``first = k``, ``stop = k + 1`` over ``t[:k + 2]`` without a
    singular passage.

    Returns ``k + 1`` when the step succeeded; ``-1`` when a reference value is not finite
    (nothing is run); ``k`` when the law failed at sample ``k`` (``FLAGS[k]`` says why), ``k +
    2`` when the step failed on its way to ``k + 1`` (``FLAGS[k + 1]``). A failed step leaves
    ``q`` and ``qd`` as they were. A second-order law whose new velocity state exceeds
    ``DIVERGE_RATE`` fails the step (``k + 2``), as :func:`~trajik._kernels.loop._run` would
    fail the next.
    """
    (chain, identity, square, task, scheme, red, general, rk4, t, ref, q, qd, band_arrays, limits,
     err_tol2, outputs, FLAGS, work, sample, stages) = args
    for rows in ref:
        for i in range(rows.shape[0]):
            for j in range(rows.shape[1]):
                if not np.isfinite(rows[i, j]):
                    return -1
    FLAGS[k + 1] = 0  # (what an earlier run left there would read as this step's failure)
    done = _run(chain, identity, square, task, scheme, red, general, rk4, t[:k + 2], k,
                k + 1, ref, q, qd, band_arrays, limits, err_tol2, outputs, FLAGS, work, sample,
                stages, None)
    failed = done == k + 1 and FLAGS[k + 1] != 0
    if done == k + 1 and scheme[2]:
        # A second-order law's velocity state past sample k at a speed the loop calls diverged:
        # track stops at sample k + 1, but here the acceleration of sample k would already be
        # handed to a controller. This step fails instead (FLAGS[k + 1] stays 0: the speed).
        for j in range(qd.shape[0]):
            if not abs(qd[j]) <= DIVERGE_RATE:
                failed = True
    if failed:
        # the state went past sample k and failed there (an RK4 stage on a singularity, a
        # jump, a diverged speed): back to the state of sample k, as recorded
        Q, QD = outputs[0], outputs[1]
        for j in range(q.shape[0]):
            q[j] = Q[k, j]
            if scheme[2]:  # (a second-order law's velocity state)
                qd[j] = QD[k, j]
        return k + 2
    return done


def entry_point(packed: Packed) -> Any:
    """:func:`step`'s compiled entry for ``packed``'s spec, past Numba's type dispatch.

    Called as ``entry(floats, ints, table, spec, k)``; compiled (or loaded from the cache) at
    the first call for a spec. Under ``NUMBA_DISABLE_JIT``, :func:`run_step` over the packing's
    views.
    """
    overloads = getattr(step, "overloads", None)
    if overloads is None:
        return lambda floats, ints, table, spec, k: run_step(unpack(floats, ints, table, spec), k)
    signature_ = (typeof(packed.floats), typeof(packed.ints), typeof(packed.table),
                  typeof(packed.spec), types.int64)
    if signature_ not in overloads:
        step.compile(signature_)
    return overloads[signature_].entry_point
