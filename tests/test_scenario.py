"""Scenario documents: every table built into the library's objects, and bad input named by key."""

import copy
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trajik import demos, presets
from trajik.exceptions import ScenarioError
from trajik.kinematics import Task
from trajik.models.urdf import chain_from_urdf
from trajik.references import Arc, Ellipse, Line, PathReference, Quintic, waypoints
from trajik.results import JointTrajectory
from trajik.scenarios import (
    check_scenario,
    load_scenario,
    parse_scenario,
    parse_toml,
    run_scenario,
    solve,
)
from trajik.singular import irb6

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "scenarios"
DATA = Path(__file__).resolve().parent / "data"
DEG = np.pi / 180.0
MESSAGE = re.compile(r"^[\w.\[\], ]+: .+$")  # "path.to.key: what is wrong (...)"

PUMA_LINE = {
    "robot": {"preset": "puma560_arm"},
    "task": {"type": "position"},
    "reference": {"type": "line", "start": [0.4521, -0.15005, 0.4318],
                  "direction": [0, 1, -1], "length": 0.5, "profile": "sinusoidal",
                  "duration": 0.5, "hold_until": 1.0},
    "scheme": {"law": "resolved-acceleration", "Kp": 100, "Kd": 20},
    "run": {"dt": 0.002, "integrator": "euler", "q0": [0, 0, 0]},
}


def doc(**changes):
    """PUMA_LINE with ``section={key: value}`` merged in (value None deletes the key)."""
    d = copy.deepcopy(PUMA_LINE)
    for section, table in changes.items():
        if table is None:
            d.pop(section, None)
            continue
        target = d.setdefault(section, {})
        for key, value in table.items():
            if value is None:
                target.pop(key, None)
            else:
                target[key] = value
    return d


def irb6_doc(method="clik"):
    d = parse_toml((EXAMPLES / "irb6_ellipse.toml").read_text())
    d["run"]["method"] = method
    return d


# -- the examples ---------------------------------------------------------------------------------
def test_puma_line_example_builds_the_demo_set_up():
    s = load_scenario(EXAMPLES / "puma_line.toml")
    demo = demos.puma_line()
    assert s.chain.name == demo.chain.name and s.task.m == 3
    assert s.scheme.law == demo.scheme.law == "resolved-acceleration"
    assert (s.run.dt, s.run.integrator) == (demo.dt, demo.integrator)
    t = np.linspace(0.0, 1.0, 101)
    for mine, theirs in zip(s.reference.sample(t), demo.reference.sample(t), strict=True):
        np.testing.assert_array_equal(mine, theirs)
    np.testing.assert_array_equal(s.q0, demo.q0)


def test_puma_line_example_reproduces_the_demo_trajectory_exactly(tmp_path):
    demos.run_puma(tmp_path / "demo")
    run_scenario(load_scenario(EXAMPLES / "puma_line.toml"), tmp_path / "scenario")
    assert (tmp_path / "scenario" / "trajectory.csv").read_bytes() == \
        (tmp_path / "demo" / "trajectory.csv").read_bytes()


def test_irb6_example_states_formulas_27_and_the_chart():
    s = parse_scenario(irb6_doc(), base_dir=EXAMPLES)
    t = np.linspace(0.0, 6.0, 61)
    samples = s.reference.sample(t)
    y, yd, ydd, yddd = irb6.example27_reference(t)
    for mine, exact in ((samples.x, y), (samples.xd, yd), (samples.xdd, ydd),
                        (samples.xddd, yddd)):
        np.testing.assert_allclose(mine, exact, rtol=0, atol=1e-12)
    # the chart of the task is (3), checked against the closed form
    q = np.array([0.6, 0.4, 1.4, 0.1, 0.3, -0.2])
    np.testing.assert_allclose(s.task.value(s.chain, q), irb6.chart(q), atol=1e-12)
    # q0 solved by IK on the branch inside the limits (1)
    assert s.chain.limits.contains(s.q0)
    assert s.start_error < 1e-9


def test_irb6_example_run_matches_the_demo(tmp_path):
    if not hasattr(demos, "run_irb6"):
        pytest.skip("trajik.demos.run_irb6 (the IRb-6 demo) does not exist yet")
    s = load_scenario(EXAMPLES / "irb6_ellipse.toml")
    assert s.run.method == "normal-form"
    demo, _ = demos.run_irb6(tmp_path / "demo", method="normal-form")
    outcome = run_scenario(s, tmp_path / "scenario")
    traj = outcome.trajectory
    np.testing.assert_array_equal(traj.t, demo.t)
    # Both parse the paper's formulas (27) as strings: the same trajectory, to the byte.
    assert (tmp_path / "scenario" / "trajectory.csv").read_bytes() == (
        tmp_path / "demo" / "trajectory.csv").read_bytes()
    assert {p.name for p in outcome.files} >= {"trajectory.csv", "postures.png", "report.html"}


