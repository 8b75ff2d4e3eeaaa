"""The ``trajik`` command line.

Exit codes: 0 solved cleanly, 1 solved with events the user must see, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from trajik import __version__, presets
from trajik.exceptions import InvalidInput, TrajikError

EXIT_OK, EXIT_EVENTS, EXIT_BAD_INPUT = 0, 1, 2


def _cmd_robots(args: argparse.Namespace) -> int:
    for name, text in presets.describe().items():
        chain = presets.get(name)
        assert chain.limits is not None
        print(f"{name}: {text}")
        print(f"  dof {chain.dof}")
        for i, coord in enumerate(chain.coordinates or ()):
            lo, hi = chain.limits.lower[i], chain.limits.upper[i]
            if chain.is_prismatic[i]:
                rng = f"[{lo:g}, {hi:g}] m"
            else:
                rng = f"[{np.rad2deg(lo):g}, {np.rad2deg(hi):g}] deg"
            kind = "prismatic" if chain.is_prismatic[i] else "revolute"
            print(f"  {coord:<6} {kind:<9} {rng}")
        for lim in chain.limits.linear:
            print(f"  {lim.name:<6} linear    [{np.rad2deg(lim.lower):g}, "
                  f"{np.rad2deg(lim.upper):g}] deg")
    return EXIT_OK


def _fresh_dir(base: Path) -> Path:
    """``base`` if it does not exist yet, else the first free ``base-2``, ``base-3``, ..."""
    if not base.exists():
        return base
    k = 2
    while Path(f"{base}-{k}").exists():
        k += 1
    return Path(f"{base}-{k}")


def _out_dir(args: argparse.Namespace, default: str) -> Path:
    if args.out is None:
        return _fresh_dir(Path(default))
    out = Path(args.out)
    if out.exists() and any(out.iterdir()) and not args.force:
        raise InvalidInput("--out", "exists and is not empty; nothing was overwritten",
                           got=str(out), expected="a new directory, or --force to replace its "
                           "files")
    return out


def _print_table(rows: list[dict[str, object]]) -> None:
    keys = list(rows[0])
    widths = [max(len(k), *(len(_fmt(r[k])) for r in rows)) for k in keys]
    print("  ".join(k.ljust(w) for k, w in zip(keys, widths, strict=True)))
    for r in rows:
        print("  ".join(_fmt(r[k]).ljust(w) for k, w in zip(keys, widths, strict=True)))


def _fmt(v: object) -> str:
    return f"{v:.3e}" if isinstance(v, float) else str(v)


def _cmd_demo(args: argparse.Namespace) -> int:
    from trajik import demos

    names = ["puma"] if args.name in ("puma", "all") else []
    code = EXIT_OK
    root = _out_dir(args, "trajik-demo")
    for name in names:
        out = root / name if args.name == "all" else root
        print(f"trajik demo {name} -> {out}/ (the first run compiles the kernels: a few "
              "seconds; later runs load them from the cache)")
        traj, rows = demos.run_puma(out, overwrite=args.force)
        _print_table(rows)
        print(f"wrote {', '.join(sorted(p.name for p in out.iterdir()))}")
        if traj.status != "ok":
            code = EXIT_EVENTS
            for ev in traj.events:
                print(f"  event: {ev}")
    return code


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = argparse.ArgumentParser(
        prog="trajik",
        description="Turn end-effector trajectories into joint trajectories (CLIK, singular "
        "passage).",
        epilog="example: trajik robots",
    )
    parser.add_argument("--version", action="version", version=f"trajik {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("robots", help="list the built-in robots",
                       description="List the built-in robots with their coordinates and limits.",
                       epilog="example: trajik robots")
    p.set_defaults(func=_cmd_robots)
    p = sub.add_parser(
        "demo", help="run the papers' worked examples",
        description="Run the built-in worked examples: 'puma' (seed 001: PUMA 560 arm, line, "
        "scheme (11)), 'irb6' (seed 000: IRb-6 ellipse through q2 = 90 deg), 'all'.",
        epilog="example: trajik demo puma --out runs/puma")
    p.add_argument("name", nargs="?", default="all", choices=["puma", "irb6", "all"])
    p.add_argument("--out", help="output directory (default: a new ./trajik-demo[-N])")
    p.add_argument("--force", action="store_true", help="replace files in an existing --out")
    p.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``trajik`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return int(args.func(args))
    except TrajikError as exc:
        if args.debug:
            raise
        print(f"trajik: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
