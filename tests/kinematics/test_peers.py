"""trajik's kinematics against two peers as oracles: roboticstoolbox-python and Pinocchio.

The peers never see a trajik model. The DH chains are rebuilt here from docs/theory.md (rtb as a
``DHRobot``; Pinocchio programmatically, composing its own ``SE3`` elementary transforms), and the
URDF chains are loaded by Pinocchio's own parser from the same file. Neither peer has coupled
joints, so they are evaluated at the joint variables ``theta = C q + theta0`` and their Jacobians
mapped with ``J_q = J_theta C``; the drift needs no mapping (``thetad = C qd``, ``thetadd = 0``).

Compared at random configurations: the tool pose and the geometric Jacobian (world frame, linear
rows first, at the tool point) to 1e-12, ``Jdot`` and ``Jdot qd`` to 1e-10.

CI installs the ``peers`` extra. Locally a missing peer skips this module (``-ra`` lists the skip);
with ``TRAJIK_REQUIRE_PEERS=1`` in the environment it is an import error instead, so that CI
cannot pass without having run these tests.
"""

import importlib
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from tests.conftest import random_q
from trajik import presets
from trajik.models.urdf import chain_from_urdf


def _peer(module):
    if os.environ.get("TRAJIK_REQUIRE_PEERS"):
        return importlib.import_module(module)
    return pytest.importorskip(module)


pin = _peer("pinocchio")
rtb = _peer("roboticstoolbox")
SE3 = _peer("spatialmath").SE3

pytestmark = pytest.mark.peers

TOL_FK = TOL_J = 1e-12
TOL_DRIFT = 1e-10
N_SAMPLES = 25
DATA = Path(__file__).resolve().parents[1] / "data"
DEG = np.pi / 180


class DH(NamedTuple):
    """A standard DH table, ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, SI units."""

    a: tuple[float, ...]
    d: tuple[float, ...]
    alpha: tuple[float, ...]
    types: str
    tool_z: float = 0.0  # tool = Tz(tool_z) in the last DH frame
    coupling: np.ndarray | None = None

    @property
    def n(self):
        return len(self.a)

    def theta0(self):
        """Joint variables at q = 0: the table's theta (all 0 here) or, if prismatic, its d."""
        return np.array([self.d[i] if t == "P" else 0.0 for i, t in enumerate(self.types)])

    def C(self):
        return np.eye(self.n) if self.coupling is None else self.coupling


_PUMA_A = (0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0)
_PUMA_D = (0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0)
_PUMA_ALPHA = tuple(x * DEG for x in (90, 0, -90, 90, -90, 0))
_IRB6_C = np.eye(6)
_IRB6_C[3, 2] = _IRB6_C[4, 3] = -1.0  # theta4 = q4 - q3, theta5 = q5 - q4

# docs/theory.md §2 and §3, restated.
TABLES = {
    "puma560": DH(_PUMA_A, _PUMA_D, _PUMA_ALPHA, "RRRRRR"),
    "puma560_arm": DH(_PUMA_A[:3], _PUMA_D[:3], _PUMA_ALPHA[:3], "RRR", tool_z=0.4318),
    "irb6": DH((0, 0, 0.45, 0.67, 0, 0), (0, 0.7, 0, 0, 0, 0.095),
               tuple(x * DEG for x in (90, 90, 0, 0, 90, -90)), "PRRRRR", coupling=_IRB6_C),
    "planar2r": DH((1.0, 0.7), (0.0, 0.0), (0.0, 0.0), "RR"),
}


class Kinematics(NamedTuple):
    T: np.ndarray  # (4, 4) tool pose
    J: np.ndarray  # (6, n) w.r.t. the peer's joint variables
    Jdot: np.ndarray  # (6, n)
    drift: np.ndarray  # (6,) Jdot thetad


# -- roboticstoolbox -----------------------------------------------------------------------------
def _rtb_robot(dh):
    links = [
        rtb.PrismaticDH(theta=0.0, a=dh.a[i], alpha=dh.alpha[i]) if t == "P"
        else rtb.RevoluteDH(d=dh.d[i], a=dh.a[i], alpha=dh.alpha[i])
        for i, t in enumerate(dh.types)
    ]
    return rtb.DHRobot(links, tool=SE3.Tz(dh.tool_z))


def _rtb_eval(robot, theta, thetad):
    Jdot = robot.jacob0_dot(theta, thetad)
    return Kinematics(robot.fkine(theta).A, robot.jacob0(theta), Jdot, Jdot @ thetad)


# -- Pinocchio -----------------------------------------------------------------------------------
def _pin_rot(axis, angle):
    return pin.SE3(pin.utils.rotate(axis, angle), np.zeros(3))


def _pin_trans(x=0.0, z=0.0):
    return pin.SE3(np.eye(3), np.array([x, 0.0, z]))


