"""What a scenario run writes: trajectory files, summary, figures and the HTML report."""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trajik import __version__, _files
from trajik.exceptions import InvalidInput, ScenarioError, TrajikError
from trajik.models import Chain
from trajik.results.events import Event
from trajik.results.report import write_report
from trajik.results.trajectory import JointTrajectory
from trajik.scenarios._doc import Table, json_safe
from trajik.scenarios.core import Scenario, solve
from trajik.scenarios.keys import DEFAULT_FIGURES, FIGURES
from trajik.scenarios.robot import build_chain

__all__ = ["RunOutcome", "check_directory", "draw_figures", "output_names", "redraw",
           "run_scenario", "write_outputs"]


@dataclass(frozen=True)
class RunOutcome:
    """What :func:`run_scenario` produced: the trajectory, the files written, the timings (s)."""

    trajectory: JointTrajectory
    files: tuple[Path, ...]
    timings: dict[str, float]


def write_outputs(scenario: Scenario, traj: JointTrajectory, directory: str | Path, *,
                  overwrite: bool = False,
                  timings: Mapping[str, float] | None = None) -> tuple[Path, ...]:
    """Write the outputs ``[output]`` asks for into ``directory``, and its manifest last.

    ``trajectory.csv``, ``trajectory.npz``, ``summary.json`` (with the scenario, the trajik
    version and the timings), ``trajectory.ros2.yaml`` and ``goal.ros2.yaml`` (ROS 2's
    ``JointTrajectory`` and a ``FollowJointTrajectory`` goal), the figures (``errors.png``,
    ``joints.png``, ``sigma.png``), ``report.html`` (self-contained) and the manifest
    :data:`trajik._files.MANIFEST` listing them with their sizes and hashes. Each file is
    written whole or not at all; a directory without the manifest holds an interrupted run.

    With ``overwrite`` the files an earlier run listed in its manifest are removed first (see
    :func:`trajik._files.claim_directory`); other files are never touched.

    Returns
    -------
    tuple of Path
        The files written (the manifest not included).

    Raises
    ------
    InvalidInput
        Naming ``output.directory`` when the directory is not empty and ``overwrite`` is False,
        when it would replace a file trajik did not write, or is a file.
    """
    out = Path(directory)
    _files.claim_directory(out, output_names(scenario), overwrite=overwrite,
                           field="output.directory", error=ScenarioError)
    opts = scenario.output
    files: list[Path] = []
    tic = time.perf_counter()
    if "csv" in opts.formats:
        files.append(traj.to_csv(out / "trajectory.csv", overwrite, degrees=opts.degrees))
    if "npz" in opts.formats:
        files.append(traj.to_npz(out / "trajectory.npz", overwrite))
    if "ros2" in opts.formats:
        files.append(traj.to_ros2_yaml(out / "trajectory.ros2.yaml", overwrite=overwrite))
        files.append(traj.to_ros2_yaml(out / "goal.ros2.yaml", goal=True, drop_start=True,
                                       overwrite=overwrite))
    figures = draw_figures(traj, out, opts.figures, overwrite, scenario.name, scenario.chain)
    files += figures.values()
    all_timings = {**traj.info.get("timings", {}), **(timings or {}),
                   "outputs_s": time.perf_counter() - tic}
    extra = {"scenario_name": scenario.name, "scenario": json_safe(scenario.document),
             "source": None if scenario.source is None else str(scenario.source),
             "method": scenario.run.method, "trajik_version": __version__,
             "timings": all_timings}
    if scenario.ik_note:
        extra["start"] = scenario.ik_note
    if "json" in opts.formats:
        files.append(traj.write_summary(out / "summary.json", overwrite, extra=extra))
    if opts.report:
        summary = {**traj.summary(), **extra}
        files.append(write_report(out / "report.html", traj, title=scenario.name,
                                  figures=figures, summary=summary,
                                  scenario=scenario.text or extra["scenario"],
                                  description=scenario.description, overwrite=overwrite))
    _files.write_manifest(out, files, extra={"trajik_version": __version__,
                                             "scenario_name": scenario.name})
    return tuple(files)


