"""Compiled numeric core: plain functions over flat float64 arrays.

Nothing here knows about Python objects. A :class:`trajik.models.Chain` packs itself once into the
arrays these kernels take (``fixed``, ``axis``, ``kind``, ``coupling``, ``offset``); every public
function of trajik ends in one of them. Kernels are ``numba.njit(cache=True)`` through
:func:`trajik._kernels.jit.kernel`, which also drops what they never use (see
:mod:`trajik._kernels.jit`, which makes Numba's comparison of compile flags cheaper on import).

The cache (see :mod:`trajik._kernels.cache`) is keyed to the content of *all* the kernel sources
together, not to each file: a kernel compiled into its caller (the loop inlines most of them) is
then never loaded stale after an edit of another file, and a reinstall of the same sources stays
warm.
"""

from trajik._kernels.cache import install_locators
from trajik._kernels.jit import (
    install_fast_flag_equality,
    install_lean_cache_load,
    install_lean_library_load,
)

install_locators()
install_fast_flag_equality()
install_lean_cache_load()
install_lean_library_load()
