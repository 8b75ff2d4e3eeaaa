"""docs/scenarios.md: every key of the schema is documented, and every TOML example validates."""

import copy
import re
from pathlib import Path

import numpy as np
import pytest

from trajik import presets
from trajik.scenarios import parse_scenario, parse_toml
from trajik.scenarios.keys import OUTPUT_KEYS, RETIME_KEYS, RUN_KEYS, SCHEME_KEYS
from trajik.scenarios.reference import _ORIENTATION_KEYS, REFERENCE_KEYS
from trajik.scenarios.robot import _DH_KEYS, ROBOT_KEYS
from trajik.scenarios.task import TASK_KEYS

ROOT = Path(__file__).resolve().parents[1]
DOCS = (ROOT / "docs" / "scenarios.md").read_text()
DATA = Path(__file__).resolve().parent / "data"
BLOCKS = re.findall(r"```toml\n(.*?)```", DOCS, flags=re.DOTALL)

ALL_KEYS = sorted(
    {k for keys in (*ROBOT_KEYS.values(), *TASK_KEYS.values(), *REFERENCE_KEYS.values())
     for k in keys}
    | set(_DH_KEYS) | set(_ORIENTATION_KEYS) | set(SCHEME_KEYS) | set(RUN_KEYS)
    | set(OUTPUT_KEYS) | set(RETIME_KEYS)
    | {"linear", "velocity", "acceleration", "xyz", "rpy", "coefficients", "lower", "upper"})


@pytest.mark.parametrize("key", ALL_KEYS)
def test_every_key_is_documented(key):
    assert f"`{key}`" in DOCS


PUMA_LINE = parse_toml((ROOT / "examples" / "scenarios" / "puma_line.toml").read_text())
PUMA_POSE = parse_toml((ROOT / "examples" / "scenarios" / "puma_pose.toml").read_text())
IRB6 = parse_toml((ROOT / "examples" / "scenarios" / "irb6_ellipse.toml").read_text())
IRB6["run"]["method"] = "clik"
PANDA = parse_toml((ROOT / "examples" / "scenarios" / "panda_line.toml").read_text())


def _base(block):
    if "panda" in block:
        return PANDA
    if "irb6" in block or "-165" in block or "165, 77" in block or "PRRRRR" in block:
        return IRB6
    if "puma560.urdf" in block or "slerp" in block:
        return PUMA_POSE
    return PUMA_LINE


def test_every_section_has_an_example():
    tables = {re.match(r"\[+([\w.]+)", b.strip()).group(1).split(".")[0] for b in BLOCKS}
    assert tables == {"robot", "task", "reference", "scheme", "run", "output", "retime"}


@pytest.mark.parametrize("block", BLOCKS, ids=[b.splitlines()[0] for b in BLOCKS])
def test_documented_example_validates(block, tmp_path):
    document = copy.deepcopy(_base(block))
    document.update(parse_toml(block))
    if "demonstration.csv" in block:
        arm = presets.puma560_arm()
        t = np.linspace(0.0, 1.0, 21)
        p = arm.fk(np.zeros(3))[:3, 3] + np.outer(t**3, [0.0, 0.05, -0.05])
        lines = ["time,px,py,pz"] + [",".join(repr(float(v)) for v in (ti, *pi))
                                     for ti, pi in zip(t, p, strict=True)]
        (tmp_path / "demonstration.csv").write_text("\n".join(lines) + "\n")
        document["reference"]["smoothing"] = 0.0  # the example's data are exact here
    base_dir = DATA if "urdf" in block else tmp_path
    scenario = parse_scenario(document, base_dir=base_dir)
    assert scenario.samples > 1
