"""An adversarial suite: mutated API arguments, CSVs, URDFs, scenarios, paths and command lines.

Every case must end in a result or a :class:`~trajik.exceptions.TrajikError` (the CLI: an exit
code 0, 1 or 2 and no traceback), within a time limit, touching nothing outside its output
directory. The default run draws a few hundred cases; ``-m slow`` draws thousands.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import signal
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomllib
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajik import presets
from trajik.cli import main
from trajik.exceptions import TrajikError
from trajik.kinematics import Task
from trajik.models import chain_from_urdf, dh_chain
from trajik.references import (
    Arc,
    ConstantVector,
    FormulaReference,
    Line,
    PathReference,
    SampledReference,
    Sinusoidal,
    Slerp,
    waypoints,
)
from trajik.results.trajectory import JointTrajectory
from trajik.scenarios import parse_scenario
from trajik.schemes import solve_ik

ROOT = Path(__file__).resolve().parent
EXAMPLES = ROOT.parent / "examples" / "scenarios"
URDF_TEXT = (ROOT / "data" / "puma560.urdf").read_text()
SCENARIOS = {p.stem: tomllib.loads(p.read_text()) for p in sorted(EXAMPLES.glob("*.toml"))}

#: Seconds any one case may take before it counts as a hang.
LIMIT_S = 20.0


def tiers(default: int, slow: int) -> Callable[[Callable[..., Any]], Any]:
    """Hypothesis settings for the default tier; the slow tier re-runs with ``slow`` cases."""
    count = slow if os.environ.get("TRAJIK_FUZZ_SLOW") else default
    return settings(max_examples=count, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])


@contextlib.contextmanager
def time_limit(seconds: float = LIMIT_S) -> Iterator[None]:
    """Fail the case (instead of hanging the suite) when it runs longer than ``seconds``."""
    def expired(signum: int, frame: Any) -> None:
        raise TimeoutError(f"case ran over {seconds} s: a hang")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def outcome(call: Callable[[], Any]) -> Any:
    """``call()``'s result, or its TrajikError; any other exception fails the case."""
    with time_limit():
        try:
            return call()
        except TrajikError as exc:
            assert str(exc).strip(), "an error without a message"
            return exc


# -- bad values ---------------------------------------------------------------------------------
SCALARS = st.one_of(
    st.sampled_from([True, False, None, "0.5", "", "nan", b"1", 1j, 2 + 0j, [], {}, [1.0],
                     math.nan, math.inf, -math.inf, 0, -0.0, -1, 1e-300, 5e-324, 1e300,
                     10**400, np.float32(0.5), np.int64(2), np.bool_(True), np.array(1.0),
                     np.array([1.0, 2.0]), np.complex128(1)]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-10**6, 10**6),
)


def vectors(n: int) -> st.SearchStrategy[Any]:
    good = st.lists(st.floats(-2.0, 2.0), min_size=n, max_size=n)
    return st.one_of(
        good, SCALARS,
        st.lists(st.floats(-2.0, 2.0), min_size=0, max_size=n + 2),
        st.lists(SCALARS, min_size=n, max_size=n),
        good.map(lambda v: [v, v]),
        good.map(lambda v: [v[:1], v]),  # ragged
        good.map(lambda v: np.array(v) + 1j),
        good.map(lambda v: [str(x) for x in v]),
    )


# -- the API ------------------------------------------------------------------------------------
@tiers(120, 2000)
@given(start=vectors(3), end=vectors(3), duration=SCALARS, t0=SCALARS, t=SCALARS)
def test_paths_and_profiles(start, end, duration, t0, t):
    ref = outcome(lambda: PathReference(Line(start, end), Sinusoidal(), duration=duration,
                                        t_start=t0))
    if not isinstance(ref, TrajikError):
        s = outcome(lambda: ref.sample(t))
        if not isinstance(s, TrajikError):
            assert np.all(np.isfinite(s.x)) and s.x.shape[1] == 3


