"""trajik.warmup: the kinds of run compiled ahead, their markers, and the progress line."""

import io
import time

import numpy as np
import pytest
from numba import njit

from tests.conftest import source_env
from trajik import warmup
from trajik.cli import main
from trajik.demos.irb6 import IRB6_METHODS
from trajik.exceptions import InvalidInput


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_warm_case_leaves_its_marker_and_its_run_is_right(tmp_path, monkeypatch):
    monkeypatch.setattr(warmup, "cache_dir", lambda: tmp_path)
    assert not warmup.is_warm(["puma"])
    seconds = warmup.warm(["puma"])
    assert set(seconds) == {"puma"} and seconds["puma"] > 0.0
    assert warmup.is_warm(["puma"])
    assert not warmup.is_warm(["puma", "pose"])
    # the marker names the kernel sources it was compiled from
    from trajik._kernels.cache import sources_digest

    assert [p.name for p in tmp_path.iterdir()] == [f"trajik-warm-puma-{sources_digest()[:16]}"]


def test_every_case_runs_and_reaches_its_kind_of_loop():
    from trajik._kernels import loop
    from trajik.results import JointTrajectory

    for case in warmup.CASES:
        result = case.run()
        if isinstance(result, JointTrajectory):  # solved to its end
            assert result.status in ("ok", "events"), case.name
    import inspect

    names = list(inspect.signature(loop._run.py_func).parameters)
    switches = [names.index(n) for n in ("square", "red", "general", "passage")]
    kinds = {tuple(str(sig[i]) for i in switches) for sig in loop._run.signatures}
    # the size classes, redundancy, the exact and other inverses, the passage compiled apart:
    # the 3-joint arm's exact inverse alone; the 6 x 6 Jacobian's exact and damped inverses in
    # one kind, with and without the passage; a redundant arm's inverse; redundancy resolution
    from numba import typeof

    three, six = str(typeof(loop.size_class(3, 3))), str(typeof(loop.size_class(6, 6)))
    assert (three, "none", "none", "none") in kinds
    assert (six, "none", "bool", "none") in kinds
    assert not [k for k in kinds if k[0] == six and k[1:3] == ("none", "none")]
    assert len(kinds) >= 5


def test_warming_waits_for_some_cases_and_reports_each_as_it_finishes(tmp_path, monkeypatch):
    monkeypatch.setattr(warmup, "cache_dir", lambda: tmp_path)
    stream = io.StringIO()
    with warmup.Warming(["puma", "puma-support"], progress=stream) as warming:
        assert set(warming.wait(["puma-support"])) == {"puma-support"}
        assert set(warming.done) == {"puma-support"}  # (in this process: run when waited for)
        assert warmup.is_warm(["puma-support"]) and not warmup.is_warm(["puma"])
        assert set(warming.wait()) == {"puma", "puma-support"}
        with pytest.raises(InvalidInput, match="warmup case: was not started here"):
            warming.wait(["pose"])
    # one report per case (wrapped lines continue indented)
    lines = [line for line in stream.getvalue().splitlines() if not line.startswith(" ")]
    assert [line.split("]")[0] for line in lines] == ["trajik warmup [1/2", "trajik warmup [2/2"]
    assert "] puma-support (" in lines[0] and "] puma (" in lines[1]
    # each report fits the 100 columns of the demo's tables (wrapped, the longest case named)
    long = max(warmup.CASES, key=lambda c: len(c.what))
    warming.progress = stream = io.StringIO()
    warming._report(long.name, 123.4)
    assert max(len(line) for line in stream.getvalue().splitlines()) <= 100
    assert long.what.split()[-1] in stream.getvalue()


def test_bad_warmup_requests_are_named():
    with pytest.raises(InvalidInput, match="warmup case"):
        warmup.warm(["nonsense"])
    with pytest.raises(InvalidInput, match="jobs"):
        warmup.warm(["puma"], jobs=0)
    assert main(["warmup", "nonsense"]) == 2
    assert main(["warmup", "--jobs", "0"]) == 2


def test_warmup_lists_its_cases(capsys):
    assert main(["warmup", "--list"]) == 0
    out = capsys.readouterr().out
    assert all(case.name in out for case in warmup.CASES)


def test_the_progress_line_shows_a_compile_on_a_terminal_only():
    def compile_something():
        @njit  # (a fresh function: compiled on every call of this test)
        def f(x):
            return np.sin(x) + np.cos(x) * x

        f(1.0)

    import threading

    term = _Terminal()
    threads = threading.active_count()
    with warmup.CompileProgress(term, interval=0.005, after=0.0):
        # no thread until something compiles (trajik demo forks its writer meanwhile)
        assert threading.active_count() == threads
        compile_something()
        time.sleep(0.05)
    text = term.getvalue()
    assert "compiling" in text and "compiled" in text and "kernels in" in text

    pipe = io.StringIO()  # not a terminal: nothing
    with warmup.CompileProgress(pipe, interval=0.005, after=0.0):
        compile_something()
    assert pipe.getvalue() == ""

    quiet = _Terminal()  # --quiet
    with warmup.CompileProgress(quiet, enabled=False, interval=0.005, after=0.0):
        compile_something()
    assert quiet.getvalue() == ""


_DEMO_COVERAGE = r"""
import importlib, json, pkgutil, sys
from pathlib import Path
from numba.core.registry import CPUDispatcher
import trajik._kernels as kernels
from trajik import warmup
from trajik.demos import run_irb6, run_puma

def compiled():  # every compiled (or loaded) signature of every kernel of trajik._kernels
    out = set()
    for info in pkgutil.iter_modules(kernels.__path__):
        module = importlib.import_module("trajik._kernels." + info.name)
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher):
                out |= {(info.name + "." + name, str(sig)) for sig in value.signatures}
    return out

out, demo, method, written_out = Path(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4] == "1"
for name in (warmup.demo_cases(demo, method, written_out) if demo else warmup.DEMO_CASES):
    warmup.case_named(name).run()
before = compiled()
if written_out:  # (the run the IRb-6 demo writes out, and its files)
    from trajik.demos import irb6_files, solve_example27

    for part in irb6_files(solve_example27(method), out, method=method).parts:
        part()
else:
    if demo in ("", "puma"):
        run_puma(out / "puma")
    if demo in ("", "irb6"):
        run_irb6(out / "irb6", method)
print(json.dumps(sorted({name for name, _ in compiled() - before})))
"""


@pytest.mark.parametrize(("demo", "method", "written_out"), [
    ("", "normal-form", False), ("irb6", "normal-form", False), ("puma", "normal-form", False),
    *(("irb6", m, True) for m in IRB6_METHODS)])
def test_the_demo_cases_cover_every_kernel_the_demo_runs(tmp_path, demo, method, written_out):
    # trajik demo warms the demos' cases on all cores, then runs: a kernel they miss would
    # compile after the warm-up, on one core (tens of seconds for a kind of loop). Each demo
    # alone, both, and the IRb-6 run written out, which starts once its own cases are compiled
    # (warmup.demo_cases). In a fresh process: in this one, earlier tests may have loaded the
    # demo's kernels already.
    import json
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _DEMO_COVERAGE, str(tmp_path), demo, method,
                           "1" if written_out else "0"], env=source_env(),
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []
