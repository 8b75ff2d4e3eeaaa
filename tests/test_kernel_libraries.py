"""The code libraries kernels compile into (trajik._kernels.libraries)."""

import numpy as np
import pytest
from numba import njit
from numba.core import config

from trajik._kernels import chain, tasks
from trajik._kernels.libraries import (
    InternalCompiler,
    KernelCompiler,
    KernelLibrary,
    loop_vectorizer_off,
)

jit_only = pytest.mark.skipif(not hasattr(tasks.task_dims, "py_func"),
                              reason="NUMBA_DISABLE_JIT=1: kernels are plain functions")


def _saxpy(a, x, y, out):
    for i in range(x.size):  # (a trip count known at run time only: a loop LLVM vectorises)
        out[i] = a * x[i] + y[i]


def test_the_vectoriser_is_off_only_meanwhile_and_restored_after_an_error():
    before = config.LOOP_VECTORIZE
    with pytest.raises(RuntimeError), loop_vectorizer_off():
        assert config.LOOP_VECTORIZE == 0
        raise RuntimeError
    assert config.LOOP_VECTORIZE == before


@jit_only
def test_a_kernel_is_optimised_without_the_loop_vectoriser_and_computes(monkeypatch):
    monkeypatch.setattr(config, "LOOP_VECTORIZE", 1)  # (Numba's default, whatever the shell)
    plain, ours = njit(_saxpy), njit(_saxpy, pipeline_class=KernelCompiler)  # (as kernel())
    x, y = np.arange(1000.0), np.full(1000, 0.5)
    for fn in (plain, ours):
        out = np.empty_like(x)
        fn(2.0, x, y, out)
        np.testing.assert_array_equal(out, 2.0 * x + 0.5)
    plain_ir, our_lib = (next(iter(f.overloads.values())).library for f in (plain, ours))
    assert isinstance(our_lib, KernelLibrary)
    # Numba's own keeps vector code for this loop (else this test would show nothing)
    assert "vector.body" in plain_ir.get_llvm_str()
    assert "vector.body" not in our_lib.get_llvm_str()
    assert config.LOOP_VECTORIZE == 1


@jit_only
def test_every_kernel_compiles_into_a_kernel_library():
    for dispatcher in (tasks.task_dims, chain.fk_one):
        assert dispatcher._compiler.pipeline_class is KernelCompiler
    assert chain.jacobian_into._compiler.pipeline_class is InternalCompiler
    assert issubclass(InternalCompiler, KernelCompiler)
