"""``dmfb export PROBLEM SOLUTION --subproblem K --format bio -o FILE.bio``.

Writes a routed subproblem in BioViz's ``.bio`` format (1-indexed cells), atomically, and
says what it wrote. The output path is checked before anything is loaded; the solution must
belong to the problem (name, chip size, nets); illegal routes are exported with a warning.

>>> import argparse
>>> register(argparse.ArgumentParser().add_subparsers())
"""

from __future__ import annotations

import argparse
import sys

SUFFIXES = (".bio", ".txt")


def run(args: argparse.Namespace) -> int:
    """Export subproblem ``args.subproblem`` of the solution."""
    from dmfb.errors import InputError
    from dmfb.formats.bio import write_bio
    from dmfb.io import atomic_write_text, check_output_path, load_problem, load_solution
    from dmfb.validate import check_solution_for, warn_illegal

    to_stdout = args.output in (None, "-")
    if not to_stdout:
        check_output_path(args.output, SUFFIXES)
    problem = load_problem(args.problem)
    solution = load_solution(args.solution)
    index = args.subproblem
    if index is None:
        if len(problem.subproblems) != 1:
            raise InputError(f"{problem.name} has {len(problem.subproblems)} subproblems; "
                             "choose one with --subproblem K")
        index = problem.subproblems[0].index
    try:
        sub = problem.subproblem(index)
    except KeyError as exc:
        raise InputError(str(exc.args[0])) from None
    warn_illegal(check_solution_for(problem, solution, file=args.solution, subproblems=[index]))
    text = write_bio(problem, solution, index, pad=not args.no_pad)
    if to_stdout:
        sys.stdout.write(text)
    else:
        atomic_write_text(args.output, text)
        ss = next(s for s in solution.subproblems if s.index == index)
        print(f"wrote {args.output} (BioViz .bio: {problem.name} subproblem {index}, "
              f"{len(sub.droplets())} droplets, latest arrival {ss.latest_arrival} cycles, "
              "cells 1-based from (1,1) at the bottom left)")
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
    p.add_argument("-o", "--output", metavar="FILE.bio",
                   help="output file, .bio or .txt (default: standard output)")
    p.add_argument("--no-pad", action="store_true",
                   help="end each route at its arrival instead of padding at the sink")
    p.set_defaults(func=run)
