"""The issue's Panda line with hard limits: SNS alone, as written (with the limit avoidance the
scheme adds), and with a user's own compiled gradient, under Euler and RK4."""

from pathlib import Path

import numba
import numpy as np

from trajik import Scheme, presets, track
from trajik.kinematics import Task
from trajik.objectives import CustomGradient
from trajik.references import Line, PathReference, Sinusoidal
from trajik.results.plots import plot_limits

arm = presets.panda()                              # panda_link0 to panda_hand_tcp
q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
start = arm.fk(q0)[:3, 3]
direction = np.array([-0.96, 0.0, -0.28]) / np.linalg.norm([-0.96, 0.0, -0.28])
reference = PathReference(Line(start, start + 0.576 * direction), Sinusoidal(), duration=2.0)
lower, upper = arm.limits.lower, arm.limits.upper


@numba.njit
def elbow_away_from_its_fold(q, out):
    # grad H of H = -(q4 - mid4)^2 / 2: only panda_joint4 is steered (towards mid-range)
    for i in range(q.shape[0]):
        out[i] = 0.0
    out[3] = -(q[3] + 1.5708)


settings = {
    "SNS alone (objectives=[])": Scheme("inverse", K=100.0, inverse="pinv",
                                        enforce_limits=True, objectives=[]),
    "enforce_limits as written": Scheme("inverse", K=100.0, inverse="pinv",
                                        enforce_limits=True),
    "enforce_limits + CustomGradient": Scheme(
        "inverse", K=100.0, inverse="pinv", enforce_limits=True,
        objectives=[CustomGradient(elbow_away_from_its_fold, 20.0)]),
}
for label, scheme in settings.items():
    for integrator in ("euler", "rk4"):
        traj = track(arm, reference, scheme, q0=q0, dt=0.002, task=Task.position_only(),
                     integrator=integrator)
        added = "; ".join(traj.info["scheme"]["added_objectives"]) or "nothing added"
        print(f"{label}, {integrator}: max ||e|| {traj.error_norm.max():.2e} m, smallest task "
              f"scale {traj.task_scale.min():.2f}, min slack {traj.limit_slack.min():.2e} rad "
              f"({added})")

out = Path("panda_limits.png")
plot_limits(traj, lower, upper, out, overwrite=True)
print(f"wrote {out}")
