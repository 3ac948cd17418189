"""The CP-SAT optimum per subproblem: status, latest arrival T or its proven bound, work, memory.

For every subproblem of the chosen benchmarks, :class:`scheduler.cpsat.CPSATSolver` proves the
minimal latest arrival T (iterative deepening from the lower bound; optionally hinted with the
A* + LNS solution, ``--hint astar``, or the default solver's, IACA + LNS, ``--hint lns``:
a hint at the lower bound proves the optimum at once) and then, in a second solve at that T,
looks for the fewest used cells (``--cells-limit``, 0 to skip). Every solution is checked by
the validator before it is counted. Each benchmark file runs in a child process under an
address-space limit (``--mem-limit``), so that its peak resident memory (``VmHWM``) is
measured on its own.

Budgets are CP-SAT deterministic seconds (the same figures on any machine); the wall times
depend on the machine and its load, printed with the results.

Usage::

    python benchmarks/cpsat_optimum.py --only suite1 --suite-limit 100 --cells-limit 0
    python benchmarks/cpsat_optimum.py --only assays
    python benchmarks/cpsat_optimum.py --only suite1/test_48_48_1 --cells-limit 0
    python benchmarks/cpsat_optimum.py --table            # the tables of the JSON again
    python benchmarks/cpsat_optimum.py --repair suite1/test_24_24_4 --repair-start 52

``--repair NAME``: the exact LNS repair (:func:`scheduler.cpsat.repair_result`) on a legal start
(CP-SAT's first solution with every droplet parked by ``--repair-start``), freeing the latest
droplet and its nearest (by source) in neighbourhoods of 2, 4, 6 and 8 droplets, three rounds
each, each round from the previous result; writes ``cpsat_repair.{json,md}``.

Writes (merging with the records of other benchmarks) ``benchmarks/results/cpsat_optimum.json``:
``{"runs": {name: {"machine", "settings", "peak_rss_mb", "wall", "subproblems": [{"index",
"status", "routed", "T", "bound", "T_proven", "lb", "work", "wall", "cells", "cellset",
"valid", ...}]}}}`` (the optima the other benchmarks read) and ``cpsat_optimum.md``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import ortools

from dmfb.io import atomic_write_text, bundled_names, load_problem
from dmfb.metrics import subproblem_metrics
from dmfb.model import Solution
from dmfb.validate import validate
from scheduler.api import route
from scheduler.bounds import lower_bound
from scheduler.cpsat import CPSATSolver

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "cpsat_optimum.json"
ASSAYS = ("in-vitro_1", "in-vitro_2", "protein_1", "protein_2")
GROUPS = {
    "assays": list(ASSAYS),
    "suite1": [n for n in bundled_names() if n.startswith("suite1/")],
    "suite2": [n for n in bundled_names() if n.startswith("suite2/")],
}


def _check(problem, sub, ss) -> list[str]:
    if not ss.routed:
        return []
    return [str(v) for v in validate(problem, Solution(problem.name, [ss]), [sub.index])]


def run_one(problem, sub, limit: float, args) -> dict:
    """Prove T for one subproblem, then (``--cells-limit``) the fewest cells at T; validate."""
    kw = {"workers": args.workers, "seed": args.seed, "strategy": args.strategy}
    wall = time.perf_counter()
    if args.hint == "lns":
        # the default solver's routes (IACA + LNS, default budget) as the upper bound and hint
        first = route(problem, router="iaca", seed=args.seed, subproblems=[sub.index])
        hint = first.subproblems[0] if first.subproblems[0].routed else None
        hint_wall = time.perf_counter() - wall
        ss = CPSATSolver(time_limit=limit, **kw).solve(problem, sub, hint=hint)
        pre = f"LNS hint T={hint.latest_arrival}" if hint is not None else "no LNS hint"
        ss.reason = f"{pre}; {ss.reason}" if ss.reason else pre
    else:
        hint_wall = None
        ss = CPSATSolver(time_limit=limit, hint=args.hint, **kw).solve(problem, sub)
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
        "work": ss.work,
        "wall": round(wall, 3),
        "hint_wall": None if hint_wall is None else round(hint_wall, 3),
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
        cs = CPSATSolver(time_limit=args.cells_limit, objective="cells", latest=t, **kw).solve(
            problem, sub, hint=ss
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


def peak_rss_mb() -> float:
    """This process's peak resident memory (VmHWM) in MB."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def child(name: str, args) -> int:
    """Run one benchmark file here; print its record as one JSON line."""
    problem = load_problem(name)
    limit = args.assay_limit if name in ASSAYS else args.suite_limit
    wall = time.perf_counter()
    subs = [run_one(problem, sub, limit, args) for sub in problem.subproblems]
    record = {
        "subproblems": subs,
        "wall": round(time.perf_counter() - wall, 2),
        "peak_rss_mb": round(peak_rss_mb(), 1),
    }
    print(json.dumps(record))
    return 0


