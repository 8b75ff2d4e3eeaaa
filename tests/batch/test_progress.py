"""The batch progress line: done / total, failures, ETA; rewritten in place on a terminal."""

import io

from trajik.batch.progress import Progress


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_counts_failures_and_extrapolates_the_time_left(monkeypatch):
    clock = Clock()
    monkeypatch.setattr("trajik.batch.progress.time.perf_counter", clock)
    out = io.StringIO()
    bar = Progress(4, "2 workers", stream=out)
    clock.now += 2.0
    bar.step("a", "ok")
    clock.now += 4.0
    bar.step("b", "failed", failed=True)
    clock.now += 3.0
    bar.step("c", "events")
    bar.step("d", "ok")
    bar.close()
    assert out.getvalue().splitlines() == [
        "trajik: running 4 jobs (2 workers)",
        "trajik: [1/4] a: ok (2.0 s, ETA 6 s)",        # 2 s per job, 3 left
        "trajik: [2/4] b: failed, 1 failed (6.0 s, ETA 6 s)",
        "trajik: [3/4] c: events, 1 failed (9.0 s, ETA 3 s)",
        "trajik: [4/4] d: ok, 1 failed (9.0 s)",
    ]


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_on_a_terminal_the_line_is_rewritten_and_failures_stay(monkeypatch):
    monkeypatch.setattr("trajik.batch.progress.time.perf_counter", Clock())
    out = Tty()
    bar = Progress(3, "x", stream=out)
    bar.step("a", "ok")
    bar.step("b", "failed", failed=True)
    bar.step("c", "ok")
    bar.close()
    assert out.getvalue() == (
        "trajik: running 3 jobs (x)\n"
        "trajik: [1/3] a: ok (0.0 s, ETA 0 s)\r\x1b[K"        # rewritten by the next line
        "trajik: [2/3] b: failed, 1 failed (0.0 s, ETA 0 s)\n"  # a failure stays on screen
        "trajik: [3/3] c: ok, 1 failed (0.0 s)\n")


def test_silent_when_disabled_and_for_one_quick_job():
    out = io.StringIO()
    bar = Progress(5, "x", enabled=False, stream=out)
    bar.step("a", "ok")
    bar.close()
    one = Progress(1, "y", stream=out)
    one.step("y", "ok")
    one.close()
    assert out.getvalue() == ""
