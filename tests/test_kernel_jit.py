"""How kernels compile (trajik._kernels.jit): no C wrapper, and the flags' equality unchanged."""

import itertools

import numpy as np
import pytest
from numba.core import config, targetconfig
from numba.core.compiler import Flags
from numba.core.cpu import CPUTargetOptions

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
