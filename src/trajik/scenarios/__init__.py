"""Scenarios: a TOML document describing one run — robot, task, reference, scheme, run, output.

A scenario is validated into the library's own objects (a :class:`~trajik.models.Chain` from a
preset, URDF or DH table, a :class:`~trajik.kinematics.Task`, a :mod:`trajik.references`
reference, a :class:`~trajik.schemes.Scheme`) and solved by :func:`trajik.tracking.track`. Every
key is documented in ``docs/scenarios.md``. Bad input raises
:class:`~trajik.exceptions.ScenarioError` naming the dotted TOML key:
``scheme.Kp: gains must be positive (got -1; expected ...)``.

Examples
--------
>>> from trajik.scenarios import parse_scenario
>>> s = parse_scenario({
...     "robot": {"preset": "puma560_arm"},
...     "reference": {"type": "line", "start": [0.4521, -0.15005, 0.4318],
...                   "direction": [0, 1, -1], "length": 0.5, "duration": 0.5,
...                   "hold_until": 1.0},
...     "scheme": {"law": "resolved-acceleration", "Kp": 100, "Kd": 20},
...     "run": {"dt": 0.002, "q0": [0, 0, 0]},
... })
>>> s.samples, s.task.m
(501, 3)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from trajik._lazy import lazy_attributes

if TYPE_CHECKING:
    from trajik.scenarios._doc import parse_toml
    from trajik.scenarios.check import Finding, check_scenario
    from trajik.scenarios.core import Scenario, load_scenario, parse_scenario, solve
    from trajik.scenarios.outputs import RunOutcome, redraw, run_scenario, write_outputs
    from trajik.scenarios.task import CHARTS

# imported on first use (see trajik._lazy): the CLI reads trajik.scenarios.keys on every
# start, and needs the rest only to run a scenario
__getattr__, __dir__ = lazy_attributes(globals(), {
    "parse_toml": "trajik.scenarios._doc", "Finding": "trajik.scenarios.check",
    "check_scenario": "trajik.scenarios.check", "Scenario": "trajik.scenarios.core",
    "load_scenario": "trajik.scenarios.core", "parse_scenario": "trajik.scenarios.core",
    "solve": "trajik.scenarios.core", "RunOutcome": "trajik.scenarios.outputs",
    "redraw": "trajik.scenarios.outputs", "run_scenario": "trajik.scenarios.outputs",
    "write_outputs": "trajik.scenarios.outputs", "CHARTS": "trajik.scenarios.task"})

__all__ = ["CHARTS", "Finding", "RunOutcome", "Scenario", "check_scenario",
           "load_scenario", "parse_scenario", "parse_toml", "redraw",
           "run_scenario", "solve", "write_outputs"]
