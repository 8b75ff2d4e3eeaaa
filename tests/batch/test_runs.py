"""Runs of a batch: recordings found, a run directory published whole, the batch summary."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from trajik import presets
from trajik._files import MANIFEST
from trajik.batch.runs import (
    RunJob,
    RunRecord,
    check_batch_directory,
    finished,
    finished_since,
    recordings,
    run_job,
    skipped,
    with_recording,
    write_batch_summary,
)
from trajik.exceptions import InvalidInput
from trajik.scenarios import load_scenario, solve

SCENARIO = """
[robot]
preset = "puma560_arm"
[reference]
type = "csv"
path = "placeholder.csv"
columns = ["x", "y", "z"]
[run]
dt = 0.005
q0 = "ik"
[output]
figures = []
"""


def recording(path, dy, n=21):
    """A rest-to-rest move of the PUMA arm's wrist centre by dy along y (quintic timing)."""
    p0 = presets.puma560_arm().fk(np.zeros(3))[:3, 3]
    t = np.linspace(0.0, 0.2, n)
    s = (t / 0.2) ** 3 * (10 - 15 * t / 0.2 + 6 * (t / 0.2) ** 2)
    p = p0 + np.outer(s, [0.0, dy, 0.0])
    rows = [",".join(f"{v:.17g}" for v in (ti, *pi)) for ti, pi in zip(t, p, strict=True)]
    path.write_text("t,x,y,z\n" + "\n".join(rows) + "\n")
    return path


def job(tmp_path, rec, **kw):
    source = tmp_path / "sc.toml"
    source.write_text(SCENARIO)
    return RunJob(rec.stem, str(source), SCENARIO, str(tmp_path / "out" / rec.stem),
                  recording=str(rec), **kw)


def test_recordings_of_a_directory_or_a_glob_sorted(tmp_path):
    for name in ("b.csv", "a.parquet", "c.CSV", "notes.txt"):
        (tmp_path / name).write_text("")
    assert [p.name for p in recordings(str(tmp_path))] == ["a.parquet", "b.csv", "c.CSV"]
    assert [p.name for p in recordings(str(tmp_path / "*.csv"))] == ["b.csv"]


def test_recordings_refuse_nothing_and_shared_stems(tmp_path):
    with pytest.raises(InvalidInput, match=r"--inputs: matches no file"):
        recordings(str(tmp_path / "*.csv"))
    (tmp_path / "a.csv").write_text("")
    (tmp_path / "a.parquet").write_text("")
    with pytest.raises(InvalidInput, match=r"would write to the same directory \(got 'a'"):
        recordings(str(tmp_path))


def test_with_recording_needs_a_csv_reference():
    doc = {"reference": {"type": "line"}}
    with pytest.raises(InvalidInput, match=r"--inputs: replaces the path of a csv reference "
                       r"\(got 'line'"):
        with_recording(doc, "a.csv")
    doc = {"reference": {"type": "csv", "path": "x.csv", "columns": ["x"]}}
    new = with_recording(doc, "a.csv")
    assert new["reference"] == {"type": "csv", "path": str(Path("a.csv").resolve()),
                                "columns": ["x"]}
    assert doc["reference"]["path"] == "x.csv"  # not modified


def test_a_recording_run_equals_the_scenario_written_for_it(tmp_path):
    rec = recording(tmp_path / "demo.csv", 0.05)
    result = run_job(job(tmp_path, rec))
    assert result.status == "ok" and result.samples == 41, result.error
    # independent of the batch path: the same scenario with the recording as its own path
    direct = tmp_path / "direct.toml"
    direct.write_text(SCENARIO.replace("placeholder.csv", "demo.csv"))
    want = solve(load_scenario(direct))
    out = tmp_path / "out" / "demo"
    got = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(got[:, 1:4], want.q, rtol=0, atol=1e-12)
    assert result.max_error == pytest.approx(float(want.error_norm.max()), rel=1e-12)
    assert sorted(p.name for p in out.iterdir()) == sorted([*result.files, MANIFEST])
    assert json.loads((out / "summary.json").read_text())["scenario_name"] == "demo"


def test_a_run_is_published_whole_and_stale_partials_are_replaced(tmp_path):
    rec = recording(tmp_path / "demo.csv", 0.05)
    stale = tmp_path / "out" / ".demo.partial"
    stale.mkdir(parents=True)
    (stale / "trajectory.csv").write_text("half")
    assert run_job(job(tmp_path, rec)).status == "ok"
    assert not stale.exists()
    assert finished(tmp_path / "out" / "demo")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["demo"]