def output_names(scenario: Scenario) -> tuple[str, ...]:
    """The names of the files :func:`write_outputs` writes for ``scenario`` (manifest aside)."""
    opts = scenario.output
    names = [f"trajectory.{ext}" for ext in ("csv", "npz") if ext in opts.formats]
    if "ros2" in opts.formats:
        names += ["trajectory.ros2.yaml", "goal.ros2.yaml"]
    names += [f"{n}.png" for n in opts.figures]
    if "json" in opts.formats:
        names.append("summary.json")
    if opts.report:
        names.append("report.html")
    return tuple(names)


def draw_figures(traj: JointTrajectory, directory: Path, names: tuple[str, ...],
                 overwrite: bool, title: str = "", chain: Chain | None = None) -> dict[str, Path]:
    """Draw the named figures (:data:`~trajik.scenarios.keys.FIGURES`) as PNG files.

    ``"postures"`` and ``"limits"`` need the ``chain`` and are skipped without it.

    Returns
    -------
    dict of str to Path
        Figure name -> file, in the order asked.
    """
    from trajik.results import plots
    from trajik.results.postures import plot_postures

    out: dict[str, Path] = {}
    for name in names:
        path = directory / f"{name}.png"
        if name == "errors":
            out[name] = plots.plot_errors(traj, path, overwrite,
                                          title=f"{title}: a) ||e||, b) ||edot||" if title
                                          else None)
        elif name == "joints":
            out[name] = plots.plot_joints(traj, path, overwrite=overwrite)
        elif name == "sigma":
            out[name] = plots.plot_sigma(traj, path, overwrite)
        elif name == "limits" and chain is not None:
            assert chain.limits is not None
            out[name] = plots.plot_limits(traj, chain.limits.lower, chain.limits.upper, path,
                                          overwrite)
        elif name == "postures" and chain is not None:
            out[name] = plot_postures(chain, traj, path, overwrite=overwrite,
                                      title=f"{title}: postures" if title else None)
    return out


def check_directory(directory: Path, overwrite: bool, field: str = "output.directory",
                    names: tuple[str, ...] = ()) -> None:
    """Refuse ``directory`` unless a run writing ``names`` may use it; nothing is changed.

    See :func:`trajik._files.claim_directory`: an existing, non-empty directory needs
    ``overwrite``, and even then no file trajik did not write is replaced.
    """
    _files.claim_directory(directory, names, overwrite=overwrite, field=field, clear=False,
                           error=ScenarioError)


def run_scenario(scenario: Scenario, directory: str | Path, *,
                 overwrite: bool = False) -> RunOutcome:
    """Solve a scenario and write its outputs into ``directory``.

    Parameters
    ----------
    scenario : Scenario
    directory : str or Path
        Created if needed; an existing non-empty directory needs ``overwrite=True``.
    overwrite : bool
        Replace files of an earlier run.

    Returns
    -------
    RunOutcome
    """
    out = Path(directory)
    check_directory(out, overwrite, names=output_names(scenario))
    tic = time.perf_counter()
    traj = solve(scenario)
    solve_s = time.perf_counter() - tic
    files = write_outputs(scenario, traj, out, overwrite=overwrite,
                          timings={"solve_s": solve_s})
    return RunOutcome(traj, files, {"solve_s": solve_s,
                                    "total_s": time.perf_counter() - tic})


def _chain_of_run(summary: Mapping[str, Any]) -> Chain | None:
    """The robot of a saved run, rebuilt from the scenario in its summary (None if it cannot)."""
    scenario = summary.get("scenario")
    if not isinstance(scenario, dict) or not isinstance(scenario.get("robot"), dict):
        return None
    source = summary.get("source")
    base = Path(source).parent if isinstance(source, str) else Path(".")
    try:
        return build_chain(Table(scenario["robot"], "robot"), base)
    except TrajikError:
        return None


def _event(d: Mapping[str, Any]) -> Event:
    fields = {k: d[k] for k in Event._fields if k in d}
    fields["value"] = float("nan") if fields.get("value") is None else fields["value"]
    return Event(**fields)


