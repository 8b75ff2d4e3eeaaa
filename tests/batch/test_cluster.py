"""A real Dask LocalCluster runs the batch: the same trajectories and files as a local run."""

import json
import zipfile

import numpy as np
import pytest

import trajik
from tests.conftest import SMALL_SCENARIO
from trajik.cli import main
from trajik.exceptions import InvalidInput

pytest.importorskip("distributed", reason='needs dask.distributed: pip install "trajik[dask]"')

pytestmark = [pytest.mark.dask, pytest.mark.slow]

SMALL = SMALL_SCENARIO
# written by the run itself (timings of that run), not by the trajectory
TIMED = ("timings",)


def npz_arrays(path):
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files if k != "info"}


def without_timings(summary_file):
    doc = json.loads(summary_file.read_text())
    doc.pop("timings")
    return doc


def test_dask_local_writes_what_a_local_run_writes(tmp_path, capsys):
    paths = []
    for k, length in enumerate(("0.2", "0.1", "0.15")):
        paths.append(tmp_path / f"s{k}.toml")
        paths[-1].write_text(SMALL.replace("length = 0.2", f"length = {length}"))
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.replace("length = 0.2", "length = -1"))
    args = ["run", *map(str, paths), str(bad)]
    assert main([*args, "--out", str(tmp_path / "local"), "--jobs", "1"]) == 2
    assert main([*args, "--out", str(tmp_path / "dask"), "--dask", "local", "--jobs", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("bad.toml: reference.length: must be positive") == 2
    for k in range(3):
        local, dask = tmp_path / "local" / f"s{k}", tmp_path / "dask" / f"s{k}"
        assert sorted(p.name for p in local.iterdir()) == sorted(p.name for p in dask.iterdir())
        for name in ("trajectory.csv", "errors.png"):
            assert (local / name).read_bytes() == (dask / name).read_bytes(), name
        a, b = npz_arrays(local / "trajectory.npz"), npz_arrays(dask / "trajectory.npz")
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        assert without_timings(local / "summary.json") == without_timings(dask / "summary.json")
        with zipfile.ZipFile(dask / "trajectory.npz") as z:
            assert "info.npy" in z.namelist()


def test_track_many_on_a_dask_executor_equals_in_process():
    from trajik.batch.cluster import dask_executor
    from trajik.references import Line, PathReference, Sinusoidal

    arm = trajik.presets.puma560_arm()
    p0 = arm.fk(np.zeros(3))[:3, 3]
    jobs = [(arm, PathReference(Line(p0, p0 + np.array([0.0, d, -d])), Sinusoidal(), 0.2), None,
             {"q0": np.zeros(3), "dt": dt}) for d, dt in ((0.05, 0.005), (0.1, 0.003))]
    with dask_executor("local", 1) as executor:
        remote = trajik.track_many(jobs, executor=executor, progress=False)
    here = trajik.track_many(jobs, executor=None, progress=False)
    assert [r.ok for r in remote] == [True, False]
    np.testing.assert_array_equal(remote[0].trajectory.q, here[0].trajectory.q)
    assert remote[1].error == here[1].error and remote[1].error.startswith("dt: ")


def test_bad_cluster_addresses_are_named():
    from trajik.batch.cluster import dask_executor

    with pytest.raises(InvalidInput, match=r"--dask: unknown cluster \(got 'locl'"):
        with dask_executor("locl"):
            pass
    with pytest.raises(InvalidInput, match=r"--dask: cannot reach the scheduler"):
        with dask_executor("tcp://127.0.0.1:9", timeout_s=2):
            pass


@pytest.mark.parametrize(("address", "problem"), [
    ("tcp://127.0.0.1:1", "cannot reach the scheduler: nothing listens there (connection "
     "refused)"),
    ("tcp://nosuch.invalid:8786", "cannot reach the scheduler: unknown host"),
    ("tcp://127.0.0.1", "needs a host and a port"),  # (was dask's ValueError, a traceback)
    ("tls://127.0.0.1:port", "needs a host and a port"),
    ("tcp://:8786", "needs a host and a port"),
])
def test_an_address_without_a_scheduler_fails_at_once(address, problem):
    import time

    from trajik.batch.cluster import dask_executor

    tic = time.monotonic()
    with pytest.raises(InvalidInput) as info:
        with dask_executor(address):  # (default timeout 30 s: a refused port waited it out)
            pass
    assert (info.value.field, info.value.problem) == ("--dask", problem)
    assert time.monotonic() - tic < 10
