"""What `trajik run` and `trajik plot` write, replace and keep: --force, --out, interrupts."""

import json

import numpy as np
import pytest

from tests.conftest import SMALL_SCENARIO
from trajik import _files
from trajik.cli import EXIT_INTERRUPTED, main

SMALL = SMALL_SCENARIO + 'formats = ["csv", "npz", "json"]\n'  # (in [output])


def _scenario(tmp_path, text=SMALL, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _error_line(err):
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_force_replaces_exactly_the_files_of_the_earlier_run(tmp_path, capsys):
    s = _scenario(tmp_path)
    runs = tmp_path / "runs"
    assert main(["run", str(s), "--out", str(runs)]) == 0
    run = runs / "s"
    listed = json.loads((run / _files.MANIFEST).read_text())["files"]
    assert sorted(listed) == ["errors.png", "report.html", "summary.json", "trajectory.csv",
                              "trajectory.npz"]
    (run / "notes.txt").write_text("mine")
    s.write_text(SMALL.replace('formats = ["csv", "npz", "json"]', 'formats = ["csv"]'))
    assert main(["run", str(s), "--out", str(runs), "--force"]) == 0
    # the old npz and summary are gone (plot cannot draw stale data); the user's file stays
    assert sorted(p.name for p in run.iterdir()) == sorted(
        ["errors.png", "report.html", "trajectory.csv", "notes.txt", _files.MANIFEST])
    capsys.readouterr()


def test_force_never_writes_through_a_link_nor_replaces_a_foreign_file(tmp_path, capsys):
    s = _scenario(tmp_path)
    runs = tmp_path / "runs"
    assert main(["run", str(s), "--out", str(runs)]) == 0
    run = runs / "s"
    outside = tmp_path / "precious.csv"
    outside.write_text("keep")
    (run / "trajectory.csv").unlink()
    (run / "trajectory.csv").symlink_to(outside)
    capsys.readouterr()
    assert main(["run", str(s), "--out", str(runs), "--force"]) == 0
    assert outside.read_text() == "keep"  # the link was removed, not followed
    assert not (run / "trajectory.csv").is_symlink()
    capsys.readouterr()
    mine = tmp_path / "mine"
    (mine / "s").mkdir(parents=True)
    (mine / "s" / "trajectory.csv").write_text("someone else's")
    assert main(["run", str(s), "--out", str(mine), "--force"]) == 2
    line = _error_line(capsys.readouterr().err)
    assert "trajectory.csv, which trajik did not write" in line
    assert (mine / "s" / "trajectory.csv").read_text() == "someone else's"


def test_out_that_is_a_file_or_below_one_is_one_line(tmp_path, capsys):
    s = _scenario(tmp_path)
    f = tmp_path / "file"
    f.write_text("x")
    for out in (f, f / "below"):
        assert main(["run", str(s), "--out", str(out)]) == 2
        assert "a file, not a directory" in _error_line(capsys.readouterr().err)
    assert f.read_text() == "x"


def test_a_batch_into_a_file_or_over_a_users_batch_csv_is_one_line(tmp_path, capsys):
    a, b = _scenario(tmp_path, name="a.toml"), _scenario(tmp_path, name="b.toml")
    f = tmp_path / "file"
    f.write_text("x")
    # (was: both runs failed under output.directory, then a FileExistsError traceback)
    assert main(["run", str(a), str(b), "--out", str(f), "--jobs", "1"]) == 2
    assert _error_line(capsys.readouterr().err) == (
        f"trajik: --out: is a file, not a directory (got '{f}'; expected a directory path)")
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "batch.csv").write_text("my own table")
    for extra in ([], ["--force"]):
        assert main(["run", str(a), str(b), "--out", str(runs), "--jobs", "1", *extra]) == 2
        assert "--out: holds batch.csv, which trajik did not write" in \
            _error_line(capsys.readouterr().err)
        assert (runs / "batch.csv").read_text() == "my own table"
        assert sorted(p.name for p in runs.iterdir()) == ["batch.csv"]  # nothing was run


