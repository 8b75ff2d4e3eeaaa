"""The first run: cold and warm ``trajik demo`` against a hand-written Numba loop, same run.

Run from the repository root::

    PYTHONPATH=src python benchmarks/startup.py --markdown benchmarks/results/startup.md

Every measurement is a fresh process, timed from its start to its exit (imports included):

* ``hand-written loop, cold`` — ``benchmarks/_handwritten_clik.py``: the CLIK paper's example
  (scheme (11), Euler, 2 ms) as a competent user would write it with Numba in an afternoon,
  compiled with an empty cache (the yardstick of the issue on the first run);
* ``trajik demo puma, cold`` and ``trajik demo, cold`` — with an empty ``NUMBA_CACHE_DIR`` each;
* ``trajik demo, warm`` — the whole demo again on the cache the cold run left, :data:`WARM_RUNS`
  times (the first run after a cold one reads high on this machine: a median of several).

The cold runs are interleaved with the hand-written loop (hand, puma, hand, all, ...) so that
each ratio compares neighbours in time: this machine's speed drifts. The table gives both each
cold demo's median over the round's median loop and the ratios pair by pair (each demo over the
loop run just before it), the fairer reading when the machine drifts. ``--compare TREE`` measures
another checkout's ``src`` the same way (e.g. the commit before a change), and ``--kernels``
adds the compile time of each kernel for the first ``track`` of the PUMA demo (exclusive of the
kernels it calls, from Numba's compile events).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Warm demos per round, after each cold one.
WARM_RUNS = 3
HAND = ROOT / "benchmarks" / "_handwritten_clik.py"

_KERNELS = r'''
import collections, json, time
from numba.core import event as ev
rec = ev.RecordingListener()
with ev.install_listener("numba:compile", rec):
    from trajik.demos.puma import puma_line, solve
    solve(puma_line())
stack, excl, count = [], collections.defaultdict(float), collections.Counter()
for ts, e in rec.buffer:
    f = e.data["dispatcher"].py_func
    name = f"{f.__module__.replace('trajik._kernels.', '')}.{f.__name__}"
    if e.is_start:
        stack.append([name, ts, 0.0])
    else:
        n, s, child = stack.pop()
        excl[n] += ts - s - child
        count[n] += 1
        if stack:
            stack[-1][2] += ts - s
print(json.dumps({n: [excl[n], count[n]] for n in excl}))
'''


def _timed(cmd: list[str], src: Path, cache: Path, cwd: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache))
    tic = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - tic
    if proc.returncode not in (0, 1):  # 1: the demo's runs with events (expected)
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
    return seconds


def measure(trees: dict[str, Path], repeats: int
            ) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Seconds per measurement name, ``repeats`` each, interleaved with the hand-written loop.

    And, per cold demo, its ratios to the hand-written loop run just before it (the pairs).
    """
    out: dict[str, list[float]] = {}
    pairs: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        k = 0

        def fresh() -> Path:
            nonlocal k
            k += 1
            return work / f"cache{k}"

        def add(name: str, value: float) -> None:
            out.setdefault(name, []).append(value)
            note = ""
            if name.endswith(", cold") and not name.startswith("hand"):
                pairs.setdefault(name, []).append(value / out["hand-written loop, cold"][-1])
                note = f" ({pairs[name][-1]:.2f}x the loop just before)"
            print(f"{name}: {value:.1f} s{note}", file=sys.stderr, flush=True)

        for _ in range(repeats):
            for label, tree in trees.items():
                src = tree / "src"
                demo = [sys.executable, "-m", "trajik.cli", "demo"]
                if "--quiet" in (src / "trajik" / "cli.py").read_text():  # (older trees lack it)
                    demo.append("--quiet")
                add("hand-written loop, cold", _timed([sys.executable, str(HAND)], src,
                                                     fresh(), work))
                add(f"{label}: trajik demo puma, cold",
                    _timed([*demo, "puma", "--out", str(fresh())], src, fresh(), work))
                add("hand-written loop, cold", _timed([sys.executable, str(HAND)], src,
                                                     fresh(), work))
                cache = fresh()
                add(f"{label}: trajik demo, cold", _timed([*demo, "--out", str(fresh())], src,
                                                          cache, work))
                for _ in range(WARM_RUNS):
                    add(f"{label}: trajik demo, warm", _timed([*demo, "--out", str(fresh())],
                                                              src, cache, work))
    return out, pairs


def kernels(tree: Path) -> dict[str, tuple[float, int]]:
    """Exclusive compile seconds and compile count per kernel, first PUMA ``track``, cold."""
    import json

    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, PYTHONPATH=str(tree / "src"), NUMBA_CACHE_DIR=tmp)
        proc = subprocess.run([sys.executable, "-c", _KERNELS], env=env, capture_output=True,
                              text=True, check=True)
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    return {n: (float(v[0]), int(v[1])) for n, v in data.items()}


def markdown(results: dict[str, list[float]], pairs: dict[str, list[float]],
             per_kernel: dict[str, dict[str, tuple[float, int]]]) -> str:
    # the pairs' column is the fairer reading: this machine's speed drifts within a round
    hand = statistics.median(results["hand-written loop, cold"])
    lines = ["| measurement | seconds (median) | ÷ hand-written loop, cold (round's median) "
             "| ÷ the loop just before (median; each pair) |", "|---|---|---|---|"]
    for name, values in results.items():
        med = statistics.median(values)
        ratios = pairs.get(name)
        each = (f"{statistics.median(ratios):.2f}; " + ", ".join(f"{r:.2f}" for r in ratios)
                if ratios else "")
        lines.append(f"| {name} | {med:.1f} | {med / hand:.2f} | {each} |")
    for label, table in per_kernel.items():
        total = sum(v[0] for v in table.values())
        lines += ["", f"Compile time per kernel, first `track` of the PUMA demo ({label}; "
                  f"{total:.1f} s in all; exclusive of the kernels each calls):", "",
                  "| kernel | seconds | compiles |", "|---|---|---|"]
        for name, (sec, n) in sorted(table.items(), key=lambda kv: -kv[1][0])[:15]:
            lines.append(f"| `{name}` | {sec:.1f} | {n} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="write the table here")
    parser.add_argument("--repeats", type=int, default=1, help="rounds (each takes minutes)")
    parser.add_argument("--compare", type=Path, metavar="TREE",
                        help="also measure this checkout (its src/) the same way")
    parser.add_argument("--kernels", action="store_true",
                        help="also the compile time per kernel of the PUMA track")
    args = parser.parse_args(argv)
    trees = {"this tree": ROOT}
    if args.compare is not None:
        trees[f"{args.compare.name}"] = args.compare.resolve()
    results, pairs = measure(trees, args.repeats)
    per_kernel = {label: kernels(tree) for label, tree in trees.items()} if args.kernels else {}
    text = markdown(results, pairs, per_kernel)
    if args.markdown:
        args.markdown.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
