"""The CLIK paper's PUMA 560 line with scheme (11), solved through the Python API and plotted."""

from pathlib import Path

import numpy as np

from trajik import Scheme, presets, track
from trajik.references import Hold, Line, PathReference, Sinusoidal
from trajik.results.plots import plot_errors

arm = presets.puma560_arm()                       # first three joints, tool point = wrist centre
q0 = np.zeros(3)
start = arm.fk(q0)[:3, 3]                         # (0.4521, -0.15005, 0.4318) m
direction = np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0)
line = Line(start, start + 0.5 * direction)       # 0.5 m
reference = Hold(PathReference(line, Sinusoidal(), duration=0.5), until=1.0)
scheme = Scheme("resolved-acceleration", Kp=100.0, Kd=20.0)   # (11)

traj = track(arm, reference, scheme, q0=q0, dt=0.002, integrator="euler")
moving = traj.t <= 0.5
print(f"status {traj.status}: max ||e|| {traj.error_norm[moving].max():.3e} m during the motion, "
      f"{traj.error_norm[-1]:.3e} m at t = {traj.t[-1]:g} s")

out = Path("puma_line_errors.png")
plot_errors(traj, out, overwrite=True, title="PUMA 560 arm, scheme (11), Euler 2 ms")
print(f"wrote {out}")
