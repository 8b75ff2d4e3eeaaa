"""The ``trajik`` command line, in-process (``main([...])``) plus one console-entry smoke test."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import SMALL_SCENARIO, source_env
from trajik import __version__, demos
from trajik.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "scenarios"
PUMA_LINE = EXAMPLES / "puma_line.toml"

SMALL = SMALL_SCENARIO


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def one_error_line(err):
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# -- basics ---------------------------------------------------------------------------------------
def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"trajik {__version__}"


def test_console_entry_smoke():
    env = source_env()
    proc = subprocess.run([sys.executable, "-m", "trajik.cli", "--version"], capture_output=True,
                          text=True, env=env, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"trajik {__version__}"


def test_console_entry_exits_at_once_with_everything_printed(capsys):
    # run() leaves by os._exit: what main() printed to a pipe must still arrive, with its code
    assert main(["robots"]) == 0
    printed = capsys.readouterr().out
    env = source_env()
    proc = subprocess.run([sys.executable, "-m", "trajik.cli", "robots"], capture_output=True,
                          text=True, env=env, timeout=120, check=False)
    assert (proc.returncode, proc.stdout) == (0, printed)
    proc = subprocess.run([sys.executable, "-m", "trajik.cli", "demo", "nonsense"],
                          capture_output=True, text=True, env=env, timeout=120, check=False)
    assert proc.returncode == 2 and "invalid choice: 'nonsense'" in proc.stderr


@pytest.mark.parametrize("command", ["robots", "demo", "run", "check", "plot"])
def test_help_of_each_command_has_an_example(command, capsys):
    assert main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert "example: trajik " + command in out


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_usage_error_is_exit_2(capsys):
    assert main(["demo", "nonsense"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_robots_lists_every_preset(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name in ("puma560", "puma560_arm", "irb6", "planar2r", "panda", "ur5e", "iiwa14"):
        assert f"{name}:" in out
    assert "q3-q4" in out
    # Franka's joint 1: 2.175 rad/s and 15 rad/s^2, shown in degrees
    assert "panda_joint1 revolute  [-166.003, 166.003] deg, 124.6 deg/s, 859.4 deg/s^2" in out


# -- demo -----------------------------------------------------------------------------------------
def test_demo_without_arguments_never_overwrites(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    first = main(["demo"])
    assert first in (0, 1)
    out = capsys.readouterr().out
    # an 80-100 column terminal: every line of the tables and events fits
    assert max(len(line) for line in out.splitlines() if line.startswith("  ")) <= 100
    for name in ("puma", "irb6"):  # each demo writes a self-contained report and says so
        report = tmp_path / "trajik-demo" / name / "report.html"
        assert report.is_file() and f"open {report.relative_to(tmp_path)}" in out
        assert 'src="data:image/png;base64,' in report.read_text()
    assert (tmp_path / "trajik-demo" / "puma" / "trajectory.csv").is_file()
    assert main(["demo", "puma"]) in (0, 1)
    assert (tmp_path / "trajik-demo-2" / "trajectory.csv").is_file()
    if hasattr(demos, "run_irb6"):
        assert (tmp_path / "trajik-demo" / "irb6" / "trajectory.csv").is_file()


def test_demo_existing_out_needs_force(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["demo", "puma", "--out", str(out)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "--out: exists and is not empty" in line
    assert not (out / "trajectory.csv").exists()
    assert main(["demo", "puma", "--out", str(out), "--force"]) == 0
    assert (out / "trajectory.csv").is_file() and (out / "keep.txt").read_text() == "mine"


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc (Linux)")
def test_a_demo_directory_that_cannot_be_made_is_named_before_anything_runs(capsys):
    assert main(["demo", "puma", "--out", "/proc/trajik-cannot-be-made"]) == 2
    err = capsys.readouterr().err
    assert "--out: cannot be created (" in one_error_line(err) and "Traceback" not in err


def test_a_demo_stopped_before_writing_leaves_no_empty_directory(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("trajik.demos.solve_puma", interrupted)
    out = tmp_path / "new" / "demo"
    assert main(["demo", "puma", "--out", str(out)]) == 130
    assert not (tmp_path / "new").exists()  # (made for the demo, removed again: empty)
    assert "interrupted" in capsys.readouterr().err


def _interrupted_figure(*args, **kwargs):
    raise KeyboardInterrupt  # as Ctrl-C would, in the process drawing the figure


def _failed_figure(*args, **kwargs):
    from trajik.exceptions import TrajikError

    raise TrajikError("joints.png: the disk is full")


@pytest.mark.parametrize(("figure", "code", "message"), [
    (_interrupted_figure, 130, "interrupted"),
    (_failed_figure, 2, "joints.png: the disk is full"),
])
def test_a_demo_whose_file_fails_writes_no_report(tmp_path, capsys, monkeypatch, figure, code,
                                                 message):
    # the files are written in forked processes (trajik._writer): a part that fails there stops
    # the demo with its reason, and the report, which would claim every file, is not written
    monkeypatch.setattr("trajik.demos.puma.plot_joints", figure)
    out = tmp_path / "demo"
    assert main(["demo", "puma", "--out", str(out)]) == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    names = {p.name for p in out.iterdir()}
    assert "report.html" not in names and "joints.png" not in names
    assert {"trajectory.csv", "errors.png"} <= names  # (the other parts are whole)
    assert not [n for n in names if n.startswith(".")]  # no temporary file left


# -- run ------------------------------------------------------------------------------------------
def test_run_puma_line_reproduces_demo_puma(tmp_path, capsys):
    assert main(["demo", "puma", "--out", str(tmp_path / "demo")]) == 0
    assert main(["run", str(PUMA_LINE), "--out", str(tmp_path / "runs")]) == 0
    run_dir = tmp_path / "runs" / "puma_line"
    assert (run_dir / "trajectory.csv").read_bytes() == \
        (tmp_path / "demo" / "trajectory.csv").read_bytes()
    for name in ("trajectory.npz", "summary.json", "errors.png", "joints.png", "sigma.png",
                 "report.html"):
        assert (run_dir / name).is_file(), name
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["scenario"]["reference"]["type"] == "line"
    assert summary["trajik_version"] == __version__
    assert {"solve_s", "loop_s"} <= set(summary["timings"])
    assert "puma_line: ok" in capsys.readouterr().out


def test_run_format_ros2_writes_the_yaml_beside_the_csv(tmp_path, capsys):
    yaml = pytest.importorskip("yaml")
    a = write(tmp_path, "a.toml", SMALL)
    b = write(tmp_path, "b.toml", SMALL.replace("length = 0.2", "length = 0.1"))
    assert main(["run", str(a), str(b), "--out", str(tmp_path / "runs"), "--jobs", "2",
                 "--format", "ros2"]) == 0
    for name in ("a", "b"):
        run_dir = tmp_path / "runs" / name
        rows = (run_dir / "trajectory.csv").read_text().splitlines()
        doc = yaml.safe_load((run_dir / "trajectory.ros2.yaml").read_text())
        assert len(doc["points"]) == len(rows) - 1
        assert doc["points"][-1]["positions"] == [float(v) for v in rows[-1].split(",")[1:4]]
        goal = yaml.safe_load((run_dir / "goal.ros2.yaml").read_text())
        assert len(goal["trajectory"]["points"]) == len(rows) - 2  # without t = 0
    assert main(["run", str(a), "--out", str(tmp_path / "x"), "--format", "bag"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_run_several_in_parallel_with_progress(tmp_path, capsys):
    a = write(tmp_path, "a.toml", SMALL)
    b = write(tmp_path, "b.toml", SMALL.replace("length = 0.2", "length = 0.1"))
    assert main(["run", str(a), str(b), "--out", str(tmp_path / "runs"), "--jobs", "2"]) == 0
    captured = capsys.readouterr()
    assert "[1/2]" in captured.err and "[2/2]" in captured.err
    assert (tmp_path / "runs" / "a" / "trajectory.csv").is_file()
    assert (tmp_path / "runs" / "b" / "trajectory.csv").is_file()
    assert captured.out.index("a: ok") < captured.out.index("b: ok")  # in the order given


class _DyingPool:
    # a real process pool whose worker dies (as SIGKILL or the OOM killer would) on run "b"
    def __init__(self):
        import concurrent.futures

        self.pool = concurrent.futures.ProcessPoolExecutor(1)
        self._max_workers = 1

    def submit(self, fn, job_fn, job):
        import os

        if job.name == "b":
            return self.pool.submit(os._exit, 9)
        return self.pool.submit(fn, job_fn, job)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.pool.shutdown(wait=True, cancel_futures=True)


def test_runs_a_dead_worker_left_unfinished_exit_3_not_bad_input(tmp_path, capsys, monkeypatch):
    import csv

    from trajik import cli

    paths = [write(tmp_path, f"{n}.toml", SMALL) for n in "abc"]
    monkeypatch.setattr(cli, "_executor", lambda args, jobs: _DyingPool())
    code = main(["run", *map(str, paths), "--out", str(tmp_path / "runs"), "--jobs", "2"])
    assert code == 3  # (2 would say the input was bad: it was not)
    rows = {r["name"]: r for r in csv.DictReader((tmp_path / "runs" / "batch.csv").open())}
    assert rows["a"]["status"] == "ok" and (tmp_path / "runs" / "a" / "trajectory.csv").is_file()
    assert rows["b"]["status"] == "failed" and "worker process died" in rows["b"]["error"]
    assert rows["c"]["status"] == "failed" and rows["c"]["error"].endswith(
        "not run: a worker process died and the pool stopped taking jobs")
    assert not (tmp_path / "runs" / "b").exists()


def test_run_refuses_a_run_directory_inside_another(tmp_path, capsys):
    outer = write(tmp_path, "a.toml", SMALL + 'directory = "runs/a"\n')  # (in [output])
    inner = write(tmp_path, "b.toml", SMALL + 'directory = "runs/a/b"\n')
    import os

    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert main(["run", str(outer), str(inner)]) == 2
    finally:
        os.chdir(cwd)
    line = one_error_line(capsys.readouterr().err)
    assert "output.directory: " in line
    assert "b.toml would write inside runs/a, the directory of" in line
    assert "a.toml" in line and "none inside another" in line
    assert not (tmp_path / "runs").exists()  # refused before anything ran


def test_run_takes_a_directory_or_a_quoted_glob_of_scenarios(tmp_path, capsys, monkeypatch):
    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    write(scenarios, "b.toml", SMALL)
    write(scenarios, "a.toml", SMALL.replace("length = 0.2", "length = 0.1"))
    (scenarios / "notes.txt").write_text("not a scenario")
    assert main(["run", str(scenarios), "--out", str(tmp_path / "runs"), "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert out.index("a: ok") < out.index("b: ok")  # (sorted)
    assert (tmp_path / "runs" / "a" / "trajectory.csv").is_file()
    assert main(["check", str(scenarios / "*.toml")]) == 0
    out = capsys.readouterr().out
    assert f"{scenarios / 'a.toml'}: valid" in out and f"{scenarios / 'b.toml'}: valid" in out
    (tmp_path / "empty").mkdir()
    monkeypatch.chdir(tmp_path)  # (short names: a long one is shortened in the message)
    for nothing in ("empty", "scenarios/*.yaml"):
        assert main(["run", nothing, "--out", "none"]) == 2
        line = one_error_line(capsys.readouterr().err)
        assert "scenario: names no .toml scenario file" in line and nothing in line
    assert not (tmp_path / "none").exists()


def test_run_never_overwrites_without_force(tmp_path, capsys):
    s = write(tmp_path, "s.toml", SMALL)
    out = tmp_path / "runs"
    assert main(["run", str(s), "--out", str(out)]) == 0
    before = (out / "s" / "trajectory.csv").stat().st_mtime_ns
    capsys.readouterr()
    assert main(["run", str(s), "--out", str(out)]) == 2
    assert "--out: exists and is not empty" in one_error_line(capsys.readouterr().err)
    assert (out / "s" / "trajectory.csv").stat().st_mtime_ns == before
    assert main(["run", str(s), "--out", str(out), "--force"]) == 0


def test_run_without_out_uses_output_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = write(tmp_path, "s.toml", SMALL + 'directory = "results/here"\n')
    assert main(["run", str(s)]) == 0
    assert (tmp_path / "results" / "here" / "report.html").is_file()


def test_run_with_events_exits_1(tmp_path, capsys):
    text = SMALL.replace('preset = "puma560_arm"', 'preset = "puma560_arm"\ndegrees = true\n'
                         "limits = { q2 = [-5, 5] }")
    s = write(tmp_path, "limited.toml", text)
    assert main(["run", str(s), "--out", str(tmp_path / "runs")]) == 1
    out = capsys.readouterr().out
    assert "limited: events" in out and "event: limit" in out


BAD_RUNS = [
    (SMALL.replace("Kp = 100", "Kp = -1"),
     "scheme.Kp: gains must be positive (got -1; expected"),
    (SMALL.replace("Kp = 100", "kp = 100"), "scheme.kp: unknown key for the scheme; did you "
     "mean 'Kp'?"),
    (SMALL.replace("Kd = 20", 'Kd = "20"'), "scheme.Kd: must be a number or a list of numbers"),
    (SMALL.replace("q0 = [0, 0, 0]", "q0 = [0, 0]"), "run.q0: has the wrong length (got 2;"),
    (SMALL.replace("q0 = [0, 0, 0]", "q0 = [0.3, 0, 0]"), "run.q0: the start is unreachable"),
    (SMALL.replace('"puma560_arm"', '"puma_arm"'), "robot.preset: unknown value; did you mean "
     "'puma560_arm'?"),
    (SMALL.replace('law = "resolved-acceleration"', 'law = "newton"'), "scheme.law: unknown law"),
    (SMALL.replace("dt = 0.005", "dt = 0.003"), "run.dt: does not divide the horizon"),
    (SMALL.replace("length = 0.2", "length = 0.2\nlenght = 0.2"),
     "reference.lenght: unknown key for a 'line' reference; did you mean 'length'?"),
    (SMALL.replace("[run]", "[run\n"), ": line 14, column 5: malformed TOML: Expected ']'"),
    (SMALL.replace('type = "line"', 'type = "formula"\nexpressions = ["0.45", "sin(t", "0"]\n'
                   "t_end = 1.0").replace("start = [0.4521, -0.15005, 0.4318]\n", "")
     .replace("direction = [0, 1, -1]\nlength = 0.2\nduration = 0.2\n", ""),
     "reference.expressions[1]: syntax error"),
    (SMALL.replace('type = "line"', 'type = "formula"\nexpressions = ["0.45", "u*t", "0"]\n'
                   "t_end = 1.0").replace("start = [0.4521, -0.15005, 0.4318]\n", "")
     .replace("direction = [0, 1, -1]\nlength = 0.2\nduration = 0.2\n", ""),
     "reference.expressions[1]: unknown name 'u'"),
]


@pytest.mark.parametrize("text, expected", BAD_RUNS, ids=[e[1].split(":")[0] + f"-{i}"
                                                          for i, e in enumerate(BAD_RUNS)])
def test_bad_scenario_is_one_line_and_exit_2(tmp_path, capsys, text, expected):
    s = write(tmp_path, "bad.toml", text)
    assert main(["run", str(s), "--out", str(tmp_path / "runs")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith(f"trajik: {s}: ")
    assert expected in line
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("rows, expected", [
    ("t,x,y\n0,0.4521,-0.15005\n0.1,0.4521,-0.1\n", "reference.columns: data.csv: not in the "
     "header: ['z']"),
    ("t,x,y,z\n0,0.4521,-0.15005,0.4318\n0.2,0.4521,-0.1,0.4\n0.1,0.4521,-0.1,0.4\n",
     "reference.path: data.csv, line 4, column 't': time goes backwards"),
])
def test_bad_csv_is_one_line_and_exit_2(tmp_path, capsys, rows, expected):
    (tmp_path / "data.csv").write_text(rows)
    text = SMALL.replace('type = "line"', 'type = "csv"\npath = "data.csv"\n'
                         'columns = ["x", "y", "z"]').replace(
        "start = [0.4521, -0.15005, 0.4318]\ndirection = [0, 1, -1]\nlength = 0.2\n"
        "duration = 0.2\n", "")
    s = write(tmp_path, "csvref.toml", text)
    assert main(["run", str(s), "--out", str(tmp_path / "runs")]) == 2
    assert expected in one_error_line(capsys.readouterr().err)


def test_singular_start_found_by_the_solver_is_exit_2(tmp_path, capsys):
    # the elbow stretched out: the wrist-centre Jacobian is singular at q0
    text = SMALL.replace("start = [0.4521, -0.15005, 0.4318]", 'start = "fk(q0)"').replace(
        "q0 = [0, 0, 0]", "q0 = [0, 0, -1.5238184104468135]")
    s = write(tmp_path, "stretched.toml", text)
    # the same kind of loop compiled first: on a cold cache a run of over a second also prints
    # its progress lines (a lone error line is this test's point, not the compile)
    assert main(["run", str(write(tmp_path, "warm.toml", SMALL)), "--out",
                 str(tmp_path / "warm")]) == 0
    capsys.readouterr()
    assert main(["run", str(s), "--out", str(tmp_path / "runs")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith(f"trajik: {s}: run.q0: the task Jacobian is singular")


def test_bad_scenarios_are_each_reported_and_the_others_run(tmp_path, capsys, monkeypatch):
    # relative paths: a long temporary directory (pytest-xdist's) would shorten the echoed value
    monkeypatch.chdir(tmp_path)
    here = Path()
    good = write(here, "good.toml", SMALL)
    bad1 = write(here, "bad1.toml", SMALL.replace("Kp = 100", "Kp = 0"))
    bad2 = write(here, "bad2.toml", SMALL.replace("dt = 0.005", "dt = -1"))
    missing = here / "missing.toml"
    out = here / "r"
    assert main(["run", str(good), str(bad1), str(bad2), str(missing), "--out", str(out),
                 "--jobs", "1"]) == 2
    captured = capsys.readouterr()
    errors = [line for line in captured.err.splitlines()
              if line.startswith(("trajik: bad", "trajik: missing"))]
    assert errors == [f"trajik: {bad1}: scheme.Kp: gains must be positive (got 0; expected a "
                      "number > 0 or 3 values)",
                      f"trajik: {bad2}: run.dt: must be positive (got -1; expected a number > 0)",
                      f"trajik: {missing}: scenario: file not found (got '{missing}'; expected a "
                      "path to a .toml scenario)"]
    assert "Traceback" not in captured.err
    assert "good: ok" in captured.out
    assert sorted(p.name for p in out.iterdir()) == ["batch.csv", "batch.html", "good"]
    rows = (out / "batch.csv").read_text().splitlines()
    assert [r.split(",")[:2] for r in rows[1:]] == [["good", "ok"], ["bad1", "failed"],
                                                    ["bad2", "failed"], ["missing", "failed"]]


def test_debug_shows_the_traceback(tmp_path):
    from trajik.exceptions import ScenarioError

    s = write(tmp_path, "bad.toml", SMALL.replace("Kp = 100", "Kp = -1"))
    with pytest.raises(ScenarioError, match="scheme.Kp"):
        main(["run", str(s), "--out", str(tmp_path / "runs"), "--debug"])


def test_missing_scenario_file(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "scenario: file not found" in one_error_line(capsys.readouterr().err)


# -- check ----------------------------------------------------------------------------------------
def test_check_valid_scenario(capsys):
    assert main(["check", str(PUMA_LINE)]) == 0
    out = capsys.readouterr().out
    assert f"{PUMA_LINE}: valid" in out and "11/11 reference instants reached" in out
    assert "no singular crossing" in out


def test_check_output_fits_100_columns(capsys):
    # its longest findings (the admissibility test, a 7-joint start) wrap under their message
    assert main(["check", str(EXAMPLES / "irb6_ellipse.toml"),
                 str(EXAMPLES / "panda_limits.toml")]) == 1  # (panda: a limit warning)
    out = capsys.readouterr().out
    assert max(len(line) for line in out.splitlines() if line.startswith("  ")) <= 100
    joined = " ".join(out.split())
    assert "kernel-tangent crossing at t = 3 s: admissible" in joined
    assert "position-level test (26): the reference meets the singular set's image" in joined
    assert "! limits the nearest IK solution leaves the limit of panda_joint4" in joined


def test_check_warns_about_limits_at_the_start(tmp_path, capsys):
    text = SMALL.replace('preset = "puma560_arm"', 'preset = "puma560_arm"\ndegrees = true\n'
                         "limits = { q3 = [10, 90] }")
    assert main(["check", str(write(tmp_path, "lim.toml", text))]) == 1
    assert "at the start: q3" in capsys.readouterr().out


def test_check_unreachable_start_is_exit_2(tmp_path, capsys):
    s = write(tmp_path, "far.toml", SMALL.replace("q0 = [0, 0, 0]", "q0 = [1, 1, 1]"))
    assert main(["check", str(s)]) == 2
    assert "run.q0: the start is unreachable" in one_error_line(capsys.readouterr().err)


def test_check_inadmissible_crossing_is_exit_2(tmp_path, capsys):
    text = (EXAMPLES / "irb6_ellipse.toml").read_text()
    text = text.replace('method = "normal-form"', 'method = "clik"')
    ok = write(tmp_path, "ellipse.toml", text)
    assert main(["check", str(ok)]) in (0, 1)
    assert "crossing at t = 3 s: admissible" in capsys.readouterr().out
    shifted = write(tmp_path, "shifted.toml",
                    text.replace('"0.7*sin(0.5*t - 1.5)"', '"0.01 + 0.7*sin(0.5*t - 1.5)"'))
    assert main(["check", str(shifted)]) == 2
    out = capsys.readouterr().out
    assert "has errors" in out and "INADMISSIBLE" in out


# -- plot -----------------------------------------------------------------------------------------
def test_plot_redraws_from_the_npz(tmp_path, capsys):
    s = write(tmp_path, "s.toml", SMALL)
    assert main(["run", str(s), "--out", str(tmp_path / "runs")]) == 0
    run_dir = tmp_path / "runs" / "s"
    (run_dir / "errors.png").unlink()
    assert main(["plot", str(run_dir), "--figures", "errors,sigma"]) == 0
    assert (run_dir / "errors.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (run_dir / "sigma.png").is_file()
    assert "report.html" in capsys.readouterr().out  # the report is refreshed too


def test_plot_needs_a_run_directory(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    assert "DIR: has no trajectory.npz" in one_error_line(capsys.readouterr().err)
    s = write(tmp_path, "s.toml", SMALL)
    assert main(["run", str(s), "--out", str(tmp_path / "runs")]) == 0
    capsys.readouterr()
    assert main(["plot", str(tmp_path / "runs" / "s"), "--figures", "errors,postcards"]) == 2
    assert "--figures: unknown figure (got 'postcards'" in one_error_line(capsys.readouterr().err)
    # the list is read as run reads it: spaces and empty items dropped; naming none is refused
    assert main(["plot", str(tmp_path / "runs" / "s"), "--figures", " errors,,joints ",
                 "--force"]) == 0
    assert "redrew errors.png, joints.png" in capsys.readouterr().out
    for nothing in ("none", ","):
        assert main(["plot", str(tmp_path / "runs" / "s"), "--figures", nothing]) == 2
        assert "--figures: names no figure to draw" in one_error_line(capsys.readouterr().err)


# -- batches (issue 15) ---------------------------------------------------------------------------
CSV_SCENARIO = """
[robot]
preset = "puma560_arm"
[reference]
type = "csv"
path = "not-used.csv"
[run]
dt = 0.005
q0 = "ik"
[output]
figures = ["errors"]
"""


def recorded_move(path, dy, n=21):
    """The PUMA arm's wrist centre moved by dy along y, rest to rest (quintic timing)."""
    p0 = np.array([0.4521, -0.15005, 0.4318])
    t = np.linspace(0.0, 0.2, n)
    s = (t / 0.2) ** 3 * (10 - 15 * t / 0.2 + 6 * (t / 0.2) ** 2)
    rows = [",".join(f"{v:.17g}" for v in (ti, *(p0 + si * np.array([0.0, dy, 0.0]))))
            for ti, si in zip(t, s, strict=True)]
    path.write_text("t,x,y,z\n" + "\n".join(rows) + "\n")


