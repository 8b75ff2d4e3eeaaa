"""The ``[scheme]``, ``[run]`` and ``[output]`` tables."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik import objectives as obj
from trajik import validation
from trajik.exceptions import InvalidScheme, ScenarioError
from trajik.integration import Tolerances
from trajik.models import Chain
from trajik.scenarios._doc import Table, library_errors, suggest, type_name
from trajik.scenarios.keys import (
    DEFAULT_FIGURES,
    DEFAULT_FORMATS,
    FIGURES,
    FORMATS,
    METHODS,
    OBJECTIVE_KEYS,
    OUTPUT_KEYS,
    PASSAGE_KEYS,
    RETIME_KEYS,
    RUN_KEYS,
    SCHEME_KEYS,
)
from trajik.scenarios.robot import q_in_si
from trajik.schemes.scheme import INVERSES, LAWS, Scheme
from trajik.singular.passage import REMEDIES, PassageSettings

__all__ = ["OutputSettings", "RetimeSettings", "RunSettings", "build_output", "build_retime",
           "build_run", "build_scheme"]

_DEG = np.pi / 180.0
#: Most samples a run may have (a typo in ``dt`` should not exhaust the memory).
MAX_SAMPLES = 5_000_000


def build_scheme(table: Table, chain: Chain, m: int, degrees: bool) -> Scheme:
    """Build the scheme a ``[scheme]`` table describes, its gains checked against the task size.

    Parameters
    ----------
    table : Table
        The ``[scheme]`` table (may be empty: scheme (11), ``Kp = 100``, ``Kd = 20``).
    chain : Chain
    m : int
        Task dimension.
    degrees : bool
        ``run.degrees``, the default unit flag of ``q_rest``.
    """
    table.allow(SCHEME_KEYS, "the scheme")
    kwargs: dict[str, Any] = {}
    if "law" in table:
        kwargs["law"] = _law(table)
    if "inverse" in table:
        kwargs["inverse"] = table.string("inverse", choices=tuple(INVERSES))
    for key, n in (("K", m), ("Kp", m), ("Kd", m), ("Kv", chain.dof)):
        if key in table:
            kwargs[key] = validation.gain(table.get(key), n, table.key(key),
                                          allow_zero=key == "Kv", error=ScenarioError)
    for key in ("damping", "threshold", "null_gain"):
        if key in table:
            kwargs[key] = table.number(key, nonnegative=True)
    if "q_rest" in table:
        kwargs["q_rest"] = q_in_si(table.get("q_rest"), table.key("q_rest"), chain,
                                   table.boolean("degrees", degrees))
    elif "degrees" in table:
        table.boolean("degrees")
    if "objectives" in table:
        kwargs["objectives"] = _objectives(table, chain, table.boolean("degrees", degrees))
    if "null_damping" in table:
        kwargs["null_damping"] = table.number("null_damping", nonnegative=True)
    if "weights" in table:
        kwargs["weights"] = table.vector("weights", chain.dof).tolist()
    if "enforce_limits" in table:
        kwargs["enforce_limits"] = table.boolean("enforce_limits")
    if "primary_rows" in table:
        kwargs["primary_rows"] = table.integer("primary_rows")
    with library_errors("scheme"):
        scheme = Scheme(**kwargs)
        assert chain.limits is not None
        scheme.packed(m, chain.dof, chain.limits.velocity)
    return scheme


def _objectives(table: Table, chain: Chain, degrees: bool) -> list[Any]:
    # [[scheme.objectives]] tables: type = "posture" | "joint-limit-avoidance" | ...
    items = table.get("objectives")
    field = table.key("objectives")
    if not isinstance(items, list):
        raise ScenarioError(field, f"must be an array of tables, not {type_name(items)}",
                            got=items, expected="[[scheme.objectives]] with type and gain")
    out: list[Any] = []
    for k, item in enumerate(items):
        if not isinstance(item, dict):
            raise ScenarioError(f"{field}[{k}]", f"must be a table, not {type_name(item)}",
                                got=item)
        entry = Table(item, f"{field}[{k}]")
        kind = entry.string("type", choices=tuple(OBJECTIVE_KEYS))
        entry.allow(("type", *OBJECTIVE_KEYS[kind]), f"a {kind} objective")
        gain = entry.number("gain", 1.0, nonnegative=True)
        with library_errors(f"scheme.objectives[{k}]"):
            if kind == "posture":
                rest = q_in_si(entry.get("q_rest"), entry.key("q_rest"), chain,
                               entry.boolean("degrees", degrees))
                out.append(obj.Posture(rest, gain))
            elif kind == "joint-limit-avoidance":
                out.append(obj.JointLimitAvoidance(gain, entry.number("zone", 0.5,
                                                                      positive=True)))
            else:
                out.append(obj.Manipulability(gain))
    return out


def _law(table: Table) -> str:
    law = table.string("law")
    try:
        Scheme(law=law)
    except InvalidScheme as exc:
        if exc.field != "scheme.law":
            raise
        hint = suggest(law, LAWS)
        raise ScenarioError(table.key("law"), "unknown law" + (
            f"; did you mean {hint!r}?" if hint else ""), got=law, expected=exc.expected) from None
    return law


@dataclass(frozen=True)
class RunSettings:
    """How the loop runs: ``dt`` (s), integrator, horizon, start state, method (SI units).

    ``q0`` is None when ``run.q0 = "ik"`` and not solved yet; ``q_guess`` is the IK guess then.
    """

    dt: float
    integrator: str
    t_start: float | None
    t_end: float | None
    q0: NDArray[np.float64] | None
    q_guess: NDArray[np.float64] | None
    qd0: NDArray[np.float64] | None
    method: str
    start_tolerance: float
    allow_start_error: bool
    degrees: bool
    passage: dict[str, Any]
    admissibility_tolerance: float | None = None
    error_tolerance: float = 1e-2

    @property
    def tolerances(self) -> Tolerances:
        """The run's :class:`~trajik.Tolerances`: start, task error, start error allowed."""
        return Tolerances(start=self.start_tolerance, task_error=self.error_tolerance,
                          allow_start_error=self.allow_start_error)

    @property
    def passage_settings(self) -> PassageSettings:
        """The generic passage's :class:`~trajik.PassageSettings` from the run's keys."""
        return PassageSettings(window=self.passage.get("passage_window"),
                               admissibility_tolerance=self.admissibility_tolerance,
                               fallback_speed=self.passage.get("fallback_speed", 1.0),
                               remedy=self.passage.get("passage_remedy", "damp"))


