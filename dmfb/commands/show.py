"""``dmfb show PROBLEM [--subproblem K] [--solution S] -o FILE.png``: draw a subproblem.

The output path and ``--dpi`` are checked before anything is loaded; a solution must belong
to the problem (name, chip size, nets) and illegal routes are drawn with a warning.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
>>> dpi_type("150"), DPI_RANGE
(150, (10, 600))
"""

from __future__ import annotations

import argparse

from dmfb.commands import number_in

IMAGE_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg")
DPI_RANGE = (10, 600)
"""Allowed ``--dpi``: below 10 nothing is legible, above 600 a picture takes minutes."""


dpi_type = number_in(int, *DPI_RANGE)
"""``--dpi``: an integer in :data:`DPI_RANGE` (argparse type)."""


def run(args: argparse.Namespace) -> int:
    """Draw the subproblem (and its routes) to ``args.output``."""
    from dmfb.io import check_output_path, load_problem, load_solution

    check_output_path(args.output, IMAGE_SUFFIXES)
    problem = load_problem(args.problem)
    solution = None
    if args.solution:
        from dmfb.validate import check_solution_for, warn_illegal

        solution = load_solution(args.solution)
        from dmfb.plots import subproblem

        subproblem(problem, args.subproblem)
        warn_illegal(check_solution_for(problem, solution, file=args.solution,
                                        subproblems=[args.subproblem]))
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
        "blockages, sources (circles) and sinks (squares) labelled with their net, cells "
        "numbered from (0,0) at the bottom left; with --solution each droplet's route in its "
        "own colour and line style with cycle numbers along it.",
    )
    p.add_argument("problem", metavar="PROBLEM", help="bundled benchmark name or file")
    p.add_argument(
        "--subproblem", "-k", type=int, default=1, metavar="K", help="1-based (default 1)"
    )
    p.add_argument("--solution", "-s", metavar="S", help="dmfb-solution/1 JSON file")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png",
                   help=f"image to write ({', '.join(IMAGE_SUFFIXES)})")
    p.add_argument("--dpi", type=dpi_type, default=120,
                   help=f"resolution, {DPI_RANGE[0]}..{DPI_RANGE[1]} (default 120)")
    p.set_defaults(func=run)
