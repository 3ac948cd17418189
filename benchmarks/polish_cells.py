"""Used cells at the optimal latest arrival: the LNS solver's against CP-SAT's fewest.

For each assay and router the default solver (``scheduler.make_solver(router, seed=...)``)
routes every subproblem; each solution is checked by the independent validator, its latest
arrival against its lower bound and against CP-SAT's T (``benchmarks/results/cpsat_optimum.json``),
and its used cells (distinct cells of all routes, the sources and sinks aside) against the
fewest cells CP-SAT found at that T (proven fewest only where its record says ``optimal``),
both summed over the subproblems with a CP-SAT record (all 168 of the four assays').
``--polish 0`` gives the routes before the cell polish (the search stops at the bound).

Usage::

    python benchmarks/polish_cells.py [--seed 0] [--routers iaca astar] [--polish N]
        [assay ...]

Prints one line per assay and router (cells, CP-SAT's, the gap, T, CPU seconds of the solves)
and the machine it ran on.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import cpsat_optima, machine  # noqa: E402

from dmfb.io import load_problem  # noqa: E402
from dmfb.metrics import subproblem_metrics  # noqa: E402
from dmfb.validate import validate_subproblem  # noqa: E402
from scheduler import make_solver  # noqa: E402

ASSAYS = ("in-vitro_1", "in-vitro_2", "protein_1", "protein_2")


def measure(name: str, router: str, seed: int, polish: int | None) -> dict:
    """Route assay ``name`` and compare it with CP-SAT's record: a dict of the figures."""
    p = load_problem(name)
    solver = make_solver(router, seed=seed)
    if polish is not None:
        solver.polish = polish
    ref = cpsat_optima().get(name, {}).get("subproblems", [])
    out = {"cells": 0, "cp_cells": 0, "T": 0, "cp_T": 0, "at_bound": 0, "at_cp_T": 0,
           "invalid": 0, "cpu": 0.0, "subs": len(p.subproblems), "per_sub": []}
    for k, sub in enumerate(p.subproblems):
        c0 = time.process_time()
        sol = solver.solve(p, sub)
        out["cpu"] += time.process_time() - c0
        if not sol.routed or validate_subproblem(p, sub, sol.droplets):
            out["invalid"] += 1
            continue
        cells = subproblem_metrics(sol, sub).used_cells
        out["per_sub"].append(cells)
        out["T"] += sol.latest_arrival
        out["at_bound"] += sol.latest_arrival == sol.bound
        if k < len(ref) and ref[k].get("cells") is not None:
            # Only subproblems with a CP-SAT record count, so the two sums compare alike.
            out["cells"] += cells
            out["cp_cells"] += ref[k]["cells"]
            out["cp_T"] += ref[k]["T"]
            out["at_cp_T"] += sol.latest_arrival == ref[k]["T"]
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the comparison and print it."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("assays", nargs="*", default=list(ASSAYS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--routers", nargs="+", default=["iaca", "astar"])
    ap.add_argument("--polish", type=int, default=None,
                    help="the LNS's polish (default: the solver's own; 0: no cell polish)")
    ap.add_argument("--per-sub", action="store_true", help="also print the cells per subproblem")
    args = ap.parse_args(argv)
    polish = "default" if args.polish is None else args.polish
    print(f"# polish_cells seed {args.seed}, polish {polish}; {machine()}")
    print("| assay | router | cells | CP-SAT fewest | gap | T (CP-SAT's) | at the bound | "
          "CPU s |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.assays:
        for router in args.routers:
            m = measure(name, router, args.seed, args.polish)
            gap = 100.0 * (m["cells"] - m["cp_cells"]) / m["cp_cells"] if m["cp_cells"] else 0
            bad = f", {m['invalid']} invalid" if m["invalid"] else ""
            print(f"| {name} | {router} | {m['cells']} | {m['cp_cells']} | {gap:+.1f}% | "
                  f"{m['T']} ({m['cp_T']}; {m['at_cp_T']} of {m['subs']} equal) | "
                  f"{m['at_bound']} of {m['subs']}{bad} | {m['cpu']:.2f} |", flush=True)
            if args.per_sub:
                print(f"<!-- {name} {router} cells per subproblem: {m['per_sub']} -->")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
