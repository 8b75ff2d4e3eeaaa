"""The kernels' Python path (``NUMBA_DISABLE_JIT=1``) gives the compiled path's numbers.

The compiled loop borrows its arrays and inlines its kernels (``trajik._kernels.borrow``,
``forceinline``); without Numba all of that is plain Python. Run in a subprocess: the switch is
read when Numba is imported.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import source_env

SCRIPT = r"""
import json, sys
import numpy as np
from trajik import presets, track
from trajik.kinematics import Task
from trajik.references import Hold, Line, PathReference, Sinusoidal
from trajik.schemes import Scheme

out = {}
arm = presets.puma560_arm()
p0 = arm.fk(np.zeros(3))[:3, 3]
ref = Hold(PathReference(Line(p0, p0 + np.array([0.0, 0.08, -0.08])), Sinusoidal(), 0.06), 0.08)
for integrator in ("euler", "rk4"):
    for scheme in (Scheme("resolved-acceleration", Kp=100.0, Kd=20.0), Scheme("inverse", K=50.0)):
        traj = track(arm, ref, scheme, q0=np.zeros(3), dt=0.002, integrator=integrator)
        for name in ("q", "qdd", "sigma", "manipulability"):
            out[f"{integrator} {scheme.law} {name}"] = getattr(traj, name).tolist()
puma = presets.puma560()
q = np.linspace(-1.0, 1.0, 6)
qd = np.linspace(0.5, -0.4, 6)
out["fk"] = puma.fk(q).tolist()
out["jacobian"] = puma.jacobian(q).tolist()
out["jdot_qdot"] = puma.jdot_qdot(q, qd).tolist()
out["jdot"] = puma.jdot(q, qd).tolist()
out["batch"] = puma.jdot_qdot(np.vstack([q, qd]), np.vstack([qd, q])).tolist()
out["pose task"] = Task.pose().evaluate(puma, q, qd).drift.tolist()
out["euler task"] = Task.euler("ZYX").evaluate(puma, q, qd).J.tolist()
json.dump(out, sys.stdout)
"""


def _run(disable_jit: bool) -> dict:
    env = source_env(NUMBA_DISABLE_JIT="1" if disable_jit else "0")
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True,
                         timeout=600, check=True)
    return json.loads(res.stdout)


@pytest.mark.slow
def test_python_path_matches_compiled_path():
    compiled, python = _run(False), _run(True)
    assert compiled.keys() == python.keys()
    for key in compiled:
        np.testing.assert_allclose(np.asarray(python[key], dtype=float),
                                   np.asarray(compiled[key], dtype=float),
                                   rtol=1e-12, atol=1e-12, err_msg=key)
