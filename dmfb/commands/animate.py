"""``dmfb animate PROBLEM SOLUTION --subproblem K -o FILE.gif``: one frame per cycle.

The output path, ``--fps`` and ``--dpi`` are checked before anything is loaded; the solution
must belong to the problem (name, chip size, nets); illegal routes are animated with a
warning (the droplets at fault get a red rim).

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
>>> fps_type("2.5")
2.5
"""

from __future__ import annotations

import argparse

from dmfb.commands import number_in
from dmfb.commands.show import dpi_type

FPS_RANGE = (0.1, 50.0)
MAX_FRAMES = 2000
"""The longest animation drawn (one frame per cycle, about 0.05 s each: under 2 minutes)."""


fps_type = number_in(float, *FPS_RANGE)
"""``--fps``: a finite number in :data:`FPS_RANGE` (argparse type)."""


def run(args: argparse.Namespace) -> int:
    """Write the GIF of one routed subproblem."""
    from dmfb.errors import InputError
    from dmfb.io import check_output_path, load_problem, load_solution
    from dmfb.validate import check_solution_for, warn_illegal

    check_output_path(args.output, (".gif",))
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

    plots.subproblem(problem, k)
    warn_illegal(check_solution_for(problem, solution, file=args.solution, subproblems=[k]))
    routed = next((s for s in solution.subproblems if s.index == k and s.routed), None)
    if routed is not None and routed.latest_arrival + 1 > MAX_FRAMES:
        raise InputError(f"subproblem {k} lasts {routed.latest_arrival} cycles: an animation "
                         f"of one frame per cycle is limited to {MAX_FRAMES} frames",
                         file=args.solution)
    frames = plots.save_animation(problem, solution, k, args.output, fps=args.fps, dpi=args.dpi)
    print(f"wrote {args.output} ({frames} frames)")
    return 0


def register(subparsers) -> None:
    """Add the ``animate`` subcommand."""
    p = subparsers.add_parser(
        "animate",
        help="GIF of a routed subproblem, one frame per cycle",
        description="Animate one routed subproblem: one frame per cycle, droplets as discs "
        "labelled with their net, their 3x3 fluidic exclusion zone shaded, a key beside "
        "the array; droplets breaking a rule get a red rim.",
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
    p.add_argument("--fps", type=fps_type, default=2.0,
                   help=f"frames per second, {FPS_RANGE[0]:g}..{FPS_RANGE[1]:g} (default 2)")
    p.add_argument("--dpi", type=dpi_type, default=80, help="resolution, 10..600 (default 80)")
    p.set_defaults(func=run)
