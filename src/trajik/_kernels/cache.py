"""Where the compiled kernels are cached, and the key that keeps the cache true.

Numba caches a function beside its source file (``__pycache__``, or under ``NUMBA_CACHE_DIR``)
and checks each entry against a stamp of *that file* (its content since Numba 0.68.1). A kernel
that inlines kernels of other files — the loop inlines most of the chain, task and linear-algebra
kernels — is then loaded stale after an edit of one of those files. The locators installed here
stamp every kernel with one digest over the content of all the kernel sources: any edit of any
kernel recompiles them all, and the same sources (a reinstall) keep the cache warm.

Saves into the cache are serialised across processes (:func:`save_lock`). Where the cache
lives is Numba's choice, unchanged: ``NUMBA_CACHE_DIR`` when it is set, else the
``__pycache__`` beside the installed sources when writable, else the user's cache directory.
:func:`cache_dir` says which.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from typing import Any

KERNELS = Path(__file__).resolve().parent

__all__ = ["KERNELS", "cache_dir", "digest_of", "install_locators", "save_lock", "sources_digest"]


@cache
def sources_digest() -> str:
    """SHA-256 over the names and contents of the kernel sources (``trajik/_kernels/*.py``).

    Computed once per process: the stamp of every kernel compiled or loaded in it.
    """
    return digest_of(KERNELS)


def digest_of(directory: Path) -> str:
    """SHA-256 over the names and contents of the ``*.py`` files in ``directory``."""
    h = hashlib.sha256()
    for path in sorted(Path(directory).glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _is_kernel(py_file: str) -> bool:
    return Path(py_file).resolve().parent == KERNELS


def _locators() -> list[type]:
    from numba.core import caching

    class _KernelSources:
        # stamp = the digest of all kernel sources, for the functions of trajik._kernels only
        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            if not _is_kernel(py_file):
                return None
            return super().from_function(py_func, py_file)  # type: ignore[misc]

        def get_source_stamp(self) -> str:
            return sources_digest()

    bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
             caching.UserWideCacheLocator)
    return [type(f"Kernel{base.__name__}", (_KernelSources, base), {"__module__": __name__})
            for base in bases]


def install_locators() -> None:
    """Put the kernel locators first in Numba's list, and lock cache writes (once per process)."""
    from numba.core import caching

    impl = caching.CacheImpl
    if any(getattr(c, "__module__", "") == __name__ for c in impl._locator_classes):
        return
    impl._locator_classes[:0] = _locators()  # type: ignore[assignment]
    _lock_saves(caching.IndexDataCacheFile)


@contextmanager
def save_lock(directory: str) -> Iterator[None]:
    """Hold the cache directory's write lock (one process at a time; no lock where unsupported).

    Numba names a new entry's data file after the index it has just read. Two processes saving
    new entries of one function at once (``trajik warmup`` compiling two kinds of the loop, a
    pool of workers on a cold cache) can then pick the same name, and the index one leaves would
    name the other's code: a wrong load later. Under the lock each save sees the last one's index.
    """
    try:
        import fcntl
    except ImportError:  # (not on Windows: saves there are as Numba makes them)
        yield
        return
    try:
        handle = open(Path(directory) / ".trajik-save.lock", "a")
    except OSError:  # a read-only cache saves nothing anyway
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _lock_saves(index_file: Any) -> None:
    save = index_file.save

    def locked_save(self: Any, key: Any, data: Any) -> None:
        with save_lock(self._cache_path):
            save(self, key, data)

    index_file.save = locked_save


def cache_dir() -> Path:
    """The directory the kernels are cached in (the loop's; every kernel file shares it)."""
    from trajik._kernels import loop

    return Path(str(loop._run.stats.cache_path))
