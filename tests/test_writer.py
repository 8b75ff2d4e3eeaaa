"""The forked writer (trajik._writer): tasks in forked processes, their errors raised here."""

import functools
import os
import signal
import time
from pathlib import Path

import pytest

from trajik import _writer
from trajik._writer import Writer
from trajik.exceptions import InvalidInput, TrajikError

forks = pytest.mark.skipif(not _writer.FORKS, reason="tasks run in forked processes on Linux")

PREPARED = {"by": None}


def _prepare():
    PREPARED["by"] = os.getpid()


def _write_pid(path):
    # which process ran the task, and whether it started from the writer's prepared state
    Path(path).write_text(f"{os.getpid()} {PREPARED['by']}")


def _bad():
    raise InvalidInput("figures", "is not a list of figure names", got=3)


def _interrupted():
    raise KeyboardInterrupt


class _Unpicklable(Exception):
    def __init__(self, a, b):
        super().__init__(f"{a} and {b}")


def _raises_unpicklable():
    raise _Unpicklable("one", "two")


def _exit_hard():
    os._exit(7)


@forks
def test_tasks_run_in_their_own_processes_from_the_prepared_writer(tmp_path):
    paths = [tmp_path / f"{k}.txt" for k in range(3)]
    with Writer(prepare=_prepare) as writer:
        waits = [writer.submit(functools.partial(_write_pid, p)) for p in paths]
        for wait in waits:
            wait()
        waits[0]()  # (once only: a second wait returns at once)
    pids = [tuple(int(v) for v in p.read_text().split()) for p in paths]
    assert len({pid for pid, _ in pids}) == 3  # one process per task
    assert os.getpid() not in {pid for pid, _ in pids}
    prepared_by = {by for _, by in pids}
    assert len(prepared_by) == 1 and os.getpid() not in prepared_by  # the writer prepared once
    assert PREPARED["by"] is None  # (and not here)


@forks
def test_a_tasks_error_is_raised_by_its_wait(tmp_path):
    with Writer() as writer:
        bad = writer.submit(_bad)
        fine = writer.submit(functools.partial(_write_pid, tmp_path / "a.txt"))
        unpicklable = writer.submit(_raises_unpicklable)
        died = writer.submit(_exit_hard)
        with pytest.raises(TrajikError, match="figures: is not a list of figure names"):
            bad()
        fine()
        with pytest.raises(RuntimeError, match="one and two"):
            unpicklable()
        with pytest.raises(TrajikError, match="ended with code 7"):
            died()
        with pytest.raises(KeyboardInterrupt):
            writer.submit(_interrupted)()
    assert (tmp_path / "a.txt").is_file()


@forks
def test_a_task_over_its_time_is_killed_and_named():
    tic = time.monotonic()
    with Writer(timeout=0.5) as writer:
        wait = writer.submit(functools.partial(time.sleep, 30))
        with pytest.raises(TrajikError, match="did not finish in 0 s; it was stopped"):
            wait()
    assert time.monotonic() - tic < 10


@forks
def test_a_writer_that_died_is_named_not_waited_for():
    writer = Writer()
    os.kill(writer._pid, signal.SIGKILL)
    wait = writer.submit(functools.partial(time.sleep, 0))
    with pytest.raises(TrajikError, match="the background writer stopped"):
        wait()
    writer.close()


@forks
def test_closing_waits_for_the_tasks_not_waited_for(tmp_path):
    with Writer() as writer:
        writer.submit(functools.partial(_write_pid, tmp_path / "late.txt"))
        writer.submit(_bad)  # (its error is dropped by close: nobody waited for it)
    assert (tmp_path / "late.txt").is_file()
    with pytest.raises(TrajikError, match="is closed"):
        writer.submit(_bad)


@pytest.mark.parametrize("why", ["no fork on this platform", "fork refused"])
def test_without_fork_a_task_runs_at_once_here(tmp_path, monkeypatch, why):
    if why == "no fork on this platform":
        monkeypatch.setattr(_writer, "FORKS", False)
    else:
        def refused():
            raise BlockingIOError(11, "Resource temporarily unavailable")

        monkeypatch.setattr(_writer.os, "fork", refused)
    with Writer(prepare=_prepare) as writer:
        writer.submit(functools.partial(_write_pid, tmp_path / "here.txt"))
        assert (tmp_path / "here.txt").read_text().split()[0] == str(os.getpid())
        with pytest.raises(TrajikError, match="figures"):
            writer.submit(_bad)


def _endless_steps(path):
    # a prepare that is never done: a step ahead at a time, counted in ``path``
    def steps():
        k = 0
        while True:
            k += 1
            Path(path).write_text(str(k))
            yield

    return steps()


@forks
def test_steps_ahead_never_hold_a_task_up(tmp_path):
    # the writer takes its prepare's steps only while no task waits: with steps that never
    # end, tasks still run, and the writer still closes
    count = tmp_path / "steps.txt"
    with Writer(prepare=functools.partial(_endless_steps, count)) as writer:
        for k in range(3):
            writer.submit(functools.partial(_write_pid, tmp_path / f"{k}.txt"))()
    assert int(count.read_text()) >= 1
    assert all((tmp_path / f"{k}.txt").is_file() for k in range(3))
