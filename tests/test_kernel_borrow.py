"""Borrowed views (trajik._kernels.borrow): the same values, no reference counting."""

import sys

import numpy as np
import pytest
from numba import njit, types
from numba.core import cgutils, config
from numba.core.errors import TypingError
from numba.extending import intrinsic

from trajik._kernels.borrow import borrowed, kernel_ready

pytestmark = pytest.mark.skipif(config.DISABLE_JIT, reason="NUMBA_DISABLE_JIT=1: nothing to borrow")


@njit
def _inner(a, b):
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i]
    return s


@njit
def _dot_borrowed(a, b):
    x = borrowed(a)
    y = borrowed(b)
    return _inner(x, y) + _inner(x[1:], y[1:])


@njit
def _dot_plain(a, b):
    return _inner(a, b) + _inner(a[1:], b[1:])


@njit
def _bundle(t):
    arr, scale, none, k = borrowed(t)
    return scale * arr.sum() + k, none is None


@njit
def _none(a):
    return borrowed(a) is None


def test_outside_compiled_code_it_is_the_identity():
    a = np.ones(3)
    assert borrowed(a) is a
    assert borrowed(None) is None


def test_a_borrowed_array_reads_the_same_values_and_leaves_the_count_alone():
    a, b = np.arange(5.0), np.linspace(1.0, 2.0, 5)
    count = sys.getrefcount(a)
    for _ in range(100):
        assert _dot_borrowed(a, b) == pytest.approx(a @ b + a[1:] @ b[1:])
    assert sys.getrefcount(a) == count


def test_a_tuple_borrows_its_arrays_and_passes_the_rest_and_none_passes_through():
    assert _bundle((np.arange(4.0), 2.0, None, 3)) == (15.0, True)
    assert _none(None)


@intrinsic
def _counted(typingctx, arr):
    # whether the array struct carries a reference (a non-null meminfo) for Numba to count
    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        return builder.icmp_unsigned("!=", ary.meminfo,
                                     cgutils.get_null_value(ary.meminfo.type))

    return types.boolean(arr), codegen


@njit
def _references(a, t):
    arr, _, _, _ = borrowed(t)
    return _counted(a), _counted(borrowed(a)), _counted(borrowed(a)[1:]), _counted(arr)


def test_a_borrowed_view_and_its_slices_carry_no_reference():
    a = np.arange(4.0)
    assert _references(a, (a, 1.0, None, 2)) == (True, False, False, False)


def test_what_it_cannot_borrow_is_a_typing_error():
    @njit
    def borrow_a_list(x):
        return borrowed(x)

    with pytest.raises(TypingError, match="borrowed"):
        borrow_a_list([1.0, 2.0])


def test_kernel_ready_copies_only_what_the_kernels_are_not_compiled_for():
    a = np.zeros((2, 3))
    assert kernel_ready(a) is a
    ro = a.copy()
    ro.flags.writeable = False
    for odd in (a.T, ro):
        out = kernel_ready(odd)
        assert out is not odd and out.flags.c_contiguous and out.flags.writeable
        np.testing.assert_array_equal(out, odd)
    assert kernel_ready(None) is None
