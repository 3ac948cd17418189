"""``dmfb animate PROBLEM SOLUTION --subproblem K -o FILE.gif``: one frame per cycle.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
"""

from __future__ import annotations

import argparse
from pathlib import Path


def run(args: argparse.Namespace) -> int:
    """Write the GIF of one routed subproblem."""
    from dmfb.errors import InputError
    from dmfb.io import load_problem, load_solution

    if Path(args.output).suffix.lower() != ".gif":
        raise InputError("the animation is a GIF: name the output FILE.gif", file=args.output)
    if args.fps <= 0:
        raise InputError(f"--fps must be positive, not {args.fps}")
    problem = load_problem(args.problem)
    solution = load_solution(args.solution)
    k = args.subproblem
    if k is None:
        if len(problem.subproblems) != 1:
            raise InputError(
                f"{problem.name} has {len(problem.subproblems)} subproblems: "
                "name one with --subproblem K"
            )
        k = problem.subproblems[0].index
    from dmfb import plots

    frames = plots.save_animation(problem, solution, k, args.output, fps=args.fps, dpi=args.dpi)
    print(f"wrote {args.output} ({frames} frames)")
    return 0


def register(subparsers) -> None:
    """Add the ``animate`` subcommand."""
    p = subparsers.add_parser(
        "animate",
        help="GIF of a routed subproblem, one frame per cycle",
        description="Animate one routed subproblem: one frame per cycle, droplets as discs "
        "with their 3x3 fluidic exclusion zone shaded; droplets breaking a rule get a red "
        "rim.",
    )
    p.add_argument("problem", metavar="PROBLEM", help="bundled benchmark name or file")
    p.add_argument("solution", metavar="SOLUTION", help="dmfb-solution/1 JSON file")
    p.add_argument(
        "--subproblem",
        "-k",
        type=int,
        metavar="K",
        help="1-based; may be left out when the problem has one subproblem",
    )
    p.add_argument("-o", "--output", required=True, metavar="FILE.gif", help="GIF to write")
    p.add_argument("--fps", type=float, default=2.0, help="frames per second (default 2)")
    p.add_argument("--dpi", type=int, default=80, help="resolution (default 80)")
    p.set_defaults(func=run)
