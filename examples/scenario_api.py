"""Load a TOML scenario, check it, solve it and write its outputs from Python (as `trajik run`)."""

import sys
from pathlib import Path

from trajik.scenarios import check_scenario, load_scenario, run_scenario

here = Path(__file__).resolve().parent
path = Path(sys.argv[1]) if len(sys.argv) > 1 else here / "scenarios" / "puma_pose.toml"
scenario = load_scenario(path)        # raises ScenarioError naming the TOML key on bad input
for finding in check_scenario(scenario):
    print(finding)

out = Path("scenario-api-run") / path.stem
outcome = run_scenario(scenario, out, overwrite=True)
traj = outcome.trajectory
print(f"{scenario.name}: {traj.status}, max ||e|| {traj.error_norm.max():.3g}, "
      f"solved in {outcome.timings['solve_s']:.3f} s")
print("wrote", ", ".join(p.name for p in outcome.files), "in", out)
