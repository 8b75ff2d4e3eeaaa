"""Compile the kernels ahead (``trajik warmup``), and say so while they compile.

The loop is compiled once per *kind* of run (see :mod:`trajik._kernels.loop`): the square
3-joint arm, a square 6-joint task, Euler-angle rows, the singular passage, a redundant arm,
redundancy resolution. Each kind costs tens of seconds the first time and loads from Numba's
cache (:func:`trajik._kernels.cache.cache_dir`) in well under a second afterwards.
:data:`CASES` holds one small run per kind; :func:`warm` runs them, on several processes at once
when asked (the kinds compile independently, so two cores halve the wait), and leaves a marker
per case so that a later :func:`is_warm` knows without compiling anything.

:class:`CompileProgress` is the line on stderr that says what is compiling and for how long.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor
from concurrent.futures import wait as first_finished
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from trajik import _terminal

__all__ = ["CASES", "DEMO_CASES", "CompileProgress", "Warming", "WarmupCase", "cache_dir",
           "case_named", "default_jobs", "demo_cases", "is_warm", "warm"]


@dataclass(frozen=True)
class WarmupCase:
    """One kind of run: its name, what it compiles, and a small run that compiles it."""

    name: str
    what: str
    run: Callable[[], object]


def _puma_loop() -> object:
    # the loop alone, on a reference laid out by hand: no reference kernel is compiled here, so
    # that "puma-support" compiles those on another core meanwhile
    from trajik import presets
    from trajik.demos.puma import PUMA_LINE_START
    from trajik.integration import Sampled, integrate
    from trajik.kinematics import Task, TaskReference
    from trajik.schemes import Scheme

    arm, task, n = presets.puma560_arm(), Task.position_only(), 3
    ref = TaskReference(np.tile(PUMA_LINE_START, (n, 1)), np.zeros((n, 3)), np.zeros((n, 3)))
    sampled = Sampled(0.002 * np.arange(n, dtype=np.float64), 0.002, task, ref, "euler")
    return integrate(arm, Scheme("resolved-acceleration", Kp=100.0, Kd=20.0), sampled,
                     np.zeros(3), np.zeros(3))


def _puma_support() -> object:
    # what the demos compile besides the loop: the PUMA reference sampled, forward kinematics
    # of one state and of a batch, the joint frames (the postures figure)
    from trajik.demos.puma import puma_line
    from trajik.integration import sample_reference

    run = puma_line()
    run.chain.fk(np.zeros((2, run.chain.dof)))
    run.chain.frames(np.zeros(run.chain.dof))
    return sample_reference(run.reference, run.task, run.dt, None, None, "euler")


def _pose() -> object:
    from trajik import presets
    from trajik.kinematics import Task
    from trajik.references import ConstantOrientation, ConstantVector, PoseFromParts
    from trajik.tracking import track

    robot = presets.puma560()
    q0 = np.array([0.0, 0.5, -0.5, 0.0, 0.6, 0.0])
    T = robot.fk(q0)
    pose = PoseFromParts(ConstantVector(T[:3, 3], t_end=0.01), ConstantOrientation(T[:3, :3]))
    return track(robot, pose, q0=q0, dt=0.002, task=Task.pose())


def _irb6_dls() -> object:
    # the damped inverse on the chart (the demo's "dls" method, and the singularity analysis's
    # prediction run), which also serves the exact inverse of that 6 x 6 Jacobian (the demo's
    # "resolved-rate" and the normal-form inversion's resolved-rate pieces: see
    # trajik._kernels.laws.SHARED_INVERSE_SIZES); and the task map over a batch of states (the
    # analysis's Jacobians)
    from trajik import presets
    from trajik.demos.irb6 import solve_example27

    traj = solve_example27("dls", t_start=2.95, t_end=3.05)  # 0.1 s around the crossing
    presets.irb6_chart().jacobian(presets.irb6_on_track(), traj.q)
    return traj


def _irb6_passage() -> object:
    # the passage loop alone (the demo's "generic" method), on a reference laid out by hand: the
    # analysis that plans a band in a real run compiles in "irb6-dls", on another core meanwhile
    from trajik import presets
    from trajik._kernels.passage import PASSAGE
    from trajik.integration import Band, Sampled, integrate
    from trajik.kinematics import TaskReference
    from trajik.schemes import Scheme

    chain, task, n, dt = presets.irb6_on_track(), presets.irb6_chart(), 3, 1e-3
    q0 = np.array([0.0, 0.4, 0.3, -0.2, 0.5, 0.1])
    # (the values do not matter: a run of any values compiles the same kernels)
    ref = TaskReference(np.zeros((1, task.nx)), np.zeros((1, task.m)), np.zeros((1, task.m)))
    sampled = Sampled(dt * np.arange(n, dtype=np.float64), dt, task, ref, "rk4")
    band = Band(2.0, np.full(task.m, 50.0), np.array([[dt, dt]]), PASSAGE)
    return integrate(chain, Scheme("inverse", K=50.0), sampled, q0, np.zeros(chain.dof),
                     band=band)


def _panda(objectives: bool) -> Callable[[], object]:
    def run() -> object:
        from trajik import presets
        from trajik.objectives import JointLimitAvoidance
        from trajik.references import ConstantVector
        from trajik.schemes import Scheme
        from trajik.tracking import track

        robot = presets.panda()
        q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
        scheme = (Scheme("inverse", K=50.0, inverse="pinv",
                         objectives=[JointLimitAvoidance(1.0)], enforce_limits=True)
                  if objectives else Scheme("inverse", K=50.0, inverse="pinv"))
        return track(robot, ConstantVector(robot.fk(q0)[:3, 3], t_start=0.0, t_end=0.01),
                     scheme, q0=q0, dt=0.002)
    return run


def _tracker() -> object:
    from trajik import presets
    from trajik.demos.puma import PUMA_LINE_START
    from trajik.online import Tracker

    tracker = Tracker(presets.puma560_arm(), q0=np.zeros(3), dt=0.002)
    return tracker.step(PUMA_LINE_START, np.zeros(3))


CASES: tuple[WarmupCase, ...] = (
    WarmupCase("irb6-passage", "6 joints, Euler-angle chart, singular passage",
               _irb6_passage),
    WarmupCase("puma", "3-joint arm, position task (the PUMA demo's loop)", _puma_loop),
    WarmupCase("irb6-dls", "6 joints, Euler-angle chart, damped and exact inverses; the task "
               "map", _irb6_dls),
    WarmupCase("pose", "6 joints, full pose task", _pose),
    WarmupCase("redundant", "7-joint arm, pseudo-inverse", _panda(False)),
    WarmupCase("redundancy", "7-joint arm, null-space objectives and hard limits", _panda(True)),
    WarmupCase("tracker", "the online tracker's step (3-joint arm, position task)", _tracker),
    WarmupCase("puma-support", "the PUMA demo's reference; forward kinematics, joint frames",
               _puma_support),
)
"""The kinds of run :func:`warm` compiles, largest first."""

DEMO_CASES = ("irb6-passage", "puma-support", "puma", "irb6-dls")
"""The cases ``trajik demo`` needs, in the order two processes take them.

