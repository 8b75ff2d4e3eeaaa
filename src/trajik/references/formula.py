"""A reference given by formulas in time, differentiated symbolically.

Each component is a string in the single variable ``t`` (s), e.g. Muszyński & Tchoń's example (27)::

    FormulaReference(["0.7*sin(0.5*t - 1.5)", "-0.8", "1.5 - 0.4*cos(0.5*t - 1.5)",
                      "-165 + 25*t", "180", "180"], t_end=6.0,
                     degrees=[False, False, False, True, True, True])

SymPy parses and differentiates the formulas (three times) and compiles them to numpy; it is
imported only when a formula reference is built, so ``import trajik`` stays light.

The input is checked token by token before SymPy sees it: only numbers, ``t``, ``pi``, ``e``,
the operators ``+ - * / ** ^`` (``^`` is a power), parentheses, commas and the functions in
:data:`FUNCTIONS` may appear. No other name, attribute, string or keyword gets through, so the
evaluation SymPy performs internally runs only on vetted text, without builtins.
"""

from __future__ import annotations

import functools
import io
import math
import tokenize
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NoReturn

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik.exceptions import InvalidReference
from trajik.references import _formula_cache
from trajik.references._validate import degree_mask
from trajik.references.base import Samples, VectorReference, hold_outside

__all__ = ["FUNCTIONS", "FormulaReference"]

Array = NDArray[np.float64]

#: Function names a formula may call, mapped to the SymPy names they stand for.
FUNCTIONS: dict[str, str] = {
    "sin": "sin",
    "cos": "cos",
    "tan": "tan",
    "asin": "asin",
    "acos": "acos",
    "atan": "atan",
    "atan2": "atan2",
    "sinh": "sinh",
    "cosh": "cosh",
    "tanh": "tanh",
    "exp": "exp",
    "log": "log",
    "sqrt": "sqrt",
    "abs": "Abs",
    "sign": "sign",
    "min": "Min",
    "max": "Max",
}
_CONSTANTS = {"pi": "pi", "e": "E"}
_OPERATORS = {"+", "-", "*", "/", "**", "^", "(", ")", ","}
_ORDER_NAMES = ("value", "first derivative", "second derivative", "third derivative")
_ALLOWED = f"t, pi, e, numbers, + - * / ** ^ ( ) , and {', '.join(FUNCTIONS)}"

#: Longest formula (characters) and most tokens one may have: SymPy's parse and three
#: symbolic derivatives grow faster than linearly with the size (a 2000-term sum takes > 30 s).
MAX_FORMULA_CHARS = 2000
MAX_FORMULA_TOKENS = 400
#: Largest expression (nodes) differentiated once more: keeps the three derivatives of one
#: formula within a few seconds.
MAX_DERIVATIVE_NODES = 1200
#: Most decimal digits an exact number built from a formula may have (:func:`_check_digits`):
#: SymPy evaluates integer powers exactly, so ``9**9**9`` would build a number of 370 million
#: digits before anything else happens.
MAX_DIGITS = 2000