def build_run(table: Table, chain: Chain) -> RunSettings:
    """Read a ``[run]`` table (its ``q0`` in SI, or None for ``"ik"``)."""
    table.allow(RUN_KEYS, "the run")
    degrees = table.boolean("degrees", False)
    dt = table.number("dt", positive=True)
    integrator = table.string("integrator", "euler", choices=("euler", "rk4"))
    method = table.string("method", "clik", choices=METHODS)
    q0_raw = table.get("q0")
    q_guess = None
    if q0_raw == "ik":
        q0 = None
        q_guess = q_in_si(table.get("q_guess", [0] * chain.dof), table.key("q_guess"), chain,
                          degrees)
    elif isinstance(q0_raw, str):
        raise ScenarioError(table.key("q0"), "unknown start", got=q0_raw,
                            expected=f'a list of {chain.dof} coordinates, or "ik"')
    else:
        if "q_guess" in table:
            raise ScenarioError(table.key("q_guess"), 'only meaningful with q0 = "ik"',
                                got=table.get("q_guess"))
        q0 = q_in_si(q0_raw, table.key("q0"), chain, degrees)
    qd0 = q_in_si(table.get("qd0"), table.key("qd0"), chain, degrees) if "qd0" in table else None
    passage: dict[str, Any] = {}
    for key in PASSAGE_KEYS:
        if key in table:
            if method != "generic":
                raise ScenarioError(table.key(key), "only meaningful with method = 'generic'",
                                    got=table.get(key), expected="run.method = \"generic\"")
            passage[key] = (table.string(key, choices=REMEDIES) if key == "passage_remedy"
                            else table.number(key, positive=True))
    return RunSettings(
        dt=dt, integrator=integrator, t_start=table.optional_number("t_start"),
        t_end=table.optional_number("t_end"), q0=q0, q_guess=q_guess, qd0=qd0, method=method,
        start_tolerance=table.number("start_tolerance", 1e-6, positive=True),
        allow_start_error=table.boolean("allow_start_error", False), degrees=degrees,
        passage=passage, admissibility_tolerance=passage.get("admissibility_tolerance"),
        error_tolerance=table.number("error_tolerance", 1e-2, positive=True))


