"""A reference from sampled data: a spline through (or near) the samples, with its derivatives.

Interpolation uses a quintic B-spline (:func:`scipy.interpolate.make_interp_spline`), so value,
velocity, acceleration and jerk are continuous; smoothing uses the cubic smoothing spline of
:func:`scipy.interpolate.make_smoothing_spline`, whose jerk is piecewise constant.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik._files import read_bytes, read_text
from trajik.exceptions import InvalidReference
from trajik.references._validate import degree_mask
from trajik.references.base import Samples, VectorReference, hold_outside

if TYPE_CHECKING:  # scipy.interpolate costs ~0.5 s to import: only when a recording is fitted
    from scipy.interpolate import BSpline

__all__ = ["SampledReference"]

Array = NDArray[np.float64]

# The smoothing spline needs five points whatever its degree.
_MIN_SMOOTHING_POINTS = 5


@dataclass(frozen=True, eq=False, init=False)
class SampledReference(VectorReference):
    """Spline through sampled values ``x(t)``; holds the end values outside the data.

    Build with :meth:`from_arrays` or :meth:`from_csv` (the constructor takes the same arguments
    as :meth:`from_arrays`).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times, strictly increasing, s.
    x : ndarray, shape (N, m)
        Sampled values, SI.
    smoothing : float or None
        Smoothing parameter λ of the cubic smoothing spline, or ``None`` for interpolation.
    degree : int
        Spline degree (3 when smoothing).
    names : tuple of str or None
        Component names (the CSV columns), if known.

    Notes
    -----
    Outside ``[t[0], t[-1]]`` the reference holds the spline's end value with zero derivatives,
    which is discontinuous in velocity unless the data start and end at rest. ``xddd`` is the
    spline's own third derivative: continuous for degree 5, piecewise linear for 4, piecewise
    constant for 3 (and so for the smoothing spline).
    """

    t: Array
    x: Array
    smoothing: float | None
    degree: int
    names: tuple[str, ...] | None
    dim: int = field(repr=False)
    t_start: float = field(repr=False)
    t_end: float = field(repr=False)
    duration: float = field(repr=False)
    _splines: tuple[BSpline, ...] = field(repr=False)

    def __init__(
        self,
        t: ArrayLike,
        x: ArrayLike,
        smoothing: float | None = None,
        degree: int | None = None,
        names: Sequence[str] | None = None,
    ) -> None:
        times = validation.array(t, "t", shape=(None,), copy=True, error=InvalidReference)
        try:
            ndim = np.ndim(x)
        except (TypeError, ValueError):
            raise InvalidReference("x", "must be numeric", got=x) from None
        values = validation.array(x, "x", shape=(times.size,) if ndim == 1 else (times.size, None),
                                  copy=True, error=InvalidReference)
        if values.size == 0:
            raise InvalidReference("x", "holds no values", got=f"shape {values.shape}",
                                   expected="(N,) or (N, m) with N >= 2 and m >= 1")
        values = values.reshape(times.size, -1)
        values.setflags(write=False)
        validation.times(times, "t", increasing=True, error=InvalidReference)
        lam = None if smoothing is None else validation.real(smoothing, "smoothing",
                                                             error=InvalidReference)
        if lam is not None and lam < 0.0:
            raise InvalidReference("smoothing", "must be >= 0", got=smoothing)
        k = _check_degree(degree, lam)
        need = max(k + 1, _MIN_SMOOTHING_POINTS if lam is not None else 0)
        if times.size < need:
            raise InvalidReference(
                "t", "too few samples", got=times.size, expected=f">= {need} for degree {k}"
            )
        if names is not None:
            names = tuple(str(n) for n in names)
            if len(names) != values.shape[1]:
                raise InvalidReference(
                    "names", "one name per column", got=len(names), expected=str(values.shape[1])
                )
        spline = _fit(times, values, lam, k)
        splines = (spline, *(spline.derivative(i) for i in (1, 2, 3)))
        for name, item in (
            ("t", times),
            ("x", values),
            ("smoothing", lam),
            ("degree", k),
            ("names", names),
            ("dim", values.shape[1]),
            ("t_start", float(times[0])),
            ("t_end", float(times[-1])),
            ("duration", float(times[-1] - times[0])),
            ("_splines", splines),
        ):
            object.__setattr__(self, name, item)

    @classmethod
    def from_arrays(
        cls,
        t: ArrayLike,
        x: ArrayLike,
        smoothing: float | None = None,
        degree: int | None = None,
    ) -> SampledReference:
        """Fit a spline to samples.

        Parameters
        ----------
        t : array_like, shape (N,)
            Strictly increasing sample times, s.
        x : array_like, shape (N,) or (N, m)
            Sampled values, SI; a 1-D array is one component.
        smoothing : float, optional
            ``None`` (default) interpolates. A value λ >= 0 fits the cubic smoothing spline
            minimising ``Σ |x_i - f(t_i)|² + λ ∫ |f''|² dt`` (λ has units s³; larger is smoother).
        degree : int, optional
            Interpolation degree 3, 4 or 5 (default 5); must be 3 (or omitted) when smoothing.

        Returns
        -------
        SampledReference

        Raises
        ------
        InvalidReference
            For non-finite data, mismatched lengths, non-increasing or duplicate times (the index
            is named), too few samples, or a bad degree or smoothing value.
        """
        return cls(t, x, smoothing=smoothing, degree=degree)

    @classmethod
    def from_csv(
        cls,
        path: str | Path,
        time_column: str = "t",
        columns: Sequence[str] | None = None,
        smoothing: float | None = None,
        degree: int | None = None,
        degrees: bool | Sequence[bool] = False,
    ) -> SampledReference:
        """Read samples from a CSV file with a header row and fit a spline.

        Parameters
        ----------
        path : str or Path
            The file; comma-separated, first row the column names.
        time_column : str, optional
            Name of the time column (s).
        columns : sequence of str, optional
            Value columns in order; default every column except the time column.
        smoothing, degree
            As in :meth:`from_arrays`.
        degrees : bool or sequence of bool, optional
            Which value columns hold angles in degrees (one flag for all, or one per column);
            they are converted to radians on reading. The time column is always in seconds.

        Returns
        -------
        SampledReference
            With ``names`` set to the value columns, values in SI units.

        Raises
        ------
        InvalidReference
            For a missing or unreadable file, a missing column (the available ones are listed), a
            non-numeric or missing cell (line and column named), non-increasing or duplicate
            times (line named) and too few rows.
        """
        file = Path(path)
        header, rows = _read_csv(file)
        index, wanted, in_degrees = _select(file, header, time_column, columns, degrees)
        data = np.empty((len(rows), len(index)))
        for r, (line, cells) in enumerate(rows):
            for j, col in enumerate(index):
                try:
                    data[r, j] = float(cells[col])
                except ValueError:
                    raise InvalidReference(
                        f"{file.name}: line {line}, column {header[col]!r}",
                        "not a number",
                        got=cells[col],
                    ) from None
        where = [f"line {line}" for line, _ in rows]
        _check_table(file, data, [header[i] for i in index], where,
                     lambda r, j: rows[r][1][index[j]])
        values = data[:, 1:] * np.where(in_degrees, np.pi / 180.0, 1.0)
        return cls(data[:, 0], values, smoothing=smoothing, degree=degree, names=wanted)

    @classmethod
    def from_parquet(
        cls,
        path: str | Path,
        time_column: str = "t",
        columns: Sequence[str] | None = None,
        smoothing: float | None = None,
        degree: int | None = None,
        degrees: bool | Sequence[bool] = False,
    ) -> SampledReference:
        """Read samples from a Parquet file (numeric columns) and fit a spline.

        The same conventions and checks as :meth:`from_csv`, rows counted from 1; needs
        ``pyarrow`` (``pip install "trajik[parquet]"``), imported on first use.

        Returns
        -------
        SampledReference

        Raises
        ------
        InvalidReference
            As :meth:`from_csv`, and for a column that is not numeric, or without ``pyarrow``.
        """
        file = Path(path)
        table = _read_parquet(file)
        header = [str(n) for n in table.column_names]
        index, wanted, in_degrees = _select(file, header, time_column, columns, degrees)
        data = np.empty((table.num_rows, len(index)))
        for j, col in enumerate(index):
            kind = table.schema.field(col).type
            if not _numeric_arrow(kind):
                # a timestamp became its count of ms or ns, a bool 0/1, a string its number:
                # silently other values than the recording meant
                raise InvalidReference(f"{file.name}: column {header[col]!r}", "not numeric",
                                       got=str(kind), expected="integer or floating-point "
                                       "values (times as seconds, not timestamps)")
            try:
                data[:, j] = np.asarray(table.column(col).to_numpy(zero_copy_only=False),
                                        dtype=np.float64)
            except (TypeError, ValueError):
                raise InvalidReference(f"{file.name}: column {header[col]!r}", "not numeric",
                                       got=str(table.schema.field(col).type)) from None
        where = [f"row {r + 1}" for r in range(table.num_rows)]
        _check_table(file, data, [header[i] for i in index], where,
                     lambda r, j: float(data[r, j]))
        values = data[:, 1:] * np.where(in_degrees, np.pi / 180.0, 1.0)
        return cls(data[:, 0], values, smoothing=smoothing, degree=degree, names=wanted)

    def sample(self, t: ArrayLike) -> Samples:
        """Spline value and derivatives at ``t``, each (N, m); held outside the data span.

        Parameters
        ----------
        t : array_like, shape (N,)
            Times, s.

        Returns
        -------
        Samples
        """
        return hold_outside(self._evaluate, validation.times(t, error=InvalidReference),
                            self.t_start, self.t_end)

    def _evaluate(self, t: Array) -> Samples:
        x, xd, xdd, xddd = (np.asarray(s(t), dtype=np.float64) for s in self._splines)
        return Samples(t, x, xd, xdd, xddd)


def _check_degree(degree: int | None, lam: float | None) -> int:
    if degree is None:
        return 5 if lam is None else 3
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)):
        raise InvalidReference("degree", "must be an integer", got=degree)
    if lam is not None and degree != 3:
        raise InvalidReference(
            "degree", "the smoothing spline is cubic", got=degree, expected="3 or None"
        )
    if not 3 <= degree <= 5:
        # Below 3 the acceleration is piecewise constant or zero: useless to a second-order law.
        raise InvalidReference("degree", "out of range", got=degree, expected="3, 4 or 5")
    return int(degree)


def _fit(t: Array, x: Array, lam: float | None, k: int) -> BSpline:
    from scipy.interpolate import BSpline, make_interp_spline, make_smoothing_spline

    if lam is None:
        return make_interp_spline(t, x, k=k, axis=0)
    # One fit per component (batched fits need a newer scipy); the knots depend on t alone.
    fits = [make_smoothing_spline(t, x[:, j], lam=lam) for j in range(x.shape[1])]
    for j, fit in enumerate(fits):
        _check_smoothing_fit(t, x[:, j], fit(t), lam, j)
    coeffs = np.stack([f.c for f in fits], axis=-1)
    return BSpline(fits[0].t, coeffs, fits[0].k)


def _check_smoothing_fit(t: Array, x: Array, fit: Array, lam: float, column: int) -> None:
    """Refuse a smoothing spline that fits worse than the straight line it tends to.

    The spline minimises ``RSS + lam * J`` and a line has ``J = 0``, so its residual can never
    exceed the least-squares line's; when it does, the solve has broken down numerically
    (a huge ``lam`` pulls the fit towards zero rather than towards the line).
    """
    A = np.column_stack([t - t.mean(), np.ones_like(t)])
    line = A @ np.linalg.lstsq(A, x, rcond=None)[0]
    rms_fit = float(np.sqrt(np.mean((fit - x) ** 2)))
    rms_line = float(np.sqrt(np.mean((line - x) ** 2)))
    scale = float(np.max(np.abs(x))) or 1.0
    if not np.isfinite(rms_fit) or rms_fit > 1.001 * rms_line + 1e-12 * scale:
        raise InvalidReference(
            "smoothing", f"is too large for these samples: the fit of column {column} is "
            f"numerically unreliable (rms residual {rms_fit:.3g}, above the {rms_line:.3g} of a "
            "straight line, the limit of ever larger smoothing)", got=lam,
            expected="a smaller value (the smoothing spline's lambda)")


def _read_csv(file: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header and ``(line number, cells)`` of the non-blank data rows."""
    text = read_text(file, "path", error=InvalidReference)
    try:
        lines = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise InvalidReference("path", f"cannot read the file ({exc})", got=str(file)) from None
    numbered = [(i + 1, row) for i, row in enumerate(lines) if any(c.strip() for c in row)]
    if not numbered:
        raise InvalidReference(f"{file.name}", "is empty (expected a header row)")
    header = [c.strip() for c in numbered[0][1]]
    if len(set(header)) != len(header):
        raise InvalidReference(f"{file.name}: header", "duplicate column names", got=header)
    rows = []
    for line, cells in numbered[1:]:
        if len(cells) != len(header):
            raise InvalidReference(
                f"{file.name}: line {line}",
                "wrong number of cells",
                got=len(cells),
                expected=f"{len(header)} (as in the header)",
            )
        rows.append((line, [c.strip() for c in cells]))
    return header, rows


