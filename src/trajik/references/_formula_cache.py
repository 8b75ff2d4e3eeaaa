"""A disk cache of the numpy functions SymPy prints for a :class:`FormulaReference`.

SymPy takes ~0.5 s to import and ~0.2 s more to parse, differentiate and print the functions
of a reference such as the IRb-6 ellipse (27), in every process; what it prints — the Python
source of one function per derivative order, over numpy's functions — is the same for the same
formulas and the same SymPy. So that source is kept beside the compiled kernels
(:func:`trajik._kernels.cache.cache_dir`), under a key over the formulas, the SymPy and numpy
versions and the sources of this module and of :mod:`trajik.references.formula`, and compiled
again from there: the same code, hence the same numbers, bit for bit.

Only formulas that compiled (and so passed every check of :mod:`~trajik.references.formula`)
are stored. The cache keeps the :data:`MAX_ENTRIES` entries used last (a hit refreshes an
entry's time; a store drops the oldest beyond the bound), so that a sweep over many formulas
(a batch whose scenarios each write their own numbers into a formula) cannot fill a disk. A
missing, unreadable or unwritable cache costs the SymPy route, nothing else. The cache is
trusted as Numba's beside it is (which loads pickles): it lives where only its user writes.
"""

from __future__ import annotations

import builtins
import hashlib
import importlib
import inspect
import json
import os
from collections.abc import Callable, Iterator, Sequence
from functools import cache
from importlib import metadata
from pathlib import Path
from types import CodeType, ModuleType
from typing import Any

__all__ = ["MAX_ENTRIES", "load", "store"]

#: Entries kept (each a few kB): the formulas of this many references, the ones used last.
MAX_ENTRIES = 1000
_FORMAT = 1
#: Where the names a printed function uses may come from (numpy first: its ``abs`` is not Python's).
_HOMES = ("numpy", "builtins", "math", "functools")


@cache
def _recipe() -> str:
    """Digest of the code that turns formulas into functions (this module and ``formula``)."""
    h = hashlib.sha256()
    for name in ("formula.py", "_formula_cache.py"):
        h.update((Path(__file__).parent / name).read_bytes())
    return h.hexdigest()


def _key(expressions: Sequence[str]) -> str:
    versions = [metadata.version(p) for p in ("sympy", "numpy")]
    return json.dumps([_FORMAT, _recipe(), versions, list(expressions)])


def _path(key: str) -> Path:
    from trajik._kernels.cache import cache_dir

    digest = hashlib.sha256(key.encode()).hexdigest()[:32]
    return cache_dir() / "trajik-formulas" / f"{digest}.json"


def _names(code: CodeType) -> Iterator[str]:
    yield from code.co_names
    for const in code.co_consts:
        if isinstance(const, CodeType):
            yield from _names(const)


def _origin(name: str, value: Any) -> list[str] | None:
    """``[module, attribute]`` that ``value`` (a global of a printed function) comes from."""
    if isinstance(value, ModuleType):
        return [value.__name__, ""]
    for home in _HOMES:
        if getattr(importlib.import_module(home), name, None) is value:
            return [home, name]
    return None


def store(expressions: Sequence[str], functions: Sequence[Callable[..., Any]]) -> None:
    """Keep the source of ``functions`` (SymPy's, for ``expressions``), where it can."""
    entries = []
    for fn in functions:
        try:
            source = inspect.getsource(fn)
        except (OSError, TypeError):
            return  # (a SymPy that prints elsewhere: nothing to keep)
        names = {}
        for name in set(_names(fn.__code__)):
            if name in fn.__globals__ and name != "__builtins__":
                origin = _origin(name, fn.__globals__[name])
                if origin is None:
                    return  # an object only SymPy's namespace has: not kept
                names[name] = origin
        entries.append({"name": fn.__name__, "source": source, "names": names})
    key = _key(expressions)
    try:
        from trajik._files import atomic_open

        path = _path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_open(path, "w", overwrite=True) as fh:
            json.dump({"key": key, "functions": entries}, fh)
    except (OSError, ValueError):  # (an unwritable cache: the next process asks SymPy again)
        return
    _prune(path.parent)


def _prune(directory: Path, keep: int | None = None) -> None:
    """Remove all but the ``keep`` (:data:`MAX_ENTRIES`) entries of ``directory`` used last."""
    keep = MAX_ENTRIES if keep is None else keep
    try:
        entries = list(directory.glob("*.json"))
        if len(entries) <= keep:
            return
        times = {}
        for entry in entries:
            try:
                times[entry] = entry.stat().st_mtime
            except OSError:  # (another process pruned it meanwhile)
                continue
        for entry in sorted(times, key=times.__getitem__)[:max(len(times) - keep, 0)]:
            entry.unlink(missing_ok=True)
    except OSError:  # (a cache that cannot be listed or changed costs space, nothing else)
        return


def load(expressions: Sequence[str]) -> tuple[Callable[..., Any], ...] | None:
    """The functions kept for ``expressions``, compiled again; None when there are none."""
    key = _key(expressions)
    path = _path(key)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data["key"] != key:
            return None
        out = []
        for i, entry in enumerate(data["functions"]):
            namespace: dict[str, Any] = {"__builtins__": builtins}
            for name, (module, attribute) in entry["names"].items():
                home = importlib.import_module(module)
                namespace[name] = getattr(home, attribute) if attribute else home
            exec(compile(entry["source"], f"<trajik formula, order {i}>", "exec"), namespace)
            out.append(namespace[entry["name"]])
    except (OSError, ValueError, KeyError, TypeError, AttributeError, ImportError,
            SyntaxError):
        return None  # none kept, or not readable as kept: SymPy again
    try:
        os.utime(path)  # (used now: the last entry a prune removes)
    except OSError:
        pass
    return tuple(out)
