"""The ``trajik`` command line.

Exit codes: 0 solved cleanly, 1 solved with events the user must see, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from trajik import __version__, presets
from trajik.exceptions import TrajikError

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
