"""Kernels compiled for other kernels only (trajik._kernels.internal)."""

import os
import subprocess
import sys

import numpy as np
import pytest
from numba import njit

from trajik._kernels import chain, linalg, tasks
from trajik._kernels.internal import InternalDispatcher, internal
from trajik._kernels.libraries import INTERNAL_PREFIX, InternalLibrary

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


@internal()
def _saxpy_into(a, x, y, out):
    for i in range(x.size):
        out[i] = a * x[i] + y[i]


@njit
def _saxpy(a, x, y):
    out = np.empty_like(x)
    _saxpy_into(a, x, y, out)
    return out


@jit_only
def test_an_internal_kernel_has_no_machine_code_of_its_own_and_its_caller_computes():
    # its module (cheap passes only) reaches the machine only inside its caller's
    x, y = np.arange(5.0), np.full(5, 0.5)
    np.testing.assert_array_equal(_saxpy(2.0, x, y), 2.0 * x + 0.5)
    library = next(iter(_saxpy_into.overloads.values())).library
    assert isinstance(library, InternalLibrary) and library.EMITS_NO_CODE
    assert library.name.startswith(INTERNAL_PREFIX)
    engine = library._codegen._engine
    name = next(f.name for f in library._final_module.functions if not f.is_declaration)
    assert not engine.is_symbol_defined(name)  # (the module never went to the engine)
    assert library.serialize_using_object_code()[1] == "bitcode"
    caller = next(iter(_saxpy.overloads.values())).library
    assert type(caller) is not InternalLibrary and caller.get_pointer_to_function(
        next(iter(_saxpy.overloads.values())).fndesc.llvm_cpython_wrapper_name)


_CACHED = """
import numpy as np
from numba import njit
from trajik._kernels.internal import internal

@internal()
def scaled(a, x):
    return a * x

@njit(cache=True)
def first(x):
    return scaled(2.0, x)

@njit(cache=True)
def second(x):
    return scaled(3.0, x) + 1.0
"""

_SECOND_RUN = """
import sys
sys.path.insert(0, sys.argv[1])
import cached
from trajik._kernels.libraries import InternalLibrary
assert cached.second(2.0) == 7.0
library = next(iter(cached.scaled.overloads.values())).library
assert isinstance(library, InternalLibrary), type(library)
print(sum(cached.scaled.stats.cache_hits.values()), sum(cached.second.stats.cache_misses.values()))
"""


@jit_only
def test_an_internal_kernel_cached_as_bitcode_links_into_a_new_caller_in_another_process(
        tmp_path):
    (tmp_path / "cached.py").write_text(_CACHED)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    first = ("import sys; sys.path.insert(0, sys.argv[1]); import cached; "
             "assert cached.first(2.0) == 4.0")
    subprocess.run([sys.executable, "-c", first, str(tmp_path)], check=True, env=env)
    out = subprocess.run([sys.executable, "-c", _SECOND_RUN, str(tmp_path)], check=True,
                         env=env, capture_output=True, text=True).stdout.split()
    # the kernel came from the cache (as bitcode: an InternalLibrary), its new caller compiled
    assert out == ["1", "1"]


@jit_only
def test_on_a_numba_laid_out_otherwise_an_internal_kernel_is_compiled_as_numba_does(
        monkeypatch):
    # the fallback: the cheap passes, then machine code made (and cached) as Numba's own
    monkeypatch.setattr(InternalLibrary, "EMITS_NO_CODE", False)

    @internal()
    def plus_one(x):
        return x + 1.0

    @njit
    def caller(x):
        return plus_one(x)

    assert caller(1.5) == 2.5
    library = next(iter(plus_one.overloads.values())).library
    name = next(f.name for f in library._final_module.functions if not f.is_declaration)
    assert library._codegen._engine.is_symbol_defined(name)
    assert library.serialize_using_object_code()[1] == "object"
