"""Measure the prioritised A* router on the bundled benchmarks; print markdown tables.

Every solution is checked by :func:`dmfb.validate.validate` before it counts. Run from the
repository root::

    python benchmarks/sched_astar.py            # the four assays, Suite I and Suite II
    python benchmarks/sched_astar.py --quick    # the four assays only

Prints the seed, the time limit and the machine with the tables. The peer's figures (an
evolutionary router, ``../shared/benchmarks/dmfb/peers.md``) stand beside ours; note that
in its files a droplet leaves the chip at its sink, a looser rule than ours (it stays); the
figures are copied in ``benchmarks/data/peers.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

from dmfb.io import bundled_names, load_problem
from dmfb.metrics import benchmark_metrics
from dmfb.validate import ILLEGAL_RULES, validate
from scheduler import route

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import cpsat_optima as cpsat_runs  # noqa: E402
from _common import machine  # noqa: E402

ASSAYS = ("in-vitro_1", "in-vitro_2", "protein_1", "protein_2")
HERE = Path(__file__).parent


def peers() -> dict:
    """The peer's figures per benchmark (``benchmarks/data/peers.json``): assays ``max_T``,
    ``avg_T``, ``cells``; suites ``best_T`` of 30 runs and ``s_per_run``."""
    return json.loads((HERE / "data" / "peers.json").read_text())["peers"]


def cpsat_optima(name: str) -> dict[int, int]:
    """Proven CP-SAT optima of the latest arrival per subproblem, where
    ``benchmarks/results/cpsat_optimum.json`` (written by ``cpsat_optimum.py``) has them."""
    run = cpsat_runs().get(name)
    if not run:
        return {}
    return {s["index"]: s["T"] for s in run["subproblems"] if s.get("T_proven")}


def run_one(name: str, seed: int, time_limit: float | None):
    """Route, validate and measure one benchmark; returns (metrics, violations, wall s)."""
    problem = load_problem(name)
    t0 = time.perf_counter()
    sol = route(problem, router="astar", seed=seed, time_limit=time_limit)
    wall = time.perf_counter() - t0
    bad = [v for v in validate(problem, sol) if v.rule in ILLEGAL_RULES]
    return benchmark_metrics(sol, problem), bad, wall, problem


def assay_table(seed: int, time_limit: float | None, peer: dict) -> None:
    """The four assays: one row each."""
    print(
        "| assay | routed within T | sum latest T | max latest T | distinct cells "
        "| sum cells | CPU s | valid | at CP-SAT optimum (sum of optima) "
        "| peer max T / mean T / cells |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in ASSAYS:
        m, bad, _, problem = run_one(name, seed, time_limit)
        within = sum(
            1
            for s in m.per_subproblem
            if s.routed
            and s.latest_arrival is not None
            and s.latest_arrival <= (problem.timing_constraint or 10**9)
        )
        pm = peer[name]
        opt = cpsat_optima(name)
        ours = {x.index: x.latest_arrival for x in m.per_subproblem if x.routed}
        at_opt = (
            f"{sum(1 for k, v in opt.items() if ours.get(k) == v)}/{len(opt)} ({sum(opt.values())})"
            if opt
            else "-"
        )
        print(
            f"| {name} | {within}/{m.subproblems} | {m.latest_arrival_sum} | "
            f"{m.latest_arrival_max} | {m.used_cells_distinct} | {m.used_cells_sum} | "
            f"{m.cpu_time:.2f} | {'yes' if not bad else f'NO ({len(bad)})'} | {at_opt} | "
            f"{pm['max_T']} / {pm['avg_T']} / {pm['cells']} |"
        )


def suite_table(suite: str, seed: int, time_limit: float | None, peer: dict) -> None:
    """One row per case of ``suite`` ("suite1" or "suite2")."""
    print(f"\n| {suite} case | routed | latest T | cells | CPU s | valid | peer best T "
          "| peer s/run |")
    print("|---|---|---|---|---|---|---|---|")
    total_cpu = worst = 0.0
    for name in [n for n in bundled_names() if n.startswith(suite + "/")]:
        m, bad, _, _ = run_one(name, seed, time_limit)
        total_cpu += m.cpu_time
        worst = max(worst, m.cpu_time)
        pt = peer.get(name, {})
        latest = m.latest_arrival_max if m.all_routed else "FAIL"
        print(
            f"| {name.split('/', 1)[1]} | {'yes' if m.all_routed else 'no'} | {latest} | "
            f"{m.used_cells_sum} | {m.cpu_time:.2f} | {'yes' if not bad else 'NO'} | "
            f"{pt.get('best_T', '-')} | {pt.get('s_per_run', '-')} |"
        )
    print(f"\n{suite}: CPU {total_cpu:.1f} s in all, worst case {worst:.2f} s")


def main() -> None:
    """Print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the four assays only")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=None, help="seconds per subproblem")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    print(
        f"prioritised A* (scheduler.route router='astar'), seed {args.seed}, time limit "
        f"{args.time_limit or 'default'} s per subproblem; {machine()}\n"
    )
    peer = peers()
    assay_table(args.seed, args.time_limit, peer)
    if not args.quick:
        for suite in ("suite1", "suite2"):
            suite_table(suite, args.seed, args.time_limit, peer)


if __name__ == "__main__":
    main()
