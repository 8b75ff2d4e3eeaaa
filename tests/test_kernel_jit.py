"""How kernels compile (trajik._kernels.jit): no C wrapper, and the flags' equality unchanged."""

import itertools
import struct

import numpy as np
import pytest
from numba.core import config, targetconfig
from numba.core.compiler import Flags
from numba.core.cpu import CPUTargetOptions

from tests.conftest import source_env
from trajik import presets
from trajik._kernels import jit
from trajik._kernels.chain import fk_one

jit_only = pytest.mark.skipif(config.DISABLE_JIT, reason="NUMBA_DISABLE_JIT=1: nothing compiles")

# option values to set, per option: a default, a different value, and (for a few) the default
# set explicitly, which the original __eq__ counts as equal to unset
_VALUES = {
    "nrt": (True, False),
    "boundscheck": (False, True),
    "no_cpython_wrapper": (False, True),
    "fastmath": ({"contract"}, {"fast"}),
    "inline": ("never", "always"),
}


def _configs(cls):
    # every subset of the options above, each at each of its values
    names = list(_VALUES)
    for r in range(3):
        for subset in itertools.combinations(names, r):
            for values in itertools.product(*(_VALUES[n] for n in subset)):
                cfg = cls()
                for name, value in zip(subset, values, strict=True):
                    if name in cls.options:
                        setattr(cfg, name, value)
                yield cfg


@pytest.mark.parametrize("cls", [Flags])
def test_flags_equal_agrees_with_numba_for_every_pair(cls):
    configs = list(_configs(cls))
    assert len(configs) > 50
    defaults_set = cls()
    defaults_set.nrt = cls.options["nrt"].default  # set, to its default: equal to unset
    configs.append(defaults_set)
    for a, b in itertools.product(configs, repeat=2):
        assert jit.flags_equal(a, b) == jit._ORIGINAL_EQ(a, b), (a, b)
    for a in configs:
        assert jit.flags_hash(a) == jit._ORIGINAL_HASH(a)
    assert jit.flags_equal(defaults_set, cls())


def test_flags_of_different_classes_compare_as_numba_does():
    a, b = Flags(), CPUTargetOptions()
    assert jit.flags_equal(a, b) == jit._ORIGINAL_EQ(a, b)


def test_install_is_idempotent_and_in_place():
    assert jit.install_fast_flag_equality()
    assert jit.install_fast_flag_equality()
    assert targetconfig.TargetConfig.__eq__ is jit.flags_equal
    assert targetconfig.TargetConfig.__hash__ is jit.flags_hash


@jit_only
def test_a_kernel_has_no_c_wrapper_and_still_computes():
    # the planar 2R arm's tool position: the closed form l1 c1 + l2 c12, l1 s1 + l2 s12
    arm = presets.planar2r(1.0, 0.7)
    q = np.array([0.3, -0.8])
    T = arm.fk(q)
    np.testing.assert_allclose(
        T[:2, 3], [np.cos(0.3) + 0.7 * np.cos(-0.5), np.sin(0.3) + 0.7 * np.sin(-0.5)],
        atol=1e-14)
    cres = next(iter(fk_one.overloads.values()))
    # (compiled now, or loaded from the cache: the symbols of the machine code either way)
    address = cres.library.get_pointer_to_function
    assert address(cres.fndesc.llvm_func_name)  # (the probe finds what is there)
    assert not address(cres.fndesc.llvm_cfunc_wrapper_name)


def test_lean_cache_load_is_installed_and_idempotent():
    from numba.core import caching

    assert jit.install_lean_cache_load()
    assert jit.install_lean_cache_load()
    assert caching.Cache.load_overload is jit.lean_load_overload


def test_lean_library_load_is_installed_and_idempotent():
    from numba.core import codegen

    assert jit.install_lean_library_load()
    assert jit.install_lean_library_load()
    assert codegen.CPUCodeLibrary._get_module_for_linking is jit.module_for_linking


@jit_only
def test_the_symbols_machine_code_defines_are_those_its_module_defines():
    # what a lean load lists from the ELF symbol table, against what Numba lists from the module
    import llvmlite.binding as ll
    from numba import njit

    @njit
    def user(a):  # (NumPy's implementations, an exception: their globals and environments)
        if a.shape[0] == 0:
            raise ValueError("empty")
        return np.linalg.norm(a) + np.sort(a)[0]

    assert user(np.array([3.0, 4.0])) == 8.0
    presets.planar2r(1.0, 0.7).fk(np.zeros(2))
    # trajik's fk_one compiled afresh here (a loaded library's machine code is the engine's),
    # linking the kernels it calls, loaded or not
    kinematics = njit(fk_one.py_func)
    kinematics.compile(next(iter(fk_one.overloads)))
    for dispatcher in (user, kinematics):
        library = next(iter(dispatcher.overloads.values())).library
        _, _, (machine_code, bitcode) = library.serialize_using_object_code()
        module = ll.parse_bitcode(bitcode)
        defined = {g.name for group in (module.functions, module.global_variables)
                   for g in group if not g.is_declaration}
        assert len(defined) > 5
        assert jit.elf_defined_symbols(machine_code) == defined


