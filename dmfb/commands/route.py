"""``dmfb route PROBLEM [--router iaca|astar|cpsat] [--subproblem K] [--seed N] [--time-limit S]
[--no-improve] [-p KEY=VALUE] [-o SOLUTION.json] [--json]``: route a benchmark, check it.

Prints, per subproblem, whether it was routed, its latest arrival in cycles against the
timing constraint, the gap to the lower bound ("optimal" when it meets it), used cells and
CPU time (or the reason it failed), then a total saying whether the validator accepted
every route. The solution file holds no machine-dependent figure: the same seed and
parameters give the same bytes on any machine. The result is checked by the validator; ``-o``
writes the solution only when every subproblem was routed and the validator accepts it
(atomically, so no partial file is ever left). Exit status 0 only if all were routed and
valid, 1 otherwise, 2 on bad input.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
>>> parse_params(["n_ants=20", "pheromone=edge-time", "greedy_stop=false"])
{'n_ants': 20, 'pheromone': 'edge-time', 'greedy_stop': False}
"""

from __future__ import annotations

import argparse
import json

from dmfb.errors import InputError

ROUTERS = ("iaca", "astar", "cpsat")
"""The solvers (the same names as :data:`scheduler.solvers.SOLVERS`, kept here so that
``dmfb --help`` does not import the scheduler)."""


def parse_params(items: list[str] | None) -> dict:
    """``KEY=VALUE`` strings as keyword arguments (numbers, true/false, none, else text)."""
    out: dict = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key.isidentifier():
            raise InputError(f"--param expects KEY=VALUE, not {item!r}")
        low = text.strip().lower()
        if low in ("true", "false"):
            value: object = low == "true"
        elif low in ("none", "null"):
            value = None
        else:
            try:
                value = int(text)
            except ValueError:
                try:
                    value = float(text)
                except ValueError:
                    value = text
        out[key] = value
    return out


def _gap_text(ss, latest: int) -> str:  # ss routed, latest its latest arrival
    """``optimal`` when proven, else the gap to the lower bound."""
    if ss.bound is None:
        return "no lower bound"
    if latest <= ss.bound:
        return f"optimal (lower bound {ss.bound})"
    return f"gap {100 * ss.gap:.1f}% to lower bound {ss.bound}"


