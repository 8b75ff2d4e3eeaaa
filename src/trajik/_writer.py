"""Files written by forked processes while this one computes: :class:`Writer`.

``trajik demo`` solves one demo while the files of the one before are drawn and written: the
figures are most of a warm demo. :class:`Writer` forks a *writer* process first, which imports
matplotlib and draws a figure once (its ``prepare``) while this process solves; the writer
then forks one process per task. Every task so starts with matplotlib loaded, and the tasks run
side by side on the machine's cores (a task forked from this process would import matplotlib
again, 0.3-0.4 s each, on the demo's last stretch).

A task is a picklable callable (a module-level function, with :func:`functools.partial` for
its arguments). A thread of this process sends it through a socket: a task holding a
trajectory is megabytes, more than the socket holds, and sent from here it would stop this
process until the writer has read it (while the writer is still loading matplotlib). Its error
comes back pickled and is raised by the wait :meth:`Writer.submit` returns; a task not finished
after the writer's ``timeout`` is killed and named. Ctrl-C reaches the tasks (each drops its
temporary files and reports it); the writer itself only relays, and it exits once this process
has closed it (or died) and its tasks have finished.

Only where ``fork`` is the platform's cheap and safe way (Linux), and where a process can be
forked; elsewhere each task runs here, at once. The writer is forked before this process starts
any thread (a lock another thread held at the fork would never be released in the child), and
it writes to fresh standard streams.
"""

from __future__ import annotations

import contextlib
import gc
import os
import pickle
import queue
import select
import signal
import socket
import struct
import sys
import threading
import time
from collections.abc import Callable, Iterator
from types import TracebackType
from typing import Any

from trajik._exits import EXIT_INTERRUPTED
from trajik.exceptions import TrajikError

__all__ = ["FORKS", "TASK_TIMEOUT", "Writer"]

#: Whether tasks run in forked processes here (elsewhere they run in the caller, at once).
FORKS = sys.platform == "linux" and hasattr(os, "fork")

TASK_TIMEOUT = 600.0  # s a task may take before it counts as hung

_TIMED_OUT = -1  # the code the writer reports for a task it killed
_LENGTH = struct.Struct("!Q")


class Writer:
    """A forked writer process that runs tasks, each in its own fork (see the module).

    Use it as a context manager (or call :meth:`close`): leaving waits for every task not yet
    waited for, then for the writer.

    Parameters
    ----------
    prepare : callable, optional
        What the writer runs once, before any task (errors ignored: only a head start). If it
        returns an iterator (a generator function), the writer then takes a step of it
        whenever no task is waiting to start: work ahead that never holds a task up (each
        task forked takes what is done by then).
    timeout : float
        Seconds a task may run before it is killed and its wait raises.

    Examples
    --------
    >>> import functools, pathlib, tempfile
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with Writer() as writer:
    ...     wait = writer.submit(functools.partial(out.write_text, "done"))
    ...     wait()
    >>> out.read_text()
    'done'
    """

    def __init__(self, prepare: Callable[[], object] | None = None,
                 timeout: float = TASK_TIMEOUT) -> None:
        self.timeout = float(timeout)
        self._sock: socket.socket | None = None
        self._pid = 0
        self._next = 0
        self._arrived: dict[int, tuple[int, bytes]] = {}
        self._waits: list[Callable[[], None]] = []
        self._outbox: queue.Queue[bytes | None] = queue.Queue()
        self._sender: threading.Thread | None = None
        self._here = not FORKS  # tasks run in this process, at once
        if self._here:
            return
        sys.stdout.flush()
        sys.stderr.flush()
        ours, theirs = socket.socketpair()
        try:
            pid = os.fork()
        except OSError:  # (no process to spare, or none allowed: the tasks run here)
            ours.close()
            theirs.close()
            self._here = True
            return
        if pid == 0:  # the writer
            ours.close()
            code = 0
            try:
                _serve(theirs, prepare, self.timeout)
            except BaseException:  # (nothing to report to: the tasks report themselves)
                code = 1
            os._exit(code)
        theirs.close()
        self._sock, self._pid = ours, pid
        self._sender = threading.Thread(target=self._send_all, name="trajik-writer-send",
                                        daemon=True)
        self._sender.start()

    def _send_all(self) -> None:
        # the outbox's messages, in order, until None (a writer that died is seen by the waits)
        while (data := self._outbox.get()) is not None:
            with contextlib.suppress(OSError):
                if self._sock is not None:
                    self._sock.sendall(data)

    def submit(self, task: Callable[[], object]) -> Callable[[], None]:
        """Start ``task`` (picklable); return the call that waits for it and raises its error.

        The wait returns at once after the first call.
        """
        if self._here:
            task()
            return lambda: None
        if self._sock is None:
            raise TrajikError("the background writer is closed: no task can be added")
        job = self._next
        self._next += 1
        self._outbox.put(_message((job, pickle.dumps(task))))
        done = False

        def wait() -> None:
            nonlocal done
            if done:
                return
            done = True
            code, payload = self._result(job)
            _raise_for(code, payload, self.timeout)

        self._waits.append(wait)
        return wait

    def _result(self, job: int) -> tuple[int, bytes]:
        while job not in self._arrived:
            message = _receive(self._sock) if self._sock is not None else None
            if message is None:
                raise TrajikError("the background writer stopped before its task finished; "
                                  "its files may be missing (run again)")
            j, code, payload = message
            self._arrived[j] = (code, payload)
        return self._arrived.pop(job)

    def close(self) -> None:
        """Wait for the tasks not waited for yet (their errors are dropped), then the writer.

        A writer that was never given a task is stopped at once, even in its ``prepare``
        (which writes nothing): a command that fails on its input does not wait for it.
        """
        for wait in self._waits:
            with contextlib.suppress(Exception):
                wait()
        if self._sock is not None:
            self._outbox.put(None)
            if self._sender is not None:
                self._sender.join()
            self._sock.close()
            self._sock = None
            if self._next == 0:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(self._pid, signal.SIGKILL)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(self._pid, 0)

    def __enter__(self) -> Writer:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def _raise_for(code: int, payload: bytes, timeout: float) -> None:
    # a task's outcome, as the writer relayed it
    if code == 0:
        return
    if code == EXIT_INTERRUPTED:
        raise KeyboardInterrupt
    if code == _TIMED_OUT:
        raise TrajikError(f"a background write did not finish in {timeout:.0f} s; it was stopped")
    try:
        exc = pickle.loads(payload) if payload else None
    except Exception:
        exc = None
    raise exc if isinstance(exc, BaseException) else TrajikError(
        f"a background write ended with code {code}")


