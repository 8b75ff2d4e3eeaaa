"""IRb-6 through q2 = 90° on the ellipse (27): normal form, generic passage, DLS, resolved rate."""

from __future__ import annotations

import argparse
from pathlib import Path

from trajik.demos.irb6 import IRB6_METHODS, run_irb6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out", type=Path, help="output directory")
    parser.add_argument("--method", default="normal-form", choices=list(IRB6_METHODS))
    parser.add_argument("--force", action="store_true", help="overwrite existing files")
    args = parser.parse_args()
    traj, rows = run_irb6(args.out, method=args.method, overwrite=args.force)
    print(f"{args.method}: {traj.status}, {len(traj.t)} samples -> {args.out}")
    print(f"{'method':<14} {'status':<9} {'max |e|':>10} {'max |qd|':>9} {'max |dq|/dt':>12} "
          f"{'dev. from NF':>13}")
    for r in rows:
        print(f"{r['method']:<14} {r['status']:<9} {r['max_task_error']:>10.3g} "
              f"{r['max_joint_speed']:>9.3g} {r['max_step_speed']:>12.3g} "
              f"{r['max_deviation_from_normal_form']:>13.3g}")


if __name__ == "__main__":
    main()
