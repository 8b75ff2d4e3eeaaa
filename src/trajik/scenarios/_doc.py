"""Reading a scenario document: typed look-ups that name the dotted TOML key on failure.

A :class:`Table` wraps one TOML table (a ``dict``) and its dotted path. Its getters check the type
and shape of a value before any library object sees it, so that a wrong value is reported as
``scheme.Kp: must be a number or a list of numbers (got 'fast')`` and never as a traceback.
:func:`library_errors` renames the fields of errors the library raises while building objects
(``Line.end``, ``dh.a``, ``q0``) to the TOML keys they came from.
"""

from __future__ import annotations

import datetime as _dt
import difflib
import math
import re
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trajik import validation
from trajik.exceptions import InvalidInput, ScenarioError, TrajikError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["MISSING", "Table", "json_safe", "library_errors", "parse_toml", "read_text",
           "suggest", "type_name"]

MISSING: Any = object()
SECTIONS = ("robot", "task", "reference", "scheme", "run", "output", "retime")
_TOML_POSITION = re.compile(r"\(at line (\d+), column (\d+)\)")
_CLASS_PREFIX = re.compile(r"^[A-Z]\w*(\.through)?\.")
_LEADING_FIELD = re.compile(r"^([A-Za-z_][\w.\[\]-]*): (.*)$", re.DOTALL)


def type_name(value: Any) -> str:
    """The TOML name of a value's type, for messages."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, (list, tuple)):
        return "an array"
    if isinstance(value, (_dt.date, _dt.time)):
        return "a date/time"
    return type(value).__name__


def suggest(key: str, valid: Iterable[str]) -> str | None:
    """The valid key closest to ``key`` (case-insensitive), or None."""
    options = list(valid)
    lowered = {k.lower(): k for k in options}
    if key.lower() in lowered:
        return lowered[key.lower()]
    prefixed = [k for low, k in lowered.items() if len(key) >= 3 and low.startswith(key.lower())]
    if len(prefixed) == 1:
        return prefixed[0]
    close = difflib.get_close_matches(key.lower(), list(lowered), n=1, cutoff=0.6)
    return lowered[close[0]] if close else None


def read_text(path: Path) -> str:
    """The text of a scenario file; a missing or unreadable file is a :class:`ScenarioError`."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError("scenario", "file not found", got=str(path),
                            expected="a path to a .toml scenario") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("scenario", f"cannot read the file ({exc})", got=str(path)) from None


def parse_toml(text: str) -> dict[str, Any]:
    """Parse TOML text, reporting a syntax error with its line and the offending line's text."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = str(exc)
        match = _TOML_POSITION.search(message)
        problem = _TOML_POSITION.sub("", message).strip().rstrip(".")
        if match is None:
            raise ScenarioError("toml", f"malformed TOML: {problem}") from None
        line, column = int(match.group(1)), int(match.group(2))
        lines = text.splitlines()
        got = lines[line - 1].strip() if 0 < line <= len(lines) else MISSING
        kwargs: dict[str, Any] = {} if got is MISSING else {"got": got}
        raise ScenarioError(f"line {line}, column {column}", f"malformed TOML: {problem}",
                            expected="valid TOML, e.g. key = value", **kwargs) from None


def json_safe(value: Any) -> Any:
    """A copy of a parsed TOML document that :func:`json.dumps` writes as strict JSON."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, (_dt.date, _dt.time)):
        return value.isoformat()
    return value


def rename_field(field: str, section: str, aliases: Mapping[str, str] | None = None) -> str:
    """Map a library error's field to the TOML key of ``section`` it came from."""
    field = _CLASS_PREFIX.sub("", field)
    field = (aliases or {}).get(field, field)
    if field.startswith("chain."):
        field = field[len("chain."):]
    if field in SECTIONS or any(field.startswith(s + ".") for s in SECTIONS):
        return field
    return f"{section}.{field}" if field else section


def _renamed(exc: TrajikError, section: str, default_field: str,
             aliases: Mapping[str, str] | None) -> ScenarioError:
    if isinstance(exc, InvalidInput):
        field, tail = exc.field, str(exc)[len(exc.field):]
        if field.lower().endswith(".csv"):  # "<file>.csv" (sampled data, whole file)
            field, tail = "path", f": {field}{tail}"
        elif ": " in field:  # "<file>.csv: line 4, column 't'" (sampled data)
            name, where = field.split(": ", 1)
            if where in ("columns", "time_column"):
                field, tail = where, tail[:2] + f"{name}: " + tail[2:]
            else:
                field, tail = "path", f": {name}, {where}{tail}"
        new = rename_field(field, section, aliases)
        err = ScenarioError(new, exc.problem)
        err.got, err.expected = exc.got, exc.expected
        err.args = (new + tail,)
        return err
    message = str(exc)
    match = _LEADING_FIELD.match(message)
    if match:
        return ScenarioError(rename_field(match.group(1), section, aliases), match.group(2))
    return ScenarioError(default_field, message)