def test_pose_example_follows_line_and_slerp_to_the_stated_end():
    s = load_scenario(EXAMPLES / "puma_pose.toml")
    assert s.chain.dof == 6 and s.task.orientation == "matrix" and s.run.integrator == "rk4"
    traj = solve(s)
    assert traj.status == "ok"
    assert traj.error_norm.max() < 1e-6
    T_end = s.chain.fk(traj.q[-1])
    np.testing.assert_allclose(T_end[:3, 3], [0.40, 0.05, 0.25], atol=1e-9)
    R_end = Rotation.from_euler("xyz", [20, -60, 40], degrees=True).as_matrix()
    np.testing.assert_allclose(T_end[:3, :3], R_end, atol=1e-9)
    # it starts where the robot is: "fk(q0)"
    np.testing.assert_allclose(s.chain.fk(traj.q[0]), s.chain.fk(s.q0), atol=1e-15)


def test_panda_example_builds_the_preset_with_franka_acceleration_limits():
    s = load_scenario(EXAMPLES / "panda_line.toml")
    assert s.chain.name == "panda" and s.chain.dof == 7 and s.task.m == 3
    np.testing.assert_array_equal(s.chain.limits.acceleration, presets.PANDA_ACCELERATION)
    s.chain.limits.check_inside(s.q0)
    np.testing.assert_allclose(s.reference.sample(np.array([2.0])).x[0],
                               s.chain.fk(s.q0)[:3, 3] + 0.576 * np.array([-0.96, 0, -0.28]),
                               atol=1e-12)


def test_panda_example_tracks_but_reports_its_elbow_past_the_limit():
    # the baseline the null-space objectives are for: pinv alone folds joint 4 too far
    s = load_scenario(EXAMPLES / "panda_line.toml")
    traj = solve(s)
    assert traj.error_norm.max() < 2e-5
    past = s.chain.limits.lower[3] - traj.q[:, 3].min()
    assert 0.1 < past < 0.3
    assert any(e.kind == "limit" and e.message.startswith("panda_joint4 outside")
               for e in traj.events)
    assert traj.status != "ok"


def test_panda_limits_example_keeps_every_joint_inside_and_says_what_it_scaled():
    s = load_scenario(EXAMPLES / "panda_limits.toml")
    assert s.scheme.enforce_limits and type(s.scheme.objectives[0]).__name__ == \
        "JointLimitAvoidance"
    traj = solve(s)
    assert traj.limit_slack.min() >= 0.0
    assert not traj.events_of("limit")
    assert traj.task_scale is not None
    for ev in traj.events_of("task-scaled"):
        assert ev.value == pytest.approx(traj.task_scale[ev.index_start:ev.index_end + 1].min())


def test_objectives_tables_and_bad_ones_named():
    s = parse_scenario(doc(scheme={"law": "inverse", "inverse": "pinv", "objectives": [
        {"type": "posture", "gain": 2.0, "q_rest": [0, 10, 20], "degrees": True},
        {"type": "manipulability", "gain": 0.5}], "null_damping": 3.0, "weights": [1, 2, 3]}))
    posture, manip = s.scheme.objectives
    np.testing.assert_allclose(posture.q_rest, np.deg2rad([0, 10, 20]))
    assert posture.gain == 2.0 and manip.gain == 0.5 and s.scheme.null_damping == 3.0
    with pytest.raises(ScenarioError, match=r"^scheme\.objectives\[0\]\.type"):
        parse_scenario(doc(scheme={"objectives": [{"type": "elbow-up"}]}))
    with pytest.raises(ScenarioError, match=r"^scheme\.objectives\[0\]\.gain"):
        parse_scenario(doc(scheme={"objectives": [{"type": "manipulability", "gain": -1}]}))
    with pytest.raises(ScenarioError, match=r"^scheme\.objectives: must be an array"):
        parse_scenario(doc(scheme={"objectives": {"type": "manipulability"}}))


def test_a_joint_limit_avoidance_zone_and_an_empty_objectives_array():
    s = parse_scenario(doc(scheme={"law": "inverse", "inverse": "pinv", "objectives": [
        {"type": "joint-limit-avoidance", "gain": 5.0, "zone": 0.2}]}))
    (jla,) = s.scheme.objectives
    assert (jla.gain, jla.zone) == (5.0, 0.2)
    with pytest.raises(ScenarioError, match=r"^scheme\.objectives\[0\]\.zone"):
        parse_scenario(doc(scheme={"objectives": [{"type": "joint-limit-avoidance",
                                                   "zone": -1}]}))
    # (an empty array: no objective at all, not even the limit avoidance enforce_limits adds)
    s = parse_scenario(doc(scheme={"law": "inverse", "inverse": "pinv", "objectives": [],
                                   "enforce_limits": True}))
    assert s.scheme.objectives == ()
    assert parse_scenario(doc(scheme={"enforce_limits": True})).scheme.objectives is None


