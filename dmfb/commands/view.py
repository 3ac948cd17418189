"""``dmfb view PROBLEM SOLUTION -o view.html``: the solution in one offline HTML page.

The page (see :mod:`dmfb.viewer`) holds the chip, blockages, pins and every droplet of every
subproblem, with play/pause, a cycle slider, step keys, exclusion zones and hover details; it
needs no network and opens with a double click. ``--subproblem K`` and ``--cycle T`` choose
where it opens.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
"""

from __future__ import annotations

import argparse
from pathlib import Path


def run(args: argparse.Namespace) -> int:
    """Write the viewer page."""
    from dmfb.errors import InputError
    from dmfb.io import atomic_write_text, load_problem, load_solution
    from dmfb.viewer import render_html

    if Path(args.output).suffix.lower() not in (".html", ".htm"):
        raise InputError("the viewer is an HTML page: name the output FILE.html",
                         file=args.output)
    problem = load_problem(args.problem)
    solution = load_solution(args.solution)
    if args.subproblem is not None:
        known = {s.index for s in problem.subproblems}
        if args.subproblem not in known:
            raise InputError(f"{problem.name} has no subproblem {args.subproblem} "
                             f"(1..{len(known)})")
    if args.cycle is not None and args.cycle < 0:
        raise InputError(f"--cycle must be 0 or more, not {args.cycle}")
    page = render_html(problem, solution, title=args.title)
    if args.subproblem is not None or args.cycle is not None:
        k = args.subproblem if args.subproblem is not None else problem.subproblems[0].index
        start = f"#sub={k}&t={args.cycle or 0}"
        # an initial hash for pages opened without one (a double click)
        page = page.replace('"use strict";', '"use strict";\n  if (!location.hash) '
                            f'location.hash = "{start}";', 1)
    atomic_write_text(args.output, page)
    n = sum(len(s.droplets) for s in solution.subproblems)
    print(f"wrote {args.output} ({len(problem.subproblems)} subproblems, {n} droplet routes)")
    return 0


def register(subparsers) -> None:
    """Add the ``view`` subcommand."""
    p = subparsers.add_parser(
        "view",
        help="one self-contained HTML page to play a solution in a browser",
        description="Write an offline HTML page (inline SVG and JavaScript) that shows the "
        "chip, blockages, pins and droplets of every subproblem, with play/pause, a cycle "
        "slider, step keys, exclusion zones and hover details.",
    )
    p.add_argument("problem", metavar="PROBLEM", help="bundled benchmark name or file")
    p.add_argument("solution", metavar="SOLUTION", help="dmfb-solution/1 JSON file")
    p.add_argument("-o", "--output", required=True, metavar="FILE.html", help="page to write")
    p.add_argument("--subproblem", "-k", type=int, metavar="K", help="open at subproblem K")
    p.add_argument("--cycle", "-t", type=int, metavar="T", help="open at cycle T")
    p.add_argument("--title", help="page title (default: problem and router)")
    p.set_defaults(func=run)