# -- the writer's side -----------------------------------------------------------------------
def _serve(sock: socket.socket, prepare: Callable[[], object] | None, timeout: float) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # (Ctrl-C stops the tasks, which report it)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    sys.stdout = os.fdopen(os.dup(1), "w")
    sys.stderr = os.fdopen(os.dup(2), "w")
    ahead: Iterator[object] | None = None
    if prepare is not None:
        with contextlib.suppress(Exception):
            made = prepare()
            ahead = made if isinstance(made, Iterator) else None
    # what the writer holds now lives as long as it does: out of the collector's sight, so that
    # a task's collections walk only what the task made (and leave the shared pages unwritten)
    gc.freeze()
    tasks: dict[int, _Task] = {}  # by the read end of each task's pipe
    listening = True
    while listening or tasks:
        now = time.monotonic()
        wait = max(0.0, min(t.deadline for t in tasks.values()) - now) if tasks else None
        fds = list(tasks) + ([sock.fileno()] if listening else [])
        ready, _, _ = select.select(fds, [], [], 0.0 if ahead is not None else wait)
        if not ready and ahead is not None:  # (nothing to do but the next step ahead)
            try:
                next(ahead)
            except Exception:  # (StopIteration, or a failed head start: the tasks see to it)
                ahead = None
            gc.freeze()
            continue
        for fd in ready:
            if fd == sock.fileno():
                message = _receive(sock)
                if message is None:
                    listening = False
                    ahead = None
                else:
                    job, payload = message
                    task = _start(job, payload, sock, tasks, timeout)
                    tasks[task.fd] = task
            else:
                chunk = os.read(fd, 65536)
                if chunk:
                    tasks[fd].chunks.append(chunk)
                else:
                    _finish(tasks.pop(fd), sock, killed=False)
        now = time.monotonic()
        for fd in [fd for fd, t in tasks.items() if t.deadline <= now]:
            _finish(tasks.pop(fd), sock, killed=True)


class _Task:
    def __init__(self, job: int, pid: int, fd: int, deadline: float) -> None:
        self.job, self.pid, self.fd, self.deadline = job, pid, fd, deadline
        self.chunks: list[bytes] = []


def _start(job: int, payload: bytes, sock: socket.socket, others: dict[int, _Task],
           timeout: float) -> _Task:
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the task
        os.close(read_end)
        sock.close()
        for fd in others:
            os.close(fd)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, _interrupt)
        code, report = _run(payload)
        with os.fdopen(write_end, "wb") as pipe:
            pipe.write(report)
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)
    os.close(write_end)
    return _Task(job, pid, read_end, time.monotonic() + timeout)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt  # (a kill stops a task like Ctrl-C: its temporary files dropped)


def _run(payload: bytes) -> tuple[int, bytes]:
    # the task's exit code and its pickled error (empty on success)
    try:
        pickle.loads(payload)()
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED, b""
    except BaseException as exc:  # (all of it goes back, and the caller decides)
        try:
            report = pickle.dumps(exc)
            pickle.loads(report)  # (an exception whose arguments do not rebuild it)
        except Exception:
            kind = TrajikError if isinstance(exc, TrajikError) else RuntimeError
            report = pickle.dumps(kind(str(exc)))
        return 1, report
    return 0, b""


def _finish(task: _Task, sock: socket.socket, killed: bool) -> None:
    if killed:
        with contextlib.suppress(ProcessLookupError):
            os.kill(task.pid, signal.SIGKILL)
    _, status = os.waitpid(task.pid, 0)
    os.close(task.fd)
    code = _TIMED_OUT if killed else os.waitstatus_to_exitcode(status)
    with contextlib.suppress(OSError):  # (the caller may be gone: its files are still written)
        _send(sock, (task.job, code, b"".join(task.chunks)))


# -- messages: a length, then a pickle ---------------------------------------------------------
def _message(fields: tuple[Any, ...]) -> bytes:
    data = pickle.dumps(fields)
    return _LENGTH.pack(len(data)) + data


def _send(sock: socket.socket, fields: tuple[Any, ...]) -> None:
    sock.sendall(_message(fields))


def _receive(sock: socket.socket) -> Any:
    # the next message, or None once the other side has closed
    head = _read_exactly(sock, _LENGTH.size)
    if head is None:
        return None
    data = _read_exactly(sock, _LENGTH.unpack(head)[0])
    return None if data is None else pickle.loads(data)


def _read_exactly(sock: socket.socket, n: int) -> bytes | None:
    parts: list[bytes] = []
    while n:
        try:
            part = sock.recv(min(n, 1 << 20))
        except OSError:  # (reset: the other side died)
            return None
        if not part:
            return None
        parts.append(part)
        n -= len(part)
    return b"".join(parts)