def test_acceleration_limits_in_degrees_and_bad_ones_named():
    d = doc(robot={"degrees": True, "limits": {"acceleration": [90, 180, float("inf")]}})
    s = parse_scenario(d)
    np.testing.assert_allclose(s.chain.limits.acceleration, [90 * DEG, 180 * DEG, np.inf])
    with pytest.raises(ScenarioError, match=r"^robot\.limits\.acceleration: acceleration lim"):
        parse_scenario(doc(robot={"limits": {"acceleration": [1, -1, 1]}}))


def test_pick_and_place_example_visits_its_waypoints():
    s = load_scenario(EXAMPLES / "pick_and_place.toml")
    traj = solve(s)
    assert traj.status == "ok" and traj.error_norm.max() < 1e-8
    turned = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    for t, point, R in ((0.6, [0.2818, -0.15, 0.3264], np.eye(3)),
                        (2.0, [0.20, 0.10, 0.3264], turned), (3.0, [0.20, 0.10, 0.2064], turned)):
        k = int(np.argmin(np.abs(traj.t - t)))
        T = s.chain.fk(traj.q[k])
        np.testing.assert_allclose(T[:3, 3], point, atol=1e-8)
        np.testing.assert_allclose(T[:3, :3], R, atol=1e-8)
        assert np.abs(traj.qd[k]).max() < 1e-6  # at rest at each waypoint


@pytest.mark.parametrize("script, expected", [
    ("puma_line.py", "status ok: max ||e|| 1.959e-03"), ("scenario_api.py", "puma_pose: ok"),
    ("panda_limits.py", "enforce_limits as written, euler: max ||e|| 2.54e-05 m, smallest "
     "task scale 1.00")])
def test_example_scripts_run(script, expected, tmp_path, monkeypatch, capsys):
    import runpy

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("sys.argv", [script])
    runpy.run_path(str(ROOT / "examples" / script), run_name="__main__")
    assert expected in capsys.readouterr().out
    assert any(tmp_path.iterdir())


# -- [robot] --------------------------------------------------------------------------------------
def test_inline_dh_in_degrees_equals_the_preset(rng):
    d = doc(robot={"preset": None, "degrees": True,
                   "dh": {"a": [0, 0.4318, 0.0203], "d": [0, 0, 0.15005],
                          "alpha": [90, 0, -90]},
                   "tool": {"xyz": [0, 0, 0.4318]},
                   "names": ["q1", "q2", "q3"],
                   "limits": {"q1": [-160, 160], "q2": [-225, 45], "q3": [-45, 225]}})
    chain = parse_scenario(d).chain
    preset = presets.puma560_arm()
    Q = rng.uniform(-np.pi, np.pi, (50, 3))
    np.testing.assert_allclose(chain.fk(Q), preset.fk(Q), atol=1e-12)
    np.testing.assert_allclose(chain.limits.lower, preset.limits.lower, atol=1e-15)
    np.testing.assert_allclose(chain.limits.upper, preset.limits.upper, atol=1e-15)


def test_coupled_dh_with_linear_limit_equals_the_irb6_preset(rng):
    d = irb6_doc()
    d["robot"] = {
        "degrees": True,
        "dh": {"a": [0, 0, 0.45, 0.67, 0, 0], "d": [0, 0.7, 0, 0, 0, 0.095],
               "alpha": [90, 90, 0, 0, 90, -90]},
        "joint_types": "PRRRRR",
        "coordinates": ["q1", "q2", "q3", "q4", "q5", "q6"],
        "coupling": [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0],
                     [0, 0, -1, 1, 0, 0], [0, 0, 0, -1, 1, 0], [0, 0, 0, 0, 0, 1]],
        "limits": {"q1": [0, 1.5], "q2": [-170, 170], "q3": [50, 130], "q4": [-40, 25],
                   "q5": [-90, 90], "q6": [-180, 180],
                   "linear": [{"name": "q3-q4", "coefficients": [0, 0, 1, -1, 0, 0],
                               "lower": 65, "upper": 130}]},
    }
    chain = parse_scenario(d, base_dir=EXAMPLES).chain
    preset = presets.irb6_on_track()
    Q = rng.uniform(-1, 1, (50, 6))
    np.testing.assert_allclose(chain.fk(Q), preset.fk(Q), atol=1e-12)
    assert chain.limits.linear[0].lower == pytest.approx(65 * DEG)
    assert chain.limits.linear[0].upper == pytest.approx(130 * DEG)
    assert chain.limits.lower[0] == 0.0 and chain.limits.upper[0] == 1.5  # metres untouched


@pytest.mark.parametrize("linear, field, problem", [
    ({"name": "a", "coefficients": [1, 1, 0], "lower": float("inf"), "upper": float("inf")},
     "robot.limits.linear[0]", "an infinite bound must be"),  # was ...linear[0].limits.linear[a]
    ({"name": "q2", "coefficients": [1, 1, 0], "lower": -1, "upper": 1},
     "robot.limits.linear[q2]", "has the name of another limit"),
])
def test_a_bad_linear_limit_is_named_once(linear, field, problem):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc(robot={"limits": {"linear": [linear]}}))
    assert info.value.field == field and info.value.problem.startswith(problem)