@contextmanager
def library_errors(section: str, default_field: str | None = None,
                   aliases: Mapping[str, str] | None = None) -> Iterator[None]:
    """Re-raise the library's errors inside the block as :class:`ScenarioError` of TOML keys.

    Parameters
    ----------
    section : str
        The TOML table being built (``"reference"``); library fields are prefixed with it.
    default_field : str, optional
        Field of errors that name none (a :class:`~trajik.exceptions.StartMismatch`).
    aliases : mapping, optional
        Library field -> key in ``section``, where the names differ (``"R0"`` -> ``"start"``).
    """
    try:
        yield
    except ScenarioError:
        raise
    except TrajikError as exc:
        raise _renamed(exc, section, default_field or section, aliases) from exc


class Table:
    """One table of a scenario document with typed, key-naming getters.

    Parameters
    ----------
    data : mapping
        The table as parsed.
    path : str
        Its dotted path, e.g. ``"robot.dh"`` (``""`` for the document itself).
    """

    def __init__(self, data: Mapping[str, Any], path: str) -> None:
        self.data = data
        self.path = path

    @classmethod
    def child(cls, parent: Table, key: str, required: bool = False) -> Table:
        """The sub-table ``key`` of ``parent`` (empty when absent and not ``required``)."""
        value = parent.get(key, MISSING if required else {})
        if not isinstance(value, Mapping):
            raise ScenarioError(parent.key(key), "must be a table", got=value,
                                expected=f"[{parent.key(key)}] or {key} = {{ ... }}")
        return cls(value, parent.key(key))

    def key(self, key: str) -> str:
        """The dotted name of ``key`` in this table."""
        return f"{self.path}.{key}" if self.path else key

    def __contains__(self, key: str) -> bool:
        return key in self.data

    def allow(self, keys: Iterable[str], what: str | None = None) -> None:
        """Refuse any key not in ``keys``, suggesting the closest valid one.

        Parameters
        ----------
        keys : iterable of str
            The valid keys of this table.
        what : str, optional
            What the table is, for the message, e.g. ``"a 'line' reference"``.
        """
        valid = list(keys)
        for key in self.data:
            if key in valid:
                continue
            hint = suggest(str(key), valid)
            problem = f"unknown key{f' for {what}' if what else ''}"
            if hint is not None:
                problem += f"; did you mean {hint!r}?"
            raise ScenarioError(self.key(str(key)), problem, got=str(key),
                                expected="one of " + ", ".join(valid))

    def get(self, key: str, default: Any = MISSING) -> Any:
        """The raw value of ``key``; a missing key without ``default`` is an error."""
        if key in self.data:
            return self.data[key]
        if default is MISSING:
            raise ScenarioError(self.key(key), "is required", expected=_REQUIRED_HINT.get(
                key, "a value"))
        return default

    def string(self, key: str, default: Any = MISSING,
               choices: Sequence[str] | None = None) -> str:
        """A string, optionally one of ``choices`` (the closest is suggested)."""
        value = self.get(key, default)
        if not isinstance(value, str):
            raise ScenarioError(self.key(key), f"must be a string, not {type_name(value)}",
                                got=value, expected=_choices(choices) if choices else "a string")
        if choices is not None and value not in choices:
            hint = suggest(value, choices)
            problem = "unknown value" + (f"; did you mean {hint!r}?" if hint else "")
            raise ScenarioError(self.key(key), problem, got=value, expected=_choices(choices))
        return value

    def boolean(self, key: str, default: Any = MISSING) -> bool:
        """A boolean (``true``/``false``)."""
        value = self.get(key, default)
        if not isinstance(value, bool):
            raise ScenarioError(self.key(key), f"must be true or false, not {type_name(value)}",
                                got=value)
        return value

    def number(self, key: str, default: Any = MISSING, *, positive: bool = False,
               nonnegative: bool = False, allow_inf: bool = False) -> float:
        """A finite float (integers accepted), optionally > 0 or >= 0."""
        return as_number(self.get(key, default), self.key(key), positive=positive,
                         nonnegative=nonnegative, allow_inf=allow_inf)

    def optional_number(self, key: str, **kwargs: Any) -> float | None:
        """:meth:`number`, or None when the key is absent."""
        return self.number(key, **kwargs) if key in self.data else None

    def integer(self, key: str, default: Any = MISSING) -> int:
        """An integer."""
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(self.key(key), f"must be an integer, not {type_name(value)}",
                                got=value)
        return value

    def vector(self, key: str, length: int | None = None, default: Any = MISSING, *,
               allow_inf: bool = False) -> NDArray[np.float64]:
        """A list of numbers, of ``length`` when given."""
        return as_vector(self.get(key, default), self.key(key), length, allow_inf=allow_inf)

    def matrix(self, key: str, shape: tuple[int | None, int | None],
               default: Any = MISSING) -> NDArray[np.float64]:
        """A list of equally long lists of numbers (``None`` in ``shape``: any size)."""
        return as_matrix(self.get(key, default), self.key(key), shape)

    def strings(self, key: str, default: Any = MISSING, choices: Sequence[str] | None = None,
                unique: bool = False) -> list[str]:
        """A list of strings, each one of ``choices`` when given (and distinct if ``unique``)."""
        value = self.get(key, default)
        field = self.key(key)
        if not isinstance(value, list):
            raise ScenarioError(field, f"must be an array of strings, not {type_name(value)}",
                                got=value, expected=_choices(choices) if choices else None)
        seen: list[str] = []
        for i, item in enumerate(value):
            if not isinstance(item, str):
                raise ScenarioError(f"{field}[{i}]", f"must be a string, not {type_name(item)}",
                                    got=item)
            if choices is not None and item not in choices:
                hint = suggest(item, choices)
                raise ScenarioError(f"{field}[{i}]", "unknown value" + (
                    f"; did you mean {hint!r}?" if hint else ""), got=item,
                    expected=_choices(choices))
            if unique and item in seen:
                raise ScenarioError(f"{field}[{i}]", "is repeated", got=item)
            seen.append(item)
        return seen


