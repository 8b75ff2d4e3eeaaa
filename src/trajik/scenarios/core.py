"""A scenario: one TOML document validated into the library's objects, and solved."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik.exceptions import ScenarioError
from trajik.kinematics.tasks import Task
from trajik.models import Chain
from trajik.results.trajectory import JointTrajectory
from trajik.scenarios._doc import SECTIONS, Table, library_errors, parse_toml, read_text
from trajik.scenarios.reference import build_reference
from trajik.scenarios.robot import build_chain
from trajik.scenarios.settings import (
    MAX_SAMPLES,
    OutputSettings,
    RetimeSettings,
    RunSettings,
    build_output,
    build_retime,
    build_run,
    build_scheme,
)
from trajik.scenarios.task import build_task
from trajik.schemes import Scheme, solve_ik
from trajik.singular.inversion import normal_form_trajectory
from trajik.tracking import time_grid, track

__all__ = ["Scenario", "load_scenario", "parse_scenario", "solve"]

_TOP_KEYS = ("name", "description", *SECTIONS)
_DEG = np.pi / 180.0


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario: the objects :func:`trajik.tracking.track` takes, and the outputs.

    Attributes
    ----------
    name : str
        The ``name`` key, else the file's stem.
    description : str
    document : dict
        The parsed TOML, as written (stored in ``summary.json``).
    source : Path or None
        The file it was read from.
    chain, task, reference, scheme
        The library objects built from ``[robot]``, ``[task]``, ``[reference]``, ``[scheme]``.
    run : RunSettings
        With ``q0`` resolved (solved by IK when ``run.q0 = "ik"``), SI units.
    output : OutputSettings
    t_start, t_end : float
        The horizon, s.
    start_error : float
        ``||x_d(t_start) − f(q0)||``.
    ik_note : str
        How ``q0`` was solved, when ``run.q0 = "ik"``.
    text : str
        The TOML text as written, when read from a file.
    retime : RetimeSettings or None
        ``[retime]``: the solved trajectory is re-timed within these joint limits.
    """

    name: str
    description: str
    document: dict[str, Any]
    source: Path | None
    chain: Chain
    task: Task
    reference: Any
    scheme: Scheme
    run: RunSettings
    output: OutputSettings
    t_start: float
    t_end: float
    start_error: float
    ik_note: str = field(default="")
    text: str = field(default="", repr=False)
    retime: RetimeSettings | None = None

    @property
    def q0(self) -> NDArray[np.float64]:
        """The start configuration (rad, m)."""
        assert self.run.q0 is not None
        return self.run.q0

    @property
    def samples(self) -> int:
        """Number of samples of the run."""
        return round((self.t_end - self.t_start) / self.run.dt) + 1


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : str or Path
        A ``.toml`` file; relative paths inside it (``robot.urdf``, ``reference.path``) are
        resolved against its directory.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming the dotted TOML key at fault (or ``line N, column M`` for malformed TOML).

    Examples
    --------
    >>> from pathlib import Path
    >>> scenario = load_scenario(Path("examples/scenarios/puma_line.toml"))  # doctest: +SKIP
    >>> scenario.chain.name, scenario.samples  # doctest: +SKIP
    ('puma560_arm', 501)
    """
    file = Path(path)
    text = read_text(file)
    return replace(parse_scenario(parse_toml(text), source=file), text=text)


def parse_scenario(document: Mapping[str, Any], *, source: Path | None = None,
                   base_dir: Path | None = None, name: str | None = None) -> Scenario:
    """Validate a scenario document (a parsed TOML ``dict``) into a :class:`Scenario`.

    Parameters
    ----------
    document : mapping
        Tables ``robot``, ``task``, ``reference``, ``scheme``, ``run``, ``output``.
    source : Path, optional
        The file it came from (its stem is the default name, its directory the ``base_dir``).
    base_dir : Path, optional
        Directory for relative paths; the current directory by default.
    name : str, optional
        Overrides the document's ``name``.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming the dotted TOML key at fault; errors the library raises while building the
        objects are re-raised with the key they came from.
    """
    if not isinstance(document, Mapping):
        raise ScenarioError("scenario", "must be a table of tables", got=type(document).__name__,
                            expected="[robot], [reference], [run], ...")
    top = Table(document, "")
    top.allow(_TOP_KEYS, "a scenario")
    base = base_dir if base_dir is not None else (source.parent if source else Path("."))
    title = name or (top.string("name") if "name" in top else (
        source.stem if source else "scenario"))
    description = top.string("description", "")
    chain = build_chain(Table.child(top, "robot", required=True), base)
    run_table = Table.child(top, "run", required=True)
    run = build_run(run_table, chain)
    ref_table = Table.child(top, "reference", required=True)
    task = build_task(Table.child(top, "task"), chain.dof,
                      "pose" if "orientation" in ref_table else "position")
    reference = build_reference(ref_table, chain, run.q0, base)
    if "orientation" in ref_table and task.orientation == "none":
        raise ScenarioError("reference.orientation", f"would be ignored by a {task.name!r} task",
                            expected="task.type = 'pose' or 'euler', or no orientation")
    t0, t1 = _horizon(run, reference)
    with library_errors("reference"):
        x_start = task.adapt(reference.sample([t0])).x[0]
    scheme = build_scheme(Table.child(top, "scheme"), chain, task.m, run.degrees)
    output = build_output(Table.child(top, "output"))
    retime = build_retime(Table.child(top, "retime"), chain)
    note = ""
    if run.q0 is None:
        run, note = _solve_start(run, chain, task, x_start)
    q0 = run.q0
    assert q0 is not None
    with library_errors("run", "run.q0"):
        start = task.evaluate(chain, q0, x_ref=x_start)
    start_error = float(np.linalg.norm(start.e))
    if start_error > run.start_tolerance and not run.allow_start_error:
        shown = np.where(chain.is_prismatic, q0, q0 / _DEG) if run.degrees else q0
        raise ScenarioError(
            "run.q0", f"the start is unreachable: f(q0) is {start_error:.3g} from the reference "
            f"start x_d({t0:g} s) (tolerance {run.start_tolerance:g})",
            got=[round(float(v), 6) for v in shown],
            expected='a configuration on the reference start, run.q0 = "ik" to solve for one, '
            "or run.allow_start_error = true")
    if run.method == "normal-form":
        _check_normal_form(chain, task)
    return Scenario(name=title, description=description, document=dict(document),
                    source=source, chain=chain, task=task, reference=reference, scheme=scheme,
                    run=run, output=output, t_start=t0, t_end=t1, start_error=start_error,
                    ik_note=note, retime=retime)


def _horizon(run: RunSettings, reference: Any) -> tuple[float, float]:
    t0 = run.t_start if run.t_start is not None else float(reference.t_start)
    t1 = run.t_end if run.t_end is not None else float(reference.t_end)
    if not t1 > t0:
        raise ScenarioError("run.t_end", "must be after the start of the run", got=t1,
                            expected=f"> {t0:g} s (set run.t_end, or a reference with a "
                            "duration)")
    if (t1 - t0) / run.dt > MAX_SAMPLES:
        raise ScenarioError("run.dt", f"gives too many samples over {t1 - t0:g} s",
                            got=run.dt, expected=f"at most {MAX_SAMPLES} samples")
    with library_errors("run"):
        time_grid(t0, t1, run.dt)
    return t0, t1


def _solve_start(run: RunSettings, chain: Chain, task: Task,
                 x_start: NDArray[np.float64]) -> tuple[RunSettings, str]:
    assert run.q_guess is not None
    with library_errors("run", "run.q_guess"):
        sol = solve_ik(chain, task, x_start, run.q_guess)
    if not sol.success:
        raise ScenarioError("run.q0", f"inverse kinematics did not reach the reference start "
                            f"({sol.reason})", got=f"residual {sol.residual:.3g}",
                            expected="a closer run.q_guess, or a reachable reference start")
    note = f"q0 solved by inverse kinematics in {sol.iterations} iterations " \
           f"(residual {sol.residual:.2g})"
    return replace(run, q0=sol.q), note


def _check_normal_form(chain: Chain, task: Task) -> None:
    """The normal form solves the IRb-6 in its chart (3): refuse anything else."""
    from trajik import presets

    irb6, chart = presets.irb6_on_track(), presets.irb6_chart()
    probe = np.array([[0.3, 0.4, 1.2, 0.1, 0.2, -0.3], [1.1, -0.7, 1.6, -0.4, -0.5, 0.9]])
    same_robot = chain.dof == 6 and np.allclose(chain.fk(probe), irb6.fk(probe), atol=1e-12)
    if not same_robot:
        raise ScenarioError("run.method", "'normal-form' solves the IRb-6 on a track only",
                            got=chain.name, expected="robot.preset = 'irb6', or method 'clik' "
                            "or 'generic'")
    if task.describe()["coordinates"] != chart.describe()["coordinates"] or not np.allclose(
            task.value(chain, probe), chart.value(irb6, probe), atol=1e-12):
        raise ScenarioError("run.method", "'normal-form' needs the IRb-6 chart (3) as task",
                            got=task.name, expected="task.type = 'chart', task.chart = 'irb6'")


def solve(scenario: Scenario) -> JointTrajectory:
    """Solve the scenario with its ``run.method``, then re-time it when it has ``[retime]``.

    ``"clik"`` and ``"generic"`` call :func:`trajik.tracking.track` (``passage=True`` for the
    generic singular passage); ``"normal-form"`` the IRb-6 normal-form solver on the grid
    ``t_start + k dt`` (it needs no scheme and no integrator: it is exact). ``[retime]``
    passes the result through :func:`trajik.timing.retime` (the ``timing`` extra).

    Returns
    -------
    JointTrajectory

    Raises
    ------
    ScenarioError
        For errors the solver reports about the input (named by TOML key).
    """
    traj = _solved(scenario)
    settings = scenario.retime
    if settings is None:
        return traj
    from trajik.timing import retime

    with library_errors("retime", "retime"):
        return retime(traj, scenario.chain, scenario.reference, task=scenario.task,
                      velocity=settings.velocity if isinstance(settings.velocity, str)
                      else np.array(settings.velocity),
                      acceleration=settings.acceleration
                      if isinstance(settings.acceleration, str)
                      else np.array(settings.acceleration), dt=settings.dt)


def _solved(scenario: Scenario) -> JointTrajectory:
    run = scenario.run
    common: dict[str, Any] = dict(q0=scenario.q0, dt=run.dt, task=scenario.task,
                                  t_start=scenario.t_start, t_end=scenario.t_end)
    with library_errors("run", "run"):
        if run.method == "normal-form":
            t = time_grid(scenario.t_start, scenario.t_end, run.dt)
            return normal_form_trajectory(scenario.reference, t, chain=scenario.chain)
        passage = run.passage_settings if run.method == "generic" else False
        return track(scenario.chain, scenario.reference, scenario.scheme, qd0=run.qd0,
                     integrator=run.integrator,  # type: ignore[arg-type]
                     tolerances=run.tolerances, passage=passage, **common)
