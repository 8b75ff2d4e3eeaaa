"""How the kernels are compiled: :func:`kernel`, and a cheaper Numba front end.

Two costs of Numba's cold compile that buy trajik nothing:

* **C wrappers.** Numba gives every compiled function a C-callable wrapper besides the CPython
  one, for ``cfunc`` and first-class function values. No kernel is ever used that way (a
  user's :class:`~trajik.objectives.CustomGradient` is the user's own function, with its own
  wrapper), so :func:`kernel` and :func:`~trajik._kernels.internal.internal` compile none:
  less to lower, and less to optimise in every caller that links the kernel.
* **Comparing compile flags.** Numba's typing caches each ``@overload`` implementation under
  a key holding the compile flags, a :class:`numba.core.targetconfig.TargetConfig`. Its
  ``__eq__`` builds the dict of *all* its options (about forty properties) on both sides;
  every configuration hashes alike, so each cache lookup runs it, and a kind of loop looks up
  tens of thousands of times (py-spy: 11 % of the IRb-6 passage loop's cold compile; its
  ``__hash__`` builds the same dict for a value that depends on the class alone, another 2.6 %).
  :func:`install_fast_flag_equality` replaces them by a comparison of the options set on either
  side, the others taking their defaults, and by that value: the same answers as the
  originals.

Measured (the C wrappers and the equality, before the hash) on this 2-core machine, cold: the
PUMA loop's first compile (``trajik.warmup.case_named("puma").run()``, a fresh process, an
empty cache) 17.0-17.3 s against 20.0-21.3 s.

And one cost of a *warm* start: before it loads a kernel from the cache, Numba "refreshes" its
target context, which imports and registers every implementation it has (NumPy, linalg, typed
containers, random, ...), 0.32-0.35 s here, though running machine code already compiled needs
none of them. :func:`install_lean_cache_load` makes a load register only the symbols the cached
code links to (:func:`lean_load_overload`); a compile still refreshes in full (Numba's compiler
does so itself), so a cache miss, or any later compile, sees everything.

And a load parses, besides the machine code, the kernel's whole LLVM module (as bitcode: what a
later compile links into a caller) only to list the symbols it defines, 0.13 s of a warm demo's
ten loads. :func:`install_lean_library_load` lists them from the machine code's own symbol
table instead (:func:`elf_defined_symbols`: the same names, tested) and parses the module when
a compile first links it.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any

import llvmlite.binding as ll
from numba import njit
from numba.core import caching, codegen, targetconfig

from trajik._kernels.libraries import INTERNAL_PREFIX, InternalLibrary, KernelCompiler

__all__ = ["elf_defined_symbols", "flags_equal", "flags_hash", "install_fast_flag_equality",
           "install_lean_cache_load", "install_lean_library_load", "kernel"]

#: Target options every kernel compiles with (see the module).
KERNEL_OPTIONS: dict[str, Any] = {"cache": True, "no_cfunc_wrapper": True,
                                  "pipeline_class": KernelCompiler}


def kernel(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``njit`` for a kernel: cached, without a C wrapper (see the module).

    Compiled into a :class:`~trajik._kernels.libraries.KernelLibrary` (without LLVM's loop
    vectoriser).

    Parameters
    ----------
    **options
        Numba's target options (``fastmath``, ``forceinline``, ``inline``, ...).
    """
    return njit(**KERNEL_OPTIONS, **options)


_ORIGINAL_EQ = targetconfig.TargetConfig.__eq__
_ORIGINAL_HASH = targetconfig.TargetConfig.__hash__


def flags_equal(a: Any, b: Any) -> Any:
    """Whether two compile configurations hold the same value for every option.

    As ``TargetConfig.__eq__`` decides (an option not set takes its default), by the options
    set on either side only. Anything but a configuration of the same class is left to
    Numba's own comparison (``NotImplemented`` for what is not a configuration at all).
    """
    if type(a) is not type(b):
        return _ORIGINAL_EQ(a, b)  # (NotImplemented for what is not a configuration)
    va, vb = a._values, b._values
    if va == vb:
        return True
    options = a.options
    for name in va.keys() | vb.keys():
        default = options[name].default
        if va.get(name, default) != vb.get(name, default):
            return False
    return True


