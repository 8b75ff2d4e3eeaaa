"""Borrowed array views: passing arrays between kernels without reference counting.

Numba increfs every array argument when a compiled function is entered and decrefs it on the way
out: two atomic operations per array per call. In the integration loop, where a step calls a
handful of kernels with a dozen arrays each, those atomics cost more than the arithmetic (measured
on the PUMA loop: about 4 ns each, most of a 2 µs step). :func:`borrowed` returns a view that
carries no reference (its ``meminfo`` is null): passing it on, or taking views of it, costs
nothing, and a kernel inlined into its caller sees the null and drops the reference counting
altogether.

The rule that keeps this safe: borrow only arrays that a caller owns for as long as the view is
used — in practice the array *arguments* of the kernel that borrows them (its caller holds them
until it returns) — and never return a borrowed view or store it anywhere that outlives the call.
:func:`borrowed` also takes a tuple (or named tuple) of arrays and scalars (or ``None`` and
first-class functions) and borrows each array, and passes ``None`` through. Under
``NUMBA_DISABLE_JIT=1`` it is the identity.

:func:`kernel_ready`, for the Python side, makes an argument the one array type the kernels are
compiled for.
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.core import cgutils
from numba.core.imputils import lower_builtin
from numba.extending import type_callable


def kernel_ready(a):
    """``a`` if C-contiguous and writeable, else a copy that is.

    The one array type (per dtype and rank) the kernels are compiled for: Numba compiles a
    kernel again for every new argument type (seconds; the whole loop, tens of seconds), and a
    read-only or non-contiguous array is one.
    """
    if a is None:  # an optional bundle member that is off
        return a
    flags = a.flags
    return a if flags.c_contiguous and flags.writeable else np.array(a, order="C")


def borrowed(a):
    """A view of the array ``a`` (or of each array of the tuple ``a``) that holds no reference.

    The identity outside compiled code.
    """
    return a


def _borrow_value(context, builder, aryty, value):
    # a copy of the array struct `value` with null meminfo and parent
    src = context.make_array(aryty)(context, builder, value)
    dst = context.make_array(aryty)(context, builder)
    for name in ("nitems", "itemsize", "data", "shape", "strides"):
        setattr(dst, name, getattr(src, name))
    dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
    dst.parent = cgutils.get_null_value(dst.parent.type)
    return dst._getvalue()


def _borrowable(a):
    # an array, None, or a tuple of arrays, scalars, None and first-class functions
    if isinstance(a, (types.Array, types.NoneType)):
        return True
    return isinstance(a, types.BaseTuple) and all(
        isinstance(t, (types.Array, types.Boolean, types.Integer, types.Float, types.NoneType,
                       types.FunctionType)) for t in a)


# Typed and lowered directly (Numba's low-level extension API), not as an @overload: an
# overload's implementation is a small function that Numba compiles through its whole pipeline
# once per argument type, and the loop borrows a dozen types (measured: 11 such compiles, 1.7 s
# of the PUMA loop's cold compile).
@type_callable(borrowed)
def _type_borrowed(context):
    def typer(a):
        return a if _borrowable(a) else None

    return typer


@lower_builtin(borrowed, types.Array)
def _lower_borrowed_array(context, builder, sig, args):
    return _borrow_value(context, builder, sig.args[0], args[0])


@lower_builtin(borrowed, types.BaseTuple)
def _lower_borrowed_tuple(context, builder, sig, args):
    out = args[0]
    for i, ty in enumerate(sig.args[0]):
        if isinstance(ty, types.Array):  # (scalar members pass as they are)
            item = builder.extract_value(args[0], i)
            out = builder.insert_value(out, _borrow_value(context, builder, ty, item), i)
    return out


@lower_builtin(borrowed, types.NoneType)
def _lower_borrowed_none(context, builder, sig, args):
    return args[0]
