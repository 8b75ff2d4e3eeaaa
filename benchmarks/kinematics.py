"""Per-call cost of FK, the Jacobian and the drift: trajik vs Pinocchio vs roboticstoolbox.

Run from the repository root (see benchmarks/README.md)::

    PYTHONPATH=src python benchmarks/kinematics.py --markdown benchmarks/results/kinematics.md

Every implementation is first checked to give trajik's answer (to 1e-9), then timed: per-call time
is the median over ``--repeats`` blocks of back-to-back calls (each block >= 1 ms, after a
warm-up), measured with ``time.perf_counter_ns``; the blocks of all implementations are
interleaved, round by round, so that load from other processes affects them alike. The Numba
start-up (cold compile, cached load) is measured in fresh subprocesses with their own
``NUMBA_CACHE_DIR``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import trajik
from trajik import presets
from trajik._kernels import chain as _k
from trajik.validation import array

try:
    import pinocchio as pin
except ImportError:  # the peers extra is optional for a benchmark run
    pin = None
try:
    import roboticstoolbox as rtb
    from spatialmath import SE3
except ImportError:
    rtb = None

ROBOTS = {"puma560_arm": "PUMA arm (3 joints)", "puma560": "PUMA 560 (6 joints)"}
OPS = ("fk", "jacobian", "jdot_qdot")
IMPLS = ("trajik", "trajik kernel", "trajik batch/sample", "pinocchio", "rtb", "rtb ETS")
BATCH = 1000
# docs/theory.md §2, standard DH.
PUMA_A = (0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0)
PUMA_D = (0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0)
PUMA_ALPHA = tuple(np.deg2rad((90.0, 0.0, -90.0, 90.0, -90.0, 0.0)))

Fn = Callable[[], Any]


# -- timing --------------------------------------------------------------------------------------
class Timer:
    """Per-call medians of many callables, measured in interleaved rounds.

    Each callable is warmed up and given a block length (calls per timed block, doubled until a
    block takes ``min_block_ns``). :meth:`run` then times one block of every callable per round,
    so that a burst of load from another process hits all of them alike instead of one.
    """

    def __init__(self, warmup: int = 200, min_block_ns: int = 1_000_000) -> None:
        self.warmup, self.min_block_ns = warmup, min_block_ns
        self._items: list[tuple[str, str, Fn, int, int]] = []

    def add(self, case: str, impl: str, fn: Fn, per: int = 1) -> None:
        """Register ``fn`` (which performs ``per`` calls) under ``results[case][impl]``."""
        for _ in range(self.warmup):
            fn()
        block = 1
        while True:
            t0 = time.perf_counter_ns()
            for _ in range(block):
                fn()
            if time.perf_counter_ns() - t0 >= self.min_block_ns:
                break
            block *= 2
        self._items.append((case, impl, fn, block, per))

    def run(self, rounds: int) -> dict[str, dict[str, float]]:
        """``{case: {impl: median us per call}}`` over ``rounds`` blocks each."""
        samples: list[list[float]] = [[] for _ in self._items]
        for _ in range(rounds):
            for k, (_, _, fn, block, per) in enumerate(self._items):
                t0 = time.perf_counter_ns()
                for _ in range(block):
                    fn()
                samples[k].append((time.perf_counter_ns() - t0) / (block * per))
        out: dict[str, dict[str, float]] = {}
        for (case, impl, *_), times in zip(self._items, samples, strict=True):
            out.setdefault(case, {})[impl] = statistics.median(times) / 1000.0
        return out


# -- the implementations -------------------------------------------------------------------------
def _trajik(chain: trajik.Chain, q: np.ndarray, qd: np.ndarray) -> dict[str, dict[str, Fn]]:
    P = chain.packed
    rng = np.random.default_rng(0)
    QB, QDB = rng.uniform(-3, 3, (BATCH, chain.dof)), rng.uniform(-2, 2, (BATCH, chain.dof))
    args = (P.fixed, P.axis, P.kind, P.coupling, P.offset)
    flat, kind = _k.pack_flat(P.fixed, P.axis, P.coupling, P.offset), P.kind
    dof = chain.dof
    return {
        "fk": {
            "trajik": lambda: chain.fk(q),
            "trajik kernel": lambda: _k.fk_one(flat, kind, q, np.empty((4, 4))),
            "trajik batch/sample": lambda: _k.fk_batch(*args, QB),
        },
        "jacobian": {
            "trajik": lambda: chain.jacobian(q),
            "trajik kernel": lambda: _k.jacobian_one(flat, kind, q, np.empty((6, dof))),
            "trajik batch/sample": lambda: _k.jacobian_batch(*args, QB),
        },
        "jdot_qdot": {
            "trajik": lambda: chain.jdot_qdot(q, qd),
            "trajik kernel": lambda: _k.drift_one(flat, kind, q, qd, np.empty(6)),
            "trajik batch/sample": lambda: _k.drift_batch(*args, QB, QDB),
        },
    }


def _pinocchio(chain: trajik.Chain, q: np.ndarray, qd: np.ndarray) -> dict[str, dict[str, Fn]]:
    # Built from the chain's joint placements (the oracle tests build it independently); the PUMA's
    # axes are all z, so every joint is Pinocchio's fastest revolute, RZ.
    model = pin.Model()
    parent = 0
    for i, joint in enumerate(chain.joints):
        origin = chain.base @ joint.origin if i == 0 else joint.origin
        assert np.allclose(joint.axis, [0, 0, 1]) and joint.kind == "revolute"
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(origin), joint.name)
    model.addFrame(pin.Frame("tool", parent, pin.SE3(chain.tool), pin.FrameType.OP_FRAME))
    fid = model.getFrameId("tool")
    data = model.createData()
    zero = np.zeros(model.nv)
    lwa = pin.LOCAL_WORLD_ALIGNED

    def fk() -> np.ndarray:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        return data.oMf[fid].homogeneous

    def drift() -> np.ndarray:
        pin.forwardKinematics(model, data, q, qd, zero)
        return pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector

    return {"fk": {"pinocchio": fk},
            "jacobian": {"pinocchio": lambda: pin.computeFrameJacobian(model, data, q, fid, lwa)},
            "jdot_qdot": {"pinocchio": drift}}


def _rtb(name: str, q: np.ndarray, qd: np.ndarray) -> dict[str, dict[str, Fn]]:
    n = 3 if name == "puma560_arm" else 6
    links = [rtb.RevoluteDH(d=PUMA_D[i], a=PUMA_A[i], alpha=PUMA_ALPHA[i]) for i in range(n)]
    robot = rtb.DHRobot(links, tool=SE3.Tz(PUMA_D[3]) if n == 3 else None)
    ets = robot.ets()  # the C-accelerated elementary transform sequence
    return {
        "fk": {"rtb": lambda: robot.fkine(q).A, "rtb ETS": lambda: ets.fkine(q).A},
        "jacobian": {"rtb": lambda: robot.jacob0(q), "rtb ETS": lambda: ets.jacob0(q)},
        "jdot_qdot": {"rtb": lambda: robot.jacob0_dot(q, qd) @ qd,
                      "rtb ETS": lambda: np.tensordot(ets.hessian0(q), qd, (0, 0)) @ qd},
    }


def _check(name: str, op: str, impl: str, got: Any, want: np.ndarray) -> None:
    if impl in ("trajik batch/sample", "trajik kernel"):  # the kernel returns a bool
        return
    err = float(np.max(np.abs(np.asarray(got) - want)))
    if err > 1e-9:
        raise AssertionError(f"{name} {op} {impl}: differs from trajik by {err:.3g}")


def add_kinematics(timer: Timer) -> None:
    """Register every robot x operation x implementation, case ``"<op> <robot>"``."""
    rng = np.random.default_rng(20261212)
    for name in ROBOTS:
        chain = presets.get(name)
        q, qd = rng.uniform(-2, 2, chain.dof), rng.uniform(-2, 2, chain.dof)
        fns = _trajik(chain, q, qd)
        for extra in ([_pinocchio(chain, q, qd)] if pin else []) + (
                [_rtb(name, q, qd)] if rtb else []):
            for op in OPS:
                fns[op].update(extra[op])
        truth = {"fk": chain.fk(q), "jacobian": chain.jacobian(q),
                 "jdot_qdot": chain.jdot_qdot(q, qd)}
        for op in OPS:
            for impl, fn in fns[op].items():
                _check(name, op, impl, fn(), truth[op])
                timer.add(f"{op} {name}", impl, fn, BATCH if impl == "trajik batch/sample" else 1)


def add_wrapper(timer: Timer) -> None:
    """Where ``chain.fk(q)`` spends its time beyond the kernel (6-joint PUMA), case ``wrapper``."""
    chain = presets.puma560()
    q = np.linspace(-1, 1, 6)
    P = chain.packed
    Q = np.ascontiguousarray(q[None, :])
    arr = np.asarray(q, dtype=np.float64)
    flat, kind = _k.pack_flat(P.fixed, P.axis, P.coupling, P.offset), P.kind
    f64, shape = np.dtype(np.float64), (chain.dof,)
    T = np.empty((4, 4))
    steps: dict[str, Fn] = {
        "harness (empty call)": lambda: None,
        "np.ndim(q)": lambda: np.ndim(q),
        "np.asarray(q, float64)": lambda: np.asarray(q, dtype=np.float64),
        "np.all(np.isfinite(q))": lambda: np.all(np.isfinite(arr)),
        "validation.array(q, 'q', shape=(6,))": lambda: array(q, "q", shape=(6,)),
        "np.ascontiguousarray(q)[None, :]": lambda: np.ascontiguousarray(arr)[None, :],
        "Chain._q(q)": lambda: chain._q(q),
        "chain.packed (cached)": lambda: chain.packed,
        "kernel fk_batch (N=1)": lambda: _k.fk_batch(P.fixed, P.axis, P.kind, P.coupling,
                                                     P.offset, Q),
        "fast-path test (type, dtype, shape, contiguity)": lambda: (
            type(q) is np.ndarray and q.dtype is f64 and q.shape == shape
            and q.flags.c_contiguous),
        "np.empty((4, 4))": lambda: np.empty((4, 4)),
        "kernel fk_one (output given)": lambda: _k.fk_one(flat, kind, q, T),
        "chain.fk(q)": lambda: chain.fk(q),
    }
    for label, fn in steps.items():
        timer.add("wrapper puma560", label, fn)


_STARTUP = r"""
import time
t0 = time.perf_counter()
import numpy as np
import trajik
t1 = time.perf_counter()
chain = trajik.presets.puma560()
q = np.linspace(-1.0, 1.0, 6)
chain.fk(q)
t2 = time.perf_counter()
chain.jacobian(q)
chain.jdot_qdot(q, q)
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def time_startup() -> dict[str, float]:
    """Import and first calls in fresh processes: cold (empty Numba cache), then cached (us)."""
    env = dict(os.environ)
    src = str(Path(trajik.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
    out = {}
    with tempfile.TemporaryDirectory(prefix="trajik-numba-") as cache:
        env["NUMBA_CACHE_DIR"] = cache
        for label in ("cold", "cached"):
            res = subprocess.run([sys.executable, "-c", _STARTUP], env=env, check=True,
                                 capture_output=True, text=True)
            t_import, t_fk, t_rest = (float(x) for x in res.stdout.split())
            out[f"import trajik ({label})"] = t_import * 1e6
            out[f"first fk ({label})"] = t_fk * 1e6
            out[f"first jacobian + jdot_qdot ({label})"] = t_rest * 1e6
            print(f"startup    {label:7s} import {t_import:.3f} s, first fk {t_fk:.3f} s, "
                  f"first J + drift {t_rest:.3f} s", flush=True)
    return out


# -- output --------------------------------------------------------------------------------------
def _versions() -> str:
    parts = [f"Python {platform.python_version()}", f"numpy {np.__version__}"]
    import numba

    parts.append(f"numba {numba.__version__}")
    if pin:
        parts.append(f"pinocchio {pin.__version__}")
    if rtb:
        parts.append(f"roboticstoolbox {rtb.__version__}")
    blas = {k: v for k, v in os.environ.items() if k.startswith(("OPENBLAS", "OMP", "MKL"))}
    cpu = f"{os.cpu_count()} CPUs, {platform.machine()}, {platform.system()}"
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return (", ".join(parts) + f"; {cpu}; load average at the end {load}"
            + (f"; env {blas}" if blas else ""))


def markdown(results: dict[str, dict[str, float]]) -> str:
    """The tables of ``results`` as GitHub markdown."""
    lines = ["# Kinematics benchmark", "",
             "Median per-call time in µs (lower is better); `trajik batch/sample` is one call over",
             f"{BATCH} configurations divided by {BATCH}. Produced by `benchmarks/kinematics.py`.",
             "The columns of one run are comparable (their timed blocks are interleaved); absolute",
             "times follow the machine's state, so compare separate runs with care.",
             "", "| case | " + " | ".join(IMPLS) + " |", "|---" * (len(IMPLS) + 1) + "|"]
    for op in OPS:
        for name, label in ROBOTS.items():
            row = results.get(f"{op} {name}", {})
            cells = [f"{row[i]:.3g}" if i in row else "n/a" for i in IMPLS]
            lines.append(f"| {op}, {label} | " + " | ".join(cells) + " |")
    if "wrapper puma560" in results:
        lines += ["", "## Where `chain.fk(q)` spends its time (PUMA 560, µs per call)", "",
                  "| step | µs |", "|---|---|"]
        lines += [f"| `{k}` | {v:.3g} |" for k, v in results["wrapper puma560"].items()]
    if "startup" in results:
        lines += ["", "## Numba start-up (fresh process, `NUMBA_CACHE_DIR` empty, then reused)",
                  "", "| step | s |", "|---|---|"]
        lines += [f"| {k} | {v / 1e6:.3g} |" for k, v in results["startup"].items()]
    lines += ["", f"Machine: {_versions()}.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run every measurement and write the requested files."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help='write {"<case>": {"<impl>": us}} here')
    parser.add_argument("--markdown", type=Path, help="write the tables here")
    parser.add_argument("--repeats", type=int, default=101,
                        help="interleaved rounds, i.e. timed blocks per measurement")
    parser.add_argument("--no-startup", action="store_true", help="skip the subprocess timings")
    args = parser.parse_args(argv)
    if not (pin and rtb):
        print("note: peers missing (pip install '.[peers]'); their columns are n/a",
              file=sys.stderr)
    timer = Timer()
    add_kinematics(timer)
    add_wrapper(timer)
    results = timer.run(args.repeats)
    for case, row in results.items():
        for impl, us in row.items():
            print(f"{case:22s} {impl:34s} {us:10.3f} us", flush=True)
    if not args.no_startup:
        results["startup"] = time_startup()
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(markdown(results))
    else:
        print(markdown(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
