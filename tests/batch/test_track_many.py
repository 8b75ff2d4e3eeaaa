"""trajik.track_many: results in order, equal to track() one by one; a failed job is named."""

import pickle
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import trajik
from trajik.batch import init_worker
from trajik.exceptions import InvalidInput
from trajik.references import Line, PathReference, Sinusoidal
from trajik.scenarios import parse_scenario

ARM = trajik.presets.puma560_arm()
Q0 = np.zeros(3)
P0 = ARM.fk(Q0)[:3, 3]


def bundle(length, dt=0.005, law="resolved-acceleration"):
    ref = PathReference(Line(P0, P0 + length * np.array([0.0, 1.0, -1.0]) / np.sqrt(2)),
                        Sinusoidal(), 0.2)
    return (ARM, ref, trajik.Scheme(law, Kp=100, Kd=20) if law else None,
            {"q0": Q0, "dt": dt})


JOBS = [bundle(0.1), bundle(0.2, dt=0.003), bundle(0.15, law=None), bundle(0.05)]


def assert_same(a, b):
    for name in ("t", "q", "qd", "qdd", "e"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.status == b.status


@pytest.fixture(scope="module")
def truth():
    out = []
    for chain, ref, scheme, settings in JOBS:
        try:
            out.append(trajik.track(chain, ref, scheme, **settings))
        except trajik.TrajikError as exc:
            out.append(str(exc))
    return out


@pytest.mark.parametrize("make", [
    lambda: None,
    lambda: ThreadPoolExecutor(2),
    lambda: ProcessPoolExecutor(2, initializer=init_worker),
], ids=["in-process", "threads", "processes"])
def test_results_in_order_equal_to_track_one_by_one(make, truth):
    executor = make()
    try:
        results = trajik.track_many(JOBS, executor=executor, progress=False)
    finally:
        if executor is not None:
            executor.shutdown()
    assert [r.index for r in results] == [0, 1, 2, 3]
    assert [r.ok for r in results] == [True, False, True, True]
    assert isinstance(truth[1], str) and results[1].error == truth[1]
    assert results[1].error.startswith("dt: does not divide the horizon")
    assert results[1].trajectory is None and results[1].status == "failed"
    for r, want in zip(results, truth, strict=True):
        if r.ok:
            assert_same(r.trajectory, want)
            assert r.seconds > 0


def test_default_executor_is_a_process_pool_and_gives_the_same(truth, capsys):
    results = trajik.track_many(JOBS[:1] + JOBS[2:], progress=True)
    assert [r.ok for r in results] == [True, True, True]
    for r, want in zip(results, [truth[0], truth[2], truth[3]], strict=True):
        assert_same(r.trajectory, want)
    err = capsys.readouterr().err
    assert "[3/3]" in err and "running 3 jobs" in err


FORMULA = {
    "robot": {"preset": "puma560_arm"},
    "reference": {"type": "formula", "expressions": ["0.4521", "-0.15005 + 0.05*sin(t)",
                                                     "0.4318"], "t_end": 0.5},
    "run": {"dt": 0.01, "q0": [0, 0, 0]},
}


def test_scenarios_and_files_are_jobs_and_unpicklable_ones_are_named(tmp_path):
    scenario = parse_scenario(FORMULA)
    with pytest.raises(Exception):  # noqa: B017 - whatever pickle raises: the point is below
        pickle.dumps(scenario)
    path = tmp_path / "formula.toml"
    path.write_text('[robot]\npreset = "puma560_arm"\n[reference]\ntype = "formula"\n'
                    'expressions = ["0.4521", "-0.15005 + 0.05*sin(t)", "0.4318"]\n'
                    't_end = 0.5\n[run]\ndt = 0.01\nq0 = [0, 0, 0]\n')
    with ProcessPoolExecutor(1, initializer=init_worker) as pool:
        direct, by_file = trajik.track_many([scenario, path], executor=pool, progress=False)
    assert not direct.ok and direct.error.startswith("could not run in a worker:")
    assert by_file.ok and by_file.name == "formula"
    in_process = trajik.track_many([scenario], executor=None, progress=False)[0]
    assert_same(by_file.trajectory, in_process.trajectory)


def test_a_non_job_is_refused_before_anything_runs():
    with pytest.raises(InvalidInput, match=r"jobs\[1\]: is not a job \(got 'dict'"):
        trajik.track_many([JOBS[0], {"q0": Q0}], executor=None, progress=False)
