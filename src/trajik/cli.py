"""The ``trajik`` command line: run, check and plot scenarios, the papers' demos, the presets.

Exit codes: 0 solved cleanly, 1 solved with events the user must see (limits, singular stretches,
divergence), 2 bad input — reported as one line ``path.to.key: what is wrong (got X; expected Y)``
on stderr, without a traceback unless ``--debug``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from trajik import __version__, presets
from trajik.exceptions import InvalidInput, TrajikError
from trajik.scenarios.settings import FORMATS

EXIT_OK, EXIT_EVENTS, EXIT_BAD_INPUT = 0, 1, 2
DEFAULT_RUNS_DIR = "trajik-runs"
_IRB6_METHODS = ("normal-form", "generic", "dls", "resolved-rate")


# -- helpers --------------------------------------------------------------------------------------
def _error(message: str) -> None:
    print(f"trajik: {message}", file=sys.stderr)


def _status_code(status: str) -> int:
    return EXIT_OK if status == "ok" else EXIT_EVENTS


def _fresh_dir(base: Path) -> Path:
    """``base`` if it does not exist yet, else the first free ``base-2``, ``base-3``, ..."""
    if not base.exists():
        return base
    k = 2
    while Path(f"{base}-{k}").exists():
        k += 1
    return Path(f"{base}-{k}")


def _refuse_existing(out: Path, force: bool, field: str) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())) and not force:
        raise InvalidInput(field, "exists and is not empty; nothing was overwritten",
                           got=str(out), expected="a new directory, or --force to replace its "
                           "files")


class _Progress:
    """Line-based progress on stderr: shown for several tasks, or one that takes over 1 s."""

    def __init__(self, total: int, label: str) -> None:
        self.total = total
        self.done = 0
        self.start = time.perf_counter()
        self.shown = total > 1
        self._timer: threading.Timer | None = None
        if total > 1:
            self.line(f"running {total} scenarios ({label})")
        else:
            self._timer = threading.Timer(1.0, self._slow, args=(label,))
            self._timer.daemon = True
            self._timer.start()

    def _slow(self, label: str) -> None:
        self.shown = True
        self.line(f"running {label} ... (the first run compiles the kernels: up to a minute or "
                  "two)")

    @staticmethod
    def line(text: str) -> None:
        print(f"trajik: {text}", file=sys.stderr, flush=True)

    def step(self, name: str, status: str) -> None:
        self.done += 1
        if self.shown:
            elapsed = time.perf_counter() - self.start
            self.line(f"[{self.done}/{self.total}] {name}: {status} ({elapsed:.1f} s)")

    def close(self) -> None:
        if self._timer is not None:
            self._timer.cancel()


# -- robots ---------------------------------------------------------------------------------------
def _cmd_robots(args: argparse.Namespace) -> int:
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
def _print_table(rows: list[dict[str, object]]) -> None:
    keys = list(rows[0])
    widths = [max(len(k), *(len(_fmt(r[k])) for r in rows)) for k in keys]
    print("  ".join(k.ljust(w) for k, w in zip(keys, widths, strict=True)))
    for r in rows:
        print("  ".join(_fmt(r[k]).ljust(w) for k, w in zip(keys, widths, strict=True)))


def _fmt(v: object) -> str:
    return f"{v:.3e}" if isinstance(v, float) else str(v)


def _demo_runner(name: str, method: str) -> Callable[[Path, bool], Any]:
    from trajik import demos

    if name == "puma":
        return lambda out, force: demos.run_puma(out, overwrite=force)
    return lambda out, force: demos.run_irb6(out, method=method, overwrite=force)


def _cmd_demo(args: argparse.Namespace) -> int:
    names = ["puma", "irb6"] if args.name == "all" else [args.name]
    runners = {n: _demo_runner(n, args.method) for n in names}
    if args.out is None:
        root = _fresh_dir(Path("trajik-demo"))
    else:
        root = Path(args.out)
        _refuse_existing(root, args.force, "--out")
    code = EXIT_OK
    for name in names:
        runner = runners[name]
        out = root / name if args.name == "all" else root
        print(f"trajik demo {name} -> {out}/ (the first run compiles the kernels, which can "
              "take a minute or two; later runs load them from the cache in well under a second)")
        result = runner(out, args.force)
        traj, rows = result if isinstance(result, tuple) else (result, None)
        if rows:
            _print_table(rows)
        print(f"wrote {', '.join(sorted(p.name for p in out.iterdir()))}")
        if traj.status != "ok":
            code = max(code, EXIT_EVENTS)
            for ev in traj.events:
                print(f"  event: {ev}")
    return code


# -- run ------------------------------------------------------------------------------------------
def _execute(scenario: Any, out: Path, force: bool, debug: bool = False) -> dict[str, Any]:
    """Solve one scenario into ``out``; a plain dict so that it crosses process boundaries."""
    from trajik.scenarios import run_scenario

    tic = time.perf_counter()
    try:
        outcome = run_scenario(scenario, out, overwrite=force)
    except TrajikError as exc:
        if debug:
            raise
        where = scenario.source if scenario.source is not None else scenario.name
        return {"name": scenario.name, "error": f"{where}: {exc}", "code": EXIT_BAD_INPUT}
    traj = outcome.trajectory
    return {
        "name": scenario.name, "status": traj.status, "code": _status_code(traj.status),
        "samples": len(traj.t), "max_error": float(traj.error_norm.max()),
        "final_error": float(traj.error_norm[-1]), "events": [str(ev) for ev in traj.events],
        "files": [p.name for p in outcome.files], "out": str(out),
        "seconds": time.perf_counter() - tic,
    }


def _worker(path: str, out: str, force: bool, formats: Sequence[str] = ()) -> dict[str, Any]:
    """Process-pool entry: load, solve and write one scenario."""
    from trajik.scenarios import load_scenario

    try:
        scenario = _with_formats(load_scenario(Path(path)), formats)
    except TrajikError as exc:
        return {"name": Path(path).stem, "error": f"{path}: {exc}", "code": EXIT_BAD_INPUT}
    return _execute(scenario, Path(out), force)


def _with_formats(scenario: Any, formats: Sequence[str]) -> Any:
    """The scenario writing ``formats`` (``--format``) too, beside its own."""
    extra = tuple(f for f in formats if f not in scenario.output.formats)
    if not extra:
        return scenario
    output = dataclasses.replace(scenario.output, formats=scenario.output.formats + extra)
    return dataclasses.replace(scenario, output=output)


def _load_all(paths: Sequence[str], debug: bool) -> list[Any] | None:
    """Every scenario validated, or None after reporting each bad one."""
    from trajik.scenarios import load_scenario

    loaded, bad = [], False
    for p in paths:
        try:
            loaded.append(load_scenario(Path(p)))
        except TrajikError as exc:
            if debug:
                raise
            _error(f"{p}: {exc}")
            bad = True
    return None if bad else loaded


def _run_dirs(args: argparse.Namespace, scenarios: list[Any]) -> list[Path]:
    dirs = []
    for path, s in zip(args.scenarios, scenarios, strict=True):
        stem = Path(path).stem
        if args.out is not None:
            dirs.append(Path(args.out) / stem)
        else:
            dirs.append(Path(s.output.directory) if s.output.directory else
                        Path(DEFAULT_RUNS_DIR) / stem)
    seen: dict[Path, str] = {}
    for path, d in zip(args.scenarios, dirs, strict=True):
        key = d.resolve()
        if key in seen:
            raise InvalidInput("--out", f"{seen[key]} and {path} would write to the same "
                               "directory", got=str(d), expected="scenarios with distinct file "
                               "names (or output.directory)")
        seen[key] = path
        field = "--out" if args.out is not None else f"{path}: output.directory"
        _refuse_existing(d, args.force, field)
    return dirs


def _print_result(res: dict[str, Any]) -> None:
    if "error" in res:
        _error(res["error"])
        return
    print(f"{res['name']}: {res['status']}, {res['samples']} samples, max ||e|| "
          f"{res['max_error']:.3g}, final ||e|| {res['final_error']:.3g} -> {res['out']}/")
    for ev in res["events"]:
        print(f"  event: {ev}")


def _cmd_run(args: argparse.Namespace) -> int:
    if args.jobs < 1:
        raise InvalidInput("--jobs", "must be at least 1", got=args.jobs)
    scenarios = _load_all(args.scenarios, args.debug)
    if scenarios is None:
        return EXIT_BAD_INPUT
    formats = tuple(args.format or ())
    scenarios = [_with_formats(s, formats) for s in scenarios]
    dirs = _run_dirs(args, scenarios)
    progress = _Progress(len(scenarios), scenarios[0].name if len(scenarios) == 1 else
                         f"{min(args.jobs, len(scenarios))} in parallel")
    results: list[dict[str, Any]] = []
    try:
        if len(scenarios) == 1 or args.jobs == 1:
            for s, d in zip(scenarios, dirs, strict=True):
                res = _execute(s, d, args.force, args.debug)
                progress.step(res["name"], res.get("status", "bad input"))
                results.append(res)
        else:
            with ProcessPoolExecutor(max_workers=min(args.jobs, len(scenarios))) as pool:
                futures = [pool.submit(_worker, p, str(d), args.force, formats)
                           for p, d in zip(args.scenarios, dirs, strict=True)]
                for fut in as_completed(futures):
                    res = fut.result()
                    progress.step(res["name"], res.get("status", "bad input"))
                    results.append(res)
    finally:
        progress.close()
    order = {s.name: i for i, s in enumerate(scenarios)}
    for res in sorted(results, key=lambda r: order.get(r["name"], 0)):
        _print_result(res)
    return max(int(r["code"]) for r in results)


# -- check ----------------------------------------------------------------------------------------
def _cmd_check(args: argparse.Namespace) -> int:
    from trajik.scenarios import check_scenario, load_scenario

    code = EXIT_OK
    for path in args.scenarios:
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
            print(f"  {f}")
        code = max(code, EXIT_BAD_INPUT if "error" in levels else
                   EXIT_EVENTS if "warning" in levels else EXIT_OK)
    return code


# -- plot -----------------------------------------------------------------------------------------
def _cmd_plot(args: argparse.Namespace) -> int:
    from trajik.scenarios import redraw
    from trajik.scenarios.settings import DEFAULT_FIGURES

    names = tuple(args.figures.split(",")) if args.figures else DEFAULT_FIGURES
    files = redraw(args.directory, names, out=args.out, report=args.report)
    where = args.out or args.directory
    print(f"{where}/: redrew {', '.join(p.name for p in files)}")
    return EXIT_OK


# -- parser ---------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks on errors")
    parser = argparse.ArgumentParser(
        prog="trajik",
        description="Turn end-effector trajectories into joint trajectories (CLIK, singular "
        "passage). Exit codes: 0 solved cleanly, 1 solved with events, 2 bad input.",
        epilog="example: trajik demo; trajik run examples/scenarios/puma_line.toml --out runs",
    )
    parser.add_argument("--version", action="version", version=f"trajik {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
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
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser(
        "run", parents=[common], help="solve scenario files",
        description="Solve TOML scenarios (docs/scenarios.md) into joint trajectories; several "
        "run in parallel processes. Each writes trajectory.csv, trajectory.npz, summary.json, "
        "figures and report.html into DIR/<scenario-stem>/ (without --out: the scenario's "
        f"output.directory, else ./{DEFAULT_RUNS_DIR}/<stem>/). An existing non-empty "
        "directory needs --force.",
        epilog="example: trajik run examples/scenarios/puma_line.toml "
        "examples/scenarios/puma_pose.toml --out runs")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO.toml")
    p.add_argument("--out", metavar="DIR", help="parent directory of the run directories")
    p.add_argument("--force", action="store_true", help="replace files of an earlier run")
    p.add_argument("--jobs", type=int, default=max(1, os.cpu_count() or 1),
                   help="parallel processes (default: the number of CPUs)")
    p.add_argument("--format", action="append", choices=FORMATS, metavar="FORMAT",
                   help="also write this format (repeatable): " + ", ".join(FORMATS) + "; "
                   "ros2 writes trajectory.ros2.yaml (trajectory_msgs/JointTrajectory) and "
                   "goal.ros2.yaml (a FollowJointTrajectory goal) beside the CSV")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser(
        "check", parents=[common], help="validate scenario files without solving",
        description="Validate scenarios and report, without solving: the start error and the "
        "limits at the start, the reachability of the reference at a few instants, and "
        "singular crossings with their admissibility (when the analysis is available). Exit "
        "code 1 when there are warnings, 2 for bad input or an inadmissible crossing.",
        epilog="example: trajik check examples/scenarios/irb6_ellipse.toml")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO.toml")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser(
        "plot", parents=[common], help="re-draw the figures of a saved run",
        description="Re-draw the figures of a run directory from its trajectory.npz (replacing "
        "the PNG files, and report.html when there is one).",
        epilog="example: trajik plot runs/puma_line --figures errors,joints")
    p.add_argument("directory", metavar="DIR")
    p.add_argument("--figures", help="comma-separated figures (default: all)")
    p.add_argument("--out", help="directory for the figures (default: DIR)")
    p.add_argument("--report", action="store_true", help="also (re)write report.html")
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
    try:
        return int(args.func(args))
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
