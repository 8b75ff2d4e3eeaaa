"""Worst joint errors of the generic passage over the drawn known-answer crossings, per family.

PYTHONPATH=src python benchmarks/passage_cases.py [seeds]   (13 seeds: the slow tier's 208 cases)
"""

import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "singular"))
import _known_answers as ka

from trajik.schemes import Scheme
from trajik.singular.analysis import analyze
from trajik.tracking import track

seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 13
rows: dict[tuple[str, str], list[tuple[float, ...]]] = {}
for seed, fam, speed, grid in itertools.product(range(seeds), ka.FAMILIES, ka.SPEEDS, ka.GRIDS):
    c = ka.draw(seed, fam, speed, grid)
    q0 = c.ref.joints([0.0])[0][0]
    tic = time.perf_counter()
    rep = analyze(c.chain, c.ref, c.task, q0=q0, dt=0.005, t_start=0.0, t_end=c.t_end)
    t_an = time.perf_counter() - tic
    traj = track(c.chain, c.ref, Scheme("inverse", K=50.0), q0=q0, dt=ka.DT, task=c.task,
                 integrator="rk4", passage=True)
    qs, qds, _ = c.ref.joints(traj.t)
    if len(rep.crossings) != 1:
        print("NOT ONE CROSSING", c.name, [str(x) for x in rep.crossings], rep.sigma.min())
        continue
    bad = sum(not x.admissible for x in rep.crossings)
    dt0 = max(abs(x.t - c.t0) for x in rep.crossings)
    rows.setdefault((fam, speed), []).append(
        (np.abs(traj.q - qs).max(), np.abs(traj.qd - qds).max(), bad, dt0, t_an,
         max(x.margin for x in rep.crossings)))
print("| family | speed | cases | worst q err (rad) | worst qd err (rad/s) | median qd err | "
      "inadmissible | worst |t0 err| (s) | worst |rho_p|/resolution | analysis s (median) |")
print("|---|---|---|---|---|---|---|---|---|---|")
for (fam, speed), r in rows.items():
    a = np.array(r)
    print(f"| {fam} | {speed} | {len(a)} | {a[:, 0].max():.2g} | {a[:, 1].max():.2g} | "
          f"{np.median(a[:, 1]):.2g} | {int(a[:, 2].sum())} | {a[:, 3].max():.2g} | "
          f"{a[:, 5].max():.2g} | {np.median(a[:, 4]):.3f} |")
