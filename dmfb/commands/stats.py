"""``dmfb stats SOLUTION [--problem PROBLEM] [--json]``: the literature's metrics as a table.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
"""

from __future__ import annotations

import argparse
import json
import warnings


def run(args: argparse.Namespace) -> int:
    """Print the metrics of ``args.solution`` (its problem loaded by name if not given)."""
    from dmfb.errors import InputError
    from dmfb.io import load_problem, load_solution
    from dmfb.metrics import benchmark_metrics, format_table
    from dmfb.validate import check_solution_for, validate, warn_illegal

    solution = load_solution(args.solution)
    if args.problem:
        problem = load_problem(args.problem)
    elif solution.problem:
        try:
            problem = load_problem(solution.problem)
        except InputError as exc:
            warnings.warn(
                f"cannot load the solution's problem ({exc}); used cells exclude only the "
                "routes' own pins and nothing is validated (give --problem)",
                stacklevel=1,
            )
            problem = None
    else:
        raise InputError("the solution names no problem: give --problem", file=args.solution)
    violations = unrouted = None
    if problem is not None:
        violations = check_solution_for(problem, solution, file=args.solution)
        warn_illegal(violations)
        unrouted = sum(v.rule == "unrouted" for v in validate(problem, solution))
    metrics = benchmark_metrics(solution, problem)
    if args.json:
        doc = metrics.as_dict()
        doc["violations"] = None if violations is None else len(violations)
        doc["unrouted"] = unrouted
        print(json.dumps(doc, indent=2))
        return 0
    style = args.format
    print(format_table(metrics.per_subproblem, style=style))
    print()
    print(format_table([metrics], style=style))
    if violations is not None:
        if not violations and not unrouted:
            note = "valid"
        else:
            note = f"{len(violations)} rule violations"
            if unrouted:
                note += f", {unrouted} subproblems not routed"
            note += " (dmfb validate lists them)"
        print(f"\nvalidator: {note}")
    return 0


def register(subparsers) -> None:
    """Add the ``stats`` subcommand."""
    p = subparsers.add_parser(
        "stats",
        help="metrics of a solution: arrival times, used cells, stalls, moves, CPU time",
        description="Print per-subproblem and whole-benchmark metrics of a dmfb-solution/1 "
        "file: routed, latest and average arrival (cycles), used cells (sources and sinks "
        "not counted), stalls, moves (electrode actuations) and router CPU time.",
    )
    p.add_argument("solution", metavar="SOLUTION", help="dmfb-solution/1 JSON file")
    p.add_argument(
        "--problem",
        metavar="PROBLEM",
        help="bundled name or file (default: the problem the solution names)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.add_argument(
        "--format",
        choices=("plain", "markdown"),
        default="plain",
        help="table style (default plain)",
    )
    p.set_defaults(func=run)