def test_an_empty_urdf_path_is_not_the_scenario_directory():
    with pytest.raises(ScenarioError, match=r"^robot\.urdf: must not be empty"):
        parse_scenario(doc(robot={"preset": None, "urdf": ""}), base_dir=EXAMPLES)


def test_urdf_robot_is_resolved_against_the_scenario_directory(rng):
    d = doc(robot={"preset": None, "urdf": "puma560.urdf", "tip_link": "link6"},
            task={"type": "pose"}, reference={"start": "fk(q0)", "orientation": {
                "start": "fk(q0)"}, "direction": [0, 0.2, 0.1], "length": 0.1},
            run={"q0": [0.1, -0.5, 0.8, 0.2, 0.6, 0.3]})
    s = parse_scenario(d, base_dir=DATA)
    Q = rng.uniform(-np.pi, np.pi, (20, 6))
    np.testing.assert_allclose(s.chain.fk(Q), chain_from_urdf(DATA / "puma560.urdf").fk(Q),
                               atol=1e-15)
    assert s.start_error < 1e-12


def test_base_and_tool_compose_with_the_preset():
    d = doc(robot={"base": {"xyz": [1, 2, 3], "rpy": [0, 0, 90]}, "degrees": True,
                   "tool": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.1], [0, 0, 0, 1]]},
            reference={"start": "fk(q0)"})
    chain = parse_scenario(d).chain
    q = np.array([0.3, -0.2, 0.5])
    preset = presets.puma560_arm()
    Rz = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    expected = Rz @ (preset.fk(q)[:3, :3] @ [0, 0, 0.1] + preset.fk(q)[:3, 3]) + [1, 2, 3]
    np.testing.assert_allclose(chain.fk(q)[:3, 3], expected, atol=1e-12)


# -- [task] ---------------------------------------------------------------------------------------
def test_irb6_chart_is_the_chart_of_equation_3(rng):
    chain = presets.irb6_on_track()
    Q = rng.uniform(-1.5, 1.5, (30, 6))
    np.testing.assert_allclose(presets.irb6_chart().value(chain, Q), irb6.chart(Q), atol=1e-12)
    h = 1e-6
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        fd = (irb6.chart(Q + dq) - irb6.chart(Q - dq)) / (2 * h)
        np.testing.assert_allclose(presets.irb6_chart().jacobian(chain, Q)[:, :, i], fd, atol=1e-8)
    # its determinant is (4): -a2 a3 cos q2 sin(q3 - q4)
    det = np.linalg.det(presets.irb6_chart().jacobian(chain, Q))
    np.testing.assert_allclose(det, -0.45 * 0.67 * np.cos(Q[:, 1]) * np.sin(Q[:, 2] - Q[:, 3]),
                               atol=1e-12)


def test_custom_chart_rows_and_offset_in_degrees():
    d = irb6_doc()
    d["task"] = {"type": "chart", "rows": [[0, -1, 0, 0, 0, 0], [0, 0, 0, 0, -1, 0],
                                           [0, 0, 0, 0, 0, -1]],
                 "offset": [0, 180, 180], "degrees": True}
    s = parse_scenario(d, base_dir=EXAMPLES)
    q = np.array([0.6, 0.4, 1.4, 0.1, 0.3, -0.2])
    np.testing.assert_allclose(s.task.value(s.chain, q), irb6.chart(q), atol=1e-12)


def test_euler_task_takes_the_sequence():
    d = doc(robot={"preset": "puma560"}, task={"type": "euler", "sequence": "ZYX"},
            reference={"start": "fk(q0)", "orientation": {"start": "fk(q0)"}},
            run={"q0": [0.1, -0.5, 0.8, 0.2, 0.6, 0.3]})
    s = parse_scenario(d)
    assert s.task == Task.euler("ZYX")


@pytest.mark.parametrize("task", [{"type": "position", "axes": "xx"},
                                  {"type": "pose", "axes": "xw"},
                                  {"type": "chart", "axes": "zz", "rows": [[1, 0, 0]]}])
def test_bad_axes_are_named_by_their_key(task):
    # the library's field is Task.position: it was reported as task.position
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc(task=task))
    assert info.value.field == "task.axes"
    assert str(info.value).startswith("task.axes: must list distinct axes among x, y, z")


# -- [reference] ----------------------------------------------------------------------------------
def test_arc_through_three_points_and_by_centre_agree():
    p0, center = [0.4521, -0.15005, 0.4318], [0.3521, -0.15005, 0.4318]
    by_center = doc(reference={"type": "arc", "direction": None, "length": None,
                               "center": center, "axis": [0, 0, 1], "angle": 90,
                               "degrees": True, "profile": "quintic"})
    s = parse_scenario(by_center)
    expected = PathReference(Arc(center, p0, [0, 0, 1], np.pi / 2), Quintic(), duration=0.5)
    t = np.linspace(0, 0.5, 11)
    np.testing.assert_allclose(s.reference.sample(t).x, expected.sample(t).x, atol=1e-15)
    via, end = expected.sample([0.25]).x[0].tolist(), expected.sample([0.5]).x[0].tolist()
    through = doc(reference={"type": "arc", "direction": None, "length": None, "via": via,
                             "end": end, "profile": "quintic"})
    np.testing.assert_allclose(parse_scenario(through).reference.sample(t).x,
                               expected.sample(t).x, atol=1e-12)


