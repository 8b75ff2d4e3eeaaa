"""Per-step loop time of two checkouts, in interleaved processes: a before/after comparison.

Run from the repository root::

    python benchmarks/step_ab.py BEFORE_TREE AFTER_TREE [--rounds 3]

Each round runs, in a fresh process per tree (its own ``NUMBA_CACHE_DIR``, kept between rounds
so that only the first round compiles), the cases of ``benchmarks/clik.py`` (the 3-joint PUMA
line and the 6-joint pose, scheme (11), Euler at 2 ms, 5001 steps) with the tree's ``src``, and
takes the median of 7 runs of ``info["timings"]["us_per_step"]`` (the compiled loop alone).
The trees alternate, so both see the machine in the same state; the medians over the rounds are
printed.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parent

CHILD = r'''
import json, statistics, sys
sys.path.insert(0, sys.argv[1])
from clik import make_cases, trajik_run
out = {}
for case in make_cases(10.0):
    run = trajik_run(case)
    run()
    out[case.name] = statistics.median(run().info["timings"]["us_per_step"] for _ in range(7))
print(json.dumps(out))
'''


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    trees = [args.before.resolve(), args.after.resolve()]
    results: dict[Path, list[dict[str, float]]] = {tree: [] for tree in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.rounds):
            for i, tree in enumerate(trees):
                env = dict(os.environ, PYTHONPATH=str(tree / "src"),
                           NUMBA_CACHE_DIR=os.path.join(tmp, str(i)))
                proc = subprocess.run([sys.executable, "-c", CHILD, str(BENCHMARKS)], cwd=tree,
                                      env=env, capture_output=True, text=True)
                if proc.returncode:
                    raise SystemExit(proc.stderr[-3000:])
                results[tree].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    for tree, rows in results.items():
        medians = {c: round(statistics.median(r[c] for r in rows), 3) for c in rows[0]}
        print(f"{tree}: loop us per step {medians}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