def test_inputs_solve_each_recording_with_one_summary(tmp_path, capsys):
    demos = tmp_path / "demos"
    demos.mkdir()
    for k in range(3):
        recorded_move(demos / f"demo{k}.csv", 0.03 * (k + 1))
    (demos / "broken.csv").write_text("t,x,y,z\n0,1,2,3\n0.1,1,2\n")
    s = write(tmp_path, "sc.toml", CSV_SCENARIO)
    out = tmp_path / "runs"
    code = main(["run", str(s), "--inputs", str(demos / "*.csv"), "--out", str(out),
                 "--jobs", "2", "--figures", "none"])
    captured = capsys.readouterr()
    assert code == 2, captured.err
    assert "broken.csv" in captured.err and "line 3: wrong number of cells" in captured.err
    assert sorted(p.name for p in out.iterdir()) == ["batch.csv", "batch.html", "demo0", "demo1",
                                                     "demo2"]
    assert not (out / "demo0" / "errors.png").exists()  # --figures none
    with (out / "batch.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["name"], r["status"], r["exit_code"]) for r in rows] == [
        ("broken", "failed", "2"), ("demo0", "ok", "0"), ("demo1", "ok", "0"), ("demo2", "ok", "0")]
    errors = [float(r["max_task_error_m"]) for r in rows[1:]]
    assert errors == sorted(errors)  # a longer move at the same speed profile: larger errors
    for r in rows[1:]:
        summary = json.loads((out / r["name"] / "summary.json").read_text())
        assert float(r["max_task_error_m"]) == pytest.approx(summary["max_task_error"], rel=1e-5)
    html = (out / "batch.html").read_text()
    assert '<a href="demo1/report.html">demo1</a>' in html


