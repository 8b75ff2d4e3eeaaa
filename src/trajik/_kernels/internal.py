"""Kernels that only other kernels call: compiled without an entry from Python.

Numba gives every compiled function a CPython wrapper, which unboxes each argument from a
Python object: for a kernel of twenty array arguments, more code to generate and optimise than
the kernel's own body, in every kind of loop that reaches it. A kernel that no Python code
calls never runs that wrapper. :func:`internal` compiles it without one (measured: the PUMA
demo's loop compiled cold in 42.0 s against 45.4 s, medians of three back-to-back pairs, each
a fresh process and cache, on this 2-core machine).

Nor does its own machine code ever run: a caller links the kernel's LLVM module into its own,
optimises the whole again and runs that. So :class:`InternalCompiler` gives the kernel's module
only LLVM's cheap passes (the inliner and the clean-ups that reference-count pruning needs, as
Numba runs them first for every module) and leaves the full optimisation to the caller, which
runs it anyway. Numba otherwise optimises each level of a call tree in full, and again in every
module above it (measured: the PUMA loop's cold compile, in process, 24.3-24.6 s against
27.8-27.9 s; the time in module passes of the internal kernels' modules 0.3-0.4 s against
2.7-3.3 s).

Nor does it need machine code at all. Numba turns every module it finalises into machine code
(and caches that object code, with the module's bitcode beside it for callers to link), so
each internal kernel was compiled to machine code that nothing ever ran: about half the code
generation of a kind of loop, as much again as the loop's own. :class:`InternalLibrary`
finalises its module without handing it to the JIT engine, and caches the bitcode alone (a
load parses it for the next caller to link; Numba's own loader reads that form too). Measured:
the IRb-6 passage loop's cold compile, in process, code generation 3.2 s against 6.8 s.

Called from Python anyway, such a kernel would jump through a missing wrapper and crash the
process; :class:`InternalDispatcher` refuses the call with a ``TypeError`` instead. Tests and
debugging reach the Python source as ``kernel.py_func``. Under ``NUMBA_DISABLE_JIT=1`` the
decorator returns the function itself, as ``njit`` does.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NoReturn

import llvmlite.binding as ll
from numba.core import config
from numba.core.codegen import CPUCodeLibrary, JITCodeLibrary
from numba.core.compiler import Compiler, CompileResult
from numba.core.registry import CPUDispatcher

__all__ = ["INTERNAL_PREFIX", "InternalCompiler", "InternalDispatcher", "InternalLibrary",
           "internal"]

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


class InternalLibrary(JITCodeLibrary):
    """The code library of an internal kernel: its module for callers, no machine code.

    Its module gets LLVM's cheap passes only, and is finalised without the JIT engine; it is
    cached as bitcode (:meth:`serialize_using_object_code`) and loaded by :meth:`load`. On a
    Numba laid out otherwise than the one this was measured on (``EMITS_NO_CODE`` False) only
    the cheap passes remain, and the machine code is made and cached as Numba does.
    """

    EMITS_NO_CODE = _numba_as_measured()

    def __init__(self, codegen: Any, name: str) -> None:
        super().__init__(codegen, name)
        self.enable_object_caching()  # (as Numba's lowering does for a cached function)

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


class InternalCompiler(Compiler):
    """Numba's pipeline, into an :class:`InternalLibrary`.

    The library is created here as Numba's lowering would create its own (the function's
    name, :data:`INTERNAL_PREFIX` before it).
    """

    def compile_extra(self, func: Callable[..., Any]) -> Any:
        if self.state.library is None:  # (None from a dispatcher's compile: lowering's case)
            self.state.library = InternalLibrary(self.state.targetctx.codegen(),
                                                 INTERNAL_PREFIX + func.__qualname__)
        return super().compile_extra(func)


class InternalDispatcher(CPUDispatcher):
    """A dispatcher that compiles for calls from compiled code only (see the module)."""

    def __call__(self, *args: Any, **kwargs: Any) -> NoReturn:
        raise TypeError(f"{self.py_func.__module__}.{self.py_func.__qualname__} is compiled "
                        "for other kernels only (no Python entry): call it from a kernel, or "
                        "call its .py_func")


def internal(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``njit(cache=True, **options)`` for a kernel that only kernels call (no Python entry).

    Nor a C entry, as for every :func:`~trajik._kernels.jit.kernel`.

    Parameters
    ----------
    **options
        Numba's target options (``fastmath``, ``forceinline``, ...), as for ``njit``.
    """
    def decorate(func: Callable[..., Any]) -> Any:
        if config.DISABLE_JIT:  # type: ignore[attr-defined]
            return func
        dispatcher = InternalDispatcher(py_func=func, locals={}, targetoptions={
            "nopython": True, "no_cpython_wrapper": True, "no_cfunc_wrapper": True, **options},
            pipeline_class=InternalCompiler)
        dispatcher.enable_caching()
        return dispatcher

    return decorate
