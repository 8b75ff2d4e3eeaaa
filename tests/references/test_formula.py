import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trajik.exceptions import InvalidReference
from trajik.references import FormulaReference

PAPER_27 = [
    "0.7*sin(0.5*t - 1.5)",
    "-0.8",
    "1.5 - 0.4*cos(0.5*t - 1.5)",
    "-165 + 25*t",
    "180",
    "180",
]
DEGREES = [False, False, False, True, True, True]
D2R = math.pi / 180.0


@pytest.fixture(scope="module")
def paper():
    return FormulaReference(PAPER_27, t_end=6.0, degrees=DEGREES)


def test_paper_reference_at_the_singular_instant(paper):
    """Muszyński & Tchoń, (27): at t0 = 3 s, y = (0, -0.8, 1.1, -90°, 180°, 180°)."""
    s = paper.sample([3.0])
    np.testing.assert_allclose(s.x[0], [0.0, -0.8, 1.1, -math.pi / 2, math.pi, math.pi], atol=1e-15)


def test_paper_reference_derivatives_closed_form(paper):
    t = np.random.default_rng(0).uniform(0.0, 6.0, 25)
    a = 0.5 * t - 1.5
    s = paper.sample(t)
    zero = np.zeros_like(t)
    want_x = [
        0.7 * np.sin(a),
        zero - 0.8,
        1.5 - 0.4 * np.cos(a),
        (-165 + 25 * t) * D2R,
        zero + np.pi,
        zero + np.pi,
    ]
    want_xd = [0.35 * np.cos(a), zero, 0.2 * np.sin(a), zero + 25 * D2R, zero, zero]
    want_xdd = [-0.175 * np.sin(a), zero, 0.1 * np.cos(a), zero, zero, zero]
    want_xddd = [-0.0875 * np.cos(a), zero, -0.05 * np.sin(a), zero, zero, zero]
    for got, want in zip(
        (s.x, s.xd, s.xdd, s.xddd), (want_x, want_xd, want_xdd, want_xddd), strict=True
    ):
        assert got.shape == (25, 6)
        np.testing.assert_allclose(got, np.column_stack(want), atol=1e-14)


def test_global_degree_flag_and_constants_broadcast():
    ref = FormulaReference(["90", "45*t"], t_end=1.0, degrees=True)
    s = ref.sample(np.array([0.0, 1.0, 2.0]))
    np.testing.assert_allclose(
        s.x, [[np.pi / 2, 0.0], [np.pi / 2, np.pi / 4], [np.pi / 2, np.pi / 2]]
    )
    np.testing.assert_allclose(s.xd[:, 1], np.pi / 4)


def test_allowed_vocabulary():
    exprs = [
        "tan(t) + asin(t/4) + acos(t/4) + atan(t)",
        "sinh(t) - cosh(t) + tanh(t) + exp(t) + log(1 + t) + sqrt(2 + t)",
        "abs(t - 1) + sign(t - 2) + min(t, 1) + max(t, 0.5) + atan2(t, 3)",
        "pi*e + t^2 + 2**t",
    ]
    ref = FormulaReference(exprs, t_end=2.0)
    t = np.array([0.3, 1.4])
    x = ref.sample(t).x
    want = [
        np.tan(t) + np.arcsin(t / 4) + np.arccos(t / 4) + np.arctan(t),
        np.sinh(t) - np.cosh(t) + np.tanh(t) + np.exp(t) + np.log(1 + t) + np.sqrt(2 + t),
        np.abs(t - 1) + np.sign(t - 2) + np.minimum(t, 1) + np.maximum(t, 0.5) + np.arctan2(t, 3),
        np.pi * np.e + t**2 + 2**t,
    ]
    np.testing.assert_allclose(x, np.column_stack(want), rtol=1e-14)


