"""``dmfb validate PROBLEM SOLUTION [--json]``: every rule violation, one a line; exit 1 if any.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
>>> summary_line("p", 3, 3, {})
'p: valid: 3 of 3 subproblems routed, no violations'
"""

from __future__ import annotations

import argparse
import json
import warnings
from collections import Counter


def summary_line(name: str, checked: int, routed: int, counts: dict[str, int]) -> str:
    """The last line of the report: valid or not, and how many violations of each kind."""
    unrouted = counts.get("unrouted", 0)
    illegal = {k: v for k, v in counts.items() if k != "unrouted"}
    total = sum(illegal.values())
    if not counts:
        return f"{name}: valid: {routed} of {checked} subproblems routed, no violations"
    parts = []
    if total:
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(illegal.items(), key=lambda kv: -kv[1]))
        parts.append(f"{total} violation{'s' if total != 1 else ''} ({kinds})")
    if unrouted:
        parts.append(f"{unrouted} of {checked} subproblems not routed")
    return f"{name}: INVALID: " + "; ".join(parts)


def run(args: argparse.Namespace) -> int:
    """Validate ``args.solution`` against ``args.problem``; 0 if valid, 1 if not."""
    from dmfb.io import load_problem, load_solution
    from dmfb.validate import validate

    problem = load_problem(args.problem)
    solution = load_solution(args.solution)
    if solution.problem and solution.problem != problem.name:
        warnings.warn(
            f"the solution names problem {solution.problem!r}, checking it against "
            f"{problem.name!r}",
            stacklevel=1,
        )
    wanted = args.subproblem or None
    if wanted:
        known = {s.index for s in problem.subproblems}
        for k in wanted:
            if k not in known:
                from dmfb.errors import InputError

                raise InputError(f"{problem.name} has no subproblem {k} (1..{len(known)})")
    violations = validate(problem, solution, wanted)
    counts = dict(Counter(v.rule for v in violations))
    checked = len(wanted) if wanted else len(problem.subproblems)
    scope = set(wanted) if wanted else {s.index for s in problem.subproblems}
    routed = len({s.index for s in solution.subproblems if s.routed and s.index in scope})
    if args.json:
        doc = {
            "problem": problem.name,
            "solution": str(args.solution),
            "valid": not violations,
            "subproblems_checked": checked,
            "subproblems_routed": routed,
            "counts": counts,
            "violations": [v.as_dict() for v in violations],
        }
        print(json.dumps(doc, indent=2))
    else:
        for v in violations:
            print(v)
        print(summary_line(problem.name, checked, routed, counts))
    return 1 if violations else 0


def register(subparsers) -> None:
    """Add the ``validate`` subcommand."""
    p = subparsers.add_parser(
        "validate",
        help="check a solution against every routing rule; exit 1 if any is broken",
        description="Check a dmfb-solution/1 file against its problem: sources, sinks, "
        "unit moves, array bounds, blockages, static and dynamic fluidic constraints, "
        "3-pin merges, the waste-reservoir rule and the timing constraint. Prints every "
        "violation, one a line, then a summary; exit status 0 if valid, 1 if not, 2 on "
        "bad input.",
    )
    p.add_argument("problem", metavar="PROBLEM", help="bundled benchmark name or file")
    p.add_argument("solution", metavar="SOLUTION", help="dmfb-solution/1 JSON file")
    p.add_argument(
        "--subproblem",
        "-k",
        type=int,
        action="append",
        metavar="K",
        help="check only subproblem K (1-based; repeatable); default: all",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)