def test_resume_never_takes_a_directory_without_manifest_for_a_finished_run(tmp_path, capsys):
    a, b = _scenario(tmp_path, name="a.toml"), _scenario(tmp_path, name="b.toml")
    runs = tmp_path / "runs"
    (runs / "a").mkdir(parents=True)
    (runs / "a" / "notes.txt").write_text("mine")
    # (was: 'a: skipped (finished earlier (ok))', exit 0, and a batch.csv that said so)
    assert main(["run", str(a), str(b), "--out", str(runs), "--resume", "--jobs", "1"]) == 2
    captured = capsys.readouterr()
    assert f"a.toml: --out: holds no finished run (no {_files.MANIFEST}); nothing was " \
        "overwritten" in _error_line(captured.err) and "b: ok" in captured.out
    assert sorted(p.name for p in (runs / "a").iterdir()) == ["notes.txt"]
    assert main(["run", str(a), str(b), "--out", str(runs), "--resume", "--force"]) == 0
    assert "b: skipped" in capsys.readouterr().out
    assert (runs / "a" / _files.MANIFEST).is_file() and (runs / "a" / "notes.txt").is_file()


def test_plot_out_needs_force_and_replaces_only_trajiks_files(tmp_path, capsys):
    s = _scenario(tmp_path)
    runs = tmp_path / "runs"
    assert main(["run", str(s), "--out", str(runs)]) == 0
    figs = tmp_path / "figs"
    figs.mkdir()
    (figs / "errors.png").write_bytes(b"my own figure")
    capsys.readouterr()
    assert main(["plot", str(runs / "s"), "--out", str(figs)]) == 2
    assert "--out: exists and is not empty" in _error_line(capsys.readouterr().err)
    assert main(["plot", str(runs / "s"), "--out", str(figs), "--force"]) == 2
    assert "errors.png, which trajik did not write" in _error_line(capsys.readouterr().err)
    assert (figs / "errors.png").read_bytes() == b"my own figure"
    (figs / "errors.png").unlink()
    assert main(["plot", str(runs / "s"), "--out", str(figs), "--figures", "errors"]) == 0
    assert (figs / "errors.png").read_bytes()[:4] == b"\x89PNG"
    assert "errors.png" in json.loads((figs / _files.MANIFEST).read_text())["files"]


@pytest.mark.parametrize("damage", ["truncate", "summary", "manifest", "no-manifest"])
def test_plot_of_a_damaged_run_directory_is_one_line(tmp_path, capsys, damage):
    s = _scenario(tmp_path)
    runs = tmp_path / "runs"
    assert main(["run", str(s), "--out", str(runs)]) == 0
    run = runs / "s"
    if damage == "truncate":
        (run / "trajectory.npz").write_bytes((run / "trajectory.npz").read_bytes()[:100])
    elif damage == "summary":
        (run / "summary.json").write_text("{not json")
    elif damage == "manifest":
        (run / _files.MANIFEST).write_text("[]")
    else:
        (run / _files.MANIFEST).unlink()
    capsys.readouterr()
    assert main(["plot", str(run)]) == 2
    line = _error_line(capsys.readouterr().err)
    assert line.startswith("trajik: DIR") or _files.MANIFEST in line


def test_an_interrupted_run_exits_130_and_keeps_the_earlier_run(tmp_path, capsys, monkeypatch):
    s = _scenario(tmp_path)
    runs = tmp_path / "runs"
    assert main(["run", str(s), "--out", str(runs)]) == 0
    run = runs / "s"
    before = {p.name: p.read_bytes() for p in run.iterdir()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # as Ctrl-C (or SIGTERM, which the CLI turns into it) would

    monkeypatch.setattr("trajik.scenarios.outputs.write_report", interrupted)
    capsys.readouterr()
    assert main(["run", str(s), "--out", str(runs), "--force"]) == EXIT_INTERRUPTED
    err = capsys.readouterr().err
    assert "interrupted" in err and "Traceback" not in err
    # nothing of the cut run is left, not even its staging directory; the earlier run is whole
    assert sorted(p.name for p in runs.iterdir()) == ["s"]
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before
    assert _files.verify(run, "trajectory.npz")


def test_an_interrupted_write_outside_a_run_exits_130(tmp_path, capsys, monkeypatch):
    s = _scenario(tmp_path)
    runs = tmp_path / "runs"
    assert main(["run", str(s), "--out", str(runs)]) == 0
    figs = tmp_path / "figs"

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("trajik.scenarios.outputs.write_report", interrupted)
    capsys.readouterr()
    assert main(["plot", str(runs / "s"), "--out", str(figs), "--report"]) == EXIT_INTERRUPTED
    assert "interrupted" in _error_line(capsys.readouterr().err)
    assert not list(figs.glob(".*.part"))  # the figures drawn are whole, no temporary left
    data = np.frombuffer((figs / "errors.png").read_bytes()[:4], dtype=np.uint8)
    assert data.tobytes() == b"\x89PNG"
