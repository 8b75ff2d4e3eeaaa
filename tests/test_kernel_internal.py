"""Kernels compiled for other kernels only (trajik._kernels.internal)."""

import numpy as np
import pytest
from numba import njit
from numba.core.registry import CPUDispatcher

from trajik._kernels import chain, linalg, tasks
from trajik._kernels.internal import InternalCompiler, InternalDispatcher, internal

jit_only = pytest.mark.skipif(not hasattr(linalg.gram_into, "py_func"),
                              reason="NUMBA_DISABLE_JIT=1: kernels are plain functions")


@internal(fastmath={"contract"})
def _twice_plus(x, y):
    return 2.0 * x + y


@njit
def _caller(x, y):
    return _twice_plus(x, y)


@jit_only
def test_called_from_a_kernel_it_computes_and_from_python_it_refuses_by_name():
    assert _caller(1.5, 0.25) == 3.25  # compiled, reached from compiled code
    assert _twice_plus.targetoptions["no_cpython_wrapper"]
    with pytest.raises(TypeError, match=r"_twice_plus is compiled for other kernels only"):
        _twice_plus(1.5, 0.25)  # (without the guard: a jump through a missing wrapper)
    assert _twice_plus.py_func(1.5, 0.25) == 3.25


@jit_only
def test_the_kernels_that_only_kernels_call_are_internal_and_cached():
    # the loop's helpers are; what the Python layers call (forward kinematics, the task's
    # dimensions, the loop itself) keeps its entry
    for kernel in (linalg.gram_into, tasks.task_eval_into, chain.jacobian_into):
        assert isinstance(kernel, InternalDispatcher), kernel
        assert kernel._cache.__class__.__name__ == "FunctionCache"  # (cache=True)
    for kernel in (chain.fk_one, tasks.task_dims):
        assert not isinstance(kernel, InternalDispatcher), kernel


def _saxpy(a, x, y):
    out = np.empty_like(x)
    for i in range(x.size):
        out[i] = a * x[i] + y[i]
    return out


@jit_only
def test_the_internal_pipeline_gives_the_module_the_cheap_passes_and_still_computes():
    # a dispatcher of that pipeline, with a Python entry (no cache) so the machine code of the
    # cheaply optimised module itself runs here: it must compute what the function says
    kernel = CPUDispatcher(py_func=_saxpy, locals={}, targetoptions={"nopython": True},
                           pipeline_class=InternalCompiler)
    x, y = np.arange(5.0), np.full(5, 0.5)
    np.testing.assert_array_equal(kernel(2.0, x, y), 2.0 * x + 0.5)
    library = next(iter(kernel.overloads.values())).library
    assert library._optimize_final_module.__qualname__.startswith("InternalCompiler")
    plain = njit(_saxpy)
    plain(2.0, x, y)
    assert "_optimize_final_module" not in vars(next(iter(plain.overloads.values())).library)
