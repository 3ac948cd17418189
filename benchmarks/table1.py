"""Reproduce the paper's Table 1: AS, ACS and IACA, 10 runs each, on 20x20, 30x30 and 50x50 maps.

Runs every algorithm with the paper's settings (m = 50 ants, NC_max = 200, alpha = 1, beta = 6,
rho = 0.1, Q = 10, x = y = 1) for seeds 0-9 on the bundled maps ``g20_classic_weilei001``,
``paperlike_30x30`` and ``paperlike_50x50`` (start top-left, goal bottom-right, no corner
cutting), and writes to ``benchmarks/results/``:

* ``table1.md`` -- Table 1's columns (optimal = best of the 10 runs, average path length,
  minimum number of iterations, turns of the optimal path) plus the exact optimum (shortest L,
  its fewest turns, min S), each algorithm's gap to it, and the time per run;
* ``table1.json`` -- every run's numbers;
* ``fig_20x20.png``, ``fig_30x30.png``, ``fig_50x50.png`` -- paths, turns and convergence
  curves of AS, ACS and IACA (seed 0), like the paper's Figures 4-6.

Each baseline runs twice: with the paper's ``eta = 1/d_ij`` ("distance") and with the
goal-distance heuristic of published codes ("goal"); the row names say which. IACA runs with
its two presets: ``paper`` (the algorithm as printed, every arrived ant deposits, eq. (5)) and
``robust``, the default of ``dmfb plan``: our improvement, not the paper's algorithm (the
obstacle-aware distance field in the direction term, circular turn labels, iteration-best
deposit, the path-straightening local search, and an early stop after 30 iterations without a
better path; see ``aco.iaca``). Its 'min iterations' counts from the first iteration, like the
others', and its time includes the local search.

The runs are a campaign on :mod:`scheduler.campaign` (one plan task per map, algorithm and
seed): by default on an embedded Dask ``LocalCluster`` with one worker per core, ``--workers N``
for N workers, ``--scheduler tcp://HOST:PORT`` on an existing cluster, ``--workers 0`` one run
after another without Dask. Each run depends on its seed only, so every figure but the times is
the same on any number of workers (``--compare FILE.json`` checks a run against an earlier
``table1.json``). The paper's figures are read from ``benchmarks/data/paper_table1.json``.

Usage: ``python benchmarks/table1.py [--seeds 10] [--iterations 200] [--out DIR] [--workers N]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from aco import PLANNERS
from aco.exact import fewest_turns_shortest, min_score_path, shortest_path
from aco.grid import default_endpoints, load_map
from aco.result import PlanResult
from dmfb.io import atomic_write_text

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import campaign_options, machine, plan_campaign_results  # noqa: E402

MAPS = [
    ("20x20", "g20_classic_weilei001"),
    ("30x30", "paperlike_30x30"),
    ("50x50", "paperlike_50x50"),
]


def paper_table(path: Path = HERE / "data" / "paper_table1.json") -> dict:
    """The paper's Table 1 (its own, unpublished maps): ``{(map, algorithm): (optimal L,
    average L, min iterations, turns of optimal)}``, copied from ``../shared/paper.md``."""
    doc = json.loads(path.read_text())
    return {
        (r["map"], r["algorithm"]): (
            r["optimal_length"],
            r["average_length"],
            r["min_iterations"],
            r["turns_of_optimal"],
        )
        for r in doc["rows"]
    }


def algorithm_specs(n_iterations: int) -> list[tuple[str, str, str, dict]]:
    """(row name, paper row, campaign planner name, constructor parameters) per variant."""
    common = dict(n_ants=50, n_iterations=n_iterations, alpha=1.0, beta=6.0, rho=0.1, Q=10.0)
    return [
        ("AS (eta=1/d_ij)", "AS", "as", dict(heuristic="distance", **common)),
        ("AS (eta=1/d_jg)", "AS", "as", dict(heuristic="goal", **common)),
        ("ACS (eta=1/d_ij)", "ACS", "acs", dict(heuristic="distance", **common)),
        ("ACS (eta=1/d_jg)", "ACS", "acs", dict(heuristic="goal", **common)),
        ("IACA (preset paper)", "IACA", "iaca", dict(preset="paper", n_iterations=n_iterations)),
        # ours, not the paper's: the default preset (distance field, local search, patience)
        ("IACA (preset robust)", "IACA", "iaca", dict(preset="robust", n_iterations=n_iterations)),
    ]


def algorithms(n_iterations: int):
    """(row name, paper row, planner) for every algorithm variant of the table."""
    return [
        (row, paper_row, PLANNERS[name](**params))
        for row, paper_row, name, params in algorithm_specs(n_iterations)
    ]


def plan_campaign(
    maps: list[str],
    seeds: list[int],
    n_iterations: int,
    *,
    workers: int | None,
    scheduler: str | None,
) -> tuple[dict[tuple[str, str], list[PlanResult]], str]:
    """Every (map, algorithm row) run for every seed as one campaign; the results in seed
    order and the engine's name."""
    from scheduler.campaign import plan_tasks

    solvers = [(name, params, row) for row, _, name, params in algorithm_specs(n_iterations)]
    tasks = [t for m in maps for t in plan_tasks([m], solvers, seeds)]
    rows, engine = plan_campaign_results(tasks, workers, scheduler, "table1_")
    out: dict[tuple[str, str], list[PlanResult]] = {}
    for row, r in rows:
        out.setdefault((row["problem"], row["label"]), []).append(r)
    return out, engine


