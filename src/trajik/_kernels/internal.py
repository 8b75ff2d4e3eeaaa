"""Kernels that only other kernels call: compiled without an entry from Python.

Numba gives every compiled function a CPython wrapper, which unboxes each argument from a
Python object: for a kernel of twenty array arguments, more code to generate and optimise than
the kernel's own body, in every kind of loop that reaches it. A kernel that no Python code
calls never runs that wrapper. :func:`internal` compiles it without one (measured: the PUMA
demo's loop compiled cold in 42.0 s against 45.4 s, medians of three back-to-back pairs, each
a fresh process and cache, on this 2-core machine).

Nor does its own machine code ever run: a caller links the kernel's LLVM module into its own,
optimises the whole again and runs that. So its library
(:class:`~trajik._kernels.libraries.InternalLibrary`) gives the module only LLVM's cheap passes
(the inliner and the clean-ups that reference-count pruning needs, as Numba runs them first for
every module) and leaves the full optimisation to the caller, which runs it anyway. Numba
otherwise optimises each level of a call tree in full, and again in every module above it
(measured: the PUMA loop's cold compile, in process, 24.3-24.6 s against 27.8-27.9 s; the time
in module passes of the internal kernels' modules 0.3-0.4 s against 2.7-3.3 s).

Nor does that library make machine code at all. Numba turns every module it finalises into
machine code (and caches that object code, with the module's bitcode beside it for callers to
link), so each internal kernel was compiled to machine code that nothing ever ran: about half
the code generation of a kind of loop, as much again as the loop's own. The library finalises
its module without handing it to the JIT engine, and caches the bitcode alone (a load parses
it for the next caller to link; Numba's own loader reads that form too). Measured: the IRb-6
passage loop's cold compile, in process, code generation 3.2 s against 6.8 s.

Called from Python anyway, such a kernel would jump through a missing wrapper and crash the
process; :class:`InternalDispatcher` refuses the call with a ``TypeError`` instead. Tests and
debugging reach the Python source as ``kernel.py_func``. Under ``NUMBA_DISABLE_JIT=1`` the
decorator returns the function itself, as ``njit`` does.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NoReturn

from numba.core import config
from numba.core.registry import CPUDispatcher

from trajik._kernels.libraries import InternalCompiler

__all__ = ["InternalDispatcher", "internal"]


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
