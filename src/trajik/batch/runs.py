"""Scenario files and recorded trajectories as batch jobs: load, solve, write, summarise.

A job is a :class:`RunJob` (small, picklable: the scenario's TOML text travels with it) and a
worker turns it into a :class:`RunRecord`. A run directory appears complete or not at all: it is
written beside its place as ``.<name>.partial`` and renamed when every file is there, so an
interrupted batch leaves no directory that looks finished, and ``--resume`` can skip the ones
that exist.
"""

from __future__ import annotations

import copy
import csv
import io
import math
import os
import shutil
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any
from urllib.parse import quote

from trajik._exits import EXIT_BAD_INPUT, EXIT_EVENTS, EXIT_OK
from trajik.exceptions import InvalidInput, TrajikError

__all__ = ["BATCH_FILES", "RECORDING_SUFFIXES", "RunJob", "RunRecord", "check_batch_directory",
           "execute", "failed", "finished", "load", "prime", "recordings", "run_job", "skipped",
           "with_recording", "write_batch_summary"]

#: Files of the batch itself, beside the run directories.
BATCH_FILES = ("batch.csv", "batch.html")
#: What ``--inputs DIR`` takes from a directory: CSV, and Parquet (with pyarrow).
RECORDING_SUFFIXES = (".csv", ".parquet", ".pq")
_PARTIAL = ".partial"
_LIMIT_KINDS = ("limit", "velocity-limit")


@dataclass(frozen=True)
class RunJob:
    """One run of a batch: a scenario (as TOML text), optionally on a recording, into ``out``.

    Attributes
    ----------
    name : str
        The run's name (the scenario file's stem, or the recording's).
    source : str
        The scenario file (relative paths in it are resolved against its directory).
    text : str
        Its TOML text.
    out : str
        The run directory.
    overwrite : bool
        Replace the files of an earlier run.
    recording : str or None
        A CSV or Parquet file replacing the scenario's ``reference.path`` (``--inputs``).
    figures : tuple of str or None
        Replaces ``output.figures`` (``--figures``; empty: no figures).
    formats : tuple of str
        Written besides ``output.formats`` (``--format``, e.g. ``ros2``).
    """

    name: str
    source: str
    text: str
    out: str
    overwrite: bool = False
    recording: str | None = None
    figures: tuple[str, ...] | None = None
    formats: tuple[str, ...] = ()

    @property
    def where(self) -> str:
        """How messages name the job: the scenario file, or the recording and its scenario."""
        return self.source if self.recording is None else f"{self.recording} ({self.source})"


@dataclass(frozen=True)
class RunRecord:
    """The outcome of one run: a row of the batch summary (SI units).

    ``status`` is the trajectory's (``ok``, ``events``, ``diverged``), or ``failed`` (``error``
    says why), ``skipped`` (finished by an earlier run, ``--resume``) or ``cancelled``.
    """

    name: str
    out: str
    status: str
    code: int
    samples: int = 0
    max_error: float = math.nan
    final_error: float = math.nan
    limit_events: int = 0
    events: tuple[str, ...] = ()
    files: tuple[str, ...] = ()
    seconds: float = math.nan
    error: str = ""
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def solved(self) -> bool:
        """True when the run produced a trajectory (now or, skipped, earlier)."""
        return self.status not in ("failed", "cancelled")


def load(job: RunJob) -> Any:
    """The job's :class:`~trajik.scenarios.Scenario` (its recording in place, figures as asked).

    Raises
    ------
    ScenarioError, InvalidInput
        Bad input, named by its TOML key.
    """
    from trajik.scenarios import parse_scenario, parse_toml

    document = parse_toml(job.text)
    if job.recording is None:
        scenario = replace(parse_scenario(document, source=Path(job.source)), text=job.text)
    else:
        scenario = parse_scenario(with_recording(document, job.recording),
                                  source=Path(job.source), name=job.name)
    if job.figures is not None:
        scenario = replace(scenario, output=replace(scenario.output, figures=job.figures))
    extra = tuple(f for f in job.formats if f not in scenario.output.formats)
    if extra:
        scenario = replace(scenario, output=replace(scenario.output,
                                                    formats=scenario.output.formats + extra))
    return scenario


def with_recording(document: dict[str, Any], recording: str) -> dict[str, Any]:
    """The scenario document with its ``csv`` reference reading ``recording`` instead.

    Raises
    ------
    InvalidInput
        When the scenario's reference is not of type ``csv`` (its columns, time column, units
        and smoothing are what every recording is read with).
    """
    doc = copy.deepcopy(document)
    ref = doc.get("reference")
    kind = ref.get("type") if isinstance(ref, dict) else None
    if not isinstance(ref, dict) or kind != "csv":
        raise InvalidInput("--inputs", "replaces the path of a csv reference", got=kind,
                           expected='a scenario with [reference] type = "csv" (its columns, '
                           "time_column, degrees and smoothing read every recording)")
    ref["path"] = str(Path(recording).resolve())
    return doc