def test_inputs_need_one_csv_scenario(tmp_path, capsys):
    recorded_move(tmp_path / "a.csv", 0.03)
    assert main(["run", str(PUMA_LINE), "--inputs", str(tmp_path)]) == 2
    assert "--inputs: replaces the path of a csv reference (got 'line'" in \
        one_error_line(capsys.readouterr().err)
    s = write(tmp_path, "sc.toml", CSV_SCENARIO)
    assert main(["run", str(s), str(s), "--inputs", str(tmp_path)]) == 2
    assert "--inputs: needs exactly one scenario" in one_error_line(capsys.readouterr().err)


def test_resume_skips_finished_runs_only(tmp_path, capsys):
    a = write(tmp_path, "a.toml", SMALL)
    b = write(tmp_path, "b.toml", SMALL.replace("length = 0.2", "length = 0.1"))
    out = tmp_path / "runs"
    assert main(["run", str(a), "--out", str(out)]) == 0
    before = (out / "a" / "trajectory.csv").stat().st_mtime_ns
    capsys.readouterr()
    assert main(["run", str(a), str(b), "--out", str(out)]) == 2  # a exists: refused, b runs
    captured = capsys.readouterr()
    assert "--out: exists and is not empty" in captured.err and "b: ok" in captured.out
    (out / "b").rename(tmp_path / "b-first")
    assert main(["run", str(a), str(b), "--out", str(out), "--resume"]) == 0
    captured = capsys.readouterr()
    assert "a: skipped (finished earlier (ok))" in captured.out and "b: ok" in captured.out
    assert (out / "a" / "trajectory.csv").stat().st_mtime_ns == before
    assert (out / "b" / "trajectory.csv").read_bytes() == \
        (tmp_path / "b-first" / "trajectory.csv").read_bytes()
    rows = (out / "batch.csv").read_text().splitlines()
    assert [r.split(",")[1] for r in rows[1:]] == ["skipped", "ok"]


