"""Package attributes imported on first use (PEP 562): :func:`lazy_attributes`.

A package that re-exports its subsystems would otherwise import all of them with itself: the
``trajik`` console script, which needs the solver, paid for the batch runner, the online
tracker and the scenario layer on every start (60 ms of a warm demo's 0.5 s of imports).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = ["lazy_attributes"]


def lazy_attributes(package: dict[str, Any], names: dict[str, str]
                    ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """A package's ``__getattr__`` and ``__dir__`` for ``names`` (attribute -> module).

    Parameters
    ----------
    package : dict
        The package's ``globals()``: an attribute, once imported, is kept there (later lookups
        do not come back here).
    names : dict
        Each lazy attribute and the module that defines it; an attribute naming the package's
        own submodule (``"presets": "trajik.presets"``) is that module.

    Examples
    --------
    >>> space = {"__name__": "demo"}
    >>> getattr_, dir_ = lazy_attributes(space, {"sqrt": "math"})
    >>> getattr_("sqrt")(9.0), "sqrt" in space, "sqrt" in dir_()
    (3.0, True, True)
    >>> import json.decoder
    >>> getattr_, _ = lazy_attributes({"__name__": "json"}, {"decoder": "json.decoder"})
    >>> getattr_("decoder") is json.decoder  # (the package's own submodule)
    True
    >>> lazy_attributes(space, {})[0]("cbrt")
    Traceback (most recent call last):
    ...
    AttributeError: module 'demo' has no attribute 'cbrt'
    """
    def __getattr__(name: str) -> Any:
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package['__name__']!r} has no attribute {name!r}")
        imported = importlib.import_module(module)
        own = module == f"{package['__name__']}.{name}"
        value = imported if own else getattr(imported, name)
        package[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(package) | set(names))

    return __getattr__, __dir__