@dataclass(frozen=True)
class OutputSettings:
    """What a run writes: ``directory`` (None: the CLI decides), formats, figures, report.

    ``degrees``: ``trajectory.csv`` gives revolute coordinates in degrees (SI otherwise).
    """

    directory: str | None
    formats: tuple[str, ...]
    figures: tuple[str, ...]
    report: bool
    degrees: bool = False


def build_output(table: Table) -> OutputSettings:
    """Read an ``[output]`` table."""
    table.allow(OUTPUT_KEYS, "the output")
    directory = table.string("directory") if "directory" in table else None
    if directory is not None and not directory.strip():
        raise ScenarioError(table.key("directory"), "must not be empty", got=directory)
    return OutputSettings(
        directory=directory,
        formats=tuple(table.strings("formats", list(DEFAULT_FORMATS), choices=FORMATS,
                                    unique=True)),
        figures=tuple(table.strings("figures", list(DEFAULT_FIGURES), choices=FIGURES,
                                   unique=True)),
        report=table.boolean("report", True),
        degrees=table.boolean("degrees", False))


@dataclass(frozen=True)
class RetimeSettings:
    """Joint limits to re-time the solved trajectory within (:func:`trajik.timing.retime`).

    ``velocity`` and ``acceleration`` are ``"robot"`` (the chain's own limits) or one positive
    value per coordinate (SI: rad/s, m/s; rad/s², m/s²); ``dt`` the result's sampling time
    (None: the run's).
    """

    velocity: str | tuple[float, ...]
    acceleration: str | tuple[float, ...]
    dt: float | None = None


def build_retime(table: Table, chain: Chain) -> RetimeSettings | None:
    """Read a ``[retime]`` table (None when the scenario has none)."""
    if not table.data:
        return None
    table.allow(RETIME_KEYS, "the re-timing")
    limits: dict[str, str | tuple[float, ...]] = {}
    for key in ("velocity", "acceleration"):
        value = table.get(key, "robot")
        field = table.key(key)
        expected = f'"robot", a number > 0 or {chain.dof} numbers > 0 (SI units)'
        if isinstance(value, str):
            if value != "robot":
                raise ScenarioError(field, "unknown limit", got=value, expected=expected)
            if getattr(chain.limits, key, None) is None:
                raise ScenarioError(field, f"the robot has no {key} limits", got=value,
                                    expected=f"{chain.dof} numbers > 0 (SI units)")
            limits[key] = value
            continue
        values = value if isinstance(value, list) else [value] * chain.dof
        if len(values) != chain.dof:
            raise ScenarioError(field, "has the wrong length", got=len(values),
                                expected=expected)
        numbers = []
        for i, v in enumerate(values):
            where = f"{field}[{i}]" if isinstance(value, list) else field
            number = validation.real(v, where, error=ScenarioError)
            if number <= 0:
                raise ScenarioError(where, "limits must be positive", got=v,
                                    expected=expected)
            numbers.append(number)
        limits[key] = tuple(numbers)
    return RetimeSettings(velocity=limits["velocity"], acceleration=limits["acceleration"],
                          dt=table.optional_number("dt", positive=True))