def test_ellipse_reference_and_profile_table():
    center = [0.3521, -0.15005, 0.4318]
    d = doc(reference={"type": "ellipse", "start": None, "direction": None, "length": None,
                       "center": center, "axis_u": [0.1, 0, 0], "axis_v": [0, 0.05, 0],
                       "angle_start": 0, "angle_end": 90, "degrees": True,
                       "profile": {"name": "trapezoidal", "accel_fraction": 0.25}})
    s = parse_scenario(d)
    from trajik.references import Trapezoidal

    expected = PathReference(Ellipse(center, [0.1, 0, 0], [0, 0.05, 0], 0, np.pi / 2),
                             Trapezoidal(accel_fraction=0.25), duration=0.5)
    t = np.linspace(0, 0.5, 11)
    np.testing.assert_allclose(s.reference.sample(t).xd, expected.sample(t).xd, atol=1e-15)


def test_csv_reference_with_columns_and_time(tmp_path):
    t = np.linspace(0.0, 1.0, 41)
    line = PathReference(Line([0.4521, -0.15005, 0.4318], [0.4521, 0.1, 0.2]), Quintic(),
                         duration=1.0)
    x = line.sample(t).x
    rows = ["time,noise,px,py,pz"] + [",".join(repr(float(v)) for v in (ti, 0.0, *xi))
                                      for ti, xi in zip(t, x, strict=True)]
    (tmp_path / "path.csv").write_text("\n".join(rows) + "\n")
    d = doc(reference={"type": "csv", "path": "path.csv", "time_column": "time",
                       "columns": ["px", "py", "pz"], "start": None, "direction": None,
                       "length": None, "profile": None, "duration": None, "hold_until": 1.5})
    s = parse_scenario(d, base_dir=tmp_path)
    tt = np.linspace(0, 1, 17)
    np.testing.assert_allclose(s.reference.sample(tt).x, line.sample(tt).x, atol=1e-6)
    assert s.t_end == 1.5


