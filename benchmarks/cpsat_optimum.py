"""The CP-SAT optimum per subproblem: status, latest arrival T or its proven bound, solve time.

For every subproblem of the four assays and every Suite I/II file, ``solve_subproblem`` (hinted
with the prioritised A* solution unless ``--no-hint``) proves the minimal latest arrival T and
then, in a second solve at that T, looks for the fewest used cells (``--cells-limit``). Every
solution is checked by the validator before it is counted. ``--compare`` times the two
strategies (iterative deepening on T against one model that minimises T) on the same
subproblems.

Usage::

    python benchmarks/cpsat_optimum.py                      # assays and suites (long)
    python benchmarks/cpsat_optimum.py --only assays
    python benchmarks/cpsat_optimum.py --only suite1 suite2 --suite-limit 30
    python benchmarks/cpsat_optimum.py --only in-vitro_1 --compare

Writes (merging with earlier runs of other benchmarks) ``benchmarks/results/cpsat_optimum.json``:
``{"runs": {name: {"machine", "settings", "subproblems": [{"index", "status", "routed", "T",
"bound", "lb", "cells", "cellset", "wall", "cpu", "valid", ...}]}}}`` which the tables
benchmark can reuse, and prints a markdown summary with the machine and its load.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import ortools

from dmfb.io import atomic_write_text, bundled_names, load_problem
from dmfb.metrics import subproblem_metrics
from dmfb.model import Solution
from dmfb.validate import validate
from scheduler.cpsat import lower_bound, solve_subproblem

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "cpsat_optimum.json"
ASSAYS = ("in-vitro_1", "in-vitro_2", "protein_1", "protein_2")
GROUPS = {
    "assays": list(ASSAYS),
    "suite1": [n for n in bundled_names() if n.startswith("suite1/")],
    "suite2": [n for n in bundled_names() if n.startswith("suite2/")],
}


def machine() -> dict:
    """The machine and its load (1-minute average) at the time of asking."""
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if "model name" in ln), cpu)
    except OSError:
        pass
    return {
        "node": platform.node(),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "ortools": ortools.__version__,
        "load": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }


def astar_hint(problem, sub, seed: int):
    """The prioritised A* solution of ``sub`` (None if it fails or A* is unavailable)."""
    try:
        from scheduler.api import route_subproblem

        sol = route_subproblem(problem, sub, "astar", seed=seed, time_limit=5.0)
    except Exception as exc:  # the hint is optional; never let it stop the benchmark
        print(f"  (no A* hint for {problem.name} #{sub.index}: {exc})", file=sys.stderr)
        return None
    return sol if sol.routed else None


def _check(problem, sub, ss) -> list[str]:
    if not ss.routed:
        return []
    return [str(v) for v in validate(problem, Solution(problem.name, [ss]), [sub.index])]


def run_one(problem, sub, limit: float, args) -> dict:
    """Prove T for one subproblem, then (``--cells-limit``) the fewest cells at T; validate."""
    hint = astar_hint(problem, sub, args.seed) if args.hint else None
    kw = {"workers": args.workers, "seed": args.seed, "strategy": args.strategy}
    wall = time.perf_counter()
    ss = solve_subproblem(problem, sub, time_limit=limit, objective="latest", hint=hint, **kw)
    wall = time.perf_counter() - wall
    bad = _check(problem, sub, ss)
    t = ss.latest_arrival if ss.routed else None
    row = {
        "index": sub.index,
        "nets": len(sub.nets),
        "droplets": len(sub.droplets()),
        "status": ss.status,
        "routed": ss.routed,
        "T": t,
        "bound": ss.bound,
        "T_proven": t is not None and ss.bound is not None and ss.bound >= t,
        "lb": lower_bound(problem, sub),
        "hint_T": hint.latest_arrival if hint else None,
        "wall": round(wall, 3),
        "cpu": round(ss.cpu_time, 3),
        "valid": ss.routed and not bad,
        "violations": bad[:5],
        "reason": ss.reason[-400:],
        "cells": None,
        "cellset": [],
        "cells_status": None,
        "cells_wall": None,
    }
    best = ss
    if ss.routed and args.cells_limit > 0:
        wall = time.perf_counter()
        cs = solve_subproblem(
            problem, sub, time_limit=args.cells_limit, objective="cells", latest=t, hint=ss, **kw
        )
        row["cells_wall"] = round(time.perf_counter() - wall, 3)
        row["cells_status"] = cs.status
        cbad = _check(problem, sub, cs)
        if cs.routed and not cbad and cs.latest_arrival <= t:
            best = cs
        elif cs.routed:
            row["violations"] += cbad[:5]
            row["valid"] = False
    if best.routed:
        m = subproblem_metrics(best, sub)
        row["cells"], row["cellset"] = m.used_cells, sorted(m.cells)
    return row


def summary_row(name: str, subs: list[dict]) -> str:
    """One markdown row: counts by status, sums of T and bounds, times."""
    n = len(subs)
    proven = sum(1 for s in subs if s["T_proven"])
    opt = sum(1 for s in subs if s["status"] == "optimal")
    feas = sum(1 for s in subs if s["status"] == "feasible")
    unk = sum(1 for s in subs if s["status"] == "unknown")
    inf = sum(1 for s in subs if s["status"] == "infeasible")
    invalid = sum(1 for s in subs if s["routed"] and not s["valid"])
    t_sum = sum(s["T"] for s in subs if s["T"] is not None)
    b_sum = sum(s["bound"] or 0 for s in subs)
    t_max = max((s["T"] for s in subs if s["T"] is not None), default=None)
    walls = [s["wall"] for s in subs]
    cells = [s for s in subs if s["cells"] is not None]
    c_sum = sum(s["cells"] for s in cells)
    c_opt = sum(1 for s in subs if s["cells_status"] == "optimal")
    c_wall = sum(s["cells_wall"] or 0 for s in subs)
    return (
        f"| {name} | {n} | {proven} | {opt} | {feas} | {unk} | {inf} | {invalid} | "
        f"{t_sum} | {t_max} | {b_sum} | {max(walls):.2f} | {sum(walls):.1f} | "
        f"{c_sum} | {c_opt} | {c_wall:.1f} |"
    )


HEADER = (
    "| benchmark | subproblems | T proven | optimal | feasible | unknown | infeasible | "
    "invalid | sum T | max T | sum bound | max s | total s | cells | cells proven | cells s |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the table; write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--only",
        nargs="+",
        default=["assays", "suite1", "suite2"],
        help="groups (assays, suite1, suite2) or benchmark names",
    )
    ap.add_argument("--assay-limit", type=float, default=20.0, help="s per assay subproblem")
    ap.add_argument("--suite-limit", type=float, default=30.0, help="s per Suite file")
    ap.add_argument(
        "--cells-limit",
        type=float,
        default=10.0,
        help="s for the fewest-cells solve at the optimal T (0: skip)",
    )
    ap.add_argument("--strategy", choices=("deepening", "direct"), default="deepening")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-hint", dest="hint", action="store_false", help="no A* hint")
    ap.add_argument(
        "--compare",
        action="store_true",
        help="time deepening against direct (objective latest, no hint)",
    )
    ap.add_argument("-o", "--output", default=str(OUT))
    ap.add_argument("--table", action="store_true", help="print the table of the JSON; no run")
    args = ap.parse_args(argv)

    if args.table:
        data = json.loads(Path(args.output).read_text())
        print(HEADER)
        for name, run in data["runs"].items():
            print(summary_row(name, run["subproblems"]))
        return 0

    names: list[str] = []
    for item in args.only:
        names += GROUPS.get(item, [item])
    print(f"# CP-SAT optimum; seed {args.seed}, {args.workers} workers; {machine()}")

    if args.compare:
        print(
            "| benchmark | strategy | proven | sum T | total s | max s |\n|---|---|---|---|---|---|"
        )
        for name in names:
            problem = load_problem(name)
            limit = args.assay_limit if name in ASSAYS else args.suite_limit
            for strategy in ("deepening", "direct"):
                args2 = argparse.Namespace(
                    **{**vars(args), "strategy": strategy, "cells_limit": 0, "hint": False}
                )
                subs = [run_one(problem, sub, limit, args2) for sub in problem.subproblems]
                walls = [s["wall"] for s in subs]
                proven = sum(1 for s in subs if s["T_proven"])
                t_sum = sum(s["T"] or 0 for s in subs)
                print(
                    f"| {name} | {strategy} | {proven}/{len(subs)} | {t_sum} | "
                    f"{sum(walls):.1f} | {max(walls):.2f} |",
                    flush=True,
                )
        return 0

    path = Path(args.output)
    data = json.loads(path.read_text()) if path.exists() else {"runs": {}}
    print(HEADER)
    for name in names:
        problem = load_problem(name)
        limit = args.assay_limit if name in ASSAYS else args.suite_limit
        before = machine()
        subs = []
        for sub in problem.subproblems:
            subs.append(run_one(problem, sub, limit, args))
            s = subs[-1]
            if s["status"] != "optimal" or (s["routed"] and not s["valid"]):
                print(
                    f"  {name} #{s['index']}: {s['status']} T={s['T']} bound={s['bound']} "
                    f"lb={s['lb']} valid={s['valid']} {s['wall']:.1f}s",
                    file=sys.stderr,
                )
        print(summary_row(name, subs), flush=True)
        data["runs"][name] = {
            "machine": before,
            "load_after": machine()["load"],
            "settings": {
                "time_limit": limit,
                "cells_limit": args.cells_limit,
                "strategy": args.strategy,
                "workers": args.workers,
                "seed": args.seed,
                "hint": "astar" if args.hint else None,
            },
            "subproblems": subs,
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(data, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
