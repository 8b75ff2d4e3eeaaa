"""The ``trajik`` command line: run, check and plot scenarios, the papers' demos, the presets.

Exit codes: 0 solved cleanly, 1 solved with events the user must see (limits, singular stretches,
divergence), 2 bad input — reported as one line ``path.to.key: what is wrong (got X; expected Y)``
on stderr, without a traceback unless ``--debug``.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import functools
import gc
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from trajik import __version__, _files, _terminal
from trajik._exits import EXIT_BAD_INPUT, EXIT_EVENTS, EXIT_INTERRUPTED, EXIT_NOT_FINISHED, EXIT_OK
from trajik._writer import Writer
from trajik.exceptions import InvalidInput, TrajikError
from trajik.scenarios.keys import FORMATS

DEFAULT_RUNS_DIR = "trajik-runs"
# trajik.demos.irb6.IRB6_METHODS' names, written out so that parsing loads no solver (tested)
_IRB6_METHODS = ("normal-form", "generic", "dls", "resolved-rate")


# -- helpers --------------------------------------------------------------------------------------
def _error(message: str) -> None:
    print(f"trajik: {message}", file=sys.stderr)


def _fresh_dir(base: Path) -> Path:
    """``base`` if it does not exist yet, else the first free ``base-2``, ``base-3``, ..."""
    if not base.exists():
        return base
    k = 2
    while Path(f"{base}-{k}").exists():
        k += 1
    return Path(f"{base}-{k}")


def _refuse_existing(out: Path, force: bool, field: str) -> None:
    _files.claim_directory(out, (), overwrite=force, field=field, clear=False)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt  # a kill stops like Ctrl-C: temporary files dropped, exit 130


# -- robots ---------------------------------------------------------------------------------------
def _cmd_robots(args: argparse.Namespace) -> int:
    from trajik import presets

    for name, text in presets.describe().items():
        chain = presets.get(name)
        assert chain.limits is not None
        print(f"{name}: {text}")
        print(f"  dof {chain.dof}")
        vmax, amax = chain.limits.rate_bounds()
        for i, coord in enumerate(chain.coordinates or ()):
            lo, hi = chain.limits.lower[i], chain.limits.upper[i]
            unit, scale = ("m", 1.0) if chain.is_prismatic[i] else ("deg", 180.0 / np.pi)
            rng = f"[{lo * scale:g}, {hi * scale:g}] {unit}"
            # speed and acceleration only where the model has them
            if np.isfinite(vmax[i]):
                rng += f", {vmax[i] * scale:.4g} {unit}/s"
            if np.isfinite(amax[i]):
                rng += f", {amax[i] * scale:.4g} {unit}/s^2"
            kind = "prismatic" if chain.is_prismatic[i] else "revolute"
            print(f"  {coord:<6} {kind:<9} {rng}")
        for lim in chain.limits.linear:
            print(f"  {lim.name:<6} linear    [{np.rad2deg(lim.lower):g}, "
                  f"{np.rad2deg(lim.upper):g}] deg")
    return EXIT_OK


# -- demo -----------------------------------------------------------------------------------------
# the comparison tables of the demos: (key, header) per column, events below the table
_DEMO_COLUMNS = {
    "puma": (("run", "scheme, integrator"), ("status", "status"), ("max_e_m", "max|e| m"),
             ("final_e_m", "final|e| m"), ("max_edot_m_s", "max|edot|"),
             ("us_per_step", "us/step")),
    "irb6": (("method", "method"), ("status", "status"), ("max_task_error", "max|e|"),
             ("max_joint_speed", "max|qd|"), ("max_step_speed", "max|dq|/dt"),
             ("max_deviation_from_normal_form", "dq vs NF"),
             ("max_velocity_deviation_from_normal_form", "dqd vs NF"),
             ("min_limit_slack", "slack"), ("runtime_s", "time s")),
}


def _print_table(rows: list[dict[str, object]], columns: tuple[tuple[str, str], ...]) -> None:
    cells = [[_fmt(r[k]) for k, _ in columns] for r in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, (_, h) in enumerate(columns)]
    print("  ".join(h.ljust(w) for (_, h), w in zip(columns, widths, strict=True)).rstrip())
    for c in cells:
        print("  ".join(v.ljust(w) for v, w in zip(c, widths, strict=True)).rstrip())
    for r in rows:
        events = r.get("events")
        if events:
            text = f"{r[columns[0][0]]}: " + "; ".join(str(ev) for ev in events)  # type: ignore[attr-defined]
            print(_terminal.fill(text, "  "))


def _fmt(v: object) -> str:
    return f"{v:.2e}" if isinstance(v, float) else str(v)


def _demo_parts(name: str, method: str) -> tuple[Callable[..., Any], Callable[..., Any]]:
    # (solve, files) of a demo: see trajik.demos
    from trajik import demos

    if name == "puma":
        return demos.solve_puma, demos.puma_files
    return (functools.partial(demos.solve_irb6, method),
            lambda traj, out, force: demos.irb6_files(traj, out, force, method))


def _demo_names(args: argparse.Namespace) -> list[str]:
    return ["puma", "irb6"] if args.name == "all" else [args.name]


def _cmd_demo(args: argparse.Namespace) -> int:
    # args.writer: the Writer main forked for this command (see main)
    names = _demo_names(args)
    if args.out is None:
        root = _fresh_dir(Path("trajik-demo"))
    else:
        root = Path(args.out)
        _refuse_existing(root, args.force, "--out")
    outs = {n: root / n if args.name == "all" else root for n in names}
    # the directories first, so that one that cannot be made is named before anything compiles;
    # those made here are removed again if the demo stops before writing into them
    made = [d for out in outs.values() for d in _files.make_directory(out, "--out")]
    try:
        parts = {n: _demo_parts(n, args.method) for n in names}  # (the solver loads here)
        return _demo(args, names, parts, outs)
    except BaseException:
        for d in reversed(made):
            with contextlib.suppress(OSError):  # (only an empty one: nothing written is lost)
                d.rmdir()
        raise


def _demo(args: argparse.Namespace, names: list[str], parts: dict[str, Any],
          outs: dict[str, Path]) -> int:
    solved: dict[str, Any] = {}
    files: dict[str, Any] = {}
    waits: dict[str, list[Callable[[], None]]] = {}
    # a cold cache: each demo solves the run it writes out as soon as that run's kinds of loop
    # are compiled, and its comparison's other runs once all of its kinds are (the other kinds
    # go on compiling meanwhile: warmup.demo_cases); its files are written side by side in
    # forked processes from the moment the run written out is solved, while the others solve
    # (the figures are most of a warm demo); the writer has loaded matplotlib meanwhile
    writer = args.writer
    with _warming(names, args.method, quiet=getattr(args, "quiet", False)) as compiled:
        for name in names:
            compiled(name, True)
            solve, files_of = parts[name]

            def start(traj: Any, name: str = name, files_of: Any = files_of) -> None:
                files[name] = files_of(traj, outs[name], args.force)
                waits[name] = [writer.submit(part) for part in files[name].parts]
                compiled(name, False)  # (the comparison's other runs: while the files draw)

            solved[name] = solve(start)
        code = EXIT_OK
        for name in names:
            out, traj, rows = outs[name], solved[name].trajectory, solved[name].rows
            print(f"trajik demo {name} -> {out}/")
            _print_table(rows, _DEMO_COLUMNS[name])
            for wait in waits[name]:
                wait()
            files[name].last(solved[name])
            print(f"wrote {', '.join(sorted(p.name for p in out.iterdir()))}")
            print(f"open {out / 'report.html'}")
            if traj.status != "ok":
                code = max(code, EXIT_EVENTS)
                for ev in traj.events:
                    print(f"  event: {ev}")
        return code


@contextlib.contextmanager
def _warming(names: list[str], method: str,
             quiet: bool) -> Iterator[Callable[[str, bool], object]]:
    # A cold cache: compile the demo's kinds of loop on every core at once (each kind compiles
    # on its own); yields the wait for one demo's kinds (those of the run it writes out, or all
    # of them: warmup.demo_cases), so that each demo runs on the cached kernels as soon as its
    # own are compiled, while the others still compile.
    from trajik import warmup

    cases = [c for c in warmup.DEMO_CASES if any(c in warmup.demo_cases(n) for n in names)]
    jobs = warmup.default_jobs()
    if jobs < 2 or warmup.is_warm(cases):
        yield lambda name, written_out: None  # (compiled here, with the progress line, if cold)
        return
    if not quiet:  # (progress, on stderr: the tables keep stdout)
        print(f"trajik: first run: compiling the demo's kernels on {min(jobs, len(cases))} "
              f"processes (later runs skip this)\ntrajik: kernel cache: {warmup.cache_dir()}",
              file=sys.stderr, flush=True)
    with warmup.Warming(cases, jobs=jobs, progress=None if quiet else sys.stderr) as warming:
        yield lambda name, written_out: warming.wait(warmup.demo_cases(name, method, written_out))


def _prepare_demo_figures(args: argparse.Namespace) -> Iterator[None]:
    # the writer's head start, a step at a time between its tasks: matplotlib, then the grids
    # of the demos' figures (a failure is the writer's to drop: the figures report their own)
    from trajik.demos.solved import FIGURE_GRIDS
    from trajik.results.plots import preparing

    return preparing(grid for name in _demo_names(args) for grid in FIGURE_GRIDS[name])


def _cmd_warmup(args: argparse.Namespace) -> int:
    from trajik import warmup

    if args.list:
        for case in warmup.CASES:
            print(f"{case.name:<13} {case.what}")
        return EXIT_OK
    jobs = warmup.default_jobs() if args.jobs is None else args.jobs
    names = [warmup.case_named(n).name for n in args.cases] or [c.name for c in warmup.CASES]
    print(f"trajik warmup: {len(names)} kinds of run on {min(jobs, len(names))} processes; "
          f"cache: {warmup.cache_dir()}", flush=True)
    seconds = warmup.warm(names, jobs=jobs, progress=sys.stdout)
    print(f"trajik warmup: done ({sum(seconds.values()):.1f} s of work); later runs load the "
          "kernels from the cache")
    return EXIT_OK


# -- run ------------------------------------------------------------------------------------------
def _scenario_text(path: str) -> tuple[str, dict[str, Any]]:
    """The TOML text of a scenario file and its parsed document (validated in the worker)."""
    from trajik.scenarios import parse_toml
    from trajik.scenarios._doc import read_text

    text = read_text(Path(path))
    return text, parse_toml(text)


def _output_directory(document: dict[str, Any]) -> str | None:
    output = document.get("output")
    value = output.get("directory") if isinstance(output, dict) else None
    return value if isinstance(value, str) and value.strip() else None


def _plan(args: argparse.Namespace) -> tuple[list[Any], Path | None]:
    """The runs and the directory of the batch summary (None: no summary).

    One RunJob per scenario (per recording with --inputs); a file that cannot even be read is a
    failed RunRecord in its place.
    """
    from trajik.batch.runs import RunJob, failed, recordings, with_recording

    figures = _figures(args.figures)
    formats = tuple(args.format or ())
    if args.inputs is not None:
        if len(args.scenarios) != 1:
            raise InvalidInput("--inputs", "needs exactly one scenario", got=len(args.scenarios),
                               expected="trajik run SCENARIO.toml --inputs 'DIR/*.csv'")
        path = args.scenarios[0]
        text, document = _scenario_text(path)
        files = recordings(args.inputs)
        with_recording(document, str(files[0]))  # a scenario whose reference is not csv: stop
        default = _output_directory(document) or str(Path(DEFAULT_RUNS_DIR) / Path(path).stem)
        parent = Path(args.out) if args.out is not None else Path(default)
        return [RunJob(f.stem, path, text, str(parent / f.stem), args.force, str(f), figures,
                       formats) for f in files], parent
    plan: list[Any] = []
    for path in _scenario_paths(args.scenarios):
        stem = Path(path).stem
        try:
            text, document = _scenario_text(path)
        except TrajikError as exc:
            if args.debug:
                raise
            plan.append(failed(RunJob(stem, path, "", ""), exc))
            continue
        directory = _output_directory(document)
        out = (Path(args.out) / stem if args.out is not None else
               Path(directory) if directory else Path(DEFAULT_RUNS_DIR) / stem)
        plan.append(RunJob(stem, path, text, str(out), args.force, None, figures, formats))
    return plan, Path(args.out) if args.out is not None else None


def _scenario_paths(given: Sequence[str]) -> list[str]:
    """The scenario files: each given path, a directory's ``*.toml`` files, or a quoted glob's.

    A directory or a glob (one the shell did not expand: no file has that name) that names no
    ``.toml`` file is refused; the files of each are in sorted order
    (:func:`trajik._files.files_named`, as ``--inputs`` takes recordings).
    """
    import glob

    out: list[str] = []
    for text in given:
        path = Path(text)
        if not (path.is_dir() or (glob.has_magic(text) and not path.exists())):
            out.append(text)
            continue
        found = [str(p) for p in _files.files_named(text, (".toml",))]
        if not found:
            raise InvalidInput("scenario", "names no .toml scenario file", got=text,
                               expected="scenario files, a directory holding *.toml files, or "
                               "a glob such as 'scenarios/*.toml'")
        out.extend(found)
    return out


def _figures(text: str | None) -> tuple[str, ...] | None:
    from trajik.scenarios.keys import FIGURES

    if text is None:
        return None
    names = tuple(n.strip() for n in text.split(",") if n.strip() and n.strip() != "none")
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise InvalidInput("--figures", "unknown figure", got=unknown[0],
                           expected="'none' or comma-separated names among " + ", ".join(FIGURES))
    return names


def _triage(args: argparse.Namespace, plan: list[Any]) -> list[Any]:
    """Refuse runs that share a directory or nest one in another's; skip or refuse existing ones.

    An existing run directory is skipped with ``--resume`` when finished, else refused unless
    ``--force``.
    """
    from trajik._files import MANIFEST
    from trajik.batch.runs import RunJob, failed, finished, skipped

    seen: dict[Path, str] = {}  # resolved directory -> the scenario that writes it
    given: dict[Path, str] = {}  # -> the directory as the run names it
    for job in plan:
        if not isinstance(job, RunJob):
            continue
        key = Path(job.out).resolve()
        if key in seen:
            raise InvalidInput("--out", f"{seen[key]} and {job.where} would write to the same "
                               "directory", got=job.out, expected="scenarios with distinct file "
                               "names (or output.directory)")
        seen[key] = job.where
        given[key] = job.out
    field = "--out" if args.out is not None else "output.directory"
    for key, where in seen.items():
        outer = next((p for p in key.parents if p in seen), None)
        if outer is not None:  # (a run's directory is published whole: one inside it would mix)
            raise InvalidInput(field, f"{where} would write inside {given[outer]}, the directory "
                               f"of {seen[outer]}", got=given[key],
                               expected="run directories side by side, none inside another")
    triaged: list[Any] = []
    for job in plan:
        out = Path(job.out) if isinstance(job, RunJob) else None
        if out is None or not (out.exists() and (not out.is_dir() or any(out.iterdir()))):
            triaged.append(job)
        elif args.resume and finished(out):
            triaged.append(skipped(job))
        elif args.force:
            triaged.append(job)
        elif args.resume:  # files, but no manifest: not a run of trajik's, or one cut short
            triaged.append(failed(job, InvalidInput(
                field, f"holds no finished run (no {MANIFEST}); nothing was overwritten",
                got=job.out, expected="--force to run it again there (files trajik did not "
                "write are kept), or another directory")))
        else:
            triaged.append(failed(job, InvalidInput(
                field, "exists and is not empty; nothing was overwritten", got=job.out,
                expected="a new directory, --force to replace its files, or --resume to keep "
                "it")))
    return triaged


def _print_record(rec: Any) -> None:
    if rec.status == "failed":
        _error(rec.error)
        return
    if rec.status in ("skipped", "cancelled"):
        print(f"{rec.name}: {rec.status}" + (f" ({rec.error})" if rec.error else ""))
        return
    print(f"{rec.name}: {rec.status}, {rec.samples} samples, max ||e|| {rec.max_error:.3g}, "
          f"final ||e|| {rec.final_error:.3g} -> {rec.out}/")
    for ev in rec.events:
        print(f"  event: {ev}")


def _executor(args: argparse.Namespace, jobs: list[Any]) -> Any:
    """The executor of the runs: in this process, a local pool, or a Dask cluster."""
    from contextlib import nullcontext
    from functools import partial

    from trajik.batch import local_pool
    from trajik.batch.pool import owned
    from trajik.batch.runs import prime

    workers = min(args.jobs, len(jobs))
    # workers load what the first run needs before any run starts, and matplotlib if they draw
    figures, first = _figures(args.figures) != (), partial(prime, jobs[0])
    if args.dask is not None:
        from trajik.batch.cluster import dask_executor

        return dask_executor(args.dask, workers, figures=figures, prime=first)
    if len(jobs) <= 1 or workers == 1:
        return nullcontext(None)
    return owned(local_pool(workers, figures=figures, prime=first))


def _cmd_run(args: argparse.Namespace) -> int:
    import time

    from trajik.batch import Interrupted, Progress
    from trajik.batch.pool import gather
    from trajik.batch.runs import (
        BATCH_FILES,
        RunJob,
        RunRecord,
        check_batch_directory,
        execute,
        failed,
        finished_since,
        load,
        run_job,
    )

    if args.jobs < 1:
        raise InvalidInput("--jobs", "must be at least 1", got=args.jobs)
    plan, summary_dir = _plan(args)
    if summary_dir is not None:  # a file there, or a user's batch.csv: said before any run
        check_batch_directory(summary_dir, "--out" if args.out is not None else
                              "output.directory", BATCH_FILES if len(plan) > 1 else ())
    records: list[Any] = _triage(args, plan)
    todo = [i for i, job in enumerate(records) if isinstance(job, RunJob)]
    single = None
    if args.debug:
        return _run_debug(records, todo)
    if len(todo) == 1 and args.dask is None:
        # one run: load it here first, so that bad input is one line before any progress
        job = records[todo[0]]
        try:
            single = (todo[0], job, load(job))
        except TrajikError as exc:
            records[todo[0]] = failed(job, exc)
        todo = []
    jobs = [records[i] for i in todo]
    label = (single[1].name if single is not None else
             f"{min(args.jobs, max(len(todo), 1))} workers"
             + (f", dask {args.dask}" if args.dask else ""))
    progress = Progress(1 if single is not None else len(todo), label)
    interrupted = False
    started = time.time()
    try:
        if single is not None:
            i, job, scenario = single
            records[i] = rec = execute(job, scenario)
            progress.step(rec.name, rec.status, failed=rec.status == "failed")
        elif todo:
            with _executor(args, jobs) as pool:
                attempts = gather(pool, run_job, jobs, [j.name for j in jobs], progress,
                                  status=_word)
            for i, job, got in zip(todo, jobs, attempts, strict=True):
                records[i] = got.value if got.value is not None else failed(
                    job, got.error, code=EXIT_BAD_INPUT if got.finished else EXIT_NOT_FINISHED)
    except (Interrupted, KeyboardInterrupt) as exc:
        interrupted = True
        done = exc.attempts if isinstance(exc, Interrupted) else []
        for k, i in enumerate(todo):
            finished = done[k] if k < len(done) else None
            if finished is not None and finished.value is not None:
                records[i] = finished.value
    finally:
        progress.close()
    # a run whose result never came back is cancelled, unless its worker had published it
    records = [(finished_since(r, started) or RunRecord(r.name, r.out, "cancelled",
                                                        EXIT_INTERRUPTED))
               if isinstance(r, RunJob) else r for r in records]
    for rec in records:
        _print_record(rec)
    if summary_dir is not None and len(records) > 1:
        from trajik.batch.runs import write_batch_summary

        files = write_batch_summary(summary_dir, records, title=f"trajik run: {len(records)} runs")
        print(f"batch summary -> {', '.join(str(f) for f in files)}")
    if interrupted:
        kept = sum(r.solved and r.status != "skipped" for r in records)
        cancelled = sum(r.status == "cancelled" for r in records)
        _error(f"interrupted: {kept} runs finished and kept, {cancelled} cancelled")
        return EXIT_INTERRUPTED
    return max((int(r.code) for r in records), default=EXIT_OK)


def _run_debug(records: list[Any], todo: list[int]) -> int:
    """``--debug``: the runs one after the other in this process, the first error raised."""
    from trajik.batch.runs import execute, load

    for i in todo:
        records[i] = execute(records[i], load(records[i]), reraise=True)
    for rec in records:
        _print_record(rec)
    return max((int(r.code) for r in records), default=EXIT_OK)


def _word(a: Any) -> str:
    """Progress word of a finished run."""
    return a.value.status if a.value is not None else "failed"


# -- check ----------------------------------------------------------------------------------------
def _cmd_check(args: argparse.Namespace) -> int:
    from trajik.scenarios import check_scenario, load_scenario

    code = EXIT_OK
    for path in _scenario_paths(args.scenarios):
        try:
            scenario = load_scenario(Path(path))
        except TrajikError as exc:
            if args.debug:
                raise
            _error(f"{path}: {exc}")
            code = EXIT_BAD_INPUT
            continue
        findings = check_scenario(scenario)
        levels = {f.level for f in findings}
        verdict = ("has errors" if "error" in levels else
                   "valid, with warnings" if "warning" in levels else "valid")
        print(f"{path}: {verdict}")
        for f in findings:
            # wrapped under the message's column: a finding can be 200 characters long
            print(_terminal.fill(str(f), "  ", " " * 15))
        code = max(code, EXIT_BAD_INPUT if "error" in levels else
                   EXIT_EVENTS if "warning" in levels else EXIT_OK)
    return code


# -- plot -----------------------------------------------------------------------------------------
def _cmd_plot(args: argparse.Namespace) -> int:
    from trajik.scenarios import redraw
    from trajik.scenarios.keys import DEFAULT_FIGURES

    # the names parsed as run --figures parses them (spaces and empty items dropped)
    names = _figures(args.figures)
    if names is None:
        names = DEFAULT_FIGURES
    elif not names:
        raise InvalidInput("--figures", "names no figure to draw", got=args.figures,
                           expected="comma-separated names, e.g. errors,joints (or omit it: "
                           "all)")
    files = redraw(args.directory, names, out=args.out, report=args.report,
                   overwrite=args.force)
    where = args.out or args.directory
    print(f"{where}/: redrew {', '.join(p.name for p in files)}")
    return EXIT_OK


# -- parser ---------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks on errors")
    common.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS,
                        help="no progress line on stderr while kernels compile")
    parser = argparse.ArgumentParser(
        prog="trajik",
        description="Turn end-effector trajectories into joint trajectories (CLIK, singular "
        "passage). Exit codes: 0 solved cleanly, 1 solved with events, 2 bad input.",
        epilog="example: trajik demo; trajik run examples/scenarios/puma_line.toml --out runs",
    )
    parser.add_argument("--version", action="version", version=f"trajik {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress line on stderr while kernels compile")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("robots", parents=[common], help="list the built-in robots",
                       description="List the built-in robots with their coordinates and limits.",
                       epilog="example: trajik robots")
    p.set_defaults(func=_cmd_robots)

    p = sub.add_parser(
        "demo", parents=[common], help="run the papers' worked examples",
        description="Run the built-in worked examples: 'puma' (the CLIK paper: PUMA 560 arm, line, "
        "scheme (11)), 'irb6' (Muszyński & Tchoń: IRb-6 ellipse through q2 = 90 deg), "
        "'all' (default). "
        "Without --out, writes into a new ./trajik-demo[-N]; an existing non-empty --out "
        "needs --force.",
        epilog="example: trajik demo puma --out runs/puma")
    p.add_argument("name", nargs="?", default="all", choices=["puma", "irb6", "all"])
    p.add_argument("--out", help="output directory (default: a new ./trajik-demo[-N])")
    p.add_argument("--force", action="store_true", help="replace files in an existing --out")
    p.add_argument("--method", default="normal-form", choices=_IRB6_METHODS,
                   help="solver of the irb6 demo (default: normal-form)")
    p.set_defaults(func=_cmd_demo, prepare_writer=_prepare_demo_figures)

    p = sub.add_parser(
        "warmup", parents=[common], help="compile the kernels ahead",
        description="Compile the CLIK loop for each kind of run (or the CASEs named) into "
        "Numba's cache, on --jobs processes at once, and say where the cache lives: for "
        "container images, CI, and before a pool of workers starts. Later runs load the "
        "kernels in well under a second. The cache is NUMBA_CACHE_DIR when set, else "
        "__pycache__ beside the installed sources.",
        epilog="example: trajik warmup --jobs 2")
    p.add_argument("cases", nargs="*", metavar="CASE",
                   help="kinds of run (default: all; --list shows them)")
    p.add_argument("--jobs", type=int, default=None,
                   help="processes compiling at once (default: the number of CPUs)")
    p.add_argument("--list", action="store_true", help="list the kinds of run and exit")
    p.set_defaults(func=_cmd_warmup)

    p = sub.add_parser(
        "run", parents=[common], help="solve scenario files",
        description="Solve TOML scenarios (docs/scenarios.md) into joint trajectories; several "
        "run in parallel worker processes, or on a Dask cluster (docs/batch.md). Each writes "
        "trajectory.csv, trajectory.npz, summary.json, "
        "figures and report.html into DIR/<scenario-stem>/ (without --out: the scenario's "
        f"output.directory, else ./{DEFAULT_RUNS_DIR}/<stem>/). An existing non-empty "
        "directory needs --force (or --resume to skip it). A bad scenario is reported and the "
        "others run; Ctrl-C stops (exit code 130) and keeps the finished runs.",
        epilog="example: trajik run examples/scenarios/puma_line.toml "
        "examples/scenarios/puma_pose.toml --out runs")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO.toml",
                   help="scenario files; a directory runs its *.toml files, a quoted glob its "
                   "matches")
    p.add_argument("--out", metavar="DIR", help="parent directory of the run directories")
    p.add_argument("--force", action="store_true", help="replace files of an earlier run")
    p.add_argument("--jobs", type=int, default=max(1, os.cpu_count() or 1),
                   help="parallel worker processes (default: the number of CPUs)")
    p.add_argument("--format", action="append", choices=FORMATS, metavar="FORMAT",
                   help="also write this format (repeatable): " + ", ".join(FORMATS) + "; "
                   "ros2 writes trajectory.ros2.yaml (trajectory_msgs/JointTrajectory) and "
                   "goal.ros2.yaml (a FollowJointTrajectory goal) beside the CSV")
    p.add_argument("--inputs", metavar="DIR|GLOB",
                   help="recorded trajectories (a directory of .csv/.parquet files, or a quoted "
                   "glob): each replaces the csv reference of the one SCENARIO, into "
                   "DIR/<recording>/")
    p.add_argument("--dask", metavar="local|tcp://HOST:PORT",
                   help="run on a Dask cluster: 'local' starts (and stops) one with --jobs "
                   "workers, an address uses a running scheduler (pip install \"trajik[dask]\")")
    p.add_argument("--resume", action="store_true",
                   help="skip runs whose directory an earlier run finished")
    p.add_argument("--figures", metavar="LIST",
                   help="figures of every run instead of output.figures: comma-separated, or "
                   "'none' (a batch summary batch.csv / batch.html is written into --out)")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser(
        "check", parents=[common], help="validate scenario files without solving",
        description="Validate scenarios and report, without solving: the start error and the "
        "limits at the start, the reachability of the reference at a few instants, and "
        "singular crossings with their admissibility (when the analysis is available). Exit "
        "code 1 when there are warnings, 2 for bad input or an inadmissible crossing.",
        epilog="example: trajik check examples/scenarios/irb6_ellipse.toml")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO.toml",
                   help="scenario files, directories of *.toml files, or quoted globs")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser(
        "plot", parents=[common], help="re-draw the figures of a saved run",
        description="Re-draw the figures of a run directory from its trajectory.npz (replacing "
        "the PNG files, and report.html when there is one). An existing non-empty --out "
        "needs --force, which replaces only files trajik wrote there.",
        epilog="example: trajik plot runs/puma_line --figures errors,joints")
    p.add_argument("directory", metavar="DIR")
    p.add_argument("--figures", help="comma-separated figures (default: all)")
    p.add_argument("--out", help="directory for the figures (default: DIR)")
    p.add_argument("--report", action="store_true", help="also (re)write report.html")
    p.add_argument("--force", action="store_true",
                   help="replace trajik's figures and report in a non-empty --out")
    p.set_defaults(func=_cmd_plot)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``trajik`` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) and usage errors (2)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGTERM) if in_main else None
    if in_main:
        signal.signal(signal.SIGTERM, _raise_interrupt)
    from trajik.warmup import CompileProgress

    try:
        with contextlib.ExitStack() as stack:
            prepare = getattr(args, "prepare_writer", None)
            if prepare is not None:  # (a command that writes its files in forked processes)
                # forked before anything loads Numba (the progress line below does, on a
                # terminal): the writer's matplotlib import runs beside this process's own
                args.writer = stack.enter_context(Writer(functools.partial(prepare, args)))
            stack.enter_context(CompileProgress(sys.stderr,
                                                enabled=not getattr(args, "quiet", False)))
            return int(args.func(args))
    except KeyboardInterrupt:
        # every file is written to a temporary name and renamed whole: none is left cut
        _error("interrupted; the files written so far are whole, the one being written was "
               "dropped")
        return EXIT_INTERRUPTED
    except TrajikError as exc:
        if args.debug:
            raise
        _error(str(exc))
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # the reader went away (`trajik robots | head`): stop quietly, and keep Python's exit
        # flush from raising again on the closed pipe
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        if in_main and previous is not None:
            signal.signal(signal.SIGTERM, previous)


def run() -> NoReturn:
    """The ``trajik`` console script: :func:`main`, then exit at once with its code.

    Python's own exit frees, one by one, every object the run made (Numba's compiled kernels,
    matplotlib's artists: 0.45-0.8 s after ``trajik demo``, measured); the operating system
    takes the memory back at once. Exit handlers still run and the standard streams are flushed
    first; with a thread still running, or under a profiler or coverage (which write their
    results at Python's exit), Python's own exit runs as usual.

    The imports' objects (modules, Numba's typing tables, ...) live as long as the process, so
    they are first moved out of the garbage collector's sight (``gc.freeze``): its full
    collections then walk only what the run makes, here and in the processes forked from it.
    """
    gc.freeze()
    code = main()
    others = [t for t in threading.enumerate()
              if t is not threading.main_thread() and not t.daemon and t.is_alive()]
    if others or sys.getprofile() is not None or sys.gettrace() is not None:
        sys.exit(code)
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a reader that went away, a closed stream: nothing to add
        pass
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    run()
