"""Wall time of a batch: 1 and 2 worker processes and a Dask LocalCluster, scenarios and CSVs.

Run from the repository root (see benchmarks/README.md)::

    PYTHONPATH=src python benchmarks/batch.py --markdown benchmarks/results/batch.md

Two batches, each solved end to end by ``trajik run`` in a fresh process (what a user waits
for: start-up, the pool or cluster, every run's files, the batch summary):

* ``scenarios`` — ``--variants`` (24) variants of the CLIK paper's PUMA line (examples/scenarios/
  puma_line.toml: 0.5 s line held until 1 s, 2 ms, 501 samples), each with its own length,
  direction and gains, as 24 scenario files;
* ``recordings`` — as many recorded CSV files (a rest-to-rest move of the wrist centre, each
  its own length, sampled at 10 ms) solved through one scenario with ``--inputs``.

Each batch runs with the figures the scenario asks for (3 figures + report.html) and with
``--figures none`` (report.html without figures), under ``--jobs 1``, ``--jobs 2`` and
``--dask local --jobs 2``. Reported: the wall time, the speed-up of 2 workers over 1, the steps
per second over the batch (samples of all runs / wall time) beside the compiled loop's own
per-step time in one warm run, the time each run spends in its worker (mean of batch.csv's
``seconds``, and the solve / outputs split from summary.json), the per-run overhead (wall time
with one worker / runs - mean worker time: dispatch, start-up and the summary spread over the
runs), and the peak resident memory of the largest process (psutil, polled every 0.1 s): the
`trajik run` process itself with one worker, else the largest worker.
The machine is shared: the load average at the start and end of each configuration is shown.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
sys.path.insert(0, str(SRC))

PUMA_LINE = (ROOT / "examples" / "scenarios" / "puma_line.toml").read_text()
RECORDING_SCENARIO = """
[robot]
preset = "puma560_arm"
[reference]
type = "csv"
path = "unused.csv"
hold_until = 1.0
[scheme]
law = "resolved-acceleration"
Kp = 100
Kd = 20
[run]
dt = 0.002
q0 = [0, 0, 0]
[output]
figures = ["errors", "joints", "sigma"]
"""


@dataclass
class Measured:
    batch: str
    figures: str
    executor: str
    workers: int
    runs: int
    wall_s: float
    samples: int
    worker_s: float
    solve_s: float
    outputs_s: float
    peak_worker_mb: float
    load: str


def make_scenarios(directory: Path, n: int) -> list[Path]:
    rng = np.random.default_rng(15)
    paths = []
    for k in range(n):
        text = PUMA_LINE.replace("length = 0.5 ", f"length = {rng.uniform(0.2, 0.5):.3f} ")
        text = text.replace("direction = [0, 1, -1]",
                            f"direction = [0, 1, {-rng.uniform(0.5, 1.5):.3f}]")
        text = text.replace("Kp = 100", f"Kp = {rng.uniform(60, 140):.0f}")
        path = directory / f"puma_{k:02d}.toml"
        path.write_text(text)
        paths.append(path)
    return paths


def make_recordings(directory: Path, n: int) -> Path:
    from trajik import presets

    p0 = presets.puma560_arm().fk(np.zeros(3))[:3, 3]
    rng = np.random.default_rng(16)
    directory.mkdir()
    for k in range(n):
        t = np.round(np.arange(0.0, 0.5 + 1e-9, 0.01), 6)
        s = (t / 0.5) ** 3 * (10 - 15 * t / 0.5 + 6 * (t / 0.5) ** 2)
        step = rng.uniform(0.1, 0.3) * np.array([0.0, 1.0, -rng.uniform(0.5, 1.5)])
        rows = [",".join(f"{v:.17g}" for v in (ti, *(p0 + si * step)))
                for ti, si in zip(t, s, strict=True)]
        (directory / f"demo_{k:02d}.csv").write_text("t,x,y,z\n" + "\n".join(rows) + "\n")
    return directory


def load_average() -> str:
    return f"{os.getloadavg()[0]:.1f}"


def run_batch(command: list[str], out: Path) -> tuple[float, float]:
    """Wall time (s) of ``trajik run ...`` and the peak RSS (MB) of its largest process.

    With one worker that is the ``trajik run`` process itself (the runs go there), else the
    largest worker (the pool's workers, or the Dask workers; their parents are smaller).
    """
    import psutil

    env = {**os.environ, "PYTHONPATH": str(SRC)}
    tic = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "trajik.cli", "run", *command, "--out",
                             str(out)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    parent = psutil.Process(proc.pid)
    peak: dict[int, int] = {}
    while proc.poll() is None:
        try:
            for child in [parent, *parent.children(recursive=True)]:
                rss = child.memory_info().rss
                peak[child.pid] = max(peak.get(child.pid, 0), rss)
        except psutil.Error:
            pass
        time.sleep(0.1)
    wall = time.perf_counter() - tic
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"trajik run failed ({proc.returncode}): {proc.stderr.read()}")
    return wall, max(peak.values(), default=0) / 1e6


def summarise(out: Path) -> tuple[int, float, float, float]:
    rows = list(csv.DictReader((out / "batch.csv").open()))
    samples = sum(int(r["samples"]) for r in rows)
    worker = statistics.fmean(float(r["seconds"]) for r in rows)
    timings = [json.loads((out / r["name"] / "summary.json").read_text())["timings"]
               for r in rows]
    return (samples, worker, statistics.fmean(t["solve_s"] for t in timings),
            statistics.fmean(t["outputs_s"] for t in timings))


def loop_us_per_step() -> float:
    """The compiled loop's own per-step time in one warm in-process run of the CLIK paper's line."""
    from trajik.scenarios import parse_scenario, parse_toml, solve

    scenario = parse_scenario(parse_toml(PUMA_LINE))
    solve(scenario)
    return min(solve(scenario).info["timings"]["us_per_step"] for _ in range(5))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=int, default=24)
    parser.add_argument("--markdown", type=Path)
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument("--batches", default="scenarios,recordings",
                        help="comma-separated: scenarios, recordings")
    parser.add_argument("--figure-modes", default="3 + report,none",
                        help="comma-separated: '3 + report' (as the scenarios ask), 'none'")
    args = parser.parse_args()

    work = Path(tempfile.mkdtemp(prefix="trajik-batch-"))
    scenarios = make_scenarios(work, args.variants)
    recordings = make_recordings(work / "demos", args.variants)
    (work / "recording.toml").write_text(RECORDING_SCENARIO)
    batches = {"scenarios": [str(p) for p in scenarios],
               "recordings": [str(work / "recording.toml"), "--inputs", str(recordings)]}
    executors = {"1 worker": ["--jobs", "1"], "2 workers": ["--jobs", "2"]}
    if not args.no_dask:
        executors["dask local, 2 workers"] = ["--dask", "local", "--jobs", "2"]
    # warm Numba's cache for this checkout, so that no configuration pays the compile
    us_step = loop_us_per_step()
    results: list[Measured] = []
    modes = {"3 + report": [], "none": ["--figures", "none"]}
    for batch, command in batches.items():
        if batch not in args.batches.split(","):
            continue
        for figures, extra in modes.items():
            if figures not in args.figure_modes.split(","):
                continue
            for name, flags in executors.items():
                out = work / "out"
                shutil.rmtree(out, ignore_errors=True)
                before = load_average()
                wall, peak = run_batch([*command, *flags, *extra], out)
                samples, worker, solve_s, outputs_s = summarise(out)
                m = Measured(batch, figures, name, int(flags[-1]), args.variants, wall, samples,
                             worker, solve_s, outputs_s, peak, f"{before} → {load_average()}")
                results.append(m)
                print(f"{batch:<10} figures {figures:<10} {name:<22} {wall:6.1f} s "
                      f"{samples / wall:8.0f} steps/s  worker {worker:.2f} s/run "
                      f"(solve {solve_s:.3f}, outputs {outputs_s:.2f})  peak {peak:.0f} MB "
                      f"load {m.load}", flush=True)
    text = markdown(results, us_step)
    if args.markdown:
        args.markdown.write_text(text)
    print(text)
    shutil.rmtree(work, ignore_errors=True)


def markdown(results: list[Measured], us_step: float) -> str:
    lines = [
        "# Batch wall time (benchmarks/batch.py)",
        "",
        f"Machine: {os.cpu_count()} CPUs (shared with other jobs: see the load average), "
        f"Python {sys.version.split()[0]}. One warm run's compiled loop: {us_step:.1f} µs/step "
        f"({1e6 / us_step:,.0f} steps/s).",
        "",
        "| batch | figures | executor | wall (s) | speed-up vs 1 worker | steps/s over the batch "
        "| worker time per run (s): all / solve / outputs | overhead per run (s) "
        "| peak RSS, largest process (MB) | load average |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m in results:
        one = next(r for r in results if (r.batch, r.figures, r.executor) ==
                   (m.batch, m.figures, "1 worker"))
        overhead = m.wall_s * m.workers / m.runs - m.worker_s
        lines.append(
            f"| {m.batch} ({m.runs}) | {m.figures} | {m.executor} | {m.wall_s:.1f} "
            f"| {one.wall_s / m.wall_s:.2f}x | {m.samples / m.wall_s:,.0f} "
            f"| {m.worker_s:.2f} / {m.solve_s:.3f} / {m.outputs_s:.2f} "
            f"| {overhead:.2f} | {m.peak_worker_mb:.0f} | {m.load} |")
    lines += ["", "Overhead per run: wall time × workers / runs − mean worker time (start-up, "
              "pool or cluster, dispatch and the batch summary, spread over the runs). With "
              "one worker the runs go one after the other in the `trajik run` process itself.",
              ""]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
