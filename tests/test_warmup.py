"""trajik.warmup: the kinds of run compiled ahead, their markers, and the progress line."""

import io
import time

import numpy as np
import pytest
from numba import njit

from trajik import warmup
from trajik.cli import main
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
    switches = [names.index(n) for n in ("square", "red", "rate", "general", "passage")]
    kinds = {tuple(sig[i] for i in switches) for sig in loop._run.signatures}
    # the size classes, redundancy, the law's calls and the passage each compiled apart
    assert len(kinds) >= 7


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

    term = _Terminal()
    with warmup.CompileProgress(term, interval=0.005, after=0.0):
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
