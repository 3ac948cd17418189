"""Speed of single-robot IACA (both presets) beside the exact solver, on 50x50 to 200x200.

Maps: the bundled ``paperlike_50x50`` and blocky maps of 20 % density of the sizes in
``--sizes`` above 50 (:func:`aco.mapgen.block_map`, seed = the size; reachable). Per map and
preset: 50 ants x at most 200 iterations (the robust preset stops after 30 iterations without a
better path, which is part of its speed), seeds 0-2 (``--seeds``), each run ``--repeats`` times
(default 3): process CPU time and wall time per run (the median over the repeats of a seed,
then the mean over the seeds; the fastest and slowest single run are given too), iterations run,
the gap of S = L + T to the exact minimum, and the exact min-S search's time (one run;
:func:`aco.exact.min_score_path`). The repeats of a seed must give the same path (checked; a
difference is printed and the script exits 1). The paper preset runs up to 100x100
(``--paper-max-size``). Targets (issue 9): robust <= 0.3 s on 50x50, <= 1.5 s on 100x100,
<= 5 s on 200x200. The machine is shared: its load is printed before and after; CPU time is less
sensitive to it than wall time, but not immune (two cores shared by several jobs). Results go
to ``benchmarks/results/aco_speed.{md,json}`` (``--out``; ``--no-save`` to skip).
``--profile`` adds a cProfile summary of one robust run on 50x50.

Usage: ``python benchmarks/aco_speed.py [--sizes 50 100 200] [--seeds 3] [--repeats 3]
[--profile]``.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from aco.exact import min_score_path
from aco.grid import environment, load_map
from aco.iaca import IACA
from aco.mapgen import block_map
from dmfb.io import atomic_write_text

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402


def speed_map(size: int) -> tuple[str, np.ndarray]:
    """The map of a size: bundled 50x50, else the first reachable 20 % blocky map from seed."""
    if size == 50:
        return "paperlike_50x50", load_map("paperlike_50x50")
    seed = size
    while True:
        grid = block_map(size, 0.20, max(3, size // 10), np.random.default_rng(seed))
        if np.isfinite(environment(grid).field[0]):
            return f"blocky20_{size}x{size} (seed {seed})", grid
        seed += 1


def main(argv: list[str] | None = None) -> int:
    """Print (and save) the timings; returns 0, or 1 if a repeat changed a path."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--paper-max-size", type=int, default=100)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    ap.add_argument("--no-save", action="store_true")
    args = ap.parse_args(argv)
    start_machine = machine()
    lines = [
        f"machine at start: {start_machine}",
        "| map | preset | s per run, CPU (wall) | CPU min-max | iterations | S gap % "
        "| exact min-S s |",
        "|---|---|---|---|---|---|---|",
    ]
    print("\n".join(lines), flush=True)
    rows, same = [], True
    for size in args.sizes:
        name, grid = speed_map(size)
        goal = (size - 1, size - 1)
        opt = min_score_path(grid, (0, 0), goal)
        for preset in ("robust", "paper"):
            if preset == "paper" and size > args.paper_max_size:
                continue
            wall, cpu, all_cpu, its, gaps, fails = [], [], [], [], [], 0
            for seed in range(args.seeds):
                w_s, c_s, paths = [], [], set()
                for _ in range(args.repeats):
                    t, c = time.perf_counter(), time.process_time()
                    r = IACA(preset=preset).plan(grid, seed=seed)
                    w_s.append(time.perf_counter() - t)
                    c_s.append(time.process_time() - c)
                    paths.add(tuple(r.path))
                if len(paths) != 1:
                    same = False
                    print(f"NOT DETERMINISTIC: {name} {preset} seed {seed}", flush=True)
                wall.append(statistics.median(w_s))
                cpu.append(statistics.median(c_s))
                all_cpu += c_s
                its.append(r.iterations)
                if r.path:
                    gaps.append(100 * (r.score / opt.score - 1))
                else:
                    fails += 1
            gap = f"{round(statistics.mean(gaps), 2) + 0.0:.2f}" if gaps else "-"  # no "-0.00"
            if fails:
                gap += f" ({fails} failed)"
            row = dict(map=name, size=size, preset=preset, cpu_s=statistics.mean(cpu),
                       wall_s=statistics.mean(wall), cpu_min_s=min(all_cpu),
                       cpu_max_s=max(all_cpu), iterations=statistics.mean(its),
                       gap_S_mean=statistics.mean(gaps) if gaps else None, failed=fails,
                       exact_s=opt.elapsed_s, cpu_per_seed_s=cpu)
            rows.append(row)
            line = (f"| {name} | {preset} | {row['cpu_s']:.3f} ({row['wall_s']:.2f}) | "
                    f"{row['cpu_min_s']:.3f}-{row['cpu_max_s']:.3f} | "
                    f"{row['iterations']:.0f} | {gap} | {opt.elapsed_s:.2f} |")
            lines.append(line)
            print(line, flush=True)
    end_machine = machine()
    tail = (f"seeds 0-{args.seeds - 1}, {args.repeats} repeats each (CPU: median of the repeats, "
            f"mean over the seeds); repeats identical: {'yes' if same else 'NO'}; "
            f"machine at end: {end_machine}")
    lines.append(tail)
    print(tail)
    if not args.no_save:
        args.out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out / "aco_speed.md", "\n".join(lines) + "\n")
        data = dict(seeds=list(range(args.seeds)), repeats=args.repeats,
                    machine_start=start_machine, machine_end=end_machine,
                    deterministic=same, rows=rows)
        atomic_write_text(args.out / "aco_speed.json", json.dumps(data, indent=1))
    if args.profile:
        grid = load_map("paperlike_50x50")
        prof = cProfile.Profile()
        prof.enable()
        IACA().plan(grid, seed=0)
        prof.disable()
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(8)
        print("\ncProfile of one robust IACA run on 50x50 (tottime: time in the function "
              "itself, numpy ufuncs included):")
        print("\n".join(out.getvalue().splitlines()[:24]))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