def test_csv_reference_passes_degrees_on(tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    rows = ["t,px,py,pz"] + [f"{ti:.17g},0.4521,-0.15005,{0.4318 + 0.01 * ti:.17g}" for ti in t]
    (tmp_path / "p.csv").write_text("\n".join(rows) + "\n")
    d = doc(reference={"type": "csv", "path": "p.csv", "degrees": [False, False, True],
                       "start": None, "direction": None, "length": None, "profile": None,
                       "duration": None, "hold_until": None},
            run={"dt": 0.01, "q0": "ik", "q_guess": [0.1, 0.1, -0.1]})
    ref = parse_scenario(d, base_dir=tmp_path).reference
    np.testing.assert_allclose(ref.sample(np.array([0.5])).x[0, 2],
                               np.deg2rad(0.4318 + 0.005), atol=1e-12)
    d["reference"]["degrees"] = [True]
    with pytest.raises(ScenarioError, match="needs one flag per value column"):
        parse_scenario(d, base_dir=tmp_path)


def test_waypoints_reference_is_the_waypoints_move():
    points = ["fk(q0)", [0.4521, -0.15005, 0.55], [0.4521, -0.15005, 0.55], [0.35, 0.1, 0.55]]
    d = doc(reference={"type": "waypoints", "points": points, "durations": [0.5, 0.2, 0.8],
                       "profile": "quintic", "hold_until": 2.0, "start": None,
                       "direction": None, "length": None, "duration": None})
    s = parse_scenario(d)
    p0 = s.chain.fk(s.q0)[:3, 3]
    want = waypoints([p0, *points[1:]], [0.5, 0.2, 0.8], profile=Quintic())
    t = np.linspace(0.0, 1.5, 31)
    np.testing.assert_array_equal(s.reference.sample(t).x, want.sample(t).x)
    assert s.t_end == 2.0
    assert solve(s).error_norm.max() < 5e-3


def test_pose_waypoints_with_rotations_in_degrees():
    d = doc(robot={"preset": "puma560"}, task={"type": "pose"},
            reference={"type": "waypoints", "points": ["fk(q0)", [0.45, 0.1, 0.3]],
                       "rotations": ["fk(q0)", [0, 90, 0]], "durations": 1.0,
                       "degrees": True, "start": None, "direction": None, "length": None,
                       "duration": None, "hold_until": None, "profile": None},
            run={"q0": [0.2, -0.5, 0.3, 0.1, 0.6, 0.2], "dt": 0.01})
    s = parse_scenario(d)
    end = s.reference.sample(np.array([1.0]))
    np.testing.assert_allclose(end.R[0], Rotation.from_euler("y", 90, degrees=True).as_matrix(),
                               atol=1e-12)
    d["reference"]["rotations"] = ["fk(q0)"]
    with pytest.raises(ScenarioError, match="^reference.rotations: needs one rotation per point"):
        parse_scenario(d)
    d["reference"].pop("rotations")
    d["reference"]["points"] = [[0.45, 0.1, 0.3]]
    with pytest.raises(ScenarioError, match="^reference.points: must be an array of at least"):
        parse_scenario(d)


def test_formula_reference_degrees_per_component():
    d = doc(robot={"preset": "planar2r"}, task={"type": "position", "axes": "xy"},
            reference={"type": "formula", "expressions": ["1.2 + 0.1*sin(t)", "0.3*t"],
                       "t_end": 2.0, "start": None, "direction": None, "length": None,
                       "profile": None, "duration": None, "hold_until": None},
            scheme={"law": "inverse", "K": 50, "Kp": None, "Kd": None},
            run={"q0": "ik", "q_guess": [0.2, 1.0], "dt": 0.01})
    s = parse_scenario(d)
    np.testing.assert_allclose(s.chain.fk(s.q0)[:2, 3], [1.2, 0.0], atol=1e-10)
    assert solve(s).error_norm.max() < 1e-3


# -- [run] ----------------------------------------------------------------------------------------
def test_q0_ik_reaches_the_reference_start():
    s = parse_scenario(doc(run={"q0": "ik", "q_guess": [0.1, 0.1, -0.1]}))
    np.testing.assert_allclose(s.chain.fk(s.q0)[:3, 3], [0.4521, -0.15005, 0.4318], atol=1e-9)
    assert "inverse kinematics" in s.ik_note


def test_generic_method_passes_the_irb6_singularity():
    d = irb6_doc("generic")
    d["run"]["dt"] = 0.002
    d["reference"]["t_start"], d["reference"]["t_end"] = 2.5, 3.5
    traj = solve(parse_scenario(d, base_dir=EXAMPLES))
    assert traj.events_of("singular-crossing")
    assert traj.error_norm.max() < 1e-6 and np.abs(traj.qd).max() < 2.0


def test_normal_form_method_needs_the_irb6_chart():
    d = irb6_doc("normal-form")
    d["task"] = {"type": "pose"}
    d["reference"] = {"type": "line", "start": "fk(q0)", "direction": [1, 0, 0], "length": 0.1,
                      "duration": 1.0, "orientation": {"start": "fk(q0)"}}
    d["run"]["q0"] = [0.5, 0.3, 1.5, 0.2, 0.4, 0.1]
    d["run"].pop("q_guess")
    d["run"]["degrees"] = False
    with pytest.raises(ScenarioError, match="^run.method: 'normal-form' needs the IRb-6 chart"):
        parse_scenario(d)


# -- outputs --------------------------------------------------------------------------------------
def test_run_scenario_writes_the_outputs_and_refuses_to_overwrite(tmp_path):
    s = parse_scenario(doc(run={"dt": 0.01}, output={"figures": ["errors"],
                                                     "formats": ["csv", "json"]}))
    outcome = run_scenario(s, tmp_path / "run")
    names = sorted(p.name for p in outcome.files)
    assert names == ["errors.png", "report.html", "summary.json", "trajectory.csv"]
    import json

    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["scenario"]["scheme"]["Kp"] == 100
    assert summary["trajik_version"] and summary["timings"]["solve_s"] > 0
    with pytest.raises(ScenarioError, match="exists and is not empty"):
        run_scenario(s, tmp_path / "run")
    run_scenario(s, tmp_path / "run", overwrite=True)


def test_trajectory_csv_in_degrees_on_request(tmp_path):
    d = doc(run={"dt": 0.01}, output={"figures": [], "formats": ["csv", "npz"], "report": False,
                                      "degrees": True})
    run_scenario(parse_scenario(d), tmp_path / "run")
    lines = (tmp_path / "run" / "trajectory.csv").read_text().splitlines()
    assert lines[0] == ("t,q1_deg,q2_deg,q3_deg,qd1_deg,qd2_deg,qd3_deg,"
                        "qdd1_deg,qdd2_deg,qdd3_deg")
    data = np.loadtxt(tmp_path / "run" / "trajectory.csv", delimiter=",", skiprows=1)
    traj = JointTrajectory.from_npz(tmp_path / "run" / "trajectory.npz")  # SI
    np.testing.assert_allclose(data[:, 1:4], np.rad2deg(traj.q), rtol=1e-15, atol=1e-13)
    np.testing.assert_allclose(data[:, 7:10], np.rad2deg(traj.qdd), rtol=1e-15, atol=1e-12)
    np.testing.assert_array_equal(data[:, 0], traj.t)


# -- bad input ------------------------------------------------------------------------------------
BAD = [
    (doc(scheme={"Kp": -1}), "scheme.Kp", "gains must be positive (got -1; expected"),
    (doc(scheme={"Kp": [100, 100]}), "scheme.Kp", "wrong length"),
    (doc(scheme={"Kd": "fast"}), "scheme.Kd", "must be a number"),
    (doc(scheme={"kp": 100}), "scheme.kp", "did you mean 'Kp'?"),
    (doc(scheme={"law": "resolved-accel"}), "scheme.law", "did you mean 'resolved-acceleration'"),
    (doc(robot={"preset": "puma"}), "robot.preset", "expected one of 'puma560'"),
    (doc(reference={"durration": 0.5}), "reference.durration", "did you mean 'duration'?"),
    (doc(reference={"start": [1, 2]}), "reference.start",
     "wrong length (got 2; expected [x, y, z] in m: a point has three coordinates even for a "
     "task on fewer axes"),
    (doc(reference={"duration": "0.5"}), "reference.duration", "must be a number, not a string"),
    (doc(reference={"type": "spline"}), "reference.type", "expected one of 'line'"),
    (doc(reference={"hold_until": 0.2}), "reference.hold_until",
     "before the reference's end (got 0.2; expected >= the reference's end, 0.5 s)"),
    (doc(run={"q0": [0, 0]}), "run.q0", "wrong length"),
    (doc(run={"q0": [0.5, 0, 0]}), "run.q0", "the start is unreachable"),
    (doc(run={"dt": 0.0007}), "run.dt", "does not divide the horizon"),
    (doc(run={"dt": None}), "run.dt", "is required"),
    (doc(run={"method": "normal-form"}), "run.method", "solves the IRb-6 on a track only"),
    (doc(run={"integrator": "rk5"}), "run.integrator", "did you mean 'rk4'?"),
    (doc(run={"passage_window": 0.1}), "run.passage_window", "only meaningful"),
    (doc(task={"type": "pose"}), "reference", "pose task needs a pose reference"),
    (doc(task={"sequence": "ZYX"}), "task.sequence", "unknown key for a 'position' task"),
    (doc(task={"axes": ""}), "task.axes", "names no axis"),
    (doc(output={"figures": ["errors", "errors"]}), "output.figures[1]", "repeated"),
    (doc(output={"formats": ["hdf5"]}), "output.formats[0]", "unknown value"),
    (doc(outputs={}), "outputs", "did you mean 'output'?"),
    (doc(robot={"limits": {"q1": [10, -10]}}), "robot.limits.q1", "lower bound exceeds"),
    (doc(robot={"limits": {"q7": [0, 1]}}), "robot.limits.q7", "unknown key"),
    (doc(robot={"dh": {"a": [1]}}), "robot", "exactly one of preset, urdf or dh"),
    (doc(robot={"preset": None, "urdf": "missing.urdf"}), "robot.urdf", "file not found"),
    (doc(reference={"orientation": {"start": [0, 0, 0]}}), "reference.orientation",
     "ignored by a 'position xyz' task"),
    (doc(reference={"start": 10 ** 400}), "reference.start", "must be an array of numbers"),
    (doc(reference={"start": [0.4521, float("nan"), 0.4318]}), "reference.start[1]",
     "must be finite"),
    (doc(reference={"start": "fk(q0)"}, run={"q0": "ik"}), "reference.start",
     "needs an explicit start configuration"),
]


@pytest.mark.parametrize("document, field, fragment", BAD,
                         ids=[f"{b[1]}-{i}" for i, b in enumerate(BAD)])
def test_bad_input_names_the_key(document, field, fragment):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(document)
    message = str(info.value)
    assert info.value.field == field
    assert message.startswith(f"{field}: ")
    assert fragment in message
    assert "\n" not in message and MESSAGE.match(message)


FORMULA = dict(start=None, direction=None, length=None, profile=None, duration=None,
               hold_until=None, type="formula", t_end=1.0)


@pytest.mark.parametrize("expressions, field, fragment", [
    (["0.4521", "-0.15005 + 0.1*t", "sin(t"], "reference.expressions[2]", "syntax error"),
    (["0.4521", "-0.15005 + x", "0.4318"], "reference.expressions[1]", "unknown name 'x'"),
    (["__import__('os')", "0", "0"], "reference.expressions[0]", "unknown name '__import__'"),
    (["0.4521", "-0.15005"], "reference", "wrong number of components"),
])
def test_bad_formulas(expressions, field, fragment):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc(reference={**FORMULA, "expressions": expressions}))
    assert info.value.field == field and fragment in str(info.value)