@dataclass(frozen=True, eq=False, init=False)
class FormulaReference(VectorReference):
    """Components given as formulas in ``t``, with exact symbolic derivatives to third order.

    Parameters
    ----------
    expressions : sequence of str
        One formula per component, in the variable ``t`` (s). Constants are allowed.
    t_end : float
        End of the meaningful span, s (> ``t_start``).
    t_start : float, optional
        Start of the span, s.
    degrees : bool or sequence of bool, optional
        Which components are in degrees (one flag for all, or one per component); those
        components and their derivatives are converted to radians.
    hold_after_end : bool, optional
        If true, hold the value at ``t_end`` with zero derivatives after it. By default the
        formulas are evaluated at any ``t`` (unlike the other references, which hold).

    Raises
    ------
    InvalidReference
        For a formula with a syntax error, an unknown name (the component index and the name are
        given), a complex or infinite constant, a degree mask of the wrong length, or a span
        that is not positive.

    Notes
    -----
    Derivatives of ``abs``, ``sign``, ``min`` and ``max`` hold Dirac impulses at their kinks;
    they are dropped (the derivatives are exact away from the kinks). Sampling raises
    :class:`~trajik.exceptions.InvalidReference` where a formula is undefined (e.g. ``log`` of a
    negative number).

    Examples
    --------
    >>> ref = FormulaReference(["0.5*t**2"], t_end=1.0)
    >>> ref.sample([2.0]).xd
    array([[2.]])
    """

    expressions: tuple[str, ...]
    t_end: float
    t_start: float
    degrees: tuple[bool, ...]
    hold_after_end: bool
    dim: int = field(repr=False)
    duration: float = field(repr=False)
    _derivatives: tuple[Callable[[Array], list[Any]], ...] = field(repr=False)

    def __init__(
        self,
        expressions: Sequence[str],
        t_end: float,
        t_start: float = 0.0,
        degrees: bool | Sequence[bool] = False,
        hold_after_end: bool = False,
    ) -> None:
        if isinstance(expressions, str) or not isinstance(expressions, Sequence):
            raise InvalidReference(
                "expressions",
                "must be a sequence of strings, one per component",
                got=expressions,
                expected='e.g. ["0.7*sin(0.5*t)", "-0.8"]',
            )
        exprs = tuple(expressions)
        if not exprs:
            raise InvalidReference("expressions", "must not be empty")
        for i, text in enumerate(exprs):
            if not isinstance(text, str):
                raise InvalidReference(f"expressions[{i}]", "must be a string", got=text)
        t0 = validation.real(t_start, "t_start", error=InvalidReference)
        t1 = validation.real(t_end, "t_end", error=InvalidReference)
        if t1 <= t0:
            raise InvalidReference("t_end", "must be after t_start", got=t1, expected=f"> {t0!r}")
        validation.time_step(t1 - t0, "t_end", largest_time=max(abs(t0), abs(t1)),
                             error=InvalidReference)
        mask = degree_mask(degrees, len(exprs), "expression")
        if not isinstance(hold_after_end, (bool, np.bool_)):
            raise InvalidReference("hold_after_end", "must be a bool", got=hold_after_end)
        for name, value in (
            ("expressions", exprs),
            ("t_end", t1),
            ("t_start", t0),
            ("degrees", mask),
            ("hold_after_end", bool(hold_after_end)),
            ("dim", len(exprs)),
            ("duration", t1 - t0),
            ("_derivatives", _compile(exprs)),
        ):
            object.__setattr__(self, name, value)

    def sample(self, t: ArrayLike) -> Samples:
        """Values and derivatives of the formulas at ``t``, each (N, dim), in rad where flagged.

        Parameters
        ----------
        t : array_like, shape (N,)
            Times, s.

        Returns
        -------
        Samples
            ``xddd`` is always given (exact).

        Raises
        ------
        InvalidReference
            If a formula is undefined (NaN or inf) at one of the times.
        """
        times = validation.times(t, error=InvalidReference)
        if self.hold_after_end:
            return hold_outside(self._evaluate, times, -math.inf, self.t_end)
        return self._evaluate(times)

    def _evaluate(self, t: Array) -> Samples:
        scale = np.where(self.degrees, math.pi / 180.0, 1.0)
        out = []
        for order, function in enumerate(self._derivatives):
            with np.errstate(all="ignore"):
                columns = function(t)
            block = np.empty((t.size, self.dim))
            first_complex = self.dim
            for i, col in enumerate(columns):
                value = np.asarray(col)
                if value.dtype == object:  # exact numbers SymPy kept (9**400): float or fail
                    try:
                        value = value.astype(np.float64)
                    except (TypeError, ValueError, OverflowError):
                        value = np.full(t.shape, np.nan)
                if np.iscomplexobj(value):
                    first_complex = min(first_complex, i)
                    value = value.real
                block[:, i] = value
            # one check of the whole block (the analysis samples one time at a time, often)
            bad = np.flatnonzero(~np.isfinite(block).all(axis=0))
            first = min(int(bad[0]) if bad.size else self.dim, first_complex)
            if first < self.dim:
                self._undefined(order, first, t, block[:, first])
            out.append(block * scale)
        return Samples(t, out[0], out[1], out[2], out[3])

    def _undefined(self, order: int, i: int, t: Array, values: Array) -> NoReturn:
        # formula i's derivative of this order is not a finite real (values: its real part)
        bad = np.flatnonzero(~np.isfinite(values))
        at = float(t[bad[0]]) if bad.size else float("nan")
        raise InvalidReference(f"expressions[{i}]",
                               f"{_ORDER_NAMES[order]} is undefined or not real at t = {at!r}",
                               got=self.expressions[i])


