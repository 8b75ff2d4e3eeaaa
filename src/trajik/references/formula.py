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

import io
import math
import tokenize
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajik import validation
from trajik.exceptions import InvalidReference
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
            for i, col in enumerate(columns):
                value = np.asarray(col)
                if np.iscomplexobj(value) or not np.all(np.isfinite(value)):
                    bad = np.flatnonzero(~np.isfinite(np.broadcast_to(value, t.shape).real))
                    at = float(t[bad[0]]) if bad.size else float("nan")
                    raise InvalidReference(
                        f"expressions[{i}]",
                        f"{_ORDER_NAMES[order]} is undefined or not real at t = {at!r}",
                        got=self.expressions[i],
                    )
                block[:, i] = value
            out.append(block * scale)
        return Samples(t, out[0], out[1], out[2], out[3])


def _check_tokens(index: int, text: str) -> None:
    """Reject anything but numbers, ``t``, the constants, the functions and the operators."""
    field_name = f"expressions[{index}]"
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


def _compile(expressions: tuple[str, ...]) -> tuple[Callable[[Array], list[Any]], ...]:
    """Parse, differentiate three times and lambdify; one function per derivative order."""
    import sympy
    from sympy.parsing.sympy_parser import convert_xor, parse_expr, standard_transformations

    t = sympy.Symbol("t", real=True)
    names: dict[str, Any] = {"__builtins__": {}}
    # What the standard transformations emit (auto_number, auto_symbol) must resolve too.
    for helper in ("Integer", "Float", "Rational", "Symbol", "Function"):
        names[helper] = getattr(sympy, helper)
    for alias, target in {**FUNCTIONS, **_CONSTANTS}.items():
        names[alias] = getattr(sympy, target)
    transformations = (*standard_transformations, convert_xor)

    parsed = []
    for i, text in enumerate(expressions):
        _check_tokens(i, text.strip())
        try:
            expr = parse_expr(
                text.strip(),
                local_dict={"t": t},
                global_dict=names,
                transformations=transformations,
            )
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
    for _ in range(3):
        orders.append([sympy.diff(e, t) for e in orders[-1]])
    # Kinks of abs/sign/min/max differentiate to impulses; away from them the derivative is 0.
    orders = [[e.replace(sympy.DiracDelta, lambda *_: sympy.S.Zero) for e in o] for o in orders]
    return tuple(sympy.lambdify(t, o, modules="numpy") for o in orders)
