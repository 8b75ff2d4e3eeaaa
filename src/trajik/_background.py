"""Work done beside the caller's own: calls run in order in one forked process (figures).

:class:`Background` hands calls to a child process forked from the caller (Linux: ``fork``,
so the child starts with everything the caller has imported, and the calls' arguments travel
pickled through a pipe) and runs them in order while the caller goes on. Where forking is not
available, or no core is free (the cores the process may use, less the load average of the
last minute), the calls run at once in the caller instead: the same results, without the
overlap.

Failures are never lost: :meth:`Background.close` waits for every call and raises the first
failure (a :class:`~trajik.exceptions.TrajikError` keeps its message, anything else carries the
child's traceback); a child that died is reported with its exit code. Leaving the ``with`` block
on an exception (Ctrl-C, a kill) stops the child, which drops the file it was writing (every
output goes through :func:`trajik._files.atomic_open`), so an interrupted run leaves nothing
that looks complete.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from types import TracebackType
from typing import Any

from trajik.exceptions import TrajikError

__all__ = ["Background", "BackgroundFailure"]


class BackgroundFailure(RuntimeError):
    """A call run in the background process failed unexpectedly (a bug, a full disk)."""


def _free_cores() -> float:
    """Cores this process may use, less the load of the last minute (what is running)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # (not on every platform)
        cores = os.cpu_count() or 1
    try:
        return cores - os.getloadavg()[0]
    except OSError:  # (no load figure here)
        return float(cores - 1)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt  # a stop from the caller: the file being written is dropped


def _serve(jobs: Any, conn: Connection) -> None:
    """The child's loop: run each call queued, answer ``(ok, trajik_error, message, details)``."""
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        while (job := jobs.get()) is not None:
            fn, args, kwargs = pickle.loads(job)
            try:
                fn(*args, **kwargs)
            except Exception as exc:
                conn.send((False, isinstance(exc, TrajikError), str(exc),
                           traceback.format_exc()))
                return
            conn.send((True, False, "", ""))
    except (KeyboardInterrupt, BrokenPipeError):
        return  # stopped, or the caller went away: nothing more to do


class Background:
    """Run calls in order in one forked child process, beside the caller (a context manager).

    Parameters
    ----------
    enabled : bool, optional
        False runs every call at once in the caller (as does a platform without ``fork``, or a
        machine without a free core).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "note.txt"
    >>> with Background() as bg:
    ...     bg.submit(out.write_text, "drawn beside")
    >>> out.read_text()
    'drawn beside'
    """

    def __init__(self, enabled: bool = True) -> None:
        forks = "fork" in multiprocessing.get_all_start_methods()
        # A second process pays only on a core that is free: on a busy one it slows the caller
        # (measured, the demo with both cores taken: 7.4 s against 6.9 s drawn inline).
        self.parallel = enabled and forks and _free_cores() >= 1.0
        self._conn: Connection | None = None
        self._jobs: Any = None
        self._process: Any = None
        self._pending = 0

    def __enter__(self) -> Background:
        if self.parallel:
            ctx = multiprocessing.get_context("fork")
            # calls go through a queue (a thread in the caller feeds the pipe: submitting never
            # waits for the child), answers come back through a pipe
            self._jobs = ctx.Queue()
            parent, child = ctx.Pipe(duplex=False)
            self._process = ctx.Process(target=_serve, args=(self._jobs, child), daemon=True,
                                        name="trajik-background")
            self._process.start()
            child.close()
            self._conn = parent
        return self

    def submit(self, fn: Callable[..., object], *args: Any, **kwargs: Any) -> None:
        """Run ``fn(*args, **kwargs)`` in the background (after the calls submitted before).

        ``fn`` and its arguments must pickle (a module-level function, arrays, dataclasses).
        """
        if self._conn is None:
            fn(*args, **kwargs)
            return
        # pickled here, so that a call that cannot travel fails now (the queue's thread would
        # only print it, and the answer never come)
        self._jobs.put(pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL))
        self._pending += 1

    def close(self) -> None:
        """Wait for every call submitted; raise the first failure.

        Raises
        ------
        TrajikError
            A call's own error, with its message.
        BackgroundFailure
            Any other failure (with the child's traceback), or a child that died.
        """
        if self._conn is None:
            return
        conn, self._conn = self._conn, None
        try:
            self._jobs.put(None)
            for _ in range(self._pending):
                ok, trajik_error, message, details = conn.recv()
                if not ok:
                    if trajik_error:
                        raise TrajikError(message)
                    raise BackgroundFailure(f"a call in the background process failed:\n"
                                            f"{details}")
        except EOFError:
            self._process.join()
            raise BackgroundFailure("the background process stopped before finishing its "
                                    f"calls (exit code {self._process.exitcode})") from None
        finally:
            conn.close()
            self._stop()

    def _stop(self) -> None:
        if self._jobs is not None:  # (calls the child never took must not hold the exit)
            self._jobs.cancel_join_thread()
            self._jobs.close()
            self._jobs = None
        if self._process is None:
            return
        process, self._process = self._process, None
        process.join(timeout=5.0)
        if process.is_alive():
            process.terminate()
            process.join()

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 tb: TracebackType | None) -> None:
        if kind is None:
            self.close()
            return
        # the caller failed or was stopped: stop the child (it drops the file it was writing)
        if self._process is not None and self._process.is_alive():
            self._process.terminate()
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        self._stop()