def _check_tokens(index: int, text: str) -> None:
    """Reject anything but numbers, ``t``, the constants, the functions and the operators."""
    field_name = f"expressions[{index}]"
    if len(text) > MAX_FORMULA_CHARS:
        raise InvalidReference(field_name, f"is too long ({len(text)} characters)",
                               got=text, expected=f"at most {MAX_FORMULA_CHARS} (split it, or "
                               "sample it into a CSV for SampledReference)")
    try:
        tokens = list(tokenize.generate_tokens(io.StringIO(text).readline))
    except (tokenize.TokenError, SyntaxError) as exc:
        raise InvalidReference(field_name, f"syntax error ({exc.args[0]})", got=text) from None
    for tok in tokens:
        if tok.type == tokenize.NAME:
            if tok.string != "t" and tok.string not in FUNCTIONS and tok.string not in _CONSTANTS:
                raise InvalidReference(
                    field_name, f"unknown name {tok.string!r}", got=text, expected=_ALLOWED
                )
        elif tok.type == tokenize.NUMBER:
            if tok.string[-1] in "jJ":
                raise InvalidReference(field_name, "complex numbers are not allowed", got=text)
        elif tok.type == tokenize.OP:
            if tok.string not in _OPERATORS:
                raise InvalidReference(
                    field_name,
                    f"operator {tok.string!r} is not allowed",
                    got=text,
                    expected=_ALLOWED,
                )
        elif tok.type not in (tokenize.NEWLINE, tokenize.NL, tokenize.ENDMARKER):
            raise InvalidReference(
                field_name, f"unexpected {tok.string!r}", got=text, expected=_ALLOWED
            )
    _check_size(field_name, text, [tok.string for tok in tokens if tok.string.strip()])


def _check_size(field_name: str, text: str, tokens: list[str]) -> None:
    """Refuse formulas with too many tokens to hand to SymPy."""
    if len(tokens) > MAX_FORMULA_TOKENS:
        raise InvalidReference(field_name, f"is too large ({len(tokens)} tokens)", got=text,
                               expected=f"at most {MAX_FORMULA_TOKENS} numbers, names and "
                               "operators")


class _TooLarge(Exception):
    pass


def _check_digits(expr: Any) -> float:
    """``log10`` of a bound on the magnitude of any exact number SymPy may build from ``expr``.

    SymPy evaluates powers of exact numbers exactly (``9**9**9`` has 370 million digits), also
    once a symbol cancels (``(0*t + 9)**9**9``), so the bound treats a symbol as a number of
    magnitude 1 and every function but ``abs``, ``sign``, ``min`` and ``max`` (which return
    their argument's exact magnitude) as a float. Raises :class:`_TooLarge` as soon as a
    part's bound exceeds :data:`MAX_DIGITS` digits.
    """
    import sympy

    if isinstance(expr, sympy.Rational):
        size = 0.30103 * max(int(expr.p).bit_length(), int(expr.q).bit_length())
    elif isinstance(expr, sympy.Number):
        size = math.log10(abs(float(expr))) if expr != 0 and abs(float(expr)) > 1 else 0.0
    elif isinstance(expr, sympy.Pow):
        base, exponent = _check_digits(expr.base), _check_digits(expr.exp)
        size = base * 10.0**exponent if base > 0 else 0.0
    elif isinstance(expr, sympy.Add):
        size = max(_check_digits(a) for a in expr.args) + math.log10(len(expr.args))
    elif isinstance(expr, sympy.Mul):
        size = sum(_check_digits(a) for a in expr.args)
    elif isinstance(expr, (sympy.Abs, sympy.sign, sympy.Min, sympy.Max)):
        size = max((_check_digits(a) for a in expr.args), default=0.0)
    else:
        for a in expr.args:
            _check_digits(a)
        size = 0.0
    if size > MAX_DIGITS:
        raise _TooLarge
    return size