@pytest.mark.parametrize("rows, columns, field, fragment", [
    (["t,x,y", "0,1,2", "0.1,1,2"], ["x", "y", "z"], "reference.columns",
     "not in the header: ['z']"),
    (["t,x,y,z", "0,1,2,3", "0.2,1,2,3", "0.1,1,2,3", "0.3,1,2,3"], None, "reference.path",
     "line 4, column 't': time goes backwards"),
    (["t,x,y,z", "0,1,2,3", "0.1,1,2"], None, "reference.path", "wrong number of cells"),
])
def test_bad_csv(tmp_path, rows, columns, field, fragment):
    (tmp_path / "data.csv").write_text("\n".join(rows) + "\n")
    ref = {**FORMULA, "type": "csv", "path": "data.csv", "t_end": None}
    if columns:
        ref["columns"] = columns
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc(reference=ref), base_dir=tmp_path)
    assert info.value.field == field and fragment in str(info.value)


@pytest.mark.parametrize("text, line", [
    ("[robot\npreset = 'puma560_arm'\n", 1),
    ("[robot]\npreset = puma560_arm\n", 2),
    ("[robot]\npreset = 'puma560_arm'\n[run]\ndt = 0.002,\n", 4),
])
def test_malformed_toml_names_the_line(text, line):
    with pytest.raises(ScenarioError) as info:
        parse_toml(text)
    assert str(info.value).startswith(f"line {line}, column ")
    assert "malformed TOML" in str(info.value)