def _select(
    file: Path,
    header: list[str],
    time_column: str,
    columns: Sequence[str] | None,
    degrees: bool | Sequence[bool],
) -> tuple[list[int], list[str], tuple[bool, ...]]:
    """Indices of the time and value columns, the value columns' names, their degree flags."""
    if time_column not in header:
        # one header cell holding the names and a ';' or a tab: the file is not comma-separated
        other = next((sep for sep in (";", "\t", "|") if len(header) == 1 and sep in header[0]),
                     None)
        raise InvalidReference(
            f"{file.name}: time_column",
            "not in the header" + (f": the file is separated by {other!r}, not by commas"
                                   if other else ""),
            got=time_column,
            expected="a comma-separated file (t,x,y...)" if other else f"one of {header}",
        )
    if isinstance(columns, str):  # list("xy") would be the columns 'x' and 'y'
        raise InvalidReference(f"{file.name}: columns", "must be a list of column names, not "
                               "one string", got=columns, expected=f"e.g. [{columns!r}]")
    wanted = [c for c in header if c != time_column] if columns is None else list(columns)
    missing = [c for c in wanted if c not in header]
    if missing:
        raise InvalidReference(
            f"{file.name}: columns",
            f"not in the header: {missing}",
            expected=f"any of {header}",
        )
    if not wanted:
        raise InvalidReference(f"{file.name}: columns", "no value columns", got=header)
    in_degrees = degree_mask(degrees, len(wanted), "value column")
    return [header.index(c) for c in [time_column, *wanted]], wanted, in_degrees