def flags_hash(a: Any) -> int:
    """``TargetConfig.__hash__``'s value without building the dict of every option.

    Numba hashes the sorted keys of that dict, the names of the class's options: one value per
    class, so equal configurations hash alike as before.
    """
    return hash(tuple(sorted(a.options)))


def install_fast_flag_equality() -> bool:
    """Make ``TargetConfig``'s ``__eq__`` :func:`flags_equal` and ``__hash__`` :func:`flags_hash`.

    Returns False, and changes nothing, if Numba's ``TargetConfig`` is not as expected.

    Only a ``TargetConfig`` laid out as the Numba this was measured on (its set options in
    ``_values``, the class's in ``options``, each with a ``default``) is changed.
    """
    cls = targetconfig.TargetConfig
    if cls.__eq__ is flags_equal:
        return True
    probe: Any = cls.__subclasses__()[0]() if cls.__subclasses__() else None
    if (_ORIGINAL_EQ.__qualname__ != "TargetConfig.__eq__" or probe is None
            or not isinstance(getattr(probe, "_values", None), dict)
            or not all(hasattr(o, "default") for o in probe.options.values())):
        return False
    if _ORIGINAL_HASH(probe) != flags_hash(probe):
        return False
    cls.__eq__ = flags_equal  # type: ignore[method-assign]
    cls.__hash__ = flags_hash  # type: ignore[method-assign]
    return True


_ORIGINAL_LOAD = caching.Cache.load_overload


def lean_load_overload(self: Any, sig: Any, target_context: Any) -> Any:
    """``Cache.load_overload`` with the runtime initialised instead of the whole context.

    Cached machine code links to symbols Numba registers with LLVM: its C helpers and Python's
    exceptions (registered with the context itself), the runtime's (``rtsys.initialize``), the
    hash secret (on import of ``numba.cpython.hashing``) and the threading layer's (a parallel
    function's own ``reload_init``). And a call's arguments are typed by ``typeof``
    implementations: those of first-class functions and ``cfunc`` objects are registered by
    ``numba.experimental.function_type``, which a full refresh imports (a CustomGradient's
    loop loaded lean without it types the function as a Python object and fails); the others
    live where their objects are made (typed containers, jitclasses). The rest of a refresh
    registers nothing a load needs: what a cached function's types and environment need, its
    unpickling imports (a user's cached typed-dict, ``parallel=True`` and first-class-function
    kernels load and run after it: tested). A miss returns None as before, and the compile that
    follows refreshes the context.
    """
    # (imported for what they register: the hash secret's symbols, first-class functions' type)
    import numba.cpython.hashing
    import numba.experimental.function_type  # noqa: F401
    from numba.core.runtime import rtsys

    rtsys.initialize(target_context)
    with self._guard_against_spurious_io_errors():
        return self._load_overload(sig, target_context)


def install_lean_cache_load() -> bool:
    """Make ``numba.core.caching.Cache.load_overload`` :func:`lean_load_overload`.

    Returns False, and changes nothing, if Numba's ``Cache`` is not as expected (the Numba this
    was measured on: a ``load_overload`` that refreshes the context, then calls
    ``_load_overload`` under ``_guard_against_spurious_io_errors``).
    """
    cls = caching.Cache
    if cls.load_overload is lean_load_overload:
        return True
    code = _ORIGINAL_LOAD.__code__
    if (_ORIGINAL_LOAD.__qualname__ != "Cache.load_overload"
            or not {"refresh", "_load_overload", "_guard_against_spurious_io_errors"}
            <= set(code.co_names)
            or not hasattr(cls, "_load_overload")):
        return False
    cls.load_overload = lean_load_overload  # type: ignore[method-assign]
    return True


