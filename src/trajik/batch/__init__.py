"""Many trajectories at once: every core of one machine, or a Dask cluster.

:func:`track_many` solves a list of jobs — scenarios, scenario files, or ``(chain, reference,
scheme, settings)`` bundles — on any :mod:`concurrent.futures` executor and returns one
:class:`JobResult` per job, in order; a failed job says which and why, and the others finish.
``trajik run`` builds on the same machinery for scenario files and recorded trajectories
(:mod:`trajik.batch.runs`), and on a Dask cluster (:mod:`trajik.batch.cluster`). How the work is
spread and what limits it: ``docs/batch.md``.

Examples
--------
>>> import numpy as np
>>> import trajik
>>> from trajik.references import Line, PathReference, Sinusoidal
>>> arm = trajik.presets.puma560_arm()
>>> p0 = arm.fk(np.zeros(3))[:3, 3]
>>> jobs = [(arm, PathReference(Line(p0, p0 + [0.0, d, 0.0]), Sinusoidal(), 0.2), None,
...          {"q0": np.zeros(3), "dt": 0.002}) for d in (0.05, 0.1)]
>>> jobs.append((arm, PathReference(Line(p0, p0 + [0.0, 0.1, 0.0]), Sinusoidal(), 0.2),
...              None, {"q0": np.zeros(3), "dt": 0.003}))
>>> results = trajik.track_many(jobs, executor=None, progress=False)
>>> [r.ok for r in results]
[True, True, False]
>>> results[2].error
'dt: does not divide the horizon 0.2 s (got 0.003; expected a step such as 0.00298507 s)'
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trajik.batch.pool import Attempt, Interrupted, gather, init_worker, local_pool, owned
from trajik.batch.progress import Progress
from trajik.exceptions import InvalidInput
from trajik.results.trajectory import JointTrajectory

__all__ = ["Interrupted", "JobResult", "Progress", "init_worker", "local_pool", "track_many"]

_DEFAULT: Any = object()


@dataclass(frozen=True)
class JobResult:
    """The outcome of one job of :func:`track_many`.

    Attributes
    ----------
    index : int
        Its position in the list of jobs.
    name : str
        The scenario's name, the file's stem, or ``"job <index>"`` for a bundle.
    trajectory : JointTrajectory or None
        None when the job failed.
    error : str
        Why it failed (one line, naming the field at fault); empty when it did not.
    seconds : float
        Time spent in the worker, s (nan when the job never reached one).
    """

    index: int
    name: str
    trajectory: JointTrajectory | None
    error: str
    seconds: float

    @property
    def ok(self) -> bool:
        """True when the job produced a trajectory (whose own ``status`` may still be events)."""
        return self.trajectory is not None and not self.error

    @property
    def status(self) -> str:
        """The trajectory's status, or ``"failed"``."""
        return self.trajectory.status if self.trajectory is not None else "failed"


def _solve(job: Any) -> JointTrajectory:
    """Worker side: one job of :func:`track_many`."""
    from trajik.scenarios.core import Scenario, load_scenario, solve
    from trajik.tracking import track

    if isinstance(job, (str, Path)):
        return solve(load_scenario(job))
    if isinstance(job, Scenario):
        return solve(job)
    chain, reference, scheme, settings = job
    return track(chain, reference, scheme, **settings)


def _name(i: int, job: Any) -> str:
    from trajik.scenarios.core import Scenario

    if isinstance(job, Scenario):
        return job.name
    if isinstance(job, (str, Path)):
        return Path(job).stem
    return f"job {i}"


def _check(i: int, job: Any) -> None:
    from trajik.scenarios.core import Scenario

    if isinstance(job, (str, Path, Scenario)):
        return
    if isinstance(job, tuple) and len(job) == 4 and isinstance(job[3], Mapping):
        return
    raise InvalidInput(f"jobs[{i}]", "is not a job", got=type(job).__name__,
                       expected="a Scenario, a scenario file, or a (chain, reference, scheme, "
                       "settings) tuple whose settings are track()'s keywords (q0, dt, ...)")


def track_many(jobs: Sequence[Any], *, executor: Executor | None = _DEFAULT,
               progress: bool = True) -> list[JobResult]:
    """Solve many jobs in parallel; one :class:`JobResult` per job, in the order given.

    Parameters
    ----------
    jobs : sequence
        Each a :class:`~trajik.scenarios.Scenario`, the path of a scenario file (loaded in the
        worker: the way to send scenarios whose references do not pickle, such as formulas), or
        a tuple ``(chain, reference, scheme, settings)`` solved as
        ``trajik.track(chain, reference, scheme, **settings)`` (``settings`` holds ``q0``,
        ``dt`` and any other keyword of :func:`trajik.track`; ``scheme`` may be None).
    executor : concurrent.futures.Executor or None, optional
        Where the jobs run: any executor (a ``ProcessPoolExecutor``, a Dask
        ``client.get_executor()``, ...), or None for this process, one after the other. By
        default a process pool with one worker per CPU (at most one per job), each worker
        initialised once (:func:`init_worker`: one thread per library, kernels loaded from
        Numba's cache) and shut down at the end. An executor you pass stays open; initialise
        its workers with :func:`init_worker` yourself.
    progress : bool
        Show done / total, failures and the time left on stderr.

    Returns
    -------
    list of JobResult
        A failed job has ``trajectory=None`` and its one-line ``error`` (bad input is named by
        its field; a job that cannot be sent to a worker process says so).

    Raises
    ------
    InvalidInput
        For something that is not a job (before anything runs).
    Interrupted
        On Ctrl-C: jobs not started are cancelled, running ones finish; ``.attempts`` holds
        what finished.
    """
    items = list(jobs)
    for i, job in enumerate(items):
        _check(i, job)
    names = [_name(i, job) for i, job in enumerate(items)]
    pool = executor
    if executor is _DEFAULT:
        pool = local_pool(min(len(items), local_workers())) if len(items) > 1 else None
    bar = Progress(len(items), f"{names[0]}" if len(items) == 1 else "in parallel",
                   enabled=progress)
    try:
        with owned(pool if executor is _DEFAULT else None):
            attempts = gather(pool, _solve, items, names, bar, status=_word)
    finally:
        bar.close()
    return [_job_result(i, n, a) for i, (n, a) in enumerate(zip(names, attempts, strict=True))]


def local_workers() -> int:
    """The default number of worker processes: the CPUs of this machine."""
    return max(1, os.cpu_count() or 1)


def _word(a: Attempt[JointTrajectory]) -> str:
    return a.value.status if a.value is not None else "failed"


def _job_result(i: int, name: str, a: Attempt[JointTrajectory]) -> JobResult:
    return JobResult(i, name, a.value, a.error, a.seconds)