@tiers(60, 1000)
@given(center=vectors(3), start=vectors(3), axis=vectors(3), angle=SCALARS)
def test_arcs(center, start, axis, angle):
    outcome(lambda: Arc(center, start, axis, angle))


@tiers(60, 1000)
@given(value=vectors(2), t0=SCALARS, t1=SCALARS, points=vectors(3), durations=SCALARS)
def test_constants_and_waypoints(value, t0, t1, points, durations):
    outcome(lambda: ConstantVector(value, t_start=t0, t_end=t1))
    outcome(lambda: waypoints([points, [0.1, 0.2, 0.3]], durations))


@tiers(40, 600)
@given(diagonal=vectors(3), duration=SCALARS)
def test_slerp(diagonal, duration):
    def build():
        R0 = np.diag(diagonal) if isinstance(diagonal, list) and len(diagonal) == 3 and all(
            isinstance(v, float) for v in diagonal) else diagonal
        return Slerp(R0, np.eye(3), Sinusoidal(), duration=duration)

    outcome(build)


FORMULA_PARTS = st.sampled_from(
    ["t", "9", "0", "0.5", "pi", "e", "**", "^", "*", "/", "+", "-", "(", ")", ",", "sin(",
     "log(", "exp(", "sqrt(", "abs(", "max(", "atan2(", "9**9**9", "1e308", "x", "__import__",
     "lambda", "'", "[", ";", "j", "1j", " ", "\\", "\n", "\ufeff"])


@tiers(150, 3000)
@given(parts=st.lists(FORMULA_PARTS, min_size=1, max_size=25), t_end=SCALARS)
def test_formulas(parts, t_end):
    text = "".join(parts)
    ref = outcome(lambda: FormulaReference([text, "t"], t_end=t_end))
    if not isinstance(ref, TrajikError):
        outcome(lambda: ref.sample(np.linspace(0.0, 1.0, 5)))


@tiers(60, 1000)
@given(t=vectors(6), x=vectors(6), smoothing=st.one_of(st.none(), SCALARS))
def test_sampled_arrays(t, x, smoothing):
    outcome(lambda: SampledReference(t, x, smoothing=smoothing))


@tiers(60, 1000)
@given(a=vectors(2), d=vectors(2), alpha=vectors(2), q=vectors(2))
def test_dh_chains(a, d, alpha, q):
    chain = outcome(lambda: dh_chain(a=a, d=d, alpha=alpha))
    if not isinstance(chain, TrajikError):
        outcome(lambda: chain.fk(q))


PUMA = presets.puma560_arm()


@tiers(50, 800)
@given(target=vectors(3), guess=vectors(3), damping=SCALARS, tol=SCALARS,
       iterations=st.sampled_from([1, 5, 0, -1, True, 2.5, "3", None]))
def test_solve_ik(target, guess, damping, tol, iterations):
    outcome(lambda: solve_ik(PUMA, Task.position_only(), target, guess, damping=damping, tol=tol,
                             max_iterations=iterations))


# -- files --------------------------------------------------------------------------------------
CSV_ROWS = st.lists(st.lists(st.sampled_from(
    ["0", "0.1", "0.2", "1e-300", "2e-300", "nan", "inf", "-1", "abc", "", " ", "1,5", "0x10",
     "1e400", "\"", "t", "x"]), min_size=0, max_size=4), min_size=0, max_size=8)


@tiers(100, 2000)
@given(rows=CSV_ROWS, bom=st.booleans(), crlf=st.booleans(),
       smoothing=st.sampled_from([None, 0.0, 1e-3, 1e12, 1e300, -1.0]))
def test_csv_files(tmp_path, rows, bom, crlf, smoothing):
    end = "\r\n" if crlf else "\n"
    text = ("\ufeff" if bom else "") + "t,x" + end + end.join(",".join(r) for r in rows)
    path = tmp_path / "ref.csv"
    path.write_text(text, encoding="utf-8")
    outcome(lambda: SampledReference.from_csv(path, smoothing=smoothing))


