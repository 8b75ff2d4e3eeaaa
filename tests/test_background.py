"""trajik._background: calls in order in a forked process; failures surface; a stop is clean."""

import multiprocessing
import os
import pickle
import time

import pytest

from trajik import _background
from trajik._background import Background, BackgroundFailure
from trajik._files import atomic_open
from trajik.exceptions import InvalidInput


@pytest.fixture(autouse=True)
def free_core(monkeypatch):
    """The machine's load is not the tests' business: a core is free (where fork exists)."""
    monkeypatch.setattr(_background, "_free_cores", lambda: 1.0)


needs_fork = pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                                reason="no fork here: the calls run inline")


def _append(path, text):
    with open(path, "a") as fh:
        fh.write(text)


def _pid(path):
    path.write_text(str(os.getpid()))


def _refuse(field):
    raise InvalidInput(field, "is refused here", got=1, expected="2")


def _bug():
    return {}["missing"]


def _die():
    os._exit(7)


def _slow_write(path, started):
    with atomic_open(path, "w") as fh:
        fh.write("half")
        started.write_text("writing")
        time.sleep(30.0)
        fh.write(" and the rest")


@needs_fork
def test_calls_run_in_order_in_another_process(tmp_path):
    log = tmp_path / "log.txt"
    with Background() as bg:
        for k in range(5):
            bg.submit(_append, log, f"{k} ")
        bg.submit(_pid, tmp_path / "pid")
    assert log.read_text() == "0 1 2 3 4 "
    assert int((tmp_path / "pid").read_text()) != os.getpid()


def test_without_fork_the_calls_run_at_once(tmp_path):
    with Background(enabled=False) as bg:
        bg.submit(_pid, tmp_path / "pid")
        assert int((tmp_path / "pid").read_text()) == os.getpid()


@needs_fork
def test_an_input_error_keeps_its_message_and_stops_later_calls(tmp_path):
    with pytest.raises(Exception) as info, Background() as bg:
        bg.submit(_refuse, "figures")
        bg.submit(_pid, tmp_path / "pid")
    assert str(info.value) == str(InvalidInput("figures", "is refused here", got=1,
                                               expected="2"))
    assert info.type.__name__ == "TrajikError"
    assert not (tmp_path / "pid").exists()


@needs_fork
def test_a_bug_carries_the_childs_traceback():
    with pytest.raises(BackgroundFailure, match=r"(?s)in _bug.*KeyError: 'missing'"), \
            Background() as bg:
        bg.submit(_bug)


@needs_fork
def test_a_child_that_dies_is_reported_with_its_exit_code():
    with pytest.raises(BackgroundFailure, match=r"stopped before finishing.*exit code 7"), \
            Background() as bg:
        bg.submit(_die)


@needs_fork
def test_a_stop_of_the_caller_stops_the_child_and_leaves_no_file(tmp_path):
    target, started = tmp_path / "figure.png", tmp_path / "started"
    tic = time.perf_counter()
    with pytest.raises(KeyboardInterrupt), Background() as bg:
        bg.submit(_slow_write, target, started)
        while not started.exists():
            time.sleep(0.01)
        process = bg._process
        raise KeyboardInterrupt  # as Ctrl-C (or a kill, through the CLI's handler) would
    assert time.perf_counter() - tic < 10.0  # not waited for
    assert not process.is_alive()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["started"]  # no file, no temporary


@needs_fork
def test_a_call_that_cannot_travel_fails_at_once():
    with pytest.raises((AttributeError, TypeError, pickle.PicklingError)), Background() as bg:
        bg.submit(lambda: None)


def test_without_a_free_core_the_calls_run_at_once(tmp_path, monkeypatch):
    monkeypatch.setattr(_background, "_free_cores", lambda: 0.4)
    with Background() as bg:
        assert not bg.parallel
        bg.submit(_pid, tmp_path / "pid")
        assert int((tmp_path / "pid").read_text()) == os.getpid()
