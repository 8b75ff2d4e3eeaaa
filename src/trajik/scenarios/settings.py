"""The ``[scheme]``, ``[run]`` and ``[output]`` tables."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik.exceptions import InvalidScheme, ScenarioError
from trajik.models import Chain
from trajik.scenarios._doc import Table, as_number, library_errors, suggest, type_name
from trajik.scenarios.robot import q_in_si
from trajik.schemes.scheme import INVERSES, LAWS, Scheme
from trajik.singular.passage import REMEDIES

__all__ = ["DEFAULT_FIGURES", "FIGURES", "FORMATS", "METHODS", "OutputSettings", "RunSettings",
           "build_output", "build_run", "build_scheme"]

SCHEME_KEYS = ("law", "inverse", "K", "Kp", "Kd", "Kv", "damping", "threshold", "null_gain",
               "q_rest", "degrees")
RUN_KEYS = ("dt", "integrator", "t_start", "t_end", "q0", "q_guess", "qd0", "degrees",
            "method", "start_tolerance", "allow_start_error", "passage_window",
            "admissibility_tolerance", "fallback_speed", "passage_remedy")
#: Keys of the generic singular passage (``method = "generic"``).
PASSAGE_KEYS = ("passage_window", "admissibility_tolerance", "fallback_speed", "passage_remedy")
OUTPUT_KEYS = ("directory", "formats", "figures", "report", "degrees")
METHODS = ("clik", "normal-form", "generic")
FORMATS = ("csv", "npz", "json")
#: Figures a run can draw: :mod:`trajik.results.plots` (errors, joints, sigma) and
#: :func:`trajik.results.postures.plot_postures`.
FIGURES = ("errors", "joints", "sigma", "postures")
#: Figures drawn when ``output.figures`` is not given.
DEFAULT_FIGURES = ("errors", "joints", "sigma")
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
            kwargs[key] = _gain(table, key, n, allow_zero=key == "Kv")
    for key in ("damping", "threshold", "null_gain"):
        if key in table:
            kwargs[key] = table.number(key, nonnegative=True)
    if "q_rest" in table:
        kwargs["q_rest"] = q_in_si(table.get("q_rest"), table.key("q_rest"), chain,
                                   table.boolean("degrees", degrees))
    elif "degrees" in table:
        table.boolean("degrees")
    with library_errors("scheme"):
        scheme = Scheme(**kwargs)
        assert chain.limits is not None
        scheme.packed(m, chain.dof, chain.limits.velocity)
    return scheme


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


def _gain(table: Table, key: str, n: int, allow_zero: bool) -> Any:
    value = table.get(key)
    field = table.key(key)
    sign = "non-negative" if allow_zero else "positive"
    expected = f"a number > {'=' if allow_zero else ''}0 or a list of {n} (a diagonal gain)"
    values = value if isinstance(value, list) else [value]
    if isinstance(value, list) and len(value) != n:
        raise ScenarioError(field, "has the wrong length", got=len(value), expected=expected)
    for i, v in enumerate(values):
        where = f"{field}[{i}]" if isinstance(value, list) else field
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ScenarioError(where, f"must be a number or a list of numbers, not "
                                f"{type_name(v)}", got=v, expected=expected)
        number = as_number(v, where)
        if number < 0 or (number == 0 and not allow_zero):
            raise ScenarioError(where, f"gains must be {sign}", got=v, expected=expected)
    return [float(v) for v in value] if isinstance(value, list) else float(value)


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
        passage=passage, admissibility_tolerance=passage.get("admissibility_tolerance"))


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
        formats=tuple(table.strings("formats", list(FORMATS), choices=FORMATS, unique=True)),
        figures=tuple(table.strings("figures", list(DEFAULT_FIGURES), choices=FIGURES,
                                   unique=True)),
        report=table.boolean("report", True),
        degrees=table.boolean("degrees", False))
