"""The code libraries trajik's kernels compile into: how their LLVM modules are optimised and kept.

* :class:`KernelLibrary`, every :func:`~trajik._kernels.jit.kernel`'s: Numba's optimisation
  without LLVM's loop vectoriser. A kernel's loops run over a chain's joints and a task's rows
  (3 to 7 trips, often fewer): vectorised, each gets run-time alias checks, a vector body and a
  scalar remainder, code that costs compile time (module passes and code generation) and that
  these trip counts seldom enter. Measured, cold, in process (the IRb-6 passage loop): module
  passes 2.7 s against 3.3-3.9 s, code generation 3.1 s against 3.4-4.0 s; per step
  (``NUMBA_LOOP_VECTORIZE`` 0 against 1, five alternating rounds, medians): the 3-joint PUMA
  line 0.38 against 0.44 us, the 6-joint pose 0.83 against 0.78 us, the IRb-6 normal form
  5.1 against 5.0 us, the Panda with objectives and hard limits 1.41 against 1.62 us.
* :class:`InternalLibrary`, every :func:`~trajik._kernels.internal.internal` kernel's (see that
  module): LLVM's cheap passes only, and no machine code; cached as bitcode.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import llvmlite.binding as ll
from numba.core import config
from numba.core.codegen import CPUCodeLibrary, JITCodeLibrary
from numba.core.compiler import Compiler, CompileResult

__all__ = ["INTERNAL_PREFIX", "InternalCompiler", "InternalLibrary", "KernelCompiler",
           "KernelLibrary", "loop_vectorizer_off"]


@contextmanager
def loop_vectorizer_off() -> Iterator[None]:
    """Numba's pass managers built meanwhile leave out the loop vectoriser.

    Numba reads ``config.LOOP_VECTORIZE`` as each pass manager is built, under its compiler
    lock: set for that while, it is restored after (a user's own kernels keep the vectoriser).
    """
    was = config.LOOP_VECTORIZE  # type: ignore[attr-defined]
    config.LOOP_VECTORIZE = 0  # type: ignore[attr-defined]
    try:
        yield
    finally:
        config.LOOP_VECTORIZE = was  # type: ignore[attr-defined]


class KernelLibrary(JITCodeLibrary):
    """A kernel's code library: Numba's, optimised without the loop vectoriser."""

    def __init__(self, codegen: Any, name: str) -> None:
        super().__init__(codegen, name)
        self.enable_object_caching()  # (as Numba's lowering does for the library it creates)

    def _optimize_functions(self, ll_module: Any) -> None:
        with loop_vectorizer_off():
            super()._optimize_functions(ll_module)

    def _optimize_final_module(self) -> None:
        with loop_vectorizer_off():
            super()._optimize_final_module()


class KernelCompiler(Compiler):
    """Numba's pipeline, into a :class:`KernelLibrary` (named as Numba names its own)."""

    library_class: type[KernelLibrary] = KernelLibrary
    prefix = ""

    def compile_extra(self, func: Callable[..., Any]) -> Any:
        if self.state.library is None:  # (None from a dispatcher's compile: lowering's case)
            self.state.library = self.library_class(self.state.targetctx.codegen(),
                                                    self.prefix + func.__qualname__)
        return super().compile_extra(func)


#: How an :class:`InternalLibrary`'s name begins (its cache entry is recognised by it).
INTERNAL_PREFIX = "trajik.internal:"


def _numba_as_measured() -> bool:
    # a finalisation that hands the module to the engine after the two checks kept here, and a
    # cache that serialises a library by serialize_using_object_code: the Numba this was built on
    final = set(CPUCodeLibrary._finalize_final_module.__code__.co_names)
    return ({"_finalize_dynamic_globals", "_verify_declare_only_symbols", "_add_module",
             "_finalize_specific", "_finalized"} <= final
            and "serialize_using_object_code" in CompileResult._reduce.__code__.co_names)


class _EnvironmentsUnset:
    """A library's codegen, but setting no environment: the library's code never runs."""

    def __init__(self, codegen: Any) -> None:
        self._codegen = codegen

    def set_env(self, env_name: str, env: Any) -> None:
        # (Numba's would look the environment's symbol up in the engine, which never holds
        # this library's module: a fatal LLVM error)
        pass

    def __getattr__(self, name: str) -> Any:
        return getattr(self._codegen, name)


class InternalLibrary(KernelLibrary):
    """The code library of an internal kernel: its module for callers, no machine code.

    Its module gets LLVM's cheap passes only, and is finalised without the JIT engine; it is
    cached as bitcode (:meth:`serialize_using_object_code`) and loaded by :meth:`load`. On a
    Numba laid out otherwise than the one this was measured on (``EMITS_NO_CODE`` False) only
    the cheap passes remain, and the machine code is made and cached as Numba does.
    """

    EMITS_NO_CODE = _numba_as_measured()

    @property
    def codegen(self) -> Any:
        return _EnvironmentsUnset(self._codegen) if self.EMITS_NO_CODE else self._codegen

    def _optimize_final_module(self) -> None:
        # Numba's own first stage of CPUCodeLibrary._optimize_final_module, without the full
        # pipeline that follows it there: the caller's module runs that over this code again
        passes, builder = self._codegen._module_pass_manager(
            loop_vectorize=self._codegen._loopvect, slp_vectorize=False,
            opt=self._codegen._opt_level, cost="cheap")
        passes.run(self._final_module, builder)
        if not config.LLVM_REFPRUNE_PASS:  # type: ignore[attr-defined]
            from numba.core.codegen import remove_redundant_nrt_refct

            self._final_module = remove_redundant_nrt_refct(self._final_module)

    def _finalize_final_module(self) -> None:
        if not self.EMITS_NO_CODE:
            super()._finalize_final_module()
            return
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        self._finalized = True

    def serialize_using_object_code(self) -> tuple[str, str, Any]:
        """The cache's form of the library: its module for linking, as bitcode."""
        if not self.EMITS_NO_CODE:
            return super().serialize_using_object_code()
        self._ensure_finalized()
        return (self.name, "bitcode", self._get_module_for_linking().as_bitcode())

    @classmethod
    def load(cls, codegen: Any, name: str, bitcode: bytes) -> InternalLibrary:
        """The library a cache entry of :meth:`serialize_using_object_code` holds."""
        library = cls(codegen, name)
        library._final_module = ll.parse_bitcode(bitcode)
        library._finalize_final_module()
        return library


class InternalCompiler(KernelCompiler):
    """Numba's pipeline, into an :class:`InternalLibrary` (named with :data:`INTERNAL_PREFIX`)."""

    library_class = InternalLibrary
    prefix = INTERNAL_PREFIX