def test_special_files_are_refused_without_reading_them(tmp_path):
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    (tmp_path / "dir.csv").mkdir()
    (tmp_path / "link.csv").symlink_to(tmp_path / "missing.csv")
    for path in (fifo, Path("/dev/zero"), tmp_path / "dir.csv", tmp_path / "link.csv",
                 tmp_path / "none.csv"):
        assert isinstance(outcome(lambda p=path: SampledReference.from_csv(p)), TrajikError)
        assert isinstance(outcome(lambda p=path: chain_from_urdf(p)), TrajikError)


def _mutations(text: str) -> st.SearchStrategy[str]:
    cut = st.integers(0, len(text))
    return st.one_of(
        cut.map(lambda i: text[:i]),  # truncated
        st.tuples(cut, cut).map(lambda ij: text[:min(ij)] + text[max(ij):]),  # a hole
        st.tuples(cut, st.sampled_from(["nan", "1e400", "-", "<", "\"", "&", "\x00", "\ufeff",
                                        "<joint>", "]]>", "1 2"]))
        .map(lambda ia: text[:ia[0]] + ia[1] + text[ia[0]:]),
        st.just("\ufeff" + text),
    )


@tiers(80, 1500)
@given(text=_mutations(URDF_TEXT))
def test_urdf_text(text):
    outcome(lambda: chain_from_urdf(text))


def _mutate_doc(doc: dict[str, Any], path: list[str], value: Any) -> dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in doc.items()}
    table = out
    for key in path[:-1]:
        table = table.setdefault(key, {}) if isinstance(table.get(key, {}), dict) else {}
    table[path[-1]] = value
    return out


TOML_VALUES = st.one_of(
    st.sampled_from([True, "", "ik", "0.5", "eq11", -1, 0, 1e-300, 1e300, math.nan, math.inf,
                     [], [0], [0, 0, 0], [[0]], [1, "a"], {}, {"a": 1}, "../../etc/passwd",
                     "/dev/zero", "x" * 300, 2**70]),
    st.floats(allow_nan=True), st.integers(-10**9, 10**9), st.text(max_size=20))


def _keys(doc: dict[str, Any], prefix: tuple[str, ...] = ()) -> list[list[str]]:
    keys = []
    for k, v in doc.items():
        keys.append([*prefix, k])
        if isinstance(v, dict):
            keys += _keys(v, (*prefix, k))
    return keys


SCENARIO_KEYS = [(name, key) for name, d in SCENARIOS.items() for key in _keys(d)]


@tiers(150, 3000)
@given(case=st.sampled_from(SCENARIO_KEYS), value=TOML_VALUES)
def test_scenario_documents(case, value):
    name, key = case
    doc = _mutate_doc(SCENARIOS[name], key, value)
    outcome(lambda: parse_scenario(doc, base_dir=EXAMPLES))


# -- writes -------------------------------------------------------------------------------------
def _tree(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            if p.is_file() and not p.is_symlink() else "link" if p.is_symlink() else "dir"
            for p in sorted(root.rglob("*"))}


@pytest.fixture(scope="module")
def trajectory() -> JointTrajectory:
    from trajik.tracking import track

    arm = presets.puma560_arm()
    start = arm.fk(np.zeros(3))[:3, 3]
    ref = PathReference(Line(start, start + np.array([0.0, 0.05, -0.05])), Sinusoidal(),
                        duration=0.1)
    return track(arm, ref, q0=np.zeros(3), dt=0.01)


TARGETS = st.sampled_from(["new", "file", "dir", "link-out", "dangling", "below-file",
                           "missing-dir", "run", "run.npz"])


@tiers(60, 800)
@given(kind=TARGETS, writer=st.sampled_from(["csv", "npz", "json"]),
       overwrite=st.booleans())