_REQUIRED_HINT = {
    "type": "the kind of the table, see docs/scenarios.md",
    "dt": "the sampling time in s, e.g. 0.002",
    "q0": "the start configuration, e.g. [0, 0, 0], or \"ik\"",
    "duration": "the motion time in s, e.g. 0.5",
    "expressions": 'one formula in t per task coordinate, e.g. ["0.1*t", "0"]',
}


def _choices(choices: Sequence[str] | None) -> str:
    return "one of " + ", ".join(repr(c) for c in choices or ())


def as_number(value: Any, field: str, *, positive: bool = False, nonnegative: bool = False,
              allow_inf: bool = False) -> float:
    """``value`` checked by :func:`trajik.validation.real`; ``field`` names it in the error.

    A value that is no number at all is reported by its TOML type (``not an array``).
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(field, f"must be a number, not {type_name(value)}", got=value,
                            expected="e.g. 0.5")
    return validation.real(value, field, positive=positive, nonnegative=nonnegative,
                           finite=not allow_inf, error=ScenarioError)


def as_vector(value: Any, field: str, length: int | None = None, *,
              allow_inf: bool = False) -> NDArray[np.float64]:
    """A flat list of numbers as a float64 array, of ``length`` when given."""
    want = f"a list of {length} numbers" if length is not None else "a list of numbers"
    if not isinstance(value, list):
        raise ScenarioError(field, f"must be an array of numbers, not {type_name(value)}",
                            got=value, expected=want)
    if length is not None and len(value) != length:
        raise ScenarioError(field, "has the wrong length", got=len(value), expected=want)
    if not value:
        raise ScenarioError(field, "must not be empty", got=value, expected=want)
    return np.array([as_number(v, f"{field}[{i}]", allow_inf=allow_inf)
                     for i, v in enumerate(value)], dtype=np.float64)


def as_matrix(value: Any, field: str,
              shape: tuple[int | None, int | None]) -> NDArray[np.float64]:
    """A list of rows of numbers as a 2-D float64 array of ``shape``."""
    rows, cols = shape
    want = (f"{rows if rows is not None else 'n'} rows of "
            f"{cols if cols is not None else 'm'} numbers")
    if not isinstance(value, list) or not all(isinstance(r, list) for r in value):
        raise ScenarioError(field, "must be an array of arrays (one per row)", got=value,
                            expected=want)
    if (rows is not None and len(value) != rows) or not value:
        raise ScenarioError(field, "has the wrong number of rows", got=len(value),
                            expected=want)
    width = len(value[0]) if cols is None else cols
    out = [as_vector(r, f"{field}[{i}]", width) for i, r in enumerate(value)]
    return np.array(out, dtype=np.float64)
