"""The disk cache of FormulaReference's functions: the same numbers as SymPy's, or SymPy again."""

import os

import numpy as np
import pytest

from trajik.exceptions import InvalidReference
from trajik.references import FormulaReference, _formula_cache, formula

# every kind of name SymPy prints here: numpy functions, constants, abs/min/max
EXPRESSIONS = ("0.7*sin(0.5*t - 1.5) + pi*t**2", "-0.8", "exp(-t)*cos(3*t) + abs(t - 0.4)",
               "max(t, 0.5)*atan2(t, 2) + sqrt(1 + t**2)", "log(2 + t)^2", "180")
T = np.linspace(0.0, 2.0, 401)
DEGREES = [False] * 5 + [True]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache directory and a cold per-process cache."""
    monkeypatch.setattr(_formula_cache, "_path", lambda key: tmp_path / f"{hash(key)}.json")
    formula._compile.cache_clear()
    yield tmp_path
    formula._compile.cache_clear()


def _samples(ref):
    s = ref.sample(T)
    return np.stack([s.x, s.xd, s.xdd, s.xddd])


def test_a_reference_from_the_cache_is_sympys_bit_for_bit(cache, monkeypatch):
    by_sympy = _samples(FormulaReference(EXPRESSIONS, t_end=2.0, degrees=DEGREES))
    assert len(list(cache.iterdir())) == 1
    formula._compile.cache_clear()

    def no_sympy(expressions):
        raise AssertionError("SymPy asked again")

    monkeypatch.setattr(formula, "_differentiate", no_sympy)
    from_cache = _samples(FormulaReference(EXPRESSIONS, t_end=2.0, degrees=DEGREES))
    np.testing.assert_array_equal(from_cache, by_sympy)
    # the derivatives are SymPy's own: d/dt of pi t^2 is 2 pi t
    assert from_cache[1, :, 0] == pytest.approx(0.35 * np.cos(0.5 * T - 1.5) + 2 * np.pi * T)


def test_other_formulas_are_not_taken_from_the_cache(cache):
    FormulaReference(["t**2"], t_end=1.0)
    formula._compile.cache_clear()
    assert FormulaReference(["t**3"], t_end=1.0).sample([2.0]).xd[0, 0] == pytest.approx(12.0)
    assert len(list(cache.iterdir())) == 2


def test_a_broken_cache_entry_falls_back_to_sympy(cache):
    FormulaReference(["sin(t)"], t_end=1.0)
    (entry,) = cache.iterdir()
    entry.write_text('{"key": "x", "functions": [')  # cut mid-write (by hand: trajik writes whole)
    formula._compile.cache_clear()
    assert FormulaReference(["sin(t)"], t_end=1.0).sample([0.0]).xd[0, 0] == 1.0


def test_refused_formulas_are_not_kept(cache):
    with pytest.raises(InvalidReference, match="unknown name 'os'"):
        FormulaReference(["os"], t_end=1.0)
    with pytest.raises(InvalidReference, match="not finite"):
        FormulaReference(["1/0 + t"], t_end=1.0)
    assert not list(cache.iterdir())


def test_the_cache_keeps_the_entries_used_last(cache, monkeypatch):
    monkeypatch.setattr(_formula_cache, "MAX_ENTRIES", 3)
    formulas = ["t**2", "t**3", "t**4"]
    entries = [_formula_cache._path(_formula_cache._key([f])) for f in formulas]
    for age, (f, entry) in enumerate(zip(formulas, entries, strict=True)):
        FormulaReference([f], t_end=1.0)
        os.utime(entry, (1e9 + age, 1e9 + age))  # a second apart, oldest first
    formula._compile.cache_clear()
    FormulaReference(["t**2"], t_end=1.0)  # a hit: now the one used last
    FormulaReference(["t**5"], t_end=1.0)  # a fourth entry: the one used longest ago goes
    assert set(cache.iterdir()) == {entries[0], entries[2],
                                    _formula_cache._path(_formula_cache._key(["t**5"]))}
