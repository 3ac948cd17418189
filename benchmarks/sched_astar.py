"""Measure the prioritised A* router on the bundled benchmarks; print markdown tables.

Every solution is checked by :func:`dmfb.validate.validate` before it counts. Run from the
repository root::

    python benchmarks/sched_astar.py            # the four assays, Suite I and Suite II
    python benchmarks/sched_astar.py --quick    # the four assays only

Prints the seed, the time limit and the machine with the tables. The peer's figures (an
evolutionary router, ``../shared/benchmarks/dmfb/peers.md``) stand beside ours; note that
in its files a droplet leaves the chip at its sink, a looser rule than ours (it stays).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings
from pathlib import Path

from dmfb.io import bundled_names, load_problem
from dmfb.metrics import benchmark_metrics
from dmfb.validate import ILLEGAL_RULES, validate
from scheduler import route

ASSAYS = ("in-vitro_1", "in-vitro_2", "protein_1", "protein_2")
PEER_ASSAYS = {  # latest arrival max / mean per subproblem / distinct cells
    "in-vitro_1": (18, 11.82, 176),
    "in-vitro_2": (16, 10.0, 147),
    "protein_1": (24, 15.30, 395),
    "protein_2": (20, 9.51, 166),
}
PEER_SUITE = {  # best latest arrival of 30 runs / seconds per run
    "test_12_12_1": (29, 63), "test_12_12_2": (30, 86), "test_12_12_3": (39, 97),
    "test_12_12_4": (23, 80), "test_16_16_1": (28, 360), "test_16_16_2": (32, 389),
    "test_16_16_3": (37, 368), "test_16_16_4": (28, 341), "test_16_16_5": (35, 563),
    "test_16_16_6": (42, 444), "test_24_24_1": (51, 3738), "test_24_24_2": (42, 3501),
    "test_24_24_3": (46, 3686), "test_24_24_4": (69, 3880), "test_24_24_5": (62, 4527),
    "test_24_24_6": (56, 4609), "test_32_32_1": (75, 14501), "test_32_32_2": (92, 15861),
    "test_32_32_3": (72, 16200), "test_32_32_4": (81, 13500), "test_32_32_5": (70, 11912),
    "benchmark_1_minsik": (15, 14.3), "benchmark_2_minsik": (13, 12.1),
    "benchmark_3_minsik": (21, 26.6), "benchmark_4_minsik": (28, 42.0),
    "benchmark_5_minsik": (38, 100.7), "benchmark_6_minsik": (43, 96.2),
    "benchmark_7_minsik": (35, 119.7), "benchmark_8_minsik": (35, 99.8),
    "benchmark_9_minsik": (85, 415.5), "benchmark_10_minsik": (78, 7422),
}  # fmt: skip


def cpsat_optima(name: str) -> dict[int, int]:
    """Proven CP-SAT optima of the latest arrival per subproblem, where
    ``benchmarks/results/cpsat_optimum.json`` (written by ``cpsat_optimum.py``) has them."""
    path = Path(__file__).with_name("results") / "cpsat_optimum.json"
    if not path.exists():
        return {}
    run = json.loads(path.read_text()).get("runs", {}).get(name)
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


def main() -> None:
    """Print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the four assays only")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=None, help="seconds per subproblem")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    cpu = platform.processor() or platform.machine()
    print(
        f"prioritised A* (scheduler.route router='astar'), seed {args.seed}, time limit "
        f"{args.time_limit or 'default'} s per subproblem; {cpu}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}\n"
    )
    print(
        "| assay | routed within 20 | sum latest T | max latest T | distinct cells "
        "| sum cells | CPU s | valid | at CP-SAT optimum (sum of optima) "
        "| peer max T / mean T / cells |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in ASSAYS:
        m, bad, _, problem = run_one(name, args.seed, args.time_limit)
        within = sum(
            1
            for s in m.per_subproblem
            if s.routed
            and s.latest_arrival is not None
            and s.latest_arrival <= (problem.timing_constraint or 10**9)
        )
        pm = PEER_ASSAYS[name]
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
            f"{pm[0]} / {pm[1]} / {pm[2]} |"
        )
    if args.quick:
        return
    for suite in ("suite1/", "suite2/"):
        print(
            f"\n| {suite[:-1]} case | routed | latest T | cells | CPU s | valid | peer best T "
            "| peer s/run |"
        )
        print("|---|---|---|---|---|---|---|---|")
        total_cpu = 0.0
        worst = 0.0
        for name in [n for n in bundled_names() if n.startswith(suite)]:
            m, bad, wall, _ = run_one(name, args.seed, args.time_limit)
            total_cpu += m.cpu_time
            worst = max(worst, m.cpu_time)
            case = name.split("/", 1)[1]
            peer = PEER_SUITE.get(case)
            pt, ps = peer if peer else ("-", "-")
            latest = m.latest_arrival_max if m.all_routed else "FAIL"
            print(
                f"| {case} | {'yes' if m.all_routed else 'no'} | {latest} | "
                f"{m.used_cells_sum} | {m.cpu_time:.2f} | {'yes' if not bad else 'NO'} | "
                f"{pt} | {ps} |"
            )
        print(f"\n{suite[:-1]}: CPU {total_cpu:.1f} s in all, worst case {worst:.2f} s")


if __name__ == "__main__":
    main()
