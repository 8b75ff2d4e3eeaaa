"""Muszyński & Tchoń's example (27) as a demo: every method, honest figures, files written."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from trajik.demos.irb6 import IRB6_METHODS, Example27, run_irb6, solve_example27
from trajik.exceptions import InvalidInput
from trajik.singular import irb6

FILES = ("trajectory.csv", "summary.json", "joints.png", "postures.png")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("irb6")
    main, rows = run_irb6(out)
    return out, main, {r["method"]: r for r in rows}


@pytest.fixture(scope="module")
def straddle():
    """The grid t = 0.0005 + k ms: no sample at t0 = 3 s (an RK4 stage still falls on it)."""
    return {m: solve_example27(m, t_start=0.0005) for m in ("normal-form", "generic",
                                                             "resolved-rate")}


def test_every_method_is_run_and_compared(demo) -> None:
    _, main, rows = demo
    assert list(rows) == list(IRB6_METHODS) == ["normal-form", "generic", "dls", "resolved-rate"]
    assert main.info["demo_method"] == "normal-form"
    for row in rows.values():
        assert {"status", "max_task_error", "max_joint_speed", "max_step_speed",
                "max_deviation_from_normal_form", "events"} <= set(row)


def test_normal_form_is_exact_within_limits_and_bounded(demo) -> None:
    _, traj, rows = demo
    assert len(traj.t) == 6001 and traj.t[3000] == 3.0
    y = Example27().sample(traj.t).x
    assert np.abs(irb6.chart(traj.q) - y).max() < 1e-12  # k(q(t)) = y_d(t)
    assert np.abs(traj.e).max() < 1e-12
    assert np.all(traj.limit_slack > 0)  # the chain's limits, the coupled q3 - q4 included
    assert np.abs(traj.qd).max() < 0.6 and np.abs(traj.qdd).max() < 0.3  # m/s, rad/s (/s)
    # no spike through t0: every velocity step is what the bounded acceleration allows
    dt = 1e-3
    assert np.all(np.abs(np.diff(traj.qd, axis=0)) <= 1.001 * np.abs(traj.qdd).max(axis=0) * dt)
    assert np.all(np.abs(np.diff(traj.q, axis=0)) <= 1.001 * np.abs(traj.qd).max(axis=0) * dt)
    q2 = traj.q[:, 1]
    assert q2[0] > np.pi / 2 > q2[-1] and abs(q2[3000] - np.pi / 2) < 1e-15
    (ev,) = traj.events_of("singular-crossing")
    assert ev.value == pytest.approx(3.0, abs=1e-12)
    # the exact crossing is reported as information: the run is clean
    assert ev.severity == "info" and rows["normal-form"]["status"] == "ok"


def test_generic_passage_agrees_with_the_normal_form_on_both_grids(demo, straddle) -> None:
    _, _, rows = demo
    hit = rows["generic"]
    assert hit["status"] == "ok" and hit["t_end_reached_s"] == 6.0  # exact passage: clean
    assert hit["max_deviation_from_normal_form"] < 1e-9  # measured 1.3e-11
    assert hit["max_velocity_deviation_from_normal_form"] < 1e-7  # 3.4e-9, inside the band
    assert hit["max_task_error"] < 1e-9  # measured 1.2e-11
    gen, exact = straddle["generic"], straddle["normal-form"]
    assert len(gen.t) == len(exact.t) == 6000 and gen.t[0] == 0.0005
    assert np.abs(gen.t - 3.0).min() == pytest.approx(0.0005, abs=1e-12)
    assert np.abs(gen.q - exact.q).max() < 1e-9  # measured 1.7e-11
    assert np.abs(gen.qd - exact.qd).max() < 1e-7  # measured 5.5e-9
    (ev,) = gen.events_of("singular-crossing")
    assert ev.value == pytest.approx(3.0, abs=1e-3) and "crossed sigma = 0" in ev.message


def test_resolved_rate_failure_at_t0_is_detected_and_reported(demo, straddle) -> None:
    _, _, rows = demo
    rr = rows["resolved-rate"]
    assert rr["status"] == "diverged" and rr["t_end_reached_s"] < 3.0
    assert any(e.startswith("diverged at t = 3..3 s") for e in rr["events"])
    # on the straddling grid the RK4 stage at t0 throws q by ~1e10 in one step: the samples'
    # speeds stay moderate but the jump and the limits show it (the run is not reported "ok")
    off = straddle["resolved-rate"]
    assert off.status in ("diverged", "events")
    steps = np.abs(np.diff(off.q, axis=0)).max() / 1e-3
    assert off.events_of("diverged") or (steps > 1e6 and off.events_of("limit"))


def test_dls_is_bounded_but_not_exact(demo) -> None:
    _, _, rows = demo
    dls = rows["dls"]
    assert dls["status"] == "events" and dls["t_end_reached_s"] == 6.0
    assert 1e-6 < dls["max_task_error"] < 1e-4  # measured 3.1e-5
    assert 1e-4 < dls["max_deviation_from_normal_form"] < 1e-2  # measured 2.4e-3
    assert dls["max_joint_speed"] < 0.6 and dls["max_step_speed"] < 0.6


def test_files_are_written(demo) -> None:
    out, traj, _ = demo
    for name in FILES:
        assert (out / name).stat().st_size > 0
    for name in ("joints.png", "postures.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", *(f"q{i}" for i in range(1, 7)), *(f"qd{i}" for i in range(1, 7)),
                       *(f"qdd{i}" for i in range(1, 7))]
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (6001, 19)
    np.testing.assert_array_equal(data[:, 1:7], traj.q)  # q1 in m, angles in rad, full precision
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "normal-form" and summary["branch"] == 1
    assert summary["admissibility"]["residual_m"] == pytest.approx([0.0], abs=1e-12)
    assert summary["admissibility"]["checked_in_advance_at_3s_m"] == 0.0
    rejected = summary["rejected_branch"]
    assert rejected["branch"] == -1 and any("q3-q4" in v for v in rejected["violations"])
    (ev,) = summary["singular_events"]
    assert ev["kind"] == "singular-crossing" and ev["value"] == pytest.approx(3.0)
    assert summary["max_task_error"] < 1e-12 and summary["max_abs_task_error"] < 1e-12
    assert set(summary["max_joint_speed"]) == {f"q{i}" for i in range(1, 7)}
    assert min(summary["min_limit_slack"].values()) > 0
    assert [r["method"] for r in summary["comparison"]] == list(IRB6_METHODS)
    glue = summary["inversion_algorithm"]
    assert [p["kind"] for p in glue["pieces"]] == ["regular", "normal-form", "regular"]
    assert max(max(s["dq"], s["dqd"]) for s in glue["seams"]) < 1e-10
    assert glue["max_deviation_from_global_normal_form"] < 1e-9


def test_existing_files_are_refused_before_solving(demo) -> None:
    out, _, _ = demo
    before = {n: (out / n).stat().st_mtime_ns for n in FILES}
    with pytest.raises(InvalidInput, match="exists"):
        run_irb6(out, method="dls")
    assert before == {n: (out / n).stat().st_mtime_ns for n in FILES}
    with pytest.raises(InvalidInput, match="method"):
        run_irb6(out / "new", method="pinv")


def test_chosen_method_is_the_one_written(tmp_path) -> None:
    traj, _ = run_irb6(tmp_path, method="resolved-rate")
    assert traj.status == "diverged" and traj.info["demo_method"] == "resolved-rate"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["method"] == "resolved-rate" and summary["status"] == "diverged"
    assert any(ev["kind"] == "diverged" for ev in summary["singular_events"])
    assert sum(1 for _ in (tmp_path / "trajectory.csv").open()) == len(traj.t) + 1 == 3001
    run_irb6(tmp_path, method="generic", overwrite=True)
    assert json.loads((tmp_path / "summary.json").read_text())["method"] == "generic"


def test_the_run_written_out_is_handed_over_before_the_others_are_solved(monkeypatch) -> None:
    # trajik demo starts writing the files of the run written out while the comparison solves
    from trajik.demos import irb6 as demo_module
    from trajik.demos import puma, solve_irb6, solve_puma

    solved_methods: list[str] = []
    original = demo_module.solve_example27

    def recording(method: str, **kwargs):
        solved_methods.append(method)
        return original(method, **kwargs)

    monkeypatch.setattr(demo_module, "solve_example27", recording)
    handed: list[tuple[object, list[str]]] = []
    result = solve_irb6("dls", on_trajectory=lambda traj: handed.append((traj,
                                                                        list(solved_methods))))
    (traj, solved_then), = handed
    assert traj is result.trajectory and solved_then == ["dls"]
    assert sorted(solved_methods) == sorted(IRB6_METHODS)

    runs: list[object] = []
    original_solve = puma.solve
    monkeypatch.setattr(puma, "solve", lambda run: runs.append(run) or original_solve(run))
    handed_puma: list[tuple[object, int]] = []
    result_puma = solve_puma(on_trajectory=lambda t: handed_puma.append((t, len(runs))))
    (traj_puma, runs_then), = handed_puma
    # (the loading run, then the paper's: the four other schemes come after)
    assert traj_puma is result_puma.trajectory and runs_then == 2 and len(runs) == 6
