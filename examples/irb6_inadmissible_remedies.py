"""The IRb-6 ellipse shifted by 1 cm (inadmissible): damped least squares vs the reduced task."""

import sys

import numpy as np

from trajik import PassageSettings, Scheme, presets, solve_ik, track
from trajik.demos.irb6 import Example27
from trajik.singular import irb6


def solve(remedy: str, shift: float = 0.01, dt: float = 1e-3):
    ref = Example27(shift_y1=shift)
    chain, chart = presets.irb6_on_track(), presets.irb6_chart()
    t = np.array([0.0])
    q_nf = irb6.solve_normal_form(t, *irb6.example27_reference(t)).q[0]
    q0 = solve_ik(chain, chart, ref.sample(t).x[0], q_nf).q
    return track(chain, ref, Scheme("inverse", K=50.0), q0=q0, dt=dt, task=chart,
                 integrator="rk4", passage=PassageSettings(remedy=remedy))


def summary(remedy: str, shift: float = 0.01) -> dict[str, float]:
    traj = solve(remedy, shift)
    err = traj.error_norm
    k = int(np.argmax(err))
    u = np.asarray(traj.info["singularities"]["crossings"][0]["u"])
    late = np.flatnonzero(err > 1e-6)
    return {"max ||e||": float(err.max()), "at t (s)": float(traj.t[k]),
            "max |u.e|": float(np.abs(traj.e @ u).max()),
            "max |qd| (rad/s)": float(np.abs(traj.qd).max()),
            "||e|| > 1e-6 from (s)": float(traj.t[late[0]]) if late.size else float("nan"),
            "||e|| > 1e-6 until (s)": float(traj.t[late[-1]]) if late.size else float("nan"),
            "||e|| at 6 s": float(err[-1])}


if __name__ == "__main__":
    shift = float(sys.argv[1]) if len(sys.argv) > 1 else 0.01
    rows = {remedy: summary(remedy, shift) for remedy in ("damp", "reduce")}
    keys = list(rows["damp"])
    print("| remedy | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for remedy, row in rows.items():
        print(f"| {remedy} | " + " | ".join(f"{row[k]:.3g}" for k in keys) + " |")