def redraw(run_dir: str | Path, names: tuple[str, ...] = DEFAULT_FIGURES,
           out: str | Path | None = None, report: bool = False,
           overwrite: bool = False) -> tuple[Path, ...]:
    """Re-draw the figures of a saved run from its ``trajectory.npz`` (``trajik plot``).

    Parameters
    ----------
    run_dir : str or Path
        A directory written by :func:`run_scenario` (with the ``npz`` format).
    names : tuple of str
        Figures among :data:`~trajik.scenarios.keys.FIGURES`; ``"postures"`` rebuilds the
        robot from the scenario stored in ``summary.json``.
    out : str or Path, optional
        Where to draw (``run_dir`` by default, whose own figures are replaced). Another
        directory follows the rule of a run's: when not empty it needs ``overwrite``, and
        only files trajik wrote there (its manifest) are replaced.
    report : bool
        Also write ``report.html`` (it is always refreshed when one exists in ``out``).
    overwrite : bool
        ``--force``: replace trajik's files in a non-empty ``out``.

    Returns
    -------
    tuple of Path
        The files written.

    Raises
    ------
    InvalidInput
        ``DIR`` without a readable ``trajectory.npz`` (or one changed since the run wrote
        it), an unknown figure (``--figures``), or an ``--out`` that may not be written.
    """
    run = Path(run_dir)
    npz = run / "trajectory.npz"
    if not npz.is_file():
        raise InvalidInput("DIR", "has no trajectory.npz", got=str(run),
                           expected="a directory written by 'trajik run' (output.formats with "
                           "'npz')")
    _files.verify(run, "trajectory.npz")
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise InvalidInput("--figures", "unknown figure", got=unknown[0],
                           expected="comma-separated names among " + ", ".join(FIGURES))
    try:
        traj = JointTrajectory.from_npz(npz)
    except InvalidInput as exc:
        raise InvalidInput("DIR", f"trajectory.npz cannot be read ({exc.problem})",
                           got=str(npz)) from None
    summary = _summary_of_run(run)
    if summary.get("events") and not traj.events:  # trajectory.npz does not keep them
        traj = dataclasses.replace(traj, events=tuple(_event(e) for e in summary["events"]))
    chain = _chain_of_run(summary) if "postures" in names else None
    if "postures" in names and chain is None:
        raise InvalidInput("--figures", "postures need the robot, which the run's summary.json "
                           "does not describe", got="postures", expected="a run of 'trajik run'")
    target = Path(out) if out is not None else run
    own_run = target.exists() and target.resolve() == run.resolve()
    writes = report or (target / "report.html").exists()
    written = (*(f"{n}.png" for n in names), *(("report.html",) if writes else ()))
    # the run's own figures are trajik's; another directory is claimed like a run's
    _files.claim_directory(target, written, overwrite=overwrite or own_run, field="--out",
                           clear=False)
    target.mkdir(parents=True, exist_ok=True)
    title = str(summary.get("scenario_name", run.name))
    figures = draw_figures(traj, target, names, overwrite=True, title=title, chain=chain)
    files = list(figures.values())
    if writes:
        shown = {n: target / f"{n}.png" for n in FIGURES if (target / f"{n}.png").is_file()}
        files.append(write_report(target / "report.html", traj, title=title, figures=shown,
                                  summary={**traj.summary(), **summary} if summary else None,
                                  scenario=summary.get("scenario"), overwrite=True))
    _files.add_to_manifest(target, files)
    return tuple(files)


def _summary_of_run(run: Path) -> dict[str, Any]:
    """The run's ``summary.json`` as a dict (empty without one), or a named error if damaged."""
    summary_file = run / "summary.json"
    if not summary_file.is_file():
        return {}
    try:
        summary = json.loads(_files.read_text(summary_file, "DIR"))
    except json.JSONDecodeError:
        raise InvalidInput("DIR", "summary.json is damaged (not JSON)",
                           got=str(summary_file)) from None
    if not isinstance(summary, dict):
        raise InvalidInput("DIR", "summary.json is damaged (not a JSON object)",
                           got=str(summary_file))
    return summary
