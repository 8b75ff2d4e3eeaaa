"""The URDF loader against hand-written truth: the PUMA 560 preset, explicit transform products,
finite differences, and every malformed input it must refuse with the URDF element named."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.conftest import random_q
from trajik import presets
from trajik.exceptions import InvalidModel
from trajik.models.transforms import trans
from trajik.models.urdf import chain_from_urdf

DATA = Path(__file__).resolve().parents[1] / "data"
PUMA_URDF = DATA / "puma560.urdf"
MIMIC_URDF = DATA / "fixed_mimic.urdf"


# -- the PUMA 560 -------------------------------------------------------------------------------
def test_puma_urdf_matches_preset_fk(rng):
    chain = chain_from_urdf(PUMA_URDF)
    preset = presets.puma560()
    Q = rng.uniform(-np.pi, np.pi, (200, 6))
    np.testing.assert_allclose(chain.fk(Q), preset.fk(Q), rtol=0, atol=1e-12)
    assert chain.dof == 6 and chain.n_joints == 6
    assert chain.coordinates == ("q1", "q2", "q3", "q4", "q5", "q6")
    assert chain.name == "puma560"


def test_puma_urdf_limits_and_velocities():
    chain = chain_from_urdf(PUMA_URDF)
    preset = presets.puma560()
    np.testing.assert_allclose(chain.limits.lower, preset.limits.lower, atol=1e-15)
    np.testing.assert_allclose(chain.limits.upper, preset.limits.upper, atol=1e-15)
    np.testing.assert_array_equal(chain.limits.velocity, [8, 10, 10, 10, 10, 10])


def test_puma_arm_from_tip_link_and_tool(rng):
    # The arm alone: stop at link3 (DH frame 2 turned by q3). DH frame 3 is link3 ·
    # Tz(d3) Tx(a3) Rx(alpha3); the tool point, the wrist centre, is d4 further along z3.
    tool = _T((0.0203, 0.0, 0.15005), (-np.pi / 2, 0.0, 0.0)) @ trans(z=0.4318)
    arm = chain_from_urdf(PUMA_URDF, tip_link="link3", tool=tool)
    preset = presets.puma560_arm()
    Q = random_q(preset, rng, 100)
    np.testing.assert_allclose(arm.fk(Q), preset.fk(Q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm.fk(np.zeros(3))[:3, 3], [0.4521, -0.15005, 0.4318], atol=1e-15)


def test_source_may_be_a_path_a_path_string_or_the_xml(rng):
    q = rng.uniform(-3, 3, 6)
    expected = chain_from_urdf(PUMA_URDF).fk(q)
    for source in (str(PUMA_URDF), PUMA_URDF.read_text()):
        np.testing.assert_array_equal(chain_from_urdf(source).fk(q), expected)


def test_base_link_below_the_root(rng):
    # Rooting the PUMA at link2: the chain is q3..q6 and FK is link2's frame inverted times the
    # whole robot's FK.
    whole = chain_from_urdf(PUMA_URDF)
    sub = chain_from_urdf(PUMA_URDF, base_link="link2")
    assert sub.coordinates == ("q3", "q4", "q5", "q6")
    q = rng.uniform(-3, 3, 6)
    T_base_link2 = chain_from_urdf(PUMA_URDF, tip_link="link2").fk(q[:2])
    np.testing.assert_allclose(sub.fk(q[2:]), np.linalg.inv(T_base_link2) @ whole.fk(q),
                               atol=1e-12)


# -- fixed joints, a continuous joint and a mimic ------------------------------------------------
def _T(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic: Rz(y) Ry(p) Rx(r)
    T[:3, 3] = xyz
    return T


def _rot(axis, angle):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(np.asarray(axis) / np.linalg.norm(axis) * angle).as_matrix()
    return T


def _slide(axis, d):
    T = np.eye(4)
    T[:3, 3] = np.asarray(axis) / np.linalg.norm(axis) * d
    return T


def _fixed_mimic_fk(q):
    """tests/data/fixed_mimic.urdf written out as a product of transforms, world -> tcp."""
    shoulder, elbow, slide = q
    wrist = -0.5 * elbow + 0.2
    return (
        _T((0.1, -0.2, 0.3), (0.1, -0.2, 0.3))  # mount (fixed)
        @ _T((0, 0, 0.4)) @ _rot((0, 0, 1), shoulder)
        @ _T((0.3, 0, 0.02), (0, 0.5, 0))  # spacer (fixed)
        @ _T((0.05, 0, 0)) @ _rot((0, 1, 1), elbow)
        @ _T((0.25, 0.01, 0), (0.2, 0, -0.4)) @ _rot((1, 0, 0), wrist)
        @ _T((0, 0, 0.05)) @ _slide((0, 0, 2), slide)
        @ _T((0, 0, 0.08), (np.pi, 0, 0))  # tcp_joint (fixed)
    )


def test_fixed_mimic_structure():
    chain = chain_from_urdf(MIMIC_URDF, tip_link="tcp")
    assert [j.name for j in chain.joints] == ["shoulder", "elbow", "wrist", "slide"]
    assert [j.kind for j in chain.joints] == ["revolute", "revolute", "revolute", "prismatic"]
    assert chain.coordinates == ("shoulder", "elbow", "slide")
    np.testing.assert_array_equal(chain.coupling,
                                  [[1, 0, 0], [0, 1, 0], [0, -0.5, 0], [0, 0, 1]])
    np.testing.assert_array_equal(chain.offset, [0, 0, 0.2, 0])
    np.testing.assert_array_equal(chain.is_prismatic, [False, False, True])
    np.testing.assert_array_equal(chain.limits.lower, [-2.5, -np.inf, 0.0])
    np.testing.assert_array_equal(chain.limits.upper, [2.5, np.inf, 0.1])
    np.testing.assert_array_equal(chain.limits.velocity, [2.0, 3.0, 0.5])
    # The mimic's own range -1 <= -0.5 q_elbow + 0.2 <= 1 becomes a linear limit on q_elbow.
    (wrist,) = chain.limits.linear
    assert wrist.name == "wrist"
    np.testing.assert_array_equal(wrist.coefficients, [0, -0.5, 0])
    assert (wrist.lower, wrist.upper) == pytest.approx((-1.2, 0.8))
    # wrist = -0.5 q_elbow + 0.2 stays in [-1, 1] for q_elbow in [-1.6, 2.4].
    assert chain.limits.contains([0.0, -1.5, 0.05])
    assert chain.limits.contains([0.0, 2.3, 0.05])
    assert [v.name for v in chain.limits.check([0.0, -1.7, 0.05])] == ["wrist"]
    assert [v.name for v in chain.limits.check([0.0, 2.5, 0.05])] == ["wrist"]


def test_fixed_mimic_fk_matches_transform_product(rng):
    chain = chain_from_urdf(MIMIC_URDF, tip_link="tcp")
    for _ in range(50):
        q = rng.uniform([-2.5, -np.pi, 0.0], [2.5, np.pi, 0.1])
        np.testing.assert_allclose(chain.fk(q), _fixed_mimic_fk(q), rtol=0, atol=1e-12)


def test_fixed_mimic_jacobian_against_finite_differences(rng):
    # Columns are d/dq of the coordinates, so the mimic joint contributes -0.5 x its own column
    # to the elbow's column.
    chain = chain_from_urdf(MIMIC_URDF, tip_link="tcp")
    h = 1e-6
    q = rng.uniform([-2.5, -np.pi, 0.0], [2.5, np.pi, 0.1])
    R = _fixed_mimic_fk(q)[:3, :3]
    J = np.zeros((6, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        Tp, Tm = _fixed_mimic_fk(q + e), _fixed_mimic_fk(q - e)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ R.T
        J[3:, i] = [W[2, 1], W[0, 2], W[1, 0]]
    np.testing.assert_allclose(chain.jacobian(q), J, atol=1e-8)


def test_rebased_chain_and_tool(rng):
    # base_link="base" drops the fixed mount; a tool is composed after the fixed tcp joint.
    world = chain_from_urdf(MIMIC_URDF, tip_link="tcp")
    tool = _T((0.01, 0.02, 0.03), (0.3, 0.2, 0.1))
    based = chain_from_urdf(MIMIC_URDF, base_link="base", tip_link="tcp", tool=tool)
    q = rng.uniform([-2.5, -np.pi, 0.0], [2.5, np.pi, 0.1])
    mount = _T((0.1, -0.2, 0.3), (0.1, -0.2, 0.3))
    np.testing.assert_allclose(based.fk(q), np.linalg.inv(mount) @ world.fk(q) @ tool, atol=1e-12)


def test_branching_tree_needs_a_tip_and_lists_the_leaves():
    with pytest.raises(InvalidModel, match=r"urdf\.tip_link.*branches.*camera.*tcp") as err:
        chain_from_urdf(MIMIC_URDF)
    assert err.value.field == "urdf.tip_link"


def test_floating_joint_off_the_path_is_ignored_but_on_the_path_refused():
    chain_from_urdf(MIMIC_URDF, tip_link="tcp")
    with pytest.raises(InvalidModel, match="floating joints are not supported") as err:
        chain_from_urdf(MIMIC_URDF, tip_link="camera")
    assert err.value.field == "urdf.joint[camera_joint].type"


# -- refused input -------------------------------------------------------------------------------
def _robot(*joints: str, links=("a", "b", "c")) -> str:
    body = "".join(f'<link name="{name}"/>' for name in links)
    return f'<robot name="t">{body}{"".join(joints)}</robot>'


def _joint(name, parent, child, kind="revolute", inner='<axis xyz="0 0 1"/>'):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/>{inner}</joint>')


AB = _joint("j1", "a", "b")
BC = _joint("j2", "b", "c")

REFUSED = {
    "unknown link in a joint": (
        _robot(AB, _joint("j2", "b", "elbow")), {}, "urdf.joint[j2].child",
        r"unknown link.*one of a, b, c"),
    "unknown base link": (_robot(AB, BC), {"base_link": "nope"}, "urdf.base_link",
                          r"unknown link.*one of a, b, c"),
    "unknown tip link": (_robot(AB, BC), {"tip_link": "nope"}, "urdf.tip_link",
                         r"unknown link.*one of a, b, c"),
    "floating joint": (_robot(AB, _joint("j2", "b", "c", "floating")), {},
                       "urdf.joint[j2].type", "floating joints are not supported"),
    "planar joint": (_robot(_joint("j1", "a", "b", "planar"), BC), {},
                     "urdf.joint[j1].type", "planar joints are not supported"),
    "unknown joint type": (_robot(AB, _joint("j2", "b", "c", "hinge")), {},
                           "urdf.joint[j2].type", r"unknown joint type.*'hinge'.*revolute"),
    "zero axis": (_robot(AB, _joint("elbow", "b", "c", inner='<axis xyz="0 0 0"/>')), {},
                  "urdf.joint[elbow].axis", "non-zero"),
    "malformed axis": (_robot(AB, _joint("elbow", "b", "c", inner='<axis xyz="0 1"/>')), {},
                       "urdf.joint[elbow].axis", "3 finite numbers"),
    "malformed origin": (
        _robot(AB, _joint("j2", "b", "c", inner='<origin xyz="0 0 x"/>')), {},
        "urdf.joint[j2].origin.xyz", "3 finite numbers"),
    "mimic of an unknown joint": (
        _robot(AB, _joint("j2", "b", "c", inner='<mimic joint="ghost"/>')), {},
        "urdf.joint[j2].mimic.joint", r"unknown joint.*'ghost'.*one of j1"),
    "mimic of a joint off the path": (
        _robot(AB, BC, _joint("j3", "a", "d"),
               _joint("j4", "d", "e", inner='<mimic joint="j2"/>'), links="abcde"),
        {"tip_link": "e"}, "urdf.joint[j4].mimic.joint", "not between 'a' and 'e'"),
    "mimic of a fixed joint": (
        _robot(_joint("j1", "a", "b", "fixed"),
               _joint("j2", "b", "c", inner='<mimic joint="j1"/>')), {},
        "urdf.joint[j2].mimic.joint", "mimics a fixed joint"),
    "mimic cycle": (
        _robot(_joint("j1", "a", "b", inner='<mimic joint="j2"/>'),
               _joint("j2", "b", "c", inner='<mimic joint="j1"/>')), {},
        "urdf.joint[j2].mimic.joint", r"cycle.*\['j1', 'j2'\]"),
    "prismatic mimic of a revolute joint": (
        _robot(AB, _joint("j2", "b", "c", "prismatic", inner='<mimic joint="j1"/>')), {},
        "urdf.joint[j2].mimic.joint", "same kind"),
    "two parents": (_robot(AB, _joint("j2", "a", "c"), _joint("j3", "b", "c")), {},
                    "urdf.link[c]", r"child of several joints.*no unique path"),
    "several roots": (_robot(AB, links="abc"), {}, "urdf.base_link", "several root links"),
    "tip not below base": (_robot(AB, BC), {"base_link": "b", "tip_link": "a"},
                           "urdf.tip_link", "no kinematic path from base link 'b'"),
    "tip is base": (_robot(AB, BC), {"base_link": "b", "tip_link": "b"}, "urdf.tip_link",
                    "base link itself"),
    "only fixed joints": (
        _robot(_joint("j1", "a", "b", "fixed"), _joint("j2", "b", "c", "fixed")), {},
        "urdf.tip_link", "no moving joint"),
    "lower above upper": (
        _robot(AB, _joint("j2", "b", "c", inner='<limit lower="1" upper="-1" velocity="1"/>')),
        {}, "urdf.joint[j2].limit", r"lower bound exceeds upper bound.*\(1\.0, -1\.0\)"),
    "zero velocity limit": (
        _robot(AB, _joint("j2", "b", "c", inner='<limit lower="-1" upper="1" velocity="0"/>')),
        {}, "urdf.joint[j2].limit.velocity", "must be positive"),
    "duplicate joint": (_robot(AB, _joint("j1", "b", "c")), {}, "urdf.joint[j1]",
                        "defined twice"),
    "duplicate link": (_robot(AB, links="aab"), {}, "urdf.link[a]", "defined twice"),
    "not a robot": ("<model/>", {}, "urdf", "root element must be <robot>"),
    "infinite lower bound": (
        _robot(AB, _joint("j2", "b", "c", inner='<limit lower="inf" upper="inf"/>')),
        {}, "urdf.joint[j2].limit", r"an infinite bound must be -inf below"),
    "infinite mimic multiplier": (
        _robot(AB, _joint("j2", "b", "c", inner='<mimic joint="j1" multiplier="inf"/>')),
        {}, "urdf.joint[j2].mimic.multiplier", "must be finite"),
    "infinite mimic offset": (
        _robot(AB, _joint("j2", "b", "c", inner='<mimic joint="j1" offset="-inf"/>')),
        {}, "urdf.joint[j2].mimic.offset", "must be finite"),
    "mimic of a joint above the base": (
        _robot(AB, _joint("j2", "b", "c", inner='<mimic joint="j1"/>')), {"base_link": "b"},
        "urdf.joint[j2].mimic.joint", r"not between 'b' and 'c'.*a base_link above 'j1'"),
    "xacro expression left in": (
        _robot(AB, _joint("j2", "b", "c", inner='<axis xyz="0 0 ${sign}"/>')), {},
        "urdf.joint[j2].axis", r"3 finite numbers.*expand the file with `xacro` first"),
    "xacro expression in a limit": (
        _robot(AB, _joint("j2", "b", "c", inner='<limit lower="${-pi}" upper="1"/>')), {},
        "urdf.joint[j2].limit.lower", r"must be a number.*xacro"),
    "xacro macros": (
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">'
        '<xacro:include filename="arm.xacro"/><xacro:arm prefix=""/></robot>', {},
        "urdf", r"is a xacro file.*<xacro:include>.*xacro robot.urdf.xacro > robot.urdf"),
    "empty source": ("", {}, "urdf.source", "is empty"),
    "tool not a rigid transform": (_robot(AB, BC), {"tool": 2 * np.eye(4)}, "urdf.tool",
                                   "orthonormal"),
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_refused_urdf_names_the_element(case):
    xml, kwargs, field, pattern = REFUSED[case]
    with pytest.raises(InvalidModel, match=pattern) as err:
        chain_from_urdf(xml, **kwargs)
    assert err.value.field == field
    assert str(err.value).startswith(field + ":")


def test_malformed_xml_reports_the_line():
    xml = '<robot name="t">\n  <link name="a"/>\n  <link name="b">\n</robot>\n'
    with pytest.raises(InvalidModel, match=r"malformed XML at line 4, column 2") as err:
        chain_from_urdf(xml)
    assert err.value.field == "urdf"


def test_missing_file(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(InvalidModel, match="file not found") as err:
        chain_from_urdf(missing)
    assert err.value.field == "urdf.source"
    assert str(missing) in str(err.value)


def test_continuous_joint_ignores_position_bounds():
    xml = _robot(_joint("j1", "a", "b", "continuous",
                        inner='<limit lower="1" upper="-1" effort="1" velocity="2"/>'), BC)
    chain = chain_from_urdf(xml)
    np.testing.assert_array_equal(chain.limits.lower, [-np.inf, -np.inf])
    np.testing.assert_array_equal(chain.limits.velocity, [2.0, np.inf])


def test_axis_defaults_to_x_and_no_limit_means_unbounded():
    xml = _robot(_joint("j1", "a", "b", inner=""), BC)
    chain = chain_from_urdf(xml)
    np.testing.assert_array_equal(chain.joints[0].axis, [1.0, 0.0, 0.0])
    assert chain.limits.velocity is None
    assert np.all(np.isinf(chain.limits.lower)) and np.all(np.isinf(chain.limits.upper))


def test_chained_mimics_compose():
    # j3 = 2 j2 - 0.1 and j2 = -0.5 j1 + 0.3, so j3 = -j1 + 0.5: one coordinate, three joints.
    xml = _robot(AB, _joint("j2", "b", "c", inner='<mimic joint="j1" multiplier="-0.5" '
                            'offset="0.3"/>'),
                 _joint("j3", "c", "d", inner='<mimic joint="j2" multiplier="2" offset="-0.1"/>'),
                 links="abcd")
    chain = chain_from_urdf(xml)
    assert chain.coordinates == ("j1",)
    np.testing.assert_allclose(chain.coupling, [[1.0], [-0.5], [-1.0]])
    np.testing.assert_allclose(chain.offset, [0.0, 0.3, 0.5])


def test_a_negative_effort_is_named_and_velocity_becomes_the_speed_limit():
    xml = '''<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
        <limit lower="-1" upper="1" effort="{effort}" velocity="1.5"/></joint></robot>'''
    assert chain_from_urdf(xml.format(effort=3)).limits.velocity.tolist() == [1.5]
    with pytest.raises(InvalidModel, match=r"urdf\.joint\[j\]\.limit\.effort: must not be neg"):
        chain_from_urdf(xml.format(effort=-3))


def test_a_huge_axis_is_a_direction_like_any_other():
    chain = chain_from_urdf(_robot(_joint("j1", "a", "b", inner='<axis xyz="1e308 1e308 0"/>'),
                                   links="ab"))
    np.testing.assert_allclose(chain.joints[0].axis, [np.sqrt(0.5), np.sqrt(0.5), 0.0])