def test_an_object_that_is_not_whole_elf_loads_the_way_numba_does(monkeypatch):
    # a cut ELF object, or another format, goes to Numba's own load (which names what is wrong)
    calls = []
    monkeypatch.setattr(jit, "_ORIGINAL_UNSERIALIZE", lambda *args: calls.append(args) or "own")
    cut = bytearray(64)  # (an ELF header whose one section header lies past the end)
    cut[:6] = b"\x7fELF\x02\x01"
    struct.pack_into("<Q", cut, 0x28, 4096)
    struct.pack_into("<HH", cut, 0x3A, 64, 1)
    with pytest.raises(struct.error):
        jit.elf_defined_symbols(bytes(cut))
    for data in (b"\xcf\xfa\xed\xfe" + bytes(60), bytes(cut), b"\x7fELF\x02\x01" + bytes(58), b""):
        assert jit.lean_unserialize(object, None, ("lib", "object", (data, b""))) == "own"
    assert jit.lean_unserialize(object, None, ("lib", "bitcode", b"")) == "own"
    assert len(calls) == 5


_USER_KERNELS = """
import ctypes

from numba import float64, njit, prange, types
from numba.core.types.function_type import WrapperAddressProtocol
from numba.typed import Dict


@njit(cache=True)
def count(words):  # a typed dict of strings: the hash secret's symbols
    d = Dict.empty(types.unicode_type, types.int64)
    for w in words:
        d[w] = d.get(w, 0) + 1
    return d["a"]


@njit(cache=True, parallel=True)
def total(a):  # the threading layer's symbols
    s = 0.0
    for i in prange(a.shape[0]):
        s += a[i]
    return s


@njit(cache=True)
def dot(a, b):  # a cached kernel that a later compile links into its caller
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@njit(cache=True)
def apply(f, x):  # a first-class function: its argument type (as trajik's CustomGradient)
    return f(x)


class Twice(WrapperAddressProtocol):
    # a first-class function from a ctypes callback: no Numba compile in the loading process
    def __init__(self):
        self.callback = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_double)(lambda x: 2.0 * x)

    def __wrapper_address__(self):
        return ctypes.cast(self.callback, ctypes.c_void_p).value

    def signature(self):
        return float64(float64)
"""

_LOAD_THEN_COMPILE = """
import sys
import numpy as np
from numba import njit
from trajik import presets

arm = presets.planar2r(1.0, 0.7)
T = arm.fk(np.array([0.3, -0.8]))  # a kernel from the cache (compiled by the first run)
loaded_only = "numba.typed.typeddict" not in sys.modules  # (what a full refresh imports)
import user_kernels
first_class = user_kernels.apply(user_kernels.Twice(), 1.5)  # (before a typed List compiles)
from numba.typed import List
user = (user_kernels.count(List(["a", "b", "a"])), user_kernels.total(np.ones(100)),
        first_class)

d = user_kernels.dot(np.arange(1.0, 4.0), np.ones(3))
unparsed = hasattr(next(iter(user_kernels.dot.overloads.values())).library, "_trajik_bitcode")

@njit
def fresh(a):  # a compile after the lean load: Numba's compiler refreshes in full
    return np.linalg.svd(a)[1] * user_kernels.dot(a[0], a[0])  # (and links the loaded dot)

s = fresh(np.diag([3.0, 2.0]))
print(repr((float(T[0, 3]), float(T[1, 3]), loaded_only, user, s.tolist(), d, unparsed)))
"""


@jit_only
def test_a_lean_load_runs_cached_code_and_a_later_compile_sees_everything(tmp_path):
    # two fresh processes on one empty cache: the first compiles trajik's fk_one and a user's
    # cached kernels, the second loads them
    import ast
    import os
    import subprocess
    import sys

    (tmp_path / "user_kernels.py").write_text(_USER_KERNELS)
    env = source_env(NUMBA_CACHE_DIR=str(tmp_path / "cache"))  # (this tree, installed or not)
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), env["PYTHONPATH"]])
    runs = [subprocess.run([sys.executable, "-c", _LOAD_THEN_COMPILE], env=env, check=True,
                           capture_output=True, text=True, timeout=600)
            for _ in range(2)]
    first, second = (ast.literal_eval(r.stdout.strip().splitlines()[-1]) for r in runs)
    closed_form = [np.cos(0.3) + 0.7 * np.cos(-0.5), np.sin(0.3) + 0.7 * np.sin(-0.5)]
    for x, y, _, user, s, d, _ in (first, second):
        np.testing.assert_allclose([x, y], closed_form, atol=1e-14)
        assert user == (2, 100.0, 3.0)
        assert d == 6.0
        assert s == [27.0, 18.0]  # (singular values 3, 2 times 3 * 3)
    assert not first[2]  # (the first run compiled, which refreshes in full)
    assert second[2]  # (the second only loaded, and imported none of it)
    assert not first[6]  # (compiled: its module is there)
    assert second[6]  # (loaded: its module left unparsed until fresh linked it)
