import numpy as np
import pytest

from trajik import Chain, Joint, JointLimits, LinearLimit, dh_chain, presets
from trajik.exceptions import InvalidModel, TrajikError, UnknownPreset


def test_puma_arm_start_point_matches_spec():
    arm = presets.puma560_arm()
    np.testing.assert_allclose(arm.fk(np.zeros(3))[:3, 3], [0.4521, -0.15005, 0.4318], atol=1e-15)


def _irb6_closed_form(q):
    """docs/theory.md §3, equation (2)."""
    d1, a2, a3, d6 = 0.7, 0.45, 0.67, 0.095
    c2, c3, c4, c5, c6 = np.cos(q[1:6])
    s2, s3, s4, s5, s6 = np.sin(q[1:6])
    R = np.array([
        [c2 * c5 * c6 + s2 * s6, -c2 * s5, s2 * c6 - c2 * c5 * s6],
        [-c6 * s5, -c5, s5 * s6],
        [s2 * c5 * c6 - c2 * s6, -s2 * s5, -c2 * c6 - s2 * c5 * s6],
    ])
    r = a2 * c3 + a3 * c4 + d6 * s5
    p = np.array([c2 * r, -d1 + d6 * c5 - a2 * s3 - a3 * s4, q[0] + s2 * r])
    return R, p


def test_irb6_fk_matches_closed_form(rng):
    chain = presets.irb6_on_track()
    for _ in range(50):
        q = rng.uniform(-3, 3, 6)
        T = chain.fk(q)
        R, p = _irb6_closed_form(q)
        np.testing.assert_allclose(T[:3, :3], R, atol=1e-12)
        np.testing.assert_allclose(T[:3, 3], p, atol=1e-12)


def test_irb6_chart_determinant_matches_equation_4(rng):
    # The chart (3) is y = (p, -q2, pi - q5, pi - q6): its Jacobian is the position rows of J
    # stacked on constant rows; det = -a2 a3 c2 sin(q3 - q4).
    chain = presets.irb6_on_track()
    for _ in range(20):
        q = rng.uniform(-3, 3, 6)
        K = np.zeros((6, 6))
        K[:3] = chain.jacobian(q)[:3]
        K[3, 1] = K[4, 4] = K[5, 5] = -1.0
        expected = -0.45 * 0.67 * np.cos(q[1]) * np.sin(q[2] - q[3])
        assert np.linalg.det(K) == pytest.approx(expected, abs=1e-12)


def test_irb6_limits_include_coupled_limit():
    chain = presets.irb6_on_track()
    deg = np.pi / 180
    q = np.array([0.5, 0.0, 60 * deg, 20 * deg, 0.0, 0.0])  # q3 - q4 = 40 deg < 65 deg
    violations = chain.limits.check(q)
    assert [v.name for v in violations] == ["q3-q4"]
    assert violations[0].amount == pytest.approx(25 * deg)
    assert chain.limits.slack(q).shape == (7,)


def test_modified_dh_matches_standard_for_planar_arm(rng):
    std = dh_chain(a=[1.0, 0.7], d=[0, 0], alpha=[0, 0])
    # Craig's table for the same arm: row i holds a_{i-1}; the tool adds the last link.
    tool = np.eye(4)
    tool[0, 3] = 0.7
    mod = dh_chain(a=[0.0, 1.0], d=[0, 0], alpha=[0, 0], convention="modified", tool=tool)
    for _ in range(10):
        q = rng.uniform(-3, 3, 2)
        np.testing.assert_allclose(std.fk(q), mod.fk(q), atol=1e-14)


def test_batch_forms_agree_with_single(rng):
    chain = presets.puma560()
    Q = rng.uniform(-2, 2, (7, 6))
    QD = rng.uniform(-2, 2, (7, 6))
    np.testing.assert_allclose(chain.fk(Q)[3], chain.fk(Q[3]))
    np.testing.assert_allclose(chain.jacobian(Q)[4], chain.jacobian(Q[4]))
    np.testing.assert_allclose(chain.jdot_qdot(Q, QD)[5], chain.jdot_qdot(Q[5], QD[5]))


def test_frames_end_with_tool_and_are_dh_frames():
    chain = presets.puma560_arm()
    F = chain.frames(np.zeros(3))
    assert F.shape == (4, 4, 4)
    np.testing.assert_allclose(F[0], np.eye(4))
    np.testing.assert_allclose(F[-1], chain.fk(np.zeros(3)))
    # DH frame 2 of the PUMA at q = 0 sits at a2 = 0.4318 along x.
    np.testing.assert_allclose(F[2][:3, 3], [0.4318, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize(
    "q, field",
    [([0.0, 0.0], "q"), ([0.0, np.nan, 0.0], "q[1]"), ([[0, 0, 0, 0]], "q"), ("abc", "q")],
)
def test_bad_configuration_is_named(q, field):
    chain = presets.puma560_arm()
    with pytest.raises(InvalidModel) as info:
        chain.fk(q)
    assert str(info.value).startswith(field + ":")


def test_bad_models_are_named():
    with pytest.raises(InvalidModel, match="dh.a: the DH table is empty"):
        dh_chain(a=[], d=[], alpha=[])
    with pytest.raises(InvalidModel, match="dh.d: has the wrong shape"):
        dh_chain(a=[1, 2], d=[0], alpha=[0, 0])
    with pytest.raises(InvalidModel, match="dh.joint_types"):
        dh_chain(a=[1, 2], d=[0, 0], alpha=[0, 0], joint_types="RX")
    with pytest.raises(InvalidModel, match="chain.coupling: has the wrong shape"):
        dh_chain(a=[1, 2], d=[0, 0], alpha=[0, 0], coupling=np.eye(3))
    with pytest.raises(InvalidModel, match="lower bound exceeds upper"):
        JointLimits(np.array([1.0]), np.array([0.0]), ("q1",))
    with pytest.raises(InvalidModel, match="lower bound exceeds upper"):
        LinearLimit("q1-q2", np.array([1.0, -1.0]), 1.0, 0.0)
    with pytest.raises(InvalidModel, match="axis: must be a non-zero vector"):
        Joint("j", axis=np.zeros(3))
    with pytest.raises(InvalidModel, match="orthonormal"):
        Chain(joints=(Joint("j"),), base=np.diag([2.0, 1, 1, 1]))
    with pytest.raises(InvalidModel, match="unique"):
        Chain(joints=(Joint("j"), Joint("j")))


def test_unknown_preset_lists_valid_names():
    with pytest.raises(UnknownPreset) as info:
        presets.get("puma")
    assert "puma560_arm" in str(info.value)
    assert isinstance(info.value, TrajikError)


def test_degrees_only_at_the_edge():
    a = dh_chain(a=[1.0], d=[0], alpha=[90.0], degrees=True)
    b = dh_chain(a=[1.0], d=[0], alpha=[np.pi / 2])
    np.testing.assert_allclose(a.fk([0.3]), b.fk([0.3]))


def test_a_huge_axis_is_normalised_not_overflowed_to_zero():
    # np.linalg.norm((1e308, 1e308, 0)) is inf: the axis divided by it was (0, 0, 0) silently
    np.testing.assert_allclose(Joint("j", axis=[1e308, 1e308, 0.0]).axis,
                               [np.sqrt(0.5), np.sqrt(0.5), 0.0])