def run(args: argparse.Namespace) -> int:
    """Route ``args.problem``; 0 if every subproblem was routed and is valid, else 1."""
    from dmfb.formats.jsonfmt import write_solution_json
    from dmfb.io import atomic_write_text, check_output_path, load_problem
    from dmfb.metrics import subproblem_metrics
    from dmfb.progress import progress
    from dmfb.validate import ILLEGAL_RULES, validate
    from scheduler import make_solver, route

    if args.output:
        check_output_path(args.output, (".json",))
    params = parse_params(args.param)
    problem = load_problem(args.problem)
    solver = make_solver(
        args.router, seed=args.seed, time_limit=args.time_limit,
        improve=not args.no_improve, params=params,
    )
    wanted = args.subproblem or None
    if wanted:
        known = {s.index for s in problem.subproblems}
        for k in wanted:
            if k not in known:
                raise InputError(f"{problem.name} has no subproblem {k} (1..{len(known)})")
    total = len(wanted) if wanted else len(problem.subproblems)
    with progress(total, "routing") as bar:

        def step(done: int, total: int, ss) -> None:
            if not ss.routed:
                bar.failed()
            bar.advance(note=f"subproblem {ss.index}")

        solution = route(problem, solver, seed=args.seed, subproblems=wanted, progress=step)
    solution.router = args.router
    violations = [v for v in validate(problem, solution, wanted) if v.rule in ILLEGAL_RULES]
    rows = []
    for ss in solution.subproblems:
        sub = problem.subproblem(ss.index)
        m = subproblem_metrics(ss, sub)
        rows.append(
            {
                "index": ss.index,
                "routed": ss.routed,
                "status": ss.status,
                "reason": ss.reason,
                "timing_constraint": problem.deadline(sub),
                "latest_arrival": m.latest_arrival,
                "lower_bound": ss.bound,
                "gap": None if ss.gap is None else round(ss.gap, 6),
                "used_cells": m.used_cells,
                "work": round(ss.work, 6),
                "cpu_time": round(ss.cpu_time, 4),
                "cells": m.cells,
            }
        )
    routed = sum(r["routed"] for r in rows)
    done = [r for r in rows if r["routed"]]
    cells: set = set()
    for r in done:
        cells |= r["cells"]
    ok = routed == len(rows) and not violations
    written = None
    if args.output and ok:
        atomic_write_text(args.output, write_solution_json(solution, timings=False))
        written = str(args.output)
    t_sum = sum(r["latest_arrival"] for r in done)
    lb_sum = sum(r["lower_bound"] or 0 for r in done)
    summary = {
        "subproblems": len(rows),
        "routed": routed,
        "all_routed": routed == len(rows),
        "valid": routed == len(rows) and not violations,
        "latest_arrival_max": max((r["latest_arrival"] for r in done), default=None),
        "latest_arrival_sum": t_sum,
        "lower_bound_sum": lb_sum if done else None,
        "gap": round((t_sum - lb_sum) / lb_sum, 6) if done and lb_sum else None,
        "optimal": sum(1 for r in done if r["lower_bound"] is not None
                       and r["latest_arrival"] <= r["lower_bound"]),
        "used_cells_sum": sum(r["used_cells"] for r in done),
        "used_cells_distinct": len(cells),
        "work": round(sum(r["work"] for r in rows), 6),
        "cpu_time": round(sum(r["cpu_time"] for r in rows), 4),
    }
    for r in rows:
        del r["cells"]
    if args.json:
        doc = {
            "problem": problem.name,
            "router": args.router,
            "improve": not args.no_improve,
            "seed": args.seed,
            "time_limit": args.time_limit,
            "params": params,
            "subproblems": rows,
            "total": summary,
            "violations": [v.as_dict() for v in violations],
            "output": written,
        }
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0 if ok else 1
    for r, ss in zip(rows, solution.subproblems, strict=True):
        limit = r["timing_constraint"]
        within = f" (timing constraint {limit})" if limit is not None else ""
        if r["routed"]:
            print(
                f"subproblem {r['index']}: routed, latest arrival {r['latest_arrival']} cycles"
                f"{within}, {_gap_text(ss, r['latest_arrival'])}, used cells {r['used_cells']}, "
                f"CPU {r['cpu_time']:.2f} s"
            )
        else:
            print(f"subproblem {r['index']}: FAILED: {r['reason']}{within}")
    for v in violations:
        print(f"violation: {v}")
    latest = summary["latest_arrival_max"]
    gap = summary["gap"]
    verdict = "all valid (checked by the validator)" if summary["valid"] else (
        f"{len(violations)} violations" if violations else "not all routed")
    print(
        f"{problem.name} ({args.router}{', no improvement' if args.no_improve else ''}): "
        f"{routed} of {len(rows)} subproblems routed, {verdict}; latest arrival sum "
        f"{summary['latest_arrival_sum']} cycles (max {'-' if latest is None else latest}), "
        f"{summary['optimal']} at the lower bound"
        + (f", total gap {100 * gap:.1f}%" if gap is not None else "")
        + f"; used cells {summary['used_cells_sum']} ({summary['used_cells_distinct']} "
        f"distinct); CPU {summary['cpu_time']:.2f} s"
    )
    if args.output:
        if written:
            print(f"wrote {written}")
        else:
            print(f"not written: {args.output} (the solution is incomplete or invalid)")
    return 0 if ok else 1


def register(subparsers) -> None:
    """Add the ``route`` subcommand."""
    p = subparsers.add_parser(
        "route",
        help="route a benchmark with the IACA, A* or CP-SAT solver",
        description="Route every subproblem of a problem file or bundled benchmark, check "
        "the result with the validator and print per subproblem: routed, latest arrival in "
        "cycles against the timing constraint, the gap to the lower bound (or 'optimal'), "
        "used cells, CPU time; then a total. Exit status 0 only if every subproblem was "
        "routed within its timing constraint and the solution is valid.",
    )
    p.add_argument("problem", metavar="PROBLEM", help="bundled benchmark name or file")
    p.add_argument("--router", "-r", choices=ROUTERS, default="iaca", help="router (default: iaca)")
    p.add_argument(
        "--subproblem",
        "-k",
        type=int,
        action="append",
        metavar="K",
        help="route only subproblem K (1-based; repeatable); default: all",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    p.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="budget per subproblem in reference seconds of work, the same on any machine "
        "(default: iaca and astar 4.5, grown with cells x droplets past 48x48x48; cpsat 10, "
        "CP-SAT deterministic seconds)",
    )
    p.add_argument(
        "--no-improve",
        action="store_true",
        help="iaca/astar: the prioritised scheduler alone, without the large-neighbourhood "
        "search that improves its solution",
    )
    p.add_argument(
        "--param",
        "-p",
        action="append",
        metavar="KEY=VALUE",
        help="a router, scheduler or improvement parameter (repeatable), e.g. -p n_ants=20 "
        "-p max_size=6; a wrong name lists the valid ones",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="SOLUTION.json",
        help="write the solution here (only if all subproblems are routed and valid)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)