def elf_defined_symbols(obj: bytes) -> set[str] | None:
    """The names of the symbols a 64-bit little-endian ELF object defines (None: not one).

    Every symbol of its symbol table but the undefined ones and those of its sections and
    source file: for an object Numba compiled, the functions and global variables its LLVM
    module defines (what ``JitEngine._load_defined_symbols`` lists from the module).

    >>> elf_defined_symbols(b"MZ") is None
    True
    """
    if len(obj) < 64 or obj[:4] != b"\x7fELF" or obj[4:6] != b"\x02\x01":
        return None
    (table,) = struct.unpack_from("<Q", obj, 0x28)
    entry, count = struct.unpack_from("<HH", obj, 0x3A)
    # (type, offset, size, link, entry size) of each section header
    sections = [struct.unpack_from("<4xI16xQQI12xQ", obj, table + i * entry)
                for i in range(count)]
    names: set[str] = set()
    for kind, offset, size, link, step in sections:
        if kind != 2 or not step:  # (SHT_SYMTAB)
            continue
        strings = sections[link][1]
        for k in range(1, size // step):  # (entry 0 is the null symbol)
            name, info, _, index = struct.unpack_from("<IBBH", obj, offset + k * step)
            if index == 0 or (info & 0xF) in (3, 4):  # (undefined; a section's, a file's)
                continue
            start = strings + name
            names.add(obj[start:obj.index(b"\0", start)].decode())
    return names


_ORIGINAL_UNSERIALIZE = codegen.CPUCodeLibrary.__dict__["_unserialize"].__func__
_ORIGINAL_MODULE_FOR_LINKING = codegen.CPUCodeLibrary._get_module_for_linking


def lean_unserialize(cls: Any, target_codegen: Any, state: Any) -> Any:
    """``CPUCodeLibrary._unserialize`` that leaves the library's LLVM module unparsed.

    The machine code is loaded as before; the symbols it defines come from its own symbol
    table (:func:`elf_defined_symbols`), and the module (bitcode) is kept to be parsed when a
    compile links the library into a caller (:func:`module_for_linking`). An internal kernel's
    entry, bitcode alone, loads as its :class:`~trajik._kernels.libraries.InternalLibrary`
    (without the JIT engine). Anything else but ELF machine code with a symbol table loads as
    before.
    """
    name, kind, data = state
    if kind == "bitcode" and name.startswith(INTERNAL_PREFIX):
        return InternalLibrary.load(target_codegen, name, data)
    try:
        names = elf_defined_symbols(data[0]) if kind == "object" else None
    except (struct.error, IndexError, ValueError):  # (a cut or odd object: Numba's own load)
        names = None
    if not names:
        return _ORIGINAL_UNSERIALIZE(cls, target_codegen, state)
    object_code, shared_bitcode = data
    self = target_codegen.create_library(name)
    assert isinstance(self, cls)
    self.enable_object_caching()
    self._set_compiled_object(object_code)
    self._trajik_bitcode = shared_bitcode
    self._finalize_final_module()
    target_codegen._engine._defined_symbols |= names
    return self


def module_for_linking(self: Any) -> Any:
    """``CPUCodeLibrary._get_module_for_linking``, parsing first a module left unparsed."""
    bitcode = self.__dict__.pop("_trajik_bitcode", None)
    if bitcode is not None:
        self._shared_module = ll.parse_bitcode(bitcode)
    return _ORIGINAL_MODULE_FOR_LINKING(self)


def install_lean_library_load() -> bool:
    """Make ``CPUCodeLibrary`` load cached machine code by :func:`lean_unserialize`.

    Returns False, and changes nothing, if Numba's code library is not as expected (the Numba
    this was measured on: an object load that parses the module into ``_shared_module`` and
    lists its symbols by ``JitEngine._load_defined_symbols`` into ``_defined_symbols``; a
    module for linking that is ``_shared_module`` once set).
    """
    cls = codegen.CPUCodeLibrary
    if cls._get_module_for_linking is module_for_linking:
        return True
    loads = set(_ORIGINAL_UNSERIALIZE.__code__.co_names)
    links = set(_ORIGINAL_MODULE_FOR_LINKING.__code__.co_names)
    if (not {"parse_bitcode", "enable_object_caching", "_set_compiled_object",
             "_shared_module", "_finalize_final_module", "_load_defined_symbols"} <= loads
            or "_shared_module" not in links
            or "_defined_symbols" not in codegen.JitEngine._load_defined_symbols.__code__.co_names):
        return False
    cls._unserialize = classmethod(lean_unserialize)  # type: ignore[assignment]
    cls._get_module_for_linking = module_for_linking  # type: ignore[method-assign]
    return True
