"""``dmfb route PROBLEM [--router iaca|astar|cpsat] [--subproblem K] [--seed N] [--time-limit S]
[-o SOLUTION.json] [--json]``: route a benchmark, check it, report it.

Prints, per subproblem, whether it was routed, its latest arrival, used cells and CPU time
(or the reason it failed), then a total. The result is checked by the validator; ``-o``
writes the solution only when every subproblem was routed and the validator accepts it
(atomically, so no partial file is ever left). Exit status 0 only if all were routed and
valid, 1 otherwise, 2 on bad input.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
>>> parse_params(["ants=20", "pheromone=cell-time", "improve=false"])
{'ants': 20, 'pheromone': 'cell-time', 'improve': False}
"""

from __future__ import annotations

import argparse
import json
import sys

from dmfb.errors import InputError

ROUTERS = ("iaca", "astar", "cpsat")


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


class _Progress:
    """A one-line progress bar on stderr, drawn only when stderr is a terminal."""

    def __init__(self, total: int, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.total = total
        self.on = total > 1 and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.failed = 0

    def __call__(self, done: int, total: int, sol) -> None:
        if not self.on:
            return
        self.failed += 0 if sol.routed else 1
        width = 30
        fill = width * done // max(total, 1)
        bar = "#" * fill + "." * (width - fill)
        extra = f", {self.failed} failed" if self.failed else ""
        self.stream.write(f"\rrouting [{bar}] {done}/{total}{extra}")
        if done == total:
            self.stream.write("\r" + " " * (width + 40) + "\r")
        self.stream.flush()


def run(args: argparse.Namespace) -> int:
    """Route ``args.problem``; 0 if every subproblem was routed and is valid, else 1."""
    from dmfb.io import load_problem, save_solution
    from dmfb.metrics import subproblem_metrics
    from dmfb.validate import ILLEGAL_RULES, validate
    from scheduler import route

    problem = load_problem(args.problem)
    params = parse_params(args.param)
    if args.time_limit is not None and args.time_limit <= 0:
        raise InputError(f"--time-limit must be positive, not {args.time_limit:g}")
    wanted = args.subproblem or None
    if wanted:
        known = {s.index for s in problem.subproblems}
        for k in wanted:
            if k not in known:
                raise InputError(f"{problem.name} has no subproblem {k} (1..{len(known)})")
    total = len(wanted) if wanted else len(problem.subproblems)
    solution = route(
        problem,
        router=args.router,
        seed=args.seed,
        time_limit=args.time_limit,
        subproblems=wanted,
        progress=_Progress(total),
        **params,
    )
    violations = [v for v in validate(problem, solution, wanted) if v.rule in ILLEGAL_RULES]
    rows = []
    for ss in solution.subproblems:
        m = subproblem_metrics(ss, problem.subproblem(ss.index))
        rows.append(
            {
                "index": ss.index,
                "routed": ss.routed,
                "status": ss.status,
                "reason": ss.reason,
                "latest_arrival": m.latest_arrival,
                "used_cells": m.used_cells,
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
        save_solution(solution, args.output)
        written = str(args.output)
    summary = {
        "subproblems": len(rows),
        "routed": routed,
        "all_routed": routed == len(rows),
        "valid": not violations,
        "latest_arrival_max": max((r["latest_arrival"] for r in done), default=None),
        "latest_arrival_sum": sum(r["latest_arrival"] for r in done),
        "used_cells_sum": sum(r["used_cells"] for r in done),
        "used_cells_distinct": len(cells),
        "cpu_time": round(sum(r["cpu_time"] for r in rows), 4),
    }
    for r in rows:
        del r["cells"]
    if args.json:
        doc = {
            "problem": problem.name,
            "router": args.router,
            "seed": args.seed,
            "time_limit": args.time_limit,
            "params": params,
            "subproblems": rows,
            "total": summary,
            "violations": [v.as_dict() for v in violations],
            "output": written,
        }
        print(json.dumps(doc, indent=2))
    else:
        for r in rows:
            if r["routed"]:
                print(
                    f"subproblem {r['index']}: routed, latest arrival {r['latest_arrival']}, "
                    f"used cells {r['used_cells']}, CPU {r['cpu_time']:.3f} s"
                )
            else:
                print(f"subproblem {r['index']}: FAILED: {r['reason']}")
        for v in violations:
            print(f"violation: {v}")
        latest = summary["latest_arrival_max"]
        print(
            f"{problem.name} ({args.router}): {routed} of {len(rows)} subproblems routed, "
            f"latest arrival sum {summary['latest_arrival_sum']} max "
            f"{'-' if latest is None else latest}, used cells {summary['used_cells_sum']} "
            f"({summary['used_cells_distinct']} distinct), CPU {summary['cpu_time']:.2f} s"
            + (f", {len(violations)} violations" if violations else "")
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
        help="route a benchmark with the IACA, A* or CP-SAT router",
        description="Route every subproblem of a problem file or bundled benchmark, check "
        "the result with the validator and print per subproblem: routed, latest arrival, "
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
        help="seconds per subproblem (default: the router's: astar 4.5, iaca 30, cpsat 10)",
    )
    p.add_argument(
        "--param",
        "-p",
        action="append",
        metavar="KEY=VALUE",
        help="a router or scheduler parameter (repeatable), e.g. -p ants=20 -p improve=false",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="SOLUTION.json",
        help="write the solution here (only if all subproblems are routed and valid)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)