@functools.lru_cache(maxsize=64)
def _compile(expressions: tuple[str, ...]) -> tuple[Callable[[Array], list[Any]], ...]:
    """One function per derivative order: SymPy's (:func:`_differentiate`), or the same kept.

    Kept per process, and on disk (:mod:`trajik.references._formula_cache`): SymPy takes
    ~0.7 s here to import and compile the IRb-6 reference.
    """
    kept = _formula_cache.load(expressions)
    if kept is not None:
        return kept
    functions = _differentiate(expressions)
    _formula_cache.store(expressions, functions)
    return functions


def _differentiate(expressions: tuple[str, ...]) -> tuple[Callable[[Array], list[Any]], ...]:
    """Parse, differentiate three times and lambdify; one function per derivative order."""
    import sympy
    from sympy.parsing.sympy_parser import convert_xor, parse_expr, standard_transformations

    t = sympy.Symbol("t", real=True)
    names: dict[str, Any] = {"__builtins__": {}}
    # What the standard transformations emit (auto_number, auto_symbol) must resolve too.
    for helper in ("Integer", "Float", "Rational", "Symbol", "Function", "Add", "Mul", "Pow"):
        names[helper] = getattr(sympy, helper)
    for alias, target in {**FUNCTIONS, **_CONSTANTS}.items():
        names[alias] = getattr(sympy, target)
    transformations = (*standard_transformations, convert_xor)

    parsed = []
    for i, text in enumerate(expressions):
        _check_tokens(i, text.strip())
        try:
            # unevaluated first: the size of the exact numbers is bounded before SymPy
            # computes any of them
            raw = parse_expr(text.strip(), local_dict={"t": t}, global_dict=names,
                             transformations=transformations, evaluate=False)
            try:
                if isinstance(raw, sympy.Expr):  # a bare function name is refused below
                    _check_digits(raw)
            except _TooLarge:
                raise InvalidReference(
                    f"expressions[{i}]", "builds numbers too large to compute exactly "
                    "(powers of powers, or an exponent too high)", got=text,
                    expected=f"exact numbers of at most {MAX_DIGITS} digits, e.g. t**6 or "
                    "exp(6*log(t))") from None
            expr = parse_expr(
                text.strip(),
                local_dict={"t": t},
                global_dict=names,
                transformations=transformations,
            )
        except InvalidReference:
            raise
        except Exception as exc:  # user text: every failure is an input error
            what = "syntax error" if isinstance(exc, SyntaxError) else type(exc).__name__
            raise InvalidReference(
                f"expressions[{i}]", f"cannot parse ({what}: {exc})", got=text
            ) from None
        if not isinstance(expr, sympy.Expr):
            raise InvalidReference(f"expressions[{i}]", "is not a numeric expression", got=text)
        if expr.has(sympy.zoo, sympy.oo, -sympy.oo, sympy.nan) or expr.is_real is False:
            raise InvalidReference(f"expressions[{i}]", "is not finite and real", got=text)
        parsed.append(expr)

    orders = [parsed]
    for order in range(3):
        for i, e in enumerate(orders[-1]):
            # SymPy's time to differentiate grows with the expression (about 1 ms per node
            # here, faster than linearly): products of many factors explode by the third order
            size = sum(1 for _ in sympy.preorder_traversal(e))
            if size > MAX_DERIVATIVE_NODES:
                raise InvalidReference(
                    f"expressions[{i}]", f"its derivatives grow too large to compute (the "
                    f"{_ORDER_NAMES[order]} has {size} terms and operations)",
                    got=expressions[i], expected=f"at most {MAX_DERIVATIVE_NODES}: expand or "
                    "simplify it, or sample it into a CSV for SampledReference")
        orders.append([sympy.diff(e, t) for e in orders[-1]])
    # Kinks of abs/sign/min/max differentiate to impulses; away from them the derivative is 0.
    orders = [[e.replace(sympy.DiracDelta, lambda *_: sympy.S.Zero) for e in o] for o in orders]
    return tuple(sympy.lambdify(t, o, modules="numpy") for o in orders)