def test_bad_input_and_write_errors_are_failed_records_with_no_directory(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z\n0,1,2,3\n")
    result = run_job(job(tmp_path, bad))
    assert result.status == "failed" and result.code == 2
    assert result.error.startswith(f"{bad} ({tmp_path / 'sc.toml'}): reference")
    assert not (tmp_path / "out" / "bad").exists()
    rec = recording(tmp_path / "demo.csv", 0.05)
    (tmp_path / "out").write_text("a file where the directory should be")
    result = run_job(job(tmp_path, rec))
    assert result.status == "failed" and "a file, not a directory" in result.error


def test_an_existing_run_is_refused_without_overwrite(tmp_path):
    rec = recording(tmp_path / "demo.csv", 0.05)
    assert run_job(job(tmp_path, rec)).status == "ok"
    again = run_job(job(tmp_path, rec))
    assert again.status == "failed" and "exists and is not empty" in again.error
    assert run_job(job(tmp_path, rec, overwrite=True)).status == "ok"


def test_skipped_reads_the_earlier_summary(tmp_path):
    rec = recording(tmp_path / "demo.csv", 0.05)
    first = run_job(job(tmp_path, rec))
    again = skipped(job(tmp_path, rec))
    assert (again.status, again.code, again.samples) == ("skipped", 0, first.samples)
    assert again.max_error == pytest.approx(first.max_error, rel=1e-12)


def test_a_run_published_as_the_batch_stopped_is_read_back_not_cancelled(tmp_path):
    # its worker published the directory, but its result never came back (an interrupt)
    import time

    rec = recording(tmp_path / "demo.csv", 0.05)
    before = time.time() - 1.0
    first = run_job(job(tmp_path, rec))
    back = finished_since(job(tmp_path, rec), before)
    assert back is not None and (back.status, back.code, back.samples) == (
        first.status, first.code, first.samples)
    assert back.max_error == pytest.approx(first.max_error, rel=1e-12)
    assert "interrupted" in back.error
    # a directory an earlier batch finished is not this batch's run
    assert finished_since(job(tmp_path, rec), time.time() + 60.0) is None
    import dataclasses

    never = dataclasses.replace(job(tmp_path, rec), out=str(tmp_path / "never"))
    assert finished_since(never, before) is None  # (never published)


def test_batch_summary_csv_and_html(tmp_path):
    records = [RunRecord("a", str(tmp_path / "a"), "ok", 0, samples=11, max_error=1.5e-3,
                         final_error=2e-6, seconds=0.25),
               RunRecord("b", str(tmp_path / "b"), "events", 1, samples=11, max_error=0.02,
                         final_error=0.01, limit_events=2, events=("limit", "limit")),
               RunRecord("c", str(tmp_path / "c"), "failed", 2, error="c.csv: bad, \"quoted\"")]
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "report.html").write_text("<html></html>")
    csv_file, html_file = write_batch_summary(tmp_path, records, title="three")
    rows = list(csv.DictReader(csv_file.open()))
    assert [r["status"] for r in rows] == ["ok", "events", "failed"]
    assert [r["exit_code"] for r in rows] == ["0", "1", "2"]
    assert float(rows[0]["max_task_error_m"]) == 1.5e-3 and rows[0]["seconds"] == "0.250"
    assert rows[1]["limit_events"] == "2" and rows[1]["events"] == "2"
    assert rows[2]["error"] == 'c.csv: bad, "quoted"' and rows[2]["max_task_error_m"] == ""
    page = html_file.read_text()
    assert '<a href="a/report.html">a</a>' in page and "<td>b</td>" in page
    assert page.count("<tr>") == 4 and "&quot;quoted&quot;" in page
    assert not math.isnan(records[0].seconds)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "batch.csv", "batch.html"]


def test_finished_needs_the_manifest(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("the user's, or a run cut while its files moved in")
    assert not finished(out)  # (any file was 'finished': --resume skipped it as ok)
    (out / MANIFEST).symlink_to(tmp_path / "elsewhere.json")
    assert not finished(out)
    (out / MANIFEST).unlink()
    (out / MANIFEST).write_text('{"files": {}}')
    assert finished(out)


def test_batch_summary_never_replaces_a_users_file(tmp_path):
    records = [RunRecord("a", str(tmp_path / "a"), "ok", 0), RunRecord("b", "b", "failed", 2)]
    write_batch_summary(tmp_path, records, title="first")  # trajik's own: replaced again
    write_batch_summary(tmp_path, records, title="again")
    assert "again · trajik" in (tmp_path / "batch.html").read_text()
    # a batch.csv as trajik wrote it before its exit_code column is trajik's too
    (tmp_path / "batch.csv").write_text(
        "name,status,samples,max_task_error_m,final_task_error_m,limit_events,events,seconds,"
        "directory,error\na,ok,11,,,0,0,,a,\n")
    write_batch_summary(tmp_path, records, title="upgraded")
    assert (tmp_path / "batch.csv").read_text().startswith("name,status,exit_code,")
    for name in ("batch.csv", "batch.html"):
        (tmp_path / name).write_text("the user's own")
        with pytest.raises(InvalidInput, match=rf"^--out: holds {name}, which trajik did not "
                           "write .*nothing was run"):
            check_batch_directory(tmp_path)
        with pytest.raises(InvalidInput, match=f"holds {name}"):
            write_batch_summary(tmp_path, records, title="three")
        assert (tmp_path / name).read_text() == "the user's own"
        check_batch_directory(tmp_path, files=())  # one run writes no summary
        (tmp_path / name).unlink()
    (tmp_path / "f").write_text("x")
    with pytest.raises(InvalidInput, match=r"^--out: is a file, not a directory"):
        check_batch_directory(tmp_path / "f")


def test_batch_links_are_urls(tmp_path):
    out = tmp_path / "x#2 ?&"
    out.mkdir()
    (out / "report.html").write_text("<html></html>")
    write_batch_summary(tmp_path, [RunRecord("x#2", str(out), "ok", 0),
                                   RunRecord("b", "b", "failed", 2)], title="t")
    page = (tmp_path / "batch.html").read_text()
    assert '<a href="x%232%20%3F%26/report.html">x#2</a>' in page  # (was a link to 'x')