def test_a_document_that_is_not_a_table():
    with pytest.raises(ScenarioError, match="^scenario: must be a table"):
        parse_scenario([1, 2, 3])  # type: ignore[arg-type]


# -- check ----------------------------------------------------------------------------------------
def test_check_reports_start_limits_and_reachability():
    s = parse_scenario(doc(robot={"limits": {"q2": [5, 45]}}, run={"degrees": True}))
    findings = check_scenario(s)
    warnings = [str(f) for f in findings if f.level == "warning"]
    assert any("at the start: q2" in w for w in warnings)
    assert any(f.topic == "reach" and "11/11" in f.message for f in findings)
    assert not [f for f in findings if f.level == "error"]


def test_check_reports_the_crossing_of_the_irb6_ellipse_and_its_admissibility():
    ok = check_scenario(parse_scenario(irb6_doc(), base_dir=EXAMPLES))
    crossing = [f for f in ok if f.topic == "singular" and "crossing at" in f.message]
    assert len(crossing) == 1 and crossing[0].level == "info"
    assert "t = 3 s" in crossing[0].message and "admissible" in crossing[0].message
    # shifted by 1 cm in y1: same velocity, but (26) fails
    shifted = irb6_doc()
    shifted["reference"]["expressions"][0] = "0.01 + 0.7*sin(0.5*t - 1.5)"
    bad = check_scenario(parse_scenario(shifted, base_dir=EXAMPLES))
    errors = [f for f in bad if f.level == "error"]
    assert len(errors) == 1 and "INADMISSIBLE" in errors[0].message


# -- [retime] and the ros2 format ------------------------------------------------------------
def _retime_document(**retime):
    from trajik.scenarios import parse_toml

    doc = parse_toml((Path(__file__).resolve().parents[1] / "examples" / "scenarios"
                      / "puma_line.toml").read_text())
    doc["retime"] = retime
    doc["output"] = {"formats": ["csv", "ros2"], "figures": [], "report": False}
    return doc


@pytest.mark.parametrize(("retime", "field"), [
    ({"velocity": 0, "acceleration": 5.0}, "retime.velocity"),
    ({"velocity": [1.0, -1.0, 1.0], "acceleration": 5.0}, "retime.velocity[1]"),
    ({"velocity": [1.0, 1.0], "acceleration": 5.0}, "retime.velocity"),
    ({"velocity": 1.0, "acceleration": "robot"}, "retime.acceleration"),  # the PUMA has none
    ({"velocity": 1.0, "acceleration": "fast"}, "retime.acceleration"),
    ({"velocity": 1.0, "acceleration": 5.0, "speed": 1}, "retime.speed"),
])
def test_bad_retime_tables_name_the_key(retime, field):
    from trajik.scenarios import parse_scenario

    with pytest.raises(ScenarioError, match=f"^{re.escape(field)}:"):
        parse_scenario(_retime_document(**retime))


@pytest.mark.timing
def test_a_retimed_run_writes_ros2_within_the_limits(tmp_path):
    pytest.importorskip("toppra")
    yaml = pytest.importorskip("yaml")
    from trajik.scenarios import parse_scenario, run_scenario

    scenario = parse_scenario(_retime_document(velocity=[1.0, 1.0, 1.0], acceleration=5.0))
    out = run_scenario(scenario, tmp_path / "run")
    traj = out.trajectory
    assert np.abs(traj.qd).max() <= 1.0 and np.abs(traj.qdd).max() <= 5.0
    assert traj.t[-1] > 1.0 and traj.events_of("retimed")
    names = sorted(p.name for p in out.files)
    assert names == ["goal.ros2.yaml", "trajectory.csv", "trajectory.ros2.yaml"]
    doc = yaml.safe_load((tmp_path / "run" / "trajectory.ros2.yaml").read_text())
    assert len(doc["points"]) == len(traj.t)
    assert doc["points"][-1]["positions"] == traj.q[-1].tolist()