def run_isolated(name: str, args, argv: list[str]) -> dict:
    """One benchmark file in a child process under ``--mem-limit`` bytes of address space."""
    limit = int(args.mem_limit)

    def guard():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    cmd = [sys.executable, str(Path(__file__).resolve()), *argv, "--child", name]
    got = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=guard, check=False)
    lines = [ln for ln in got.stdout.splitlines() if ln.startswith("{")]
    if got.returncode != 0 or not lines:
        tail = got.stderr.strip().splitlines()[-3:]
        return {"error": f"exit {got.returncode}: {' | '.join(tail)}", "subproblems": []}
    return json.loads(lines[-1])


HEADER = (
    "| benchmark | subproblems | T proven | sum T | sum bound | invalid | max work (det s) | "
    "total work | max wall s | peak RSS MB | cells | cells proven |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|"
)

CASE_HEADER = (
    "| case | nets | status | T | bound | LB | proven | work (det s) | wall s | peak RSS MB |\n"
    "|---|---|---|---|---|---|---|---|---|---|"
)


def summary_row(name: str, run: dict) -> str:
    """One markdown row per benchmark file."""
    subs = run["subproblems"]
    if not subs:
        return f"| {name} | error: {run.get('error', '?')} |"
    proven = sum(1 for s in subs if s["T_proven"])
    invalid = sum(1 for s in subs if s["routed"] and not s["valid"])
    t_sum = sum(s["T"] for s in subs if s["T"] is not None)
    b_sum = sum(s["bound"] or 0 for s in subs)
    cells = sum(s["cells"] or 0 for s in subs)
    c_opt = sum(1 for s in subs if s["cells_status"] == "optimal")
    works = [s.get("work") or 0 for s in subs]
    return (
        f"| {name} | {len(subs)} | {proven} | {t_sum} | {b_sum} | {invalid} | {max(works):.2f} | "
        f"{sum(works):.1f} | {max(s['wall'] for s in subs):.1f} | {run.get('peak_rss_mb', '-')} | "
        f"{cells} | {c_opt} |"
    )


def case_row(name: str, run: dict) -> str:
    """One markdown row for a one-subproblem file (Suite I/II)."""
    if not run["subproblems"]:
        return f"| {name} | error: {run.get('error', '?')} |"
    s = run["subproblems"][0]
    return (
        f"| {name.split('/')[-1]} | {s['nets']} | {s['status']} | {s['T'] if s['T'] else '-'} | "
        f"{s['bound']} | {s['lb']} | {'yes' if s['T_proven'] else 'no'} | "
        f"{s.get('work') or 0:.2f} | {s['wall']:.1f} | {run.get('peak_rss_mb', '-')} |"
    )


def tables(runs: dict) -> str:
    """The markdown tables of the records this script wrote (older records in the JSON, of an
    earlier version without memory figures, are left out)."""
    runs = {n: r for n, r in runs.items() if "peak_rss_mb" in r or r.get("error")}
    out = ["Per benchmark file:", "", HEADER]
    out += [summary_row(name, run) for name, run in runs.items()]
    singles = {n: r for n, r in runs.items() if len(r["subproblems"]) == 1 or r.get("error")}
    if singles:
        out += ["", "Per case:", "", CASE_HEADER]
        out += [case_row(name, run) for name, run in singles.items()]
    return "\n".join(out) + "\n"


