"""The packing of the online step: two buffers and a table, carved back by compiled code."""

import os
from typing import NamedTuple

import numpy as np
import pytest
from numba import njit, typeof

from trajik import Tolerances, Tracker, presets, track
from trajik._kernels import loop
from trajik._kernels.laws import Work, work_buffers
from trajik._kernels.online import _carve, pack
from trajik.references import Hold, Line, PathReference, Sinusoidal

jit_only = pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1",
                              reason="the carving is compiled code")


class Pair(NamedTuple):
    a: np.ndarray
    b: np.ndarray


def nested():
    rng = np.random.default_rng(7)
    return ((rng.normal(size=(2, 3, 4)), np.arange(5, dtype=np.int64), 3, True, None),
            2.5, Pair(rng.normal(size=(4, 2)), rng.normal(size=0)), False, (0, 0, 0),
            rng.normal(size=6), -7)


@njit
def probe(floats, ints, table, spec):
    # every leaf of nested() read back through the carving (scalars and sums of arrays)
    (block, idx, three, yes, none), x, pair, no, zeros, v, minus = _carve(floats, ints, table,
                                                                        spec)
    return (block[1, 2, 3], block.sum(), block.shape, idx.sum(), idx[4], three, yes,
            none is None, x, pair.a[3, 1], pair.a.shape, pair.b.shape[0], no, zeros, v.sum(),
            minus, block.flags.c_contiguous)


def test_the_views_are_the_values_and_of_their_types():
    args = nested()
    packed = pack(args)
    assert typeof(packed.views) == packed.spec == typeof(args)
    block, idx = packed.views[0][:2]
    np.testing.assert_array_equal(block, args[0][0])
    np.testing.assert_array_equal(packed.views[2].b, args[2].b)
    assert isinstance(packed.views[2], Pair)
    assert np.shares_memory(block, packed.floats) and np.shares_memory(idx, packed.ints)
    block[1, 2, 3] = 99.0  # a write through a view is a write to the buffer
    assert 99.0 in packed.floats


@jit_only
def test_compiled_carving_reads_every_leaf_where_pack_wrote_it():
    args = nested()
    packed = pack(args)
    got = probe(packed.floats, packed.ints, packed.table, packed.spec)
    block, idx = args[0][:2]
    a = args[2].a
    assert got == (block[1, 2, 3], pytest.approx(block.sum()), (2, 3, 4), idx.sum(), 4, 3, True,
                   True, 2.5, a[3, 1], (4, 2), 0, False, (0, 0, 0),
                   pytest.approx(args[5].sum()), -7, True)


def test_pack_refuses_what_the_carving_cannot_build():
    with pytest.raises(TypeError, match="int32"):
        pack((np.zeros(3, dtype=np.int32),))
    with pytest.raises(TypeError, match="str"):
        pack(("x",))


def test_the_work_bundle_packs_field_for_field():
    # the packing derives the layout from the bundle itself: every field of Work has a row
    work = work_buffers(6, 6, 6, 3)
    packed = pack((work,))
    assert packed.table.shape[0] == len(Work._fields)
    assert packed.views[0]._fields == Work._fields
    for name in Work._fields:
        assert getattr(packed.views[0], name).shape == getattr(work, name).shape


@jit_only
def test_the_tracker_runs_the_loop_track_compiled():
    arm = presets.puma560_arm()
    start = arm.fk(np.zeros(3))[:3, 3]
    ref = Hold(PathReference(Line(start, start + np.array([0.0, 0.1, 0.0])), Sinusoidal(), 0.1),
               until=0.1)
    track(arm, ref, q0=np.zeros(3), dt=0.002)
    before = set(loop._run.signatures)
    tracker = Tracker(arm, q0=np.zeros(3), dt=0.002)
    tracker.step(start, np.zeros(3))
    assert set(loop._run.signatures) == before  # no second compile of the loop


def test_a_reset_run_does_not_read_the_last_runs_flags():
    # the first run sets FLAG_TASK_ERROR at every sample; after the reset, a sample within the
    # tolerance must not read the bits the first run left one row ahead
    arm = presets.puma560_arm()
    x0 = arm.fk(np.zeros(3))[:3, 3]
    tracker = Tracker(arm, q0=np.array([0.05, 0.0, 0.0]), dt=0.002,
                      tolerances=Tolerances(task_error=1e-6, allow_start_error=True))
    for _ in range(3):
        tracker.step(x0, np.zeros(3))
    assert tracker.last["flags"] != 0
    tracker.reset(np.zeros(3))
    tracker.step(x0, np.zeros(3))
    tracker.step(x0, np.zeros(3))
    assert tracker.last["flags"] == 0
    assert [ev.kind for ev in tracker.events] == []
