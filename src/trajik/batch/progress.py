"""Progress of a batch on stderr: done / total, failures, elapsed time and ETA."""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Batch progress on a stream (stderr by default).

    Several jobs: a header line, then one line per finished job, ``[done/total] name: status``
    with the failures so far, the elapsed time and the estimated time left; on a terminal the
    line is rewritten in place and the last one kept. A single job says nothing unless it takes
    over a second (then it says that the first run compiles the kernels).

    Parameters
    ----------
    total : int
        Number of jobs.
    label : str
        What runs (a scenario name, or ``"2 workers"``).
    enabled : bool
        False: print nothing.
    stream : file, optional
        Where to write (``sys.stderr`` at the time of the call by default).

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> bar = Progress(2, "2 workers", stream=out)
    >>> bar.step("a", "ok"); bar.step("b", "bad input", failed=True); bar.close()
    >>> print(out.getvalue().splitlines()[-1].split(" (")[0])
    trajik: [2/2] b: bad input, 1 failed
    """

    def __init__(self, total: int, label: str, enabled: bool = True,
                 stream: TextIO | None = None) -> None:
        self.total = total
        self.done = 0
        self.failed = 0
        self.start = time.perf_counter()
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.shown = enabled and total > 1
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._open_line = False
        self._timer: threading.Timer | None = None
        if self.shown:
            self.line(f"running {total} jobs ({label})")
        elif enabled and total == 1:
            self._timer = threading.Timer(1.0, self._slow, args=(label,))
            self._timer.daemon = True
            self._timer.start()

    def _slow(self, label: str) -> None:
        self.shown = True
        self.line(f"running {label} ... (the first run compiles the kernels: up to a minute or "
                  "two)")

    def line(self, text: str, transient: bool = False) -> None:
        """Write ``trajik: text``; a transient line is overwritten by the next one on a tty."""
        if self._open_line:
            self.stream.write("\r\x1b[K")
        end = "" if transient and self._tty else "\n"
        self.stream.write(f"trajik: {text}{end}")
        self.stream.flush()
        self._open_line = end == ""

    def step(self, name: str, status: str, failed: bool = False) -> None:
        """Count one finished job (``failed``: it produced no trajectory)."""
        self.done += 1
        self.failed += failed
        if not self.shown:
            return
        elapsed = time.perf_counter() - self.start
        left = self.total - self.done
        eta = f", ETA {elapsed / self.done * left:.0f} s" if left else ""
        failures = f", {self.failed} failed" if self.failed else ""
        self.line(f"[{self.done}/{self.total}] {name}: {status}{failures} ({elapsed:.1f} s"
                  f"{eta})", transient=bool(left) and not failed)

    def close(self) -> None:
        """Stop the single-job timer and end an open line."""
        if self._timer is not None:
            self._timer.cancel()
        if self._open_line:
            self.stream.write("\n")
            self.stream.flush()
            self._open_line = False
