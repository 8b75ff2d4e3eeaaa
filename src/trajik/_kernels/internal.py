"""Kernels that only other kernels call: compiled without an entry from Python.

Numba gives every compiled function a CPython wrapper, which unboxes each argument from a
Python object: for a kernel of twenty array arguments, more code to generate and optimise than
the kernel's own body, in every kind of loop that reaches it. A kernel that no Python code
calls never runs that wrapper. :func:`internal` compiles it without one (measured: the PUMA
demo's loop compiled cold in 42.0 s against 45.4 s, medians of three back-to-back pairs, each
a fresh process and cache, on this 2-core machine).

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

__all__ = ["InternalDispatcher", "internal"]


class InternalDispatcher(CPUDispatcher):
    """A dispatcher that compiles for calls from compiled code only (see the module)."""

    def __call__(self, *args: Any, **kwargs: Any) -> NoReturn:
        raise TypeError(f"{self.py_func.__module__}.{self.py_func.__qualname__} is compiled "
                        "for other kernels only (no Python entry): call it from a kernel, or "
                        "call its .py_func")


def internal(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``njit(cache=True, **options)`` for a kernel that only kernels call (no Python entry).

    Parameters
    ----------
    **options
        Numba's target options (``fastmath``, ``forceinline``, ...), as for ``njit``.
    """
    def decorate(func: Callable[..., Any]) -> Any:
        if config.DISABLE_JIT:  # type: ignore[attr-defined]
            return func
        dispatcher = InternalDispatcher(py_func=func, locals={}, targetoptions={
            "nopython": True, "no_cpython_wrapper": True, **options})
        dispatcher.enable_caching()
        return dispatcher

    return decorate