def repair_bench(name: str, start_t: int, limit: float, seed: int) -> list[dict]:
    """Rows of the repair benchmark (see the module docstring)."""
    import numpy as np

    from dmfb.model import DropletRoute
    from dmfb.validate import validate_subproblem
    from scheduler.cpsat import _Clock, _solve_at, repair_result
    from scheduler.view import TimeExpandedView

    problem = load_problem(name)
    sub = problem.subproblems[0]
    view = TimeExpandedView(problem, sub)
    first = _solve_at(view, start_t, _Clock(600, None), 1, seed, None)
    if first.routes is None:
        raise SystemExit(f"no legal start with T <= {start_t}: {first.log}")
    routes = first.routes
    src = np.array([d.source for d in view.droplets])
    rng = np.random.default_rng(seed)
    rows = []
    for k in (2, 4, 6, 8):
        for _ in range(3):
            arr = {d: len(r) - 1 for d, r in routes.items()}
            anchor = max(arr, key=arr.get)
            near = np.abs(src - src[anchor]).sum(axis=1) + rng.random(len(src))
            free = sorted(np.argsort(near)[:k].tolist())
            wall = time.perf_counter()
            got = repair_result(problem, sub, routes, free, time_limit=limit, seed=seed, view=view)
            wall = time.perf_counter() - wall
            new = got.routes or routes
            legal = not validate_subproblem(
                problem,
                sub,
                [
                    DropletRoute(o.net.name, o.source, o.sink, new[d])
                    for d, o in enumerate(view.droplets)
                ],
            )
            before = (max(arr[d] for d in free), sum(arr[d] for d in free))
            after = (max(len(new[d]) - 1 for d in free), sum(len(new[d]) - 1 for d in free))
            rows.append(
                {
                    "freed": k,
                    "states": got.states,
                    "status": got.status,
                    "work": round(got.work, 3),
                    "wall": round(wall, 2),
                    "before": before,
                    "after": after,
                    "valid": legal,
                }
            )
            print(rows[-1], flush=True)
            routes = new
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the tables; write the JSON and the markdown."""
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--only",
        nargs="+",
        default=["assays", "suite1", "suite2"],
        help="groups (assays, suite1, suite2) or benchmark names",
    )
    ap.add_argument("--assay-limit", type=float, default=20.0, help="det s per assay subproblem")
    ap.add_argument("--suite-limit", type=float, default=100.0, help="det s per Suite file")
    ap.add_argument(
        "--cells-limit",
        type=float,
        default=10.0,
        help="det s for the fewest-cells solve at the optimal T (0: skip)",
    )
    ap.add_argument("--strategy", choices=("deepening", "direct"), default="deepening")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--hint", choices=("astar", "lns"), default=None,
                    help="start from the A* + LNS routes or the default solver's (IACA + LNS)")
    ap.add_argument("--mem-limit", type=float, default=8e9, help="bytes of address space")
    ap.add_argument("-o", "--output", default=str(OUT))
    ap.add_argument("--table", action="store_true", help="print the tables of the JSON; no run")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--repair", metavar="NAME", help="the exact-repair benchmark on NAME")
    ap.add_argument("--repair-start", type=int, default=52, help="T of the legal start")
    ap.add_argument("--repair-limit", type=float, default=2.0, help="det s per repair")
    args = ap.parse_args(argv)
    if args.child:
        return child(args.child, args)
    if args.repair:
        head = f"# CP-SAT repair on {args.repair}; seed {args.seed}; {machine()}"
        print(head, flush=True)
        rows = repair_bench(args.repair, args.repair_start, args.repair_limit, args.seed)
        md = [
            head,
            "",
            "| freed droplets | states | status | det s | wall s | (latest, sum) before -> after "
            "| valid |",
            "|---|---|---|---|---|---|---|",
        ]
        md += [
            f"| {r['freed']} | {r['states']} | {r['status']} | {r['work']:.2f} | {r['wall']:.2f} | "
            f"{tuple(r['before'])} -> {tuple(r['after'])} | {r['valid']} |"
            for r in rows
        ]
        out = Path(args.output).with_name("cpsat_repair")
        atomic_write_text(out.with_suffix(".json"), json.dumps({"machine": head, "rows": rows}))
        atomic_write_text(out.with_suffix(".md"), "\n".join(md) + "\n")
        print("\n".join(md[2:]))
        return 0

    path = Path(args.output)
    data = json.loads(path.read_text()) if path.exists() else {"runs": {}}
    if args.table:
        print(tables(data["runs"]), end="")
        atomic_write_text(path.with_suffix(".md"), tables(data["runs"]))
        return 0

    names: list[str] = []
    for item in args.only:
        names += GROUPS.get(item, [item])
    settings = {
        "time_limit_assay": args.assay_limit,
        "time_limit_suite": args.suite_limit,
        "cells_limit": args.cells_limit,
        "strategy": args.strategy,
        "workers": args.workers,
        "seed": args.seed,
        "hint": args.hint,
        "mem_limit": args.mem_limit,
        "ortools": ortools.__version__,
    }
    print(f"# CP-SAT optimum; {settings}; {machine()}", flush=True)
    child_argv = [a for a in argv if a != "--table"]
    done: dict = {}
    for name in names:
        before = machine()
        run = run_isolated(name, args, child_argv)
        run.update(
            {
                "machine": before,
                "machine_after": machine(),
                "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                "settings": settings,
            }
        )
        done[name] = run
        data["runs"][name] = run
        line = case_row(name, run) if len(run["subproblems"]) == 1 else summary_row(name, run)
        print(line, flush=True)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(data, indent=1) + "\n")
        atomic_write_text(path.with_suffix(".md"), tables(data["runs"]))
    print(tables(done), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