The kinds share many kernels (the chain's, the task's, the IRb-6 law's), and two processes
that start them at once both compile them. So the passage starts on one core and the PUMA
demo's support (mostly kernels of its own) on the other; the PUMA loop then finds the chain's
kernels in the cache, and the damped inverse, last, the IRb-6 law the passage compiled.
Measured (``trajik demo``, empty cache): the kernels ready at 29 s against 31 s with the PUMA
loop beside the passage, 57.6 against 59.3 s of work.
"""

_DEMO_NEEDS = {
    "puma": ("puma-support", "puma"),
    # (the PUMA demo's support holds the joint frames the IRb-6's postures figure draws)
    "irb6": ("irb6-passage", "puma-support", "irb6-dls"),
}


def demo_cases(demo: str, method: str = "normal-form", written_out: bool = False) -> list[str]:
    """The cases of :data:`DEMO_CASES` the demo ``demo`` needs, in that order.

    With ``written_out``, only those of the run it writes out (the IRb-6 demo's ``method``):
    ``trajik demo`` solves that run, and starts drawing its files, as soon as these are
    compiled, while the comparison's other kinds still compile. The normal-form solution is no
    loop, but the kernels of its task and its figures are the damped inverse's and the PUMA
    support's; the singular passage (``generic``) plans with the damped inverse's kind too.

    >>> demo_cases("irb6"), demo_cases("irb6", "normal-form", written_out=True)
    (['irb6-passage', 'puma-support', 'irb6-dls'], ['puma-support', 'irb6-dls'])
    """
    needs = _DEMO_NEEDS[demo]
    if written_out and demo == "irb6":
        from trajik.demos.irb6 import IRB6_METHODS

        if not IRB6_METHODS[method][1]:  # (a run with the passage needs all three)
            needs = ("puma-support", "irb6-dls")
    return [c for c in DEMO_CASES if c in needs]


def cache_dir() -> Path:
    """Where Numba caches the kernels (``NUMBA_CACHE_DIR``, or beside the sources)."""
    from trajik._kernels.cache import cache_dir as kernels_cache_dir

    return kernels_cache_dir()


def _marker(name: str) -> Path:
    from trajik._kernels.cache import sources_digest

    return cache_dir() / f"trajik-warm-{name}-{sources_digest()[:16]}"


def is_warm(names: Iterable[str]) -> bool:
    """Whether :func:`warm` compiled these cases for the present kernel sources."""
    return all(_marker(n).exists() for n in names)


def case_named(name: str) -> WarmupCase:
    """The case of :data:`CASES` called ``name`` (a named error for any other)."""
    for case in CASES:
        if case.name == name:
            return case
    from trajik.exceptions import InvalidInput

    raise InvalidInput("warmup case", "is not a kind of run trajik compiles", got=name,
                       expected="one of " + ", ".join(c.name for c in CASES))


def _run_case(name: str) -> float:
    # in a worker process, or in this one: run the case, leave its marker
    tic = time.perf_counter()
    case_named(name).run()
    marker = _marker(name)
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.touch()
    except OSError:  # a read-only cache still works: it is only not known to be warm
        pass
    return time.perf_counter() - tic


def warm(names: Sequence[str] | None = None, *, jobs: int = 1,
         progress: IO[str] | None = None) -> dict[str, float]:
    """Compile (or load) the kernels of the cases ``names`` (all of :data:`CASES` by default).

    Parameters
    ----------
    names : sequence of str, optional
        Case names of :data:`CASES`.
    jobs : int
        Processes compiling at once (1: in this process). The kernels of a case compiled in
        another process are cached, so this process loads them afterwards.
    progress : text stream, optional
        Where to report each case as it finishes (e.g. ``sys.stderr``).

    Returns
    -------
    dict
        Seconds per case (compiling, or loading when already cached).
    """
    with Warming(names, jobs=jobs, progress=progress) as warming:
        return warming.wait()


class Warming:
    """The cases ``names`` compiling on ``jobs`` processes: :meth:`wait` for some or all.

    What :func:`warm` does, for a caller that runs as soon as *its* cases are compiled while
    the others still compile (``trajik demo`` solves the PUMA demo while the IRb-6 kinds
    compile). With ``jobs`` 1 (or one case) each case runs here, when waited for. Leaving the
    context waits for the cases still compiling, or cancels those not started after an error.
    """

    def __init__(self, names: Sequence[str] | None = None, *, jobs: int = 1,
                 progress: IO[str] | None = None) -> None:
        self.names = ([c.name for c in CASES] if names is None
                      else [case_named(n).name for n in names])
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            from trajik.exceptions import InvalidInput

            raise InvalidInput("jobs", "must be a whole number of processes", got=jobs,
                               expected="an integer >= 1")
        self.progress = progress
        self.done: dict[str, float] = {}
        self._tic = time.perf_counter()
        self._pool: ProcessPoolExecutor | None = None
        self._futures: dict[str, Any] = {}
        if jobs > 1 and len(self.names) > 1:
            self._pool = ProcessPoolExecutor(min(jobs, len(self.names)),
                                             mp_context=get_context("spawn"))
            self._futures = {name: self._pool.submit(_run_case, name) for name in self.names}

    def wait(self, names: Iterable[str] | None = None) -> dict[str, float]:
        """Block until the cases ``names`` (all by default) are compiled; seconds per case.

        Cases of other names that finish meanwhile are reported too, as they finish.
        """
        wanted = self.names if names is None else [case_named(n).name for n in names]
        missing = [n for n in wanted if n not in self.names]
        if missing:
            from trajik.exceptions import InvalidInput

            raise InvalidInput("warmup case", "was not started here", got=missing[0],
                               expected="one of " + ", ".join(self.names))
        while any(n not in self.done for n in wanted):
            if self._pool is None:
                name = next(n for n in wanted if n not in self.done)
                self._report(name, _run_case(name))
                continue
            pending = {f: n for n, f in self._futures.items() if n not in self.done}
            finished = first_finished(pending, return_when=FIRST_COMPLETED).done
            for future, name in pending.items():  # (in the cases' order)
                if future in finished:
                    self._report(name, future.result())
        return {n: self.done[n] for n in wanted}

    def _report(self, name: str, seconds: float) -> None:
        self.done[name] = seconds
        if self.progress is not None:
            # (the times first: a wrapped line breaks in the description, not in them)
            print(_terminal.fill(f"trajik warmup [{len(self.done)}/{len(self.names)}] {name} "
                                 f"({seconds:.1f} s; {time.perf_counter() - self._tic:.0f} s in "
                                 f"all): {case_named(name).what}"),
                  file=self.progress, flush=True)

    def __enter__(self) -> Warming:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=kind is not None)
            self._pool = None


class CompileProgress:
    """A line on ``stream`` while Numba compiles: what, for how long (a context manager).

    Silent unless ``stream`` is a terminal (a pipe or a file gets nothing) and ``enabled``.
    Compiles that load from the cache say nothing.
    """

    def __init__(self, stream: IO[str] | None = None, enabled: bool = True,
                 interval: float = 0.5, after: float = 1.0) -> None:
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = enabled and callable(isatty) and bool(isatty())
        self.interval = interval
        self.after = after  # s of compiling before the line shows (a short compile says nothing)
        self._depth = 0
        self._start = 0.0
        self._first = 0.0
        self._kernels = 0
        self._what = ""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._listener: Any = None
        self._shown = False

    def __enter__(self) -> CompileProgress:
        if not self.enabled:
            return self
        from numba.core import event

        progress = self

        class _Listener(event.Listener):
            def on_start(self, ev: Any) -> None:
                progress._on_start(ev.data["dispatcher"].py_func.__name__)

            def on_end(self, ev: Any) -> None:
                progress._on_end()

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 tb: TracebackType | None) -> None:
        if not self.enabled:
            return
        from numba.core import event

        event.unregister("numba:compile", self._listener)
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self._shown:
            self._write(_terminal.fill(
                f"trajik: compiled {self._kernels} kernels in "
                f"{time.perf_counter() - self._first:.0f} s (cached in {cache_dir()}; later runs "
                "load them)") + "\n")

    def _on_start(self, name: str) -> None:
        if self._depth == 0:
            self._start = time.perf_counter()
            self._first = self._first or self._start
            self._what = _FRIENDLY.get(name, name)
        self._depth += 1
        self._kernels += 1
        if self._thread is None:
            # (started by the first compile, not before: a process that never compiles, such as
            # a warm demo, has no thread of its own when it forks trajik._writer's writer)
            self._thread = threading.Thread(target=self._draw, daemon=True)
            self._thread.start()

    def _on_end(self) -> None:
        self._depth -= 1

    def _draw(self) -> None:
        while not self._stop.wait(self.interval):
            if self._depth > 0 and time.perf_counter() - self._start > self.after:
                self._shown = True
                self._write(f"trajik: compiling {self._what} (first run; cached afterwards): "
                            f"{time.perf_counter() - self._first:.0f} s, {self._kernels} "
                            "kernels\x1b[K", end="\r")

    def _write(self, text: str, end: str = "") -> None:
        try:
            self.stream.write("\r\x1b[K" + text + end if end else "\r\x1b[K" + text)
            self.stream.flush()
        except (OSError, ValueError):  # a closed terminal: nothing more to say
            self.enabled = False


_FRIENDLY = {
    "_run": "the CLIK loop",
    "sample_task": "the reference sampler",
    "fk_one": "the forward kinematics",
    "_task_batch": "the task map",
}


def default_jobs() -> int:
    """Processes for a cold warm-up: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # (not on every platform)
        return max(1, os.cpu_count() or 1)