def test_kinks_drop_impulses():
    ref = FormulaReference(["abs(t - 1)", "max(t, 1)"], t_end=2.0)
    s = ref.sample([0.5, 1.5])
    np.testing.assert_allclose(s.xd, [[-1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_array_equal(s.xdd, 0.0)


def test_no_hold_by_default_and_hold_on_request():
    free = FormulaReference(["t**2"], t_end=1.0)
    held = FormulaReference(["t**2"], t_end=1.0, hold_after_end=True)
    np.testing.assert_allclose(free.sample([3.0]).x, [[9.0]])
    s = held.sample([0.5, 3.0])
    np.testing.assert_allclose(s.x, [[0.25], [1.0]])
    np.testing.assert_allclose(s.xd, [[1.0], [0.0]])


@pytest.mark.parametrize(
    ("expressions", "fragments"),
    [
        (["t", "x + t"], ["expressions[1]", "'x'"]),
        (["__import__('os').system('echo pwned')"], ["expressions[0]", "'__import__'"]),
        (["t.__class__"], ["expressions[0]", "'.'"]),
        (["sin(t"], ["expressions[0]", "syntax"]),
        (["2 *"], ["expressions[0]", "syntax"]),
        (["t = 1"], ["expressions[0]", "'='"]),
        (["lambda: t"], ["expressions[0]", "'lambda'"]),
        (["'t'"], ["expressions[0]"]),
        (["Symbol('y')"], ["expressions[0]", "'Symbol'"]),
        (["1j*t"], ["expressions[0]", "complex"]),
        (["sin"], ["expressions[0]", "not a numeric expression"]),
        (["sin(t, t)"], ["expressions[0]", "cannot parse"]),
        (["1/0"], ["expressions[0]", "finite"]),
        (["sqrt(-1)"], ["expressions[0]", "real"]),
        ([""], ["expressions[0]"]),
    ],
)
def test_bad_formulas(expressions, fragments):
    with pytest.raises(InvalidReference) as info:
        FormulaReference(expressions, t_end=1.0)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, message


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"expressions": "sin(t)", "t_end": 1.0}, "expressions"),
        ({"expressions": [], "t_end": 1.0}, "expressions"),
        ({"expressions": ["t", 3], "t_end": 1.0}, "expressions[1]"),
        ({"expressions": ["t"], "t_end": 0.0}, "t_end"),
        ({"expressions": ["t"], "t_end": 1.0, "t_start": 2.0}, "t_end"),
        ({"expressions": ["t"], "t_end": np.nan}, "t_end"),
        ({"expressions": ["t", "t"], "t_end": 1.0, "degrees": [True]}, "degrees"),
        ({"expressions": ["t"], "t_end": 1.0, "degrees": [True, False]}, "degrees"),
        ({"expressions": ["t"], "t_end": 1.0, "degrees": [1]}, "degrees[0]"),
        ({"expressions": ["t"], "t_end": 1.0, "degrees": "yes"}, "degrees"),
        ({"expressions": ["t"], "t_end": 1.0, "hold_after_end": "no"}, "hold_after_end"),
    ],
)
def test_bad_arguments(kwargs, field):
    with pytest.raises(InvalidReference) as info:
        FormulaReference(**kwargs)
    assert str(info.value).startswith(field)


def test_undefined_at_sample_time_names_the_component():
    ref = FormulaReference(["t", "sqrt(t - 1)"], t_end=2.0)
    ref.sample([1.5])
    with pytest.raises(InvalidReference, match=r"^expressions\[1\].*t = 0.5"):
        ref.sample([1.5, 0.5])
    with pytest.raises(InvalidReference, match=r"^expressions\[0\].*first derivative"):
        FormulaReference(["sqrt(t)"], t_end=1.0).sample([0.0])
    # two undefined: the first formula is named, at its own first undefined time (not the other's)
    with pytest.raises(InvalidReference, match=r"^expressions\[0\].*at t = 0.5 "):
        FormulaReference(["sqrt(t - 1)", "sqrt(t - 2)"], t_end=3.0).sample([2.5, 1.5, 0.5])


SRC = str(Path(__file__).resolve().parents[2] / "src")


def _imports_sympy(code):
    out = subprocess.run(
        [sys.executable, "-c", f"import sys\n{code}\nprint('sympy' in sys.modules)"],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": SRC},
        check=True,
    )
    return out.stdout.strip() == "True"


def test_import_does_not_import_sympy():
    assert not _imports_sympy("import trajik.references")
    # ...and the check can see it once SymPy compiles a formula (a reference built again from
    # the formula cache may not need it: tests/references/test_formula_cache.py)
    assert _imports_sympy("from trajik.references import formula\nformula._differentiate(('t',))")