def _pin_from_dh(dh):
    """A Pinocchio model of the DH table: joint i sits at the previous row's fixed part."""
    model = pin.Model()
    parent, placement = 0, pin.SE3.Identity()
    for i, t in enumerate(dh.types):
        joint = pin.JointModelPZ() if t == "P" else pin.JointModelRZ()
        parent = model.addJoint(parent, joint, placement, f"j{i + 1}")
        # Rz(theta) Tz(d) with the joint's variable removed; theta = 0 in every table here.
        placement = _pin_trans(z=0.0 if t == "P" else dh.d[i]) * _pin_trans(x=dh.a[i]) \
            * _pin_rot("x", dh.alpha[i])
    tool = placement * _pin_trans(z=dh.tool_z)
    model.addFrame(pin.Frame("tool", parent, tool, pin.FrameType.OP_FRAME))
    return model, model.getFrameId("tool")


def _pin_eval(model, frame, qpin, vpin):
    data = model.createData()
    pin.forwardKinematics(model, data, qpin, vpin, np.zeros(model.nv))
    acc = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
    pin.updateFramePlacements(model, data)
    T = data.oMf[frame].homogeneous.copy()
    J = pin.computeFrameJacobian(model, data, qpin, frame, pin.LOCAL_WORLD_ALIGNED)
    pin.computeJointJacobiansTimeVariation(model, data, qpin, vpin)
    pin.updateFramePlacements(model, data)
    Jdot = pin.getFrameJacobianTimeVariation(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
    return Kinematics(T, J, Jdot, np.concatenate([acc.linear, acc.angular]))


# -- comparison ----------------------------------------------------------------------------------
def _assert_agree(chain, q, qd, peer, C):
    """trajik at (q, qd) against a peer evaluated at the joint variables, J_q = J_theta C."""
    np.testing.assert_allclose(chain.fk(q), peer.T, rtol=0, atol=TOL_FK, err_msg="fk")
    np.testing.assert_allclose(chain.jacobian(q), peer.J @ C, rtol=0, atol=TOL_J,
                               err_msg="jacobian")
    np.testing.assert_allclose(chain.jdot(q, qd), peer.Jdot @ C, rtol=0, atol=TOL_DRIFT,
                               err_msg="jdot")
    np.testing.assert_allclose(chain.jdot_qdot(q, qd), peer.drift, rtol=0, atol=TOL_DRIFT,
                               err_msg="jdot_qdot")


def _samples(chain, rng):
    for _ in range(N_SAMPLES):
        yield random_q(chain, rng), rng.uniform(-2.0, 2.0, chain.dof)


@pytest.mark.parametrize("name", sorted(TABLES))
def test_dh_presets_against_roboticstoolbox(name, rng):
    chain, dh = presets.get(name), TABLES[name]
    robot = _rtb_robot(dh)
    C, theta0 = dh.C(), dh.theta0()
    for q, qd in _samples(chain, rng):
        _assert_agree(chain, q, qd, _rtb_eval(robot, C @ q + theta0, C @ qd), C)


@pytest.mark.parametrize("name", sorted(TABLES))
def test_dh_presets_against_pinocchio(name, rng):
    chain, dh = presets.get(name), TABLES[name]
    model, frame = _pin_from_dh(dh)
    C, theta0 = dh.C(), dh.theta0()
    for q, qd in _samples(chain, rng):
        _assert_agree(chain, q, qd, _pin_eval(model, frame, C @ q + theta0, C @ qd), C)


def _pin_state(model, chain, theta, thetad):
    """Pinocchio's (q, v) with the chain's joint variables; other joints at neutral, at rest.

    Continuous joints are unbounded revolutes in Pinocchio, configured by (cos, sin).
    """
    qpin, vpin = pin.neutral(model), np.zeros(model.nv)
    for i, joint in enumerate(chain.joints):
        jm = model.joints[model.getJointId(joint.name)]
        if jm.nq == 2:
            qpin[jm.idx_q:jm.idx_q + 2] = np.cos(theta[i]), np.sin(theta[i])
        else:
            qpin[jm.idx_q] = theta[i]
        vpin[jm.idx_v] = thetad[i]
    return qpin, vpin


# The URDF files' joint variables theta = C q + theta0, read off the files by hand.
_MIMIC_C = np.array([[1.0, 0, 0], [0, 1, 0], [0, -0.5, 0], [0, 0, 1]])  # wrist mimics elbow
URDF_CASES = {
    "puma560.urdf": ("link6", np.eye(6), np.zeros(6)),
    "fixed_mimic.urdf": ("tcp", _MIMIC_C, np.array([0.0, 0.0, 0.2, 0.0])),
}


@pytest.mark.parametrize("filename", sorted(URDF_CASES))
def test_urdf_chain_against_pinocchio_urdf(filename, rng):
    # Pinocchio parses the same file itself, with mimic joints as independent joints (Pinocchio
    # 4.1 cannot mimic a continuous joint) and the off-path floating camera joint at rest.
    tip, C, theta0 = URDF_CASES[filename]
    xml = (DATA / filename).read_text()
    chain = chain_from_urdf(xml, tip_link=tip)
    model = pin.buildModelFromXML(xml)
    frame = model.getFrameId(tip)
    columns = [model.joints[model.getJointId(j.name)].idx_v for j in chain.joints]
    for q, qd in _samples(chain, rng):
        peer = _pin_eval(model, frame, *_pin_state(model, chain, C @ q + theta0, C @ qd))
        peer = peer._replace(J=peer.J[:, columns], Jdot=peer.Jdot[:, columns])
        _assert_agree(chain, q, qd, peer, C)