def test_writes_stay_inside_and_are_whole(tmp_path_factory, trajectory, kind, writer,
                                          overwrite):
    base = tmp_path_factory.mktemp("w")
    outside, out = base / "outside", base / "out"
    outside.mkdir()
    out.mkdir()
    (outside / "precious.txt").write_text("keep me")
    (out / "file").write_text("old")
    (out / "dir").mkdir()
    (out / "link-out").symlink_to(outside / "precious.txt")
    (out / "dangling").symlink_to(outside / "nothing-yet.txt")
    (out / "run.npz").write_bytes(b"old")
    target = {"below-file": out / "file" / "x", "missing-dir": out / "no" / "x"}.get(
        kind, out / kind)
    before = _tree(outside)
    write = {"csv": lambda: trajectory.to_csv(target, overwrite=overwrite),
             "npz": lambda: trajectory.to_npz(target, overwrite=overwrite),
             "json": lambda: trajectory.write_summary(target, overwrite=overwrite)}[writer]
    result = outcome(write)
    assert _tree(outside) == before  # nothing outside touched, no link followed
    assert not [p for p in out.rglob("*.part")]  # no temporary left behind
    if isinstance(result, Path):
        assert result.is_file() and not result.is_symlink()
        if writer == "npz":
            back = JointTrajectory.from_npz(result)
            np.testing.assert_array_equal(back.q, trajectory.q)


@tiers(40, 600)
@given(cut=st.integers(0, 4000), junk=st.binary(max_size=20), flip=st.integers(0, 10**6))
def test_damaged_npz_is_a_named_error(tmp_path_factory, trajectory, cut, junk, flip):
    d = tmp_path_factory.mktemp("npz")
    p = trajectory.to_npz(d / "t.npz")
    data = bytearray(p.read_bytes())
    data[flip % len(data)] ^= 0x5A  # one byte anywhere: headers, CRCs, compressed arrays
    p.write_bytes(bytes(data[:cut]) + junk if cut < len(data) else bytes(data) + junk)
    got = outcome(lambda: JointTrajectory.from_npz(p))
    if not isinstance(got, TrajikError):
        np.testing.assert_array_equal(got.q, trajectory.q)


# -- the command line ---------------------------------------------------------------------------
ARGS = st.sampled_from(["run", "check", "plot", "demo", "robots", "--out", "--force",
                        "--jobs", "0", "-1", "x", "--figures", "errors,zzz", "--report",
                        "BAD", "FILE", "DIR", "FIFO", "ZERO", "--method", "--debug-not"])


@tiers(60, 1000)
@given(argv=st.lists(ARGS, min_size=1, max_size=5))
def test_command_lines(tmp_path_factory, capsys, argv):
    base = tmp_path_factory.mktemp("cli")
    bad = base / "bad.toml"
    bad.write_text("[robot]\npreset = 'nope'\n")
    (base / "file").write_text("x")
    fifo = base / "fifo.toml"
    os.mkfifo(fifo)
    subst = {"BAD": str(bad), "FILE": str(base / "file"), "DIR": str(base),
             "FIFO": str(fifo), "ZERO": "/dev/zero"}
    argv = [subst.get(a, a) for a in argv]
    if argv[0] == "demo":
        argv = ["demo", "irb6", "--out", str(base / "file")]  # fails fast: --out is a file
    cwd = os.getcwd()
    os.chdir(base)  # whatever it writes stays in base
    try:
        with time_limit():
            code = main(argv)
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    assert code in (0, 1, 2), (argv, code, err)
    assert "Traceback" not in err, (argv, err)


SLOW = pytest.mark.slow


@SLOW
def test_slow_tier_runs_thousands_of_cases(request):
    """The slow tier: every property above again with its thousands of cases (``-m slow``)."""
    import subprocess
    import sys

    if "slow" not in str(request.config.getoption("-m") or "").replace("not slow", ""):
        pytest.skip("the fuzz suite's slow tier runs only when asked for: pytest -m slow")

    env = {**os.environ, "TRAJIK_FUZZ_SLOW": "1"}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           __file__, "-m", "not slow"], env=env, capture_output=True,
                          text=True, timeout=6 * 3600)
    assert proc.returncode == 0, proc.stdout[-4000:]
