"""IACA on random maps it was never tuned on: gap of L + T to the exact optimum, per preset.

Draws maps of two kinds -- ``blocky`` (separate rectangular blocks one free cell apart, like the
paper's figures; :func:`aco.mapgen.block_map`) and ``scattered`` (single obstacle cells;
:func:`aco.mapgen.scattered_map`) -- for each size, with obstacle densities drawn uniformly
from 10-35 % (``--maps`` maps per size and kind), start top-left and goal bottom-right, redrawn
until the goal is reachable. The map seeds come from ``--map-seed`` (default fixed, so two runs
give the same maps) or, with ``--fresh``, from the operating system's entropy (printed and
saved, so a fresh run can be repeated). Each preset runs with seeds 0-4 (``--seeds``); the
``paper`` preset is IACA as printed, ``robust`` the default. Two ablations of the default run
on the sizes up to 100 (``--no-ablation`` skips them): ``robust, no pheromone`` (alpha = 0:
the ants ignore tau, so every iteration is an independent restart with the same local search)
and ``robust, no local search``.

Reported per preset and size: the gap of S = L + T to the exact minimum S*
(:func:`aco.exact.min_score_path`) in percent -- mean, 95th percentile, worst --, the gap of L
to the shortest length L*, the mean turns against those of the min-S path, failed runs (no
path), iterations run and the time per run (wall and process CPU; the machine and its load
are printed). Results go to ``benchmarks/results/aco_robustness.{md,json}`` (``--out``).

The runs are a campaign on :mod:`scheduler.campaign` (one task per variant, map and seed):
an embedded Dask ``LocalCluster`` by default, ``--workers N``, ``--scheduler tcp://HOST:PORT``,
``--workers 0`` one run after another; ``--compare FILE.json`` checks every run's figures
against an earlier run's.

Usage: ``python benchmarks/aco_robustness.py [--fresh] [--sizes 20 30 50 100 200]
[--seeds 5] [--maps 2] [--presets robust paper] [--paper-max-size 100] [--workers N]``.
"""

from __future__ import annotations

import argparse
import json
import secrets
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from aco.exact import min_score_path, shortest_path
from aco.grid import environment
from aco.mapgen import block_map, scattered_map
from dmfb.io import atomic_write_text

sys.path.insert(0, str(Path(__file__).parent))
from _common import campaign_options, machine, plan_campaign_results  # noqa: E402

DEFAULT_MAP_SEED = 9_2026


