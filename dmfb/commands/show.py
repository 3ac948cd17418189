"""``dmfb show PROBLEM [--subproblem K] [--solution S] -o FILE.png``: draw a subproblem.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
"""

from __future__ import annotations

import argparse
from pathlib import Path

IMAGE_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg")


def run(args: argparse.Namespace) -> int:
    """Draw the subproblem (and its routes) to ``args.output``."""
    from dmfb.errors import InputError
    from dmfb.io import load_problem, load_solution

    suffix = Path(args.output).suffix.lower()
    if suffix not in IMAGE_SUFFIXES:
        raise InputError(
            f"unknown image type {suffix or '(none)'!r}: use one of {', '.join(IMAGE_SUFFIXES)}",
            file=args.output,
        )
    problem = load_problem(args.problem)
    solution = load_solution(args.solution) if args.solution else None
    from dmfb import plots

    plots.save_show(problem, args.subproblem, args.output, solution, dpi=args.dpi)
    print(f"wrote {args.output}")
    return 0


def register(subparsers) -> None:
    """Add the ``show`` subcommand."""
    p = subparsers.add_parser(
        "show",
        help="draw a subproblem: array, blockages, sources, sinks, and routes",
        description="Draw one subproblem of a problem as an image: the electrode array, "
        "blockages, sources (circles) and sinks (squares); with --solution each droplet's "
        "route in its own colour with cycle numbers along it.",
    )
    p.add_argument("problem", metavar="PROBLEM", help="bundled benchmark name or file")
    p.add_argument(
        "--subproblem", "-k", type=int, default=1, metavar="K", help="1-based (default 1)"
    )
    p.add_argument("--solution", "-s", metavar="S", help="dmfb-solution/1 JSON file")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png", help="image to write")
    p.add_argument("--dpi", type=int, default=120, help="resolution (default 120)")
    p.set_defaults(func=run)