def run_job(job: RunJob) -> RunRecord:
    """Load, solve and write one run (a worker's whole job); bad input is a failed record."""
    try:
        scenario = load(job)
    except TrajikError as exc:
        return failed(job, exc)
    return execute(job, scenario)


def prime(job: RunJob) -> None:
    """Solve ``job`` without writing anything: a worker's warm-up for a batch of its kind.

    Bad input is ignored here (the job reports it when it runs).
    """
    from trajik.scenarios.core import solve

    try:
        solve(load(job))
    except TrajikError:
        pass


def failed(job: RunJob, exc: BaseException | str, seconds: float = math.nan,
           code: int = EXIT_BAD_INPUT) -> RunRecord:
    """The record of a run that produced nothing: ``where: the one-line reason``.

    ``code``: :data:`~trajik._exits.EXIT_BAD_INPUT`, or
    :data:`~trajik._exits.EXIT_NOT_FINISHED` when the reason was not the run's own.
    """
    return RunRecord(job.name, job.out, "failed", code, error=f"{job.where}: {exc}",
                     seconds=seconds)


def execute(job: RunJob, scenario: Any, reraise: bool = False) -> RunRecord:
    """Solve a loaded run and publish its directory; errors become a failed record.

    ``reraise``: let them propagate instead (``--debug``, for the traceback).
    """
    import time

    from trajik.scenarios import run_scenario
    from trajik.scenarios.outputs import check_directory, output_names

    tic = time.perf_counter()
    out = Path(job.out)
    try:
        check_directory(out, job.overwrite, names=output_names(scenario))
        staging = out.parent / f".{out.name}{_PARTIAL}"
        if staging.exists():  # left by an interrupted run
            shutil.rmtree(staging)
        try:
            outcome = run_scenario(scenario, staging, overwrite=True)
            _publish(staging, out)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    except TrajikError as exc:
        if reraise:
            raise
        return failed(job, exc, time.perf_counter() - tic)
    except OSError as exc:  # a full disk, a read-only directory: this run fails, not the batch
        if reraise:
            raise
        return failed(job, f"cannot write {job.out} ({exc})", time.perf_counter() - tic)
    traj = outcome.trajectory
    return RunRecord(
        job.name, job.out, traj.status, EXIT_OK if traj.status == "ok" else EXIT_EVENTS,
        samples=len(traj.t), max_error=float(traj.error_norm.max()),
        final_error=float(traj.error_norm[-1]),
        limit_events=sum(ev.kind in _LIMIT_KINDS for ev in traj.events),
        events=tuple(str(ev) for ev in traj.events),
        files=tuple(sorted(p.name for p in outcome.files)),
        seconds=time.perf_counter() - tic,
        timings={**traj.info.get("timings", {}), **outcome.timings})


def _publish(staging: Path, out: Path) -> None:
    """Move a finished run into place: one rename when ``out`` is new, else file by file.

    Into an earlier run's directory (``--force``) the files its manifest lists are removed
    first (no stale file stays beside the new ones; nothing trajik did not write is touched),
    and the new manifest moves last, so the directory is complete once it is there.
    """
    from trajik import _files

    if not out.exists() or (out.is_dir() and not any(out.iterdir())):
        out.parent.mkdir(parents=True, exist_ok=True)
        os.replace(staging, out)
        return
    items = sorted(staging.iterdir(), key=lambda p: p.name == _files.MANIFEST)
    _files.claim_directory(out, [p.name for p in items], overwrite=True, field="--out")
    for item in items:
        os.replace(item, out / item.name)
    staging.rmdir()


def finished(out: Path) -> bool:
    """True when ``out`` holds a finished run: its manifest, which a run writes last.

    A directory with other files and no manifest is not one: the user's own, another tool's,
    or an earlier run into it cut while its files were being moved in (``--force``).
    """
    from trajik._files import MANIFEST

    marker = out / MANIFEST
    return marker.is_file() and not marker.is_symlink()


def skipped(job: RunJob) -> RunRecord:
    """The record of a run finished earlier (``--resume``), from its ``summary.json``."""
    record = _from_summary(job)
    return replace(record, status="skipped", error=f"finished earlier ({record.status})")


def finished_since(job: RunJob, since: float) -> RunRecord | None:
    """The record of ``job`` if its run finished after ``since`` (s, ``time.time()``), else None.

    For a batch interrupted while a worker published a run: the run is whole in its directory
    (its manifest written after ``since``), though its result never came back. From its
    ``summary.json``, with the trajectory's own status.
    """
    from trajik._files import MANIFEST

    if not finished(Path(job.out)):
        return None
    try:
        written = (Path(job.out) / MANIFEST).stat().st_mtime
    except OSError:
        return None
    if written < since:  # (an earlier batch's run, replaced by none: this one never ran)
        return None
    return replace(_from_summary(job), error="finished as the batch was interrupted")


def _from_summary(job: RunJob) -> RunRecord:
    # a finished run's record, read back from its directory's summary.json
    import json

    try:
        summary = json.loads((Path(job.out) / "summary.json").read_text())
    except (OSError, ValueError):
        summary = {}
    status = str(summary.get("status", "ok"))
    events = summary.get("events") or []
    return RunRecord(
        job.name, job.out, status, EXIT_OK if status == "ok" else EXIT_EVENTS,
        samples=int(summary.get("samples", 0)),
        max_error=_float(summary.get("max_task_error")),
        final_error=_float(summary.get("final_task_error")),
        limit_events=sum(e.get("kind") in _LIMIT_KINDS for e in events))


