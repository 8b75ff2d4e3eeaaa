"""Property: random scenario documents never raise anything but the library's own errors.

Documents are valid scenarios mutated by random keys (valid ones, misspellings, keys of other
tables) set to random values (plausible ones of every TOML type, and nested junk), plus wholly
random documents. Whatever parses is also solved (short horizons only) and checked.
"""

import copy

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajik.exceptions import TrajikError
from trajik.scenarios import check_scenario, parse_scenario, parse_toml, solve
from trajik.scenarios.keys import OUTPUT_KEYS, RUN_KEYS, SCHEME_KEYS
from trajik.scenarios.reference import REFERENCE_KEYS
from trajik.scenarios.robot import ROBOT_KEYS
from trajik.scenarios.task import TASK_KEYS

BASES = [
    {"robot": {"preset": "puma560_arm"}, "task": {"type": "position"},
     "reference": {"type": "line", "start": [0.4521, -0.15005, 0.4318],
                   "direction": [0, 1, -1], "length": 0.5, "duration": 0.5, "hold_until": 1.0},
     "scheme": {"law": "resolved-acceleration", "Kp": 100, "Kd": 20},
     "run": {"dt": 0.01, "q0": [0, 0, 0]}, "output": {}},
    {"robot": {"preset": "puma560"},
     "reference": {"type": "line", "start": "fk(q0)", "end": [0.4, 0.05, 0.25], "duration": 1.0,
                   "degrees": True, "orientation": {"start": "fk(q0)", "end": [20, -60, 40]}},
     "run": {"dt": 0.01, "q0": [10, -30, 60, 0, 45, 0], "degrees": True}},
    {"robot": {"dh": {"a": [1.0, 0.7], "d": [0, 0], "alpha": [0, 0]},
               "limits": {"j1": [-180, 180]}, "degrees": True},
     "task": {"type": "position", "axes": "xy"},
     "reference": {"type": "arc", "start": "fk(q0)", "center": [0, 0, 0], "axis": [0, 0, 1],
                   "angle": 30, "duration": 1, "degrees": True},
     "scheme": {"law": "inverse", "K": 50}, "run": {"dt": 0.01, "q0": [0, 0.3]}},
    {"robot": {"preset": "planar2r"}, "task": {"type": "position", "axes": "xy"},
     "reference": {"type": "formula", "expressions": ["1.5 + 0.1*sin(t)", "0.2*t"],
                   "t_end": 1.0},
     "run": {"dt": 0.01, "q0": "ik", "q_guess": [0.1, 0.5]}},
    {"robot": {"preset": "irb6"}, "task": {"type": "chart", "chart": "irb6"},
     "reference": {"type": "formula", "t_end": 6.0,
                   "expressions": ["0.7*sin(0.5*t - 1.5)", "-0.8", "1.5 - 0.4*cos(0.5*t - 1.5)",
                                   "-165 + 25*t", "180", "180"],
                   "degrees": [False, False, False, True, True, True]},
     "scheme": {"law": "inverse", "K": 50},
     "run": {"method": "normal-form", "dt": 0.05, "q0": "ik", "degrees": True,
             "q_guess": [1.28, 165, 77, -21, 0, 0]}},
]
SECTION_KEYS = {
    "robot": sorted({k for v in ROBOT_KEYS.values() for k in v} | {"prest"}),
    "reference": sorted({k for v in REFERENCE_KEYS.values() for k in v} | {"durration"}),
    "task": sorted({k for v in TASK_KEYS.values() for k in v} | {"sequense"}),
    "scheme": [*SCHEME_KEYS, "kp"],
    "run": [*RUN_KEYS, "q_0"],
    "output": list(OUTPUT_KEYS),
}
PAIRS = [(s, k) for s, keys in SECTION_KEYS.items() for k in keys] + [("extra", "x")]
NESTED_KEYS = sorted({k for keys in SECTION_KEYS.values() for k in keys}
                     | {"a", "d", "alpha", "xyz", "rpy", "name", "coefficients", "lower", "upper",
                        "q1", "j1"})
WORDS = ["puma560_arm", "puma560", "irb6", "planar2r", "line", "arc", "ellipse", "formula", "csv",
         "position", "pose", "euler", "chart", "ZYX", "xyz", "xy", "rk4", "clik", "generic",
         "normal-form", "ik", "fk(q0)", "sinusoidal", "quintic", "resolved-acceleration",
         "inverse", "transpose", "dls", "dls-adaptive", "pinv", "sin(t)", "1/t", "log(t - 2)",
         "PR", "modified", "npz", "errors", ""]
scalars = st.one_of(st.integers(-3, 3), st.integers(-10**30, 10**30), st.floats(),
                    st.floats(-2, 2), st.booleans(), st.sampled_from(WORDS), st.text(max_size=6))
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=7)
                      | st.dictionaries(st.sampled_from(NESTED_KEYS), inner, max_size=4),
                      max_leaves=14)
plausible = st.one_of(
    st.floats(-2, 2), st.integers(0, 3), st.sampled_from(WORDS), st.booleans(),
    st.lists(st.floats(-1, 1), min_size=1, max_size=7),
    st.lists(st.lists(st.floats(-1, 1), min_size=2, max_size=6), min_size=1, max_size=6))
edits = st.lists(st.tuples(st.sampled_from(PAIRS), st.one_of(plausible, values,
                                                             st.just("<delete>"))),
                 min_size=1, max_size=3)


def _exercise(document):
    try:
        scenario = parse_scenario(document)
        if scenario.samples <= 500:
            solve(scenario)
            check_scenario(scenario)
    except TrajikError:
        pass


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(range(len(BASES))), edits)
def test_mutated_scenarios_raise_only_trajik_errors(base, changes):
    document = copy.deepcopy(BASES[base])
    for (section, key), value in changes:
        table = document.setdefault(section, {})
        if value == "<delete>":
            table.pop(key, None)
        else:
            table[key] = value
    _exercise(document)


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.dictionaries(st.sampled_from([*SECTION_KEYS, "name"]), values, max_size=6))
def test_random_documents_raise_only_trajik_errors(document):
    _exercise(document)


@settings(max_examples=40, deadline=None)
@given(st.text(alphabet=st.sampled_from(list("[]=\"'.,#\n abc123{}")), max_size=60))
def test_random_toml_text_raises_only_trajik_errors(text):
    try:
        _exercise(parse_toml(text))
    except TrajikError:
        pass