def draw_map(size: int, kind: str, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """One reachable map of ``kind`` with a density drawn from [0.10, 0.35]; (grid, density)."""
    while True:
        density = float(rng.uniform(0.10, 0.35))
        if kind == "blocky":
            grid = block_map(size, density, max(3, size // 10), rng)
        else:
            grid = scattered_map(size, density, rng)
        if np.isfinite(environment(grid).field[0]):
            return grid, density


def variants(sizes: list[int], presets: list[str], paper_max: int, ablation: bool):
    """(label, IACA parameters, sizes it runs on)."""
    out = []
    for p in presets:
        on = [s for s in sizes if p != "paper" or s <= paper_max]
        out.append((p, {"preset": p}, on))
    if ablation and "robust" in presets:
        small = [s for s in sizes if s <= 100]
        out.append(("robust, no pheromone (alpha=0)", {"alpha": 0.0}, small))
        out.append(("robust, no local search", {"local_search": False}, small))
    return out


def map_name(m: dict) -> str:
    """A drawn map's name in the campaign rows."""
    return f"{m['kind']}{m['size']}_{m['index']}"


def plan_runs(maps: list[dict], plan: list, seeds: list[int], workers: int | None,
              scheduler: str | None) -> tuple[dict, str]:
    """Every (variant, map, seed) run as one campaign task: the results by (variant, map
    name, seed) and the engine's name."""
    from scheduler.campaign import plan_tasks

    tasks = []
    for label, params, on in plan:
        for m in maps:
            if m["size"] in on:
                grid = m["grid"].astype(np.int8)
                tasks += plan_tasks([(map_name(m), grid)], [("iaca", params, label)], seeds)
    rows, engine = plan_campaign_results(tasks, workers, scheduler, "aco_robustness_")
    out = {(row["label"], row["problem"], row["seed"]): (r, row.get("plan_cpu_s"))
           for row, r in rows}
    return out, engine


def pct(values: list[float], q: float) -> float:
    """The q-th percentile (linear interpolation), 0 for an empty list."""
    return float(np.percentile(values, q)) if values else 0.0


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print and write its table; returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--fresh", action="store_true", help="new map seeds (from os entropy)")
    ap.add_argument("--map-seed", type=int, default=DEFAULT_MAP_SEED)
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 30, 50, 100, 200])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--maps", type=int, default=2, help="maps per size and kind")
    ap.add_argument("--presets", nargs="+", default=["robust", "paper"])
    ap.add_argument("--paper-max-size", type=int, default=100)
    ap.add_argument("--no-ablation", action="store_true")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    campaign_options(
        ap, "run", "check every run's S, L, T, iterations and stop against an earlier "
        "aco_robustness.json (exit 1 if not)"
    )
    args = ap.parse_args(argv)
    map_seed = secrets.randbits(32) if args.fresh else args.map_seed
    start_machine = machine()
    print(f"machine at start: {start_machine}; map seed {map_seed}", flush=True)
    t_all = time.perf_counter()
    rng = np.random.default_rng(map_seed)
    maps = []
    for size in args.sizes:
        for kind in ("blocky", "scattered"):
            for i in range(args.maps):
                grid, density = draw_map(size, kind, rng)
                goal = (size - 1, size - 1)
                t = time.perf_counter()
                opt = min_score_path(grid, (0, 0), goal)
                t_exact = time.perf_counter() - t
                sp = shortest_path(grid, (0, 0), goal)
                maps.append(dict(
                    size=size, kind=kind, index=i, density=round(float(grid.mean()), 4),
                    drawn_density=round(density, 4), grid=grid, S_opt=opt.score,
                    T_opt=opt.turns, L_opt=sp.length, exact_s=t_exact,
                ))
    print(f"{len(maps)} maps drawn", flush=True)
    seeds = list(range(args.seeds))
    runs = []
    plan = variants(args.sizes, args.presets, args.paper_max_size, not args.no_ablation)
    got, engine = plan_runs(maps, plan, seeds, args.workers, args.scheduler)
    for label, _params, on in plan:
        for m in maps:
            if m["size"] not in on:
                continue
            for seed in seeds:
                r, cpu = got[label, map_name(m), seed]
                ok = bool(r.path)
                runs.append(dict(
                    variant=label, size=m["size"], kind=m["kind"], map=m["index"], seed=seed,
                    failed=not ok, S=r.score if ok else None, L=r.length if ok else None,
                    T=r.turns if ok else None,
                    gap_S=100 * (r.score / m["S_opt"] - 1) if ok else None,
                    gap_L=100 * (r.length / m["L_opt"] - 1) if ok else None,
                    iterations=r.iterations, converged=r.converged_iteration,
                    stop_reason=r.stop_reason, wall_s=r.elapsed_s, cpu_s=cpu,
                ))
        print(f"{label}: {sum(1 for x in runs if x['variant'] == label)} runs", flush=True)
    rows = []
    for label, _params, on in plan:
        for size in [*on, "all"]:
            sel = [
                x for x in runs
                if x["variant"] == label and (size == "all" or x["size"] == size)
            ]
            if not sel:
                continue
            good = [x for x in sel if not x["failed"]]
            gs = [x["gap_S"] for x in good]
            gl = [x["gap_L"] for x in good]
            msel = [m for m in maps if size == "all" or m["size"] == size]
            rows.append(dict(
                variant=label, size=size, runs=len(sel), failed=len(sel) - len(good),
                gap_S_mean=statistics.mean(gs) if gs else None, gap_S_p95=pct(gs, 95),
                gap_S_worst=max(gs) if gs else None,
                gap_L_mean=statistics.mean(gl) if gl else None,
                turns_mean=statistics.mean(x["T"] for x in good) if good else None,
                turns_opt_mean=statistics.mean(m["T_opt"] for m in msel),
                iterations_mean=statistics.mean(x["iterations"] for x in sel),
                wall_s_mean=statistics.mean(x["wall_s"] for x in sel),
                cpu_s_mean=statistics.mean(x["cpu_s"] for x in sel),
                exact_s_mean=statistics.mean(m["exact_s"] for m in msel),
            ))
    end_machine = machine()
    total = time.perf_counter() - t_all
    same = True
    if args.compare:
        same = _compare(runs, Path(args.compare))

    def f(v, spec=".2f"):
        return "-" if v is None else format(v, spec)

    header = (
        "| variant | size | runs | failed | S gap mean % | S gap p95 % | S gap worst % "
        "| L gap mean % | turns (opt) | iterations | s per run (CPU) | exact s |"
    )
    lines = [header, "|" + "---|" * 12]
    for r in rows:
        lines.append(
            f"| {r['variant']} | {r['size']} | {r['runs']} | {r['failed']} | "
            f"{f(r['gap_S_mean'])} | {f(r['gap_S_p95'])} | {f(r['gap_S_worst'])} | "
            f"{f(r['gap_L_mean'])} | {f(r['turns_mean'], '.1f')} ({r['turns_opt_mean']:.1f}) | "
            f"{r['iterations_mean']:.0f} | {r['wall_s_mean']:.2f} ({r['cpu_s_mean']:.2f}) | "
            f"{r['exact_s_mean']:.2f} |"
        )
    densities = ", ".join(f"{m['size']} {m['kind'][0]} {m['density']:.0%}" for m in maps)
    text = "\n".join([
        "# IACA robustness: random maps, gap to the exact optimum",
        "",
        f"Map seed {map_seed}{' (--fresh)' if args.fresh else ''}; {len(maps)} maps "
        f"({args.maps} per size and kind: blocky and scattered, densities drawn from 10-35 %; "
        f"actual: {densities}); seeds {seeds[0]}-{seeds[-1]} per map and variant; start "
        "top-left, goal bottom-right, 8-connected, no corner cutting, x = y = 1. S gap = "
        "S / S* - 1 with S* the exact minimum of L + T; L gap = L / L* - 1 with L* the "
        "shortest length. 'turns (opt)': mean turns of the runs (of the min-S paths). "
        "'iterations': mean iterations run (the robust preset stops after 30 without a "
        "better path). Times: wall seconds per run (process CPU seconds), on a shared "
        "machine; 'exact s': the exact min-S search per map.",
        "",
        *lines,
        "",
        f"Machine at start: {start_machine}.  ",
        f"Machine at end: {end_machine}.  ",
        f"Run on: {engine}.  ",
        f"Total wall time {total:.0f} s.",
        "",
    ])
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "aco_robustness.md", text)
    for m in maps:
        m["grid"] = ["".join("1" if v else "0" for v in row) for row in m["grid"]]
    data = dict(map_seed=map_seed, fresh=args.fresh, seeds=seeds, machine_start=start_machine,
                machine_end=end_machine, total_s=total, summary=rows, runs=runs, maps=maps)
    atomic_write_text(args.out / "aco_robustness.json", json.dumps(data, indent=1))
    return 0 if same else 1


RESULT_KEYS = ("failed", "S", "L", "T", "iterations", "converged", "stop_reason")


def _compare(runs: list[dict], path: Path) -> bool:
    """Print whether every run's figures (times aside) equal those of ``path``'s runs."""
    old = json.loads(path.read_text())["runs"]

    def key(x: dict) -> tuple:
        return (x["variant"], x["size"], x["kind"], x["map"], x["seed"])

    before = {key(x): x for x in old}
    diff = [key(x) for x in runs
            if key(x) not in before or any(before[key(x)][f] != x[f] for f in RESULT_KEYS)]
    if diff:
        print(f"{len(diff)} of {len(runs)} runs differ from {path}, e.g. {diff[:3]}")
        return False
    print(f"runs identical to {path} (times aside): {len(runs)} of {len(runs)}")
    return True


if __name__ == "__main__":
    sys.exit(main())
