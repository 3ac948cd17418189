"""``dmfb export PROBLEM SOLUTION --subproblem K --format bio -o FILE.bio``.

Writes a routed subproblem in BioViz's ``.bio`` format (1-indexed cells), atomically.

>>> import argparse
>>> register(argparse.ArgumentParser().add_subparsers())
"""

from __future__ import annotations

import argparse
import sys


def run(args: argparse.Namespace) -> int:
    """Export subproblem ``args.subproblem`` of the solution."""
    from dmfb.errors import InputError
    from dmfb.formats.bio import write_bio
    from dmfb.io import atomic_write_text, load_problem, load_solution

    problem = load_problem(args.problem)
    solution = load_solution(args.solution)
    index = args.subproblem
    if index is None:
        if len(problem.subproblems) != 1:
            raise InputError(f"{problem.name} has {len(problem.subproblems)} subproblems; "
                             "choose one with --subproblem K")
        index = problem.subproblems[0].index
    if solution.problem and solution.problem != problem.name:
        print(f"dmfb export: warning: solution {args.solution} is for {solution.problem!r}, "
              f"not {problem.name!r}", file=sys.stderr)
    text = write_bio(problem, solution, index, pad=not args.no_pad)
    if args.output in (None, "-"):
        sys.stdout.write(text)
    else:
        atomic_write_text(args.output, text)
    return 0


def register(subparsers) -> None:
    """Add the ``export`` subcommand."""
    p = subparsers.add_parser(
        "export", help="export a routed subproblem for another tool (BioViz .bio)",
        description="Export one routed subproblem of SOLUTION in BioViz's .bio format.")
    p.add_argument("problem", metavar="PROBLEM", help="bundled benchmark name or file")
    p.add_argument("solution", metavar="SOLUTION", help="dmfb-solution/1 JSON file")
    p.add_argument("--subproblem", "-k", type=int, metavar="K",
                   help="1-based subproblem index (default: the only one)")
    p.add_argument("--format", choices=("bio",), default="bio", help="output format")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="output file (default: standard output)")
    p.add_argument("--no-pad", action="store_true",
                   help="end each route at its arrival instead of padding at the sink")
    p.set_defaults(func=run)
