"""Compiled numeric core: plain functions over flat float64 arrays.

Nothing here knows about Python objects. A :class:`trajik.models.Chain` packs itself once into the
arrays these kernels take (``fixed``, ``axis``, ``kind``, ``coupling``, ``offset``); every public
function of trajik ends in one of them. Kernels are ``numba.njit(cache=True)``: the cache is keyed
to the source file, so they live in few, stable files.
"""