def _check_table(file: Path, data: Array, names: list[str], where: list[str],
                 cell: Callable[[int, int], Any]) -> None:
    """Rows, finite values and increasing times (column 0) a double resolves, the row named."""
    if data.shape[0] == 0:
        raise InvalidReference(f"{file.name}", "has a header but no data rows",
                               expected="a row of numbers per sample")
    if not np.all(np.isfinite(data)):
        r, j = (int(i[0]) for i in np.nonzero(~np.isfinite(data)))
        raise InvalidReference(
            f"{file.name}: {where[r]}, column {names[j]!r}",
            "must be finite",
            got=cell(r, j),
        )
    steps = np.diff(data[:, 0])
    floor = validation.MIN_STEP_S * np.maximum(1.0, np.abs(data[1:, 0]))
    bad = np.flatnonzero(steps < floor)
    if bad.size:
        r = int(bad[0]) + 1
        problem = ("duplicate time" if steps[r - 1] == 0.0 else "time goes backwards"
                   if steps[r - 1] < 0.0 else
                   "time too close to the previous one for double precision")
        raise InvalidReference(
            f"{file.name}: {where[r]}, column {names[0]!r}",
            problem,
            got=float(data[r, 0]),
            expected=f"> {float(data[r - 1, 0])!r} ({where[r - 1]})",
        )


def _numeric_arrow(kind: Any) -> bool:
    """True for an Arrow type whose values are the numbers themselves."""
    import pyarrow as pa

    return bool(pa.types.is_integer(kind) or pa.types.is_floating(kind)
                or pa.types.is_decimal(kind))


def _read_parquet(file: Path) -> Any:
    """The file as a ``pyarrow.Table`` (pyarrow imported here: it is an optional extra)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise InvalidReference("path", "reading Parquet needs pyarrow", got=str(file),
                               expected='pip install "trajik[parquet]", or a CSV file') from None
    data = read_bytes(file, "path", error=InvalidReference)  # a regular file of sane size
    if not (data[:4] == b"PAR1" and data[-4:] == b"PAR1"):  # (pyarrow: "... '<Buffer>' ...")
        raise InvalidReference("path", "is not a Parquet file (cut short, or of another "
                               "format)", got=str(file),
                               expected="a whole .parquet file, or a CSV file named .csv")
    try:
        return pq.read_table(pa.BufferReader(data))
    except (OSError, ValueError) as exc:
        raise InvalidReference("path", f"cannot read the file ({exc})", got=str(file)) from None