def _float(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) else math.nan


def recordings(pattern: str) -> list[Path]:
    """The recordings ``--inputs`` names: a directory's CSV and Parquet files, or a glob.

    Raises
    ------
    InvalidInput
        When nothing matches, or two recordings share a stem (they would share a directory).
    """
    from trajik._files import files_named

    files = files_named(pattern, RECORDING_SUFFIXES)
    if not files:
        raise InvalidInput("--inputs", "matches no file", got=pattern,
                           expected="a directory of .csv/.parquet files or a glob such as "
                           "'demos/*.csv' (quoted, so that the shell does not expand it)")
    stems: dict[str, Path] = {}
    for f in files:
        if f.stem in stems:
            raise InvalidInput("--inputs", f"{stems[f.stem]} and {f} would write to the same "
                               "directory", got=f.stem, expected="recordings with distinct stems")
        stems[f.stem] = f
    return files


_COLUMNS = ("name", "status", "exit_code", "samples", "max_task_error_m", "final_task_error_m",
            "limit_events", "events", "seconds", "directory", "error")


def _row(r: RunRecord) -> list[Any]:
    return [r.name, r.status, r.code, r.samples, _cell(r.max_error), _cell(r.final_error),
            r.limit_events, len(r.events), _cell(r.seconds, "{:.3f}"), r.out, r.error]


def _cell(v: float, fmt: str = "{:.6g}") -> str:
    return "" if not math.isfinite(v) else fmt.format(v)


#: What begins each batch file trajik writes (its header row, also as trajik wrote it before
#: the exit_code column; its page's title): another file of that name is the user's, and never
#: replaced.
_BATCH_MARKS: dict[str, str | tuple[str, ...]] = {
    BATCH_FILES[0]: tuple(",".join(c for c in _COLUMNS if c not in dropped) + "\n"
                          for dropped in ((), ("exit_code",))),
    BATCH_FILES[1]: " · trajik</title>"}


def check_batch_directory(directory: Path, field: str = "--out",
                          files: tuple[str, ...] = BATCH_FILES) -> None:
    """Refuse ``directory`` for the batch summary before any run starts; nothing is changed.

    It must be a directory (or not exist yet), and a ``batch.csv`` or ``batch.html`` already
    there (of ``files``: those the batch will write) must be one trajik wrote: a user's file
    of that name is never replaced, ``--force`` or not (``--force`` replaces a run's files).

    Raises
    ------
    InvalidInput
        Naming ``field``.
    """
    from trajik import _files

    _files.claim_directory(directory, (), overwrite=True, field=field, clear=False)
    for name in files:
        p = directory / name
        if not (p.exists() or p.is_symlink()):
            continue
        try:
            with p.open("rb") as fh:
                head = fh.read(4096).decode("utf-8", errors="replace")
        except OSError:
            head = ""
        mark = _BATCH_MARKS[name]
        ours = (not p.is_symlink() and p.is_file() and
                (head.startswith(mark) if isinstance(mark, tuple) else mark in head))
        if not ours:
            raise InvalidInput(field, f"holds {name}, which trajik did not write (the batch "
                               "summary goes there); nothing was run", got=str(p),
                               expected="another --out, or move that file away")


def write_batch_summary(directory: Path, records: list[RunRecord], title: str) -> list[Path]:
    """``batch.csv`` and ``batch.html``: one row per run (status, exit code, errors, time).

    Written whole to a temporary name and renamed, so a reader never sees half a table.

    Raises
    ------
    InvalidInput
        Naming ``--out`` when the directory cannot be written, or holds a batch file trajik
        did not write (:func:`check_batch_directory`).
    """
    from trajik.results.report import write_table_report

    check_batch_directory(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidInput("--out", f"cannot be created ({exc.strerror or exc})",
                           got=str(directory)) from None
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(_COLUMNS)
    writer.writerows(_row(r) for r in records)
    csv_path = directory / BATCH_FILES[0]
    _write_atomic(csv_path, buffer.getvalue())
    # a URL, not a path: a run named 'x#2' or 'a?b' links to its own report, not to 'x'
    links = {i: quote(Path(os.path.relpath(Path(r.out) / "report.html", directory)).as_posix())
             for i, r in enumerate(records) if (Path(r.out) / "report.html").is_file()}
    html_path = directory / BATCH_FILES[1]
    tmp = html_path.with_name(f".{html_path.name}{_PARTIAL}")
    write_table_report(tmp, title=title, columns=_COLUMNS, rows=[_row(r) for r in records],
                       links=links, overwrite=True)
    os.replace(tmp, html_path)
    return [csv_path, html_path]


def _write_atomic(path: Path, text: str) -> None:
    from trajik._files import atomic_open

    with atomic_open(path, overwrite=True, name="--out") as fh:
        fh.write(text)

