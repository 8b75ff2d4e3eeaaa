"""Task maps: Euler angles against scipy; analytical Jacobians and drifts against FD."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.conftest import random_q
from trajik import presets
from trajik.exceptions import InvalidReference, InvalidTask
from trajik.kinematics import EULER_SEQUENCES, Task
from trajik.references import ConstantOrientation, ConstantVector, PoseFromParts

SEQUENCES = [s for seq in EULER_SEQUENCES for s in (seq, seq.upper())]
H = 1e-6


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("seq", SEQUENCES)
def test_euler_angles_match_scipy(seq, rng):
    chain = presets.puma560()
    task = Task.euler(seq)
    Q = random_q(chain, rng, 30)
    x = task.value(chain, Q)
    R = chain.fk(Q)[:, :3, :3]
    expected = Rotation.from_matrix(R).as_euler(seq)
    np.testing.assert_allclose(_wrap(x[:, 3:] - expected), 0.0, atol=1e-12)
    np.testing.assert_allclose(x[:, :3], chain.fk(Q)[:, :3, 3], atol=1e-15)


@pytest.mark.parametrize("seq", ["ZYX", "xyz", "ZYZ", "yxy"])
def test_analytic_jacobian_and_drift_against_finite_differences(seq, rng):
    chain = presets.puma560()
    task = Task.euler(seq)
    for _ in range(10):
        q = random_q(chain, rng)
        qd = rng.uniform(-1, 1, 6)
        st = task.evaluate(chain, q, qd)
        if st.det_T < 1e-3:
            continue  # too close to the gimbal lock for finite differences
        J_fd = np.column_stack([
            _wrap(task.value(chain, q + H * e) - task.value(chain, q - H * e)) / (2 * H)
            for e in np.eye(6)])
        np.testing.assert_allclose(st.J, J_fd, atol=1e-6 * max(1.0, np.abs(J_fd).max()))
        drift_fd = (task.jacobian(chain, q + H * qd) - task.jacobian(chain, q - H * qd)) @ qd / (
            2 * H)
        np.testing.assert_allclose(st.drift, drift_fd, atol=1e-5 * max(1.0, np.abs(drift_fd).max()))


def test_gimbal_lock_is_reported_as_zero_rate_determinant():
    chain = presets.puma560()
    q = np.zeros(6)  # PUMA at zero: tool z along world z -> ZYZ second angle 0 (proper lock)
    assert Task.euler("ZYZ").evaluate(chain, q).det_T < 1e-9
    assert Task.euler("ZYX").evaluate(chain, q).det_T > 0.5


def test_pose_error_is_the_rotation_vector_of_rd_rt(rng):
    chain = presets.puma560()
    task = Task.pose()
    q = random_q(chain, rng)
    T = chain.fk(q)
    delta = Rotation.from_rotvec([0.1, -0.2, 0.3])
    Rd = delta.as_matrix() @ T[:3, :3]
    x_ref = np.concatenate([T[:3, 3] + [0.01, 0, 0], Rd.ravel()])
    st = task.evaluate(chain, q, x_ref=x_ref)
    np.testing.assert_allclose(st.e[:3], [0.01, 0, 0], atol=1e-15)
    np.testing.assert_allclose(st.e[3:], [0.1, -0.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(st.J, chain.jacobian(q), atol=0)


def test_irb6_chart_is_position_plus_yzy_euler(rng):
    # The chart (3): y4..y6 are the YZY Euler angles of R in the robot's own chart.
    chain = presets.irb6_on_track()
    chart = presets.irb6_chart()
    for _ in range(20):
        q = random_q(chain, rng)
        y = chart.value(chain, q)
        R = Rotation.from_euler("YZY", y[3:]).as_matrix()
        np.testing.assert_allclose(R, chain.fk(q)[:3, :3], atol=1e-12)


def test_task_validation_names_the_field():
    with pytest.raises(InvalidTask, match="task.position"):
        Task(position="xq")
    with pytest.raises(InvalidTask, match="task.sequence"):
        Task.euler("XYx")
    with pytest.raises(InvalidTask, match="task.sequence"):
        Task.euler("xxy")
    with pytest.raises(InvalidTask, match="task.joint_offset"):
        Task.chart("xyz", np.zeros((2, 6)), [1.0])
    with pytest.raises(InvalidTask, match="task: has no coordinates"):
        Task(position="")


def test_euler_reference_reaching_gimbal_lock_is_an_error():
    task = Task.euler("ZYZ")
    ref = PoseFromParts(ConstantVector(np.zeros(3), t_end=1.0), ConstantOrientation(np.eye(3)))
    with pytest.raises(InvalidReference, match="gimbal lock"):
        task.adapt(ref.sample(np.linspace(0, 1, 5)))


@pytest.mark.parametrize(("build", "field"), [
    (lambda: Task.chart("xy", [["a", 0.0, 0.0]]), "task.joint_rows"),
    (lambda: Task.chart("xy", [[1.0, 0.0], [0.0]]), "task.joint_rows"),
    (lambda: Task(position="xy", joint_rows=[[1.0, np.inf, 0.0]]), r"task.joint_rows\[0\]\[1\]"),
    (lambda: Task.chart("xy", [[1.0, 0.0, 0.0]], ["x"]), "task.joint_offset"),
])
def test_a_bad_chart_names_its_field(build, field):
    # a string or ragged row was numpy's ValueError before the task could name it
    with pytest.raises(InvalidTask, match=rf"^{field}: "):
        build()


@pytest.mark.parametrize("x_ref", [["a", 0.0, 0.0], [0.4, 0.0], [0.4, np.nan, 0.4],
                                   np.zeros((2, 3))])
def test_a_bad_reference_value_names_x_ref(x_ref):
    arm = presets.puma560_arm()
    with pytest.raises(InvalidTask, match=r"^x_ref(\[\d+\])?: "):
        Task.position_only().evaluate(arm, np.zeros(3), x_ref=x_ref)
    # one per configuration is right for a batch
    state = Task.position_only().evaluate(arm, np.zeros((2, 3)), x_ref=np.ones((2, 3)))
    np.testing.assert_allclose(state.e, 1.0 - state.x)
