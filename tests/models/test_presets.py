"""The robots people own (Panda, UR5e, iiwa 14): their shipped URDFs, kinematics and limits.

Truth: Pinocchio's own URDF parser on the same shipped file (the tool pose), central finite
differences of trajik's forward kinematics (the Jacobian), and the manufacturers' published
limits (each cited where it is asserted).
"""

import importlib
import os
from importlib import resources

import numpy as np
import pytest

from tests.conftest import random_q
from trajik import presets
from trajik.exceptions import UnknownPreset

OWNED = ("panda", "ur5e", "iiwa14")
TIPS = {"panda": "panda_hand_tcp", "ur5e": "tool0", "iiwa14": "tool0"}
DEG = np.pi / 180


def _urdf(robot):
    return resources.files("trajik") / "data" / "robots" / robot / f"{robot}.urdf"


def _pinocchio():
    if os.environ.get("TRAJIK_REQUIRE_PEERS"):
        return importlib.import_module("pinocchio")
    return pytest.importorskip("pinocchio")


@pytest.mark.peers
@pytest.mark.parametrize("robot", OWNED)
def test_tool_pose_matches_pinocchio_on_the_same_urdf(robot, rng):
    pin = _pinocchio()
    chain = presets.get(robot)
    with resources.as_file(_urdf(robot)) as path:
        model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    frame = model.getFrameId(TIPS[robot])
    # trajik's coordinates are the URDF joints on the path; Pinocchio also has the fingers
    idx = [model.joints[model.getJointId(name)].idx_q for name in chain.coordinates]
    for q in random_q(chain, rng, 20):
        qpin = pin.neutral(model)
        qpin[idx] = q
        pin.framesForwardKinematics(model, data, qpin)
        np.testing.assert_allclose(chain.fk(q), data.oMf[frame].homogeneous, atol=1e-12)


@pytest.mark.parametrize("robot", OWNED)
def test_jacobian_matches_finite_differences_of_fk(robot, rng):
    chain = presets.get(robot)
    h = 1e-6
    for q in random_q(chain, rng, 5):
        J = chain.jacobian(q)
        for k in range(chain.dof):
            dq = np.zeros(chain.dof)
            dq[k] = h
            Tp, Tm = chain.fk(q + dq), chain.fk(q - dq)
            v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ chain.fk(q)[:3, :3].T  # skew(omega)
            w = np.array([W[2, 1], W[0, 2], W[1, 0]])
            np.testing.assert_allclose(J[:3, k], v, atol=1e-8)
            np.testing.assert_allclose(J[3:, k], w, atol=1e-8)


def test_panda_reaches_the_hand_tcp():
    # Franka's description: flange 0.107 m beyond joint 7, the hand turned -45 deg about z, the
    # TCP 0.1034 m beyond the flange; at q = 0 the arm points up with the 0.088 m offset of
    # link 7 and the elbow offsets 0.0825 m cancelling out
    chain = presets.panda()
    T = chain.fk(np.zeros(7))
    np.testing.assert_allclose(T[:3, 3], [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107 - 0.1034],
                               atol=1e-12)
    assert chain.coordinates == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)  # z points down
    # the hand's -45 deg about z, after the flange's x, y = link 7's (z flipped by joint 7's
    # frame): x of the TCP is the flange's x turned by -45 deg
    flange = T[:3, :3] @ np.array([[np.cos(np.pi / 4), -np.sin(np.pi / 4), 0],
                                   [np.sin(np.pi / 4), np.cos(np.pi / 4), 0], [0, 0, 1]])
    np.testing.assert_allclose(flange[:, 0], [1.0, 0.0, 0.0], atol=1e-12)


def test_panda_limits_are_frankas_published_numbers():
    # Franka Control Interface "Robot and interface specifications", joint space limits
    lim = presets.panda().limits
    np.testing.assert_array_equal(
        lim.upper, [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    np.testing.assert_array_equal(
        lim.lower, [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
    np.testing.assert_array_equal(lim.velocity, [2.175] * 4 + [2.61] * 3)
    np.testing.assert_array_equal(lim.acceleration, [15, 7.5, 10, 12.5, 15, 20, 20])


def test_ur5e_limits_are_the_published_numbers():
    # UR5e user manual (via UR's ROS description): +-360 deg, 180 deg/s on every joint; the
    # description halves the elbow's range to +-180 deg; no published acceleration limits
    lim = presets.ur5e().limits
    np.testing.assert_allclose(lim.upper, np.array([360, 360, 180, 360, 360, 360]) * DEG)
    np.testing.assert_allclose(lim.lower, -lim.upper)
    np.testing.assert_allclose(lim.velocity, np.full(6, 180 * DEG))
    assert lim.acceleration is None


def test_ur5e_geometry_is_urs_dh_table():
    # UR's published DH parameters of the UR5e: at q = 0 the flange is at
    # (-(a2 + a3), -(d4 + d6), d1 - d5) in UR's base frame, which base_link turns by pi about z
    T = presets.ur5e().fk(np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [0.425 + 0.3922, 0.1333 + 0.0996, 0.1625 - 0.0997],
                               atol=1e-9)


def test_iiwa14_limits_are_kukas_data_sheet():
    # KUKA LBR iiwa 14 R820 data sheet: ranges and speeds (the URDF rounds the radians down)
    lim = presets.iiwa14().limits
    np.testing.assert_allclose(lim.upper, np.array([170, 120, 170, 120, 170, 120, 175]) * DEG,
                               atol=5e-4)
    np.testing.assert_allclose(lim.lower, -lim.upper)
    np.testing.assert_allclose(lim.velocity,
                               np.array([85, 85, 100, 75, 130, 135, 135]) * DEG, atol=5e-4)
    assert lim.acceleration is None


@pytest.mark.parametrize("robot", OWNED)
def test_each_shipped_robot_carries_its_licence_and_source(robot):
    folder = resources.files("trajik") / "data" / "robots" / robot
    notice = (folder / "NOTICE").read_text(encoding="utf-8")
    licence = (folder / "LICENSE").read_text(encoding="utf-8")
    assert "Source:" in notice
    assert ("Apache License" in licence) or ("Redistribution and use" in licence)


def test_presets_list_the_new_robots():
    assert set(OWNED) <= set(presets.names())
    assert set(OWNED) <= set(presets.describe())
    with pytest.raises(UnknownPreset, match="panda"):
        presets.get("panda7")