def main(argv: list[str] | None = None) -> int:
    """Run the table; returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--iterations", type=int, default=200)
    ap.add_argument("--maps", nargs="*", default=[m[0] for m in MAPS])
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    ap.add_argument("--no-figures", action="store_true")
    campaign_options(
        ap, "run", "check every run's figures (all but times) against an earlier table1.json"
    )
    args = ap.parse_args(argv)
    paper_figures = paper_table()
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = list(range(args.seeds))
    start_machine = machine()
    print(f"machine at start: {start_machine}", flush=True)
    runs: dict = {}
    rows: list[str] = []
    t_all = time.perf_counter()
    chosen = [(size, name) for size, name in MAPS if size in args.maps]
    planned, engine = plan_campaign(
        [name for _, name in chosen],
        seeds,
        args.iterations,
        workers=args.workers,
        scheduler=args.scheduler,
    )
    print(f"runs on: {engine}", flush=True)
    for size, name in chosen:
        grid = load_map(name)
        start, goal = default_endpoints(grid)
        sp = shortest_path(grid, start, goal)
        ft = fewest_turns_shortest(grid, start, goal)
        ms = min_score_path(grid, start, goal)
        # best of 5 repetitions: the exact searches take milliseconds, noise matters
        t_exact = {}
        for label, fn in (
            ("A*", shortest_path),
            ("fewest turns", fewest_turns_shortest),
            ("min S", min_score_path),
        ):
            t_exact[label] = min(fn(grid, start, goal).elapsed_s for _ in range(5))
        runs[size] = {
            "map": name,
            "exact": {
                "shortest_length": sp.length,
                "fewest_turns_of_shortest": ft.turns,
                "min_score": ms.score,
                "min_score_length": ms.length,
                "min_score_turns": ms.turns,
                "time_ms": {k: v * 1e3 for k, v in t_exact.items()},
            },
            "algorithms": {},
        }
        print(
            f"{size} {name}: L* {sp.length:.2f} (fewest turns {ft.turns}), S* {ms.score:.2f} "
            f"(L {ms.length:.2f}, T {ms.turns}); exact ms: "
            + ", ".join(f"{k} {v * 1e3:.1f}" for k, v in t_exact.items()),
            flush=True,
        )
        figure_results = {}
        for row, paper_row, planner in algorithms(args.iterations):
            results = planned[(name, row)]
            found = [r for r in results if r.path]
            lengths = [r.length for r in found]
            best = min(found, key=lambda r: (r.length, r.turns)) if found else None
            conv = [r.converged_iteration for r in found]
            times = [r.elapsed_s for r in results]
            entry = {
                "paper_row": paper_row,
                "runs": [
                    {
                        "seed": r.seed,
                        "length": r.length if r.path else None,
                        "turns": r.turns,
                        "score": r.score if r.path else None,
                        "converged_iteration": r.converged_iteration,
                        "iterations": r.iterations,
                        "stop_reason": r.stop_reason,
                        "trapped_ants": r.trapped_ants,
                        "abandoned_ants": r.abandoned_ants,
                        "elapsed_s": r.elapsed_s,
                    }
                    for r in results
                ],
                "params": {k: v for k, v in planner.get_params().items()},
            }
            runs[size]["algorithms"][row] = entry
            if best is None:
                rows.append(
                    f"| {size} | {row} | - | - | - | - | - | - | - | {statistics.mean(times):.2f} |"
                )
                continue
            scores = [r.score for r in found]
            abandoned = statistics.mean(
                r.abandoned_ants / (planner.n_ants * r.iterations) for r in results
            )
            rows.append(
                f"| {size} | {row} | {best.length:.2f} | {statistics.mean(lengths):.2f} | "
                f"{min(conv)} ({statistics.mean(conv):.0f}) | {best.turns} | "
                f"{min(scores):.2f} | {best.length - sp.length:+.2f} | "
                f"{min(scores) - ms.score:+.2f} | {abandoned:.0%} | "
                f"{statistics.mean(times):.2f} |"
            )
            print(rows[-1], flush=True)
            if "1/d_ij" in row or row == "IACA (preset paper)":
                figure_results[paper_row] = results[0]
            elif row == "IACA (preset robust)":
                figure_results["robust IACA"] = results[0]
        rows.append(
            f"| {size} | exact | {sp.length:.2f} | - | - | {ft.turns} | {ms.score:.2f} | "
            f"0 | 0 | - | {sum(t_exact.values()):.3f} |"
        )
        if not args.no_figures:
            from aco.plotting import plan_figure, save_figure

            save_figure(
                plan_figure(grid, figure_results, f"({size})"), args.out / f"fig_{size}.png"
            )
    end_machine = machine()
    total = time.perf_counter() - t_all
    header = [
        "| map | algorithm | optimal L | average L | min iterations (mean) | turns of optimal "
        "| best S | L - L* | S - S* | abandoned ants | s per run |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    paper = [
        "| map | algorithm | optimal L | average L | min iterations | turns of optimal |",
        "|---|---|---|---|---|---|",
    ]
    paper += [
        f"| {m} | {a} | {v[0]:.2f} | {v[1]:.2f} | {v[2]} | {v[3]} |"
        for (m, a), v in paper_figures.items()
    ]
    text = "\n".join(
        [
            "# Table 1, measured",
            "",
            f"Seeds {seeds[0]}-{seeds[-1]}, {args.iterations} iterations, 50 ants, alpha=1, "
            "beta=6, rho=0.1, Q=10, x=y=1 (the robust IACA preset: beta=8, tau_min/tau_max=0.1 "
            "and its other settings, at most that many iterations: it stops after 30 without a "
            "better path); 8-connected without corner cutting; start top-left, "
            "goal bottom-right. 'optimal L' is the best of the runs, 'turns of optimal' the "
            "turns of that path; 'min iterations' the least (mean) iteration at which a run "
            "first found its final best; the 'exact' row gives the shortest length L*, the "
            "fewest turns among shortest "
            "paths and the minimum S* = L + T, and its time in seconds (all three searches). "
            "'abandoned ants' is the mean share of ant walks that did not reach the goal.",
            "",
            *header,
            *rows,
            "",
            f"Runs on: {engine}.  ",
            f"Machine at start: {start_machine}.  ",
            f"Machine at end: {end_machine}.  ",
            f"Total wall time {total:.0f} s.",
            "",
            "## The paper's Table 1 (its own maps, which are not published)",
            "",
            *paper,
            "",
        ]
    )
    atomic_write_text(args.out / "table1.md", text)
    atomic_write_text(args.out / "table1.json", json.dumps(runs, indent=1, default=str))
    print(f"wrote {args.out / 'table1.md'} ({total:.0f} s)")
    if args.compare:
        return compare(runs, json.loads(Path(args.compare).read_text()), args.compare)
    return 0


TIMES = ("elapsed_s",)
"""The per-run keys that measure the machine rather than the search."""


def compare(runs: dict, earlier: dict, where: str = "the earlier run") -> int:
    """Print whether every run (by map, algorithm and seed) equals ``earlier``'s, times aside;
    0 if all do (runs of seeds or maps ``earlier`` lacks are counted as missing)."""
    same = differ = missing = 0
    for size, entry in runs.items():
        for row, alg in entry["algorithms"].items():
            old = earlier.get(size, {}).get("algorithms", {}).get(row)
            by_seed = {r["seed"]: r for r in old["runs"]} if old else {}
            for r in alg["runs"]:
                o = by_seed.get(r["seed"])
                if o is None:
                    missing += 1
                elif {k: v for k, v in r.items() if k not in TIMES} == {
                    k: v for k, v in o.items() if k not in TIMES
                }:
                    same += 1
                else:
                    differ += 1
                    print(f"  differs: {size} {row} seed {r['seed']}")
    print(
        f"runs identical to {where} (times aside): {same} of {same + differ}"
        + (f"; {missing} not in it" if missing else "")
    )
    return 1 if differ or missing else 0


if __name__ == "__main__":
    sys.exit(main())
