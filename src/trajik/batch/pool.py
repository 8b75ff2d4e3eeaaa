"""Running jobs on an executor: worker start-up, submission, results in order, Ctrl-C.

Any :class:`concurrent.futures.Executor` works (a process pool, a thread pool, a Dask
``client.get_executor()``). A job never raises out of the worker: it returns
``(ok, value or message, seconds)``, because trajik's errors carry keyword fields that do not
survive pickling and one bad job must not break the pool.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    BrokenExecutor,
    CancelledError,
    Executor,
    Future,
    ProcessPoolExecutor,
    as_completed,
    wait,
)
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from trajik.batch.progress import Progress
from trajik.exceptions import TrajikError

__all__ = ["Attempt", "Interrupted", "attempt", "gather", "init_worker", "local_pool", "owned",
           "warm", "warm_figures", "warm_kernels", "watch_parent"]

T = TypeVar("T")
R = TypeVar("R")

#: Environment that keeps numerical libraries to one thread: the batch is parallel over
#: processes, and threads inside each would only contend for the same cores.
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                     "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}


@dataclass(frozen=True)
class Attempt(Generic[R]):
    """What a worker sends back: the value, or the one-line reason it failed.

    ``finished`` is False when the job never got its own answer: its worker died, or it never
    reached one (the reason is then the pool's, not the job's).
    """

    value: R | None
    error: str
    seconds: float
    finished: bool = True

    @property
    def ok(self) -> bool:
        """True when the job produced its value."""
        return not self.error


class Interrupted(Exception):
    """Ctrl-C during :func:`gather`: the attempts finished so far (None where not run)."""

    def __init__(self, attempts: list[Attempt[Any] | None]) -> None:
        super().__init__("interrupted")
        self.attempts = attempts


def describe(exc: BaseException) -> str:
    """One line for a failed job: trajik's own message, else the exception's type and text."""
    if isinstance(exc, TrajikError):
        return str(exc)
    return f"{type(exc).__name__}: {exc}".rstrip(": ")


def attempt(fn: Callable[[T], R], item: T) -> Attempt[R]:
    """``fn(item)`` with any exception turned into its message (the worker side of a job)."""
    tic = time.perf_counter()
    try:
        value = fn(item)
    except Exception as exc:  # one bad job is reported, never fatal to the batch
        return Attempt(None, describe(exc), time.perf_counter() - tic)
    return Attempt(value, "", time.perf_counter() - tic)


def warm_kernels() -> None:
    """Compile (or load from Numba's cache) the kernels of the tracking loop: a 5-sample run.

    Run once in the parent before workers start, so that the cache is written once, then in
    each worker's initializer, so that no job pays the loading.
    """
    import numpy as np

    from trajik import presets
    from trajik.references import ConstantVector
    from trajik.tracking import track

    arm = presets.puma560_arm()
    q0 = np.zeros(3)
    for integrator in ("euler", "rk4"):
        track(arm, ConstantVector(arm.fk(q0)[:3, 3], t_start=0.0, t_end=0.008), q0=q0,
              dt=0.002, integrator=integrator)


def warm_figures() -> None:
    """Pay the first figure's set-up at a worker's start (:func:`.plots.prepare`)."""
    from trajik.results.plots import prepare

    prepare()


def init_worker(ignore_sigint: bool = True, figures: bool = False,
                prime: Callable[[], object] | None = None, exit_with_parent: bool = True) -> None:
    """Initialise a worker process once: one thread per library, kernels warm, SIGINT to parent.

    Parameters
    ----------
    ignore_sigint : bool
        Ignore Ctrl-C in the worker (a terminal sends it to the whole process group): the
        parent decides what stops, and a job is never cut half-way by it.
    figures : bool
        Also import the plotting library (:func:`warm_figures`), for jobs that draw.
    prime : callable, optional
        Run once more (a representative job, solved without writing): it loads the kernels the
        batch's jobs use beyond the tracking loop (its reference, its task, IK).
    exit_with_parent : bool
        Exit once the process that started this worker is gone (:func:`watch_parent`).
    """
    if exit_with_parent:
        watch_parent(os.getppid())
    os.environ.update(SINGLE_THREAD_ENV)
    try:  # threadpoolctl reaches BLAS pools already started (a forked worker inherits them)
        from threadpoolctl import threadpool_limits
    except ImportError:
        pass
    else:
        threadpool_limits(1)
    if ignore_sigint:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm(figures, prime)


def watch_parent(parent: int, period_s: float = 0.5) -> threading.Thread:
    """Exit this process within ``period_s`` once ``parent`` is no longer its parent.

    A pool's worker otherwise outlives a parent that was killed (SIGKILL, the OOM killer): it
    waits on its call queue for ever, an idle orphan holding its memory, or runs the jobs
    already queued with no one to read their results. A job cut here leaves only its staging
    directory (``.<name>.partial``), never one that looks finished.
    """
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period_s)
        os._exit(1)

    thread = threading.Thread(target=watch, name="trajik-watch-parent", daemon=True)
    thread.start()
    return thread


def warm(figures: bool = False, prime: Callable[[], object] | None = None) -> None:
    """Load the kernels (:func:`warm_kernels`), matplotlib if ``figures``, then run ``prime``."""
    warm_kernels()
    if figures:
        warm_figures()
    if prime is not None:
        prime()


def local_pool(workers: int | None = None, figures: bool = False,
               prime: Callable[[], object] | None = None) -> ProcessPoolExecutor:
    """A process pool of ``workers`` (default: the CPUs), each initialised by :func:`init_worker`.

    The kernels (with ``figures`` matplotlib, with ``prime`` whatever it loads) are warmed in
    this process first, so that a cold cache is compiled once and a forked worker starts with
    them loaded.
    """
    n = workers if workers is not None else max(1, os.cpu_count() or 1)
    if n < 1:
        raise ValueError("workers must be at least 1")
    warm(figures, prime)
    return ProcessPoolExecutor(max_workers=n, initializer=init_worker,
                               initargs=(True, figures, prime, True))


#: Why a job failed when a worker process died (the pool then stops: every job it held fails).
_DIED = "a worker process died while this job was queued or running (killed, out of memory?)"
_NOT_RUN = "not run: a worker process died and the pool stopped taking jobs"


def _result(fut: Future[Any]) -> Attempt[Any]:
    try:
        res = fut.result()
    except CancelledError:
        return Attempt(None, "cancelled", math.nan, finished=False)
    except BrokenExecutor:
        return Attempt(None, _DIED, math.nan, finished=False)
    except Exception as exc:  # the job could not reach a worker (pickling, a dead worker)
        return Attempt(None, f"could not run in a worker: {describe(exc)}", math.nan,
                       finished=False)
    return res if isinstance(res, Attempt) else Attempt(res, "", math.nan)


def gather(executor: Executor | None, fn: Callable[[T], R], items: Sequence[T],
           names: Sequence[str], progress: Progress,
           status: Callable[[Attempt[R]], str] | None = None,
           in_flight: int | None = None) -> list[Attempt[R]]:
    """Run ``fn`` on every item; the attempts in the order of ``items``.

    Parameters
    ----------
    executor : Executor or None
        None runs in this process, one after the other.
    fn : callable
        A module-level function (it is pickled to the workers).
    items : sequence
        Its arguments, one per job.
    names : sequence of str
        For the progress lines.
    progress : Progress
    status : callable, optional
        The progress word of a finished attempt (default ``"ok"`` or ``"failed"``; a job whose
        word is ``"failed"`` counts as a failure).
    in_flight : int, optional
        Most jobs submitted and not finished (default: the executor's ``_max_workers`` when it
        has one, else all): a job is handed out when a worker frees up, so that Ctrl-C leaves
        only the running ones to finish, not a queue.

    Raises
    ------
    Interrupted
        On Ctrl-C, after cancelling what had not started and waiting for what had (its results
        are kept), with the attempts finished.
    """
    word = status or (lambda a: "ok" if a.ok else "failed")
    out: list[Attempt[R] | None] = [None] * len(items)

    def record(i: int, a: Attempt[R]) -> None:
        out[i] = a
        text = word(a)
        progress.step(names[i], text, failed=not a.ok or text == "failed")

    if executor is None:
        try:
            for i, item in enumerate(items):
                record(i, attempt(fn, item))
        except KeyboardInterrupt:
            raise Interrupted(list(out)) from None
        return [a for a in out if a is not None]
    limit = in_flight or getattr(executor, "_max_workers", None) or len(items)
    pending: dict[Future[Attempt[R]], int] = {}
    queue = iter(range(len(items)))
    try:
        for i in queue:
            try:
                pending[executor.submit(attempt, fn, items[i])] = i
            except BrokenExecutor:
                # a worker died (killed, out of memory): the pool takes no more jobs; those
                # running fail below with the pool's reason, the others are not run
                for k in (i, *queue):
                    record(k, Attempt(None, _NOT_RUN, math.nan, finished=False))
                break
            if len(pending) < limit:
                continue
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                record(pending.pop(fut), _result(fut))
        for fut in as_completed(list(pending)):
            record(pending.pop(fut), _result(fut))
    except KeyboardInterrupt:
        for fut in pending:
            fut.cancel()
        running = [f for f in pending if not f.cancelled()]
        progress.line(f"interrupted: waiting for the {len(running)} running jobs to finish; "
                      f"{len(items) - len(running) - sum(a is not None for a in out)} not run")
        for fut in as_completed(running):
            record(pending[fut], _result(fut))
        raise Interrupted(list(out)) from None
    return [a for a in out if a is not None]


@contextmanager
def owned(executor: Executor | None) -> Iterator[Executor | None]:
    """Yield ``executor``, shutting it down afterwards (cancelling what never started)."""
    try:
        yield executor
    finally:
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