def test_unknown_figure_is_named(tmp_path, capsys):
    s = write(tmp_path, "s.toml", SMALL)
    assert main(["run", str(s), "--figures", "errors,joint"]) == 2
    assert "--figures: unknown figure (got 'joint'" in one_error_line(capsys.readouterr().err)


def test_ctrl_c_stops_cleanly_and_keeps_the_finished_runs(tmp_path):
    import signal
    import time

    n = 8
    paths = [write(tmp_path, f"s{k}.toml", SMALL.replace("length = 0.2", f"length = 0.{k + 1}"))
             for k in range(n)]
    out = tmp_path / "runs"
    env = source_env()
    # Ctrl-C as a terminal delivers it: a child inherits an ignored or blocked SIGINT from the
    # process that starts it, whatever ran there before. Under pytest-xdist the signal twice
    # never arrived (the cause was not found); the shim unblocks it and restores its default
    # action, then becomes trajik.
    shim = ("import os, signal, sys; signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT}); "
            "signal.signal(signal.SIGINT, signal.SIG_DFL); "
            "os.execv(sys.executable, [sys.executable, *sys.argv[1:]])")
    proc = subprocess.Popen([sys.executable, "-c", shim, "-m", "trajik.cli", "run",
                             *map(str, paths), "--out", str(out), "--jobs", "2"], env=env,
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while not any((out / f"s{k}").exists() for k in range(n)):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted:" in stderr
    rows = [line.split(",") for line in (out / "batch.csv").read_text().splitlines()[1:]]
    status = {r[0]: r[1] for r in rows}
    assert "cancelled" in status.values()
    assert {r[2] for r in rows if r[1] == "cancelled"} == {"130"}  # (exit_code: Ctrl-C's)
    kept = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert kept == sorted(k for k, st in status.items() if st != "cancelled"), (status, kept)
    for name in kept:  # every directory there is complete
        assert {"trajectory.csv", "trajectory.npz", "summary.json", "errors.png",
                "report.html"} <= {p.name for p in (out / name).iterdir()}, name
    assert not [p for p in out.iterdir() if p.name.endswith(".partial")]
    # and a resumed run finishes the rest
    assert main(["run", *map(str, paths), "--out", str(out), "--resume", "--jobs", "1"]) in (0, 1)
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(f"s{k}" for k in range(n))


def test_the_demo_offers_every_irb6_method_the_demo_has_and_no_other():
    # (the parser keeps its own list of names, so that --help loads no solver)
    from trajik import cli
    from trajik.demos.irb6 import IRB6_METHODS

    assert cli._IRB6_METHODS == tuple(IRB6_METHODS)
