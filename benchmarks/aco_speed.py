"""Speed of single-robot IACA (both presets) beside the exact solver, on 50x50 to 200x200.

Maps: the bundled ``paperlike_50x50`` and blocky maps of 20 % density of the sizes in
``--sizes`` above 50 (:func:`aco.mapgen.block_map`, seed = the size; reachable). Per map and
preset: 50 ants x at most 200 iterations (the robust preset stops after 30 iterations without a
better path, which is part of its speed), seeds 0-2 (``--seeds``): wall and process CPU time per
run, iterations run, the gap of S = L + T to the exact minimum, and the exact min-S search's
time (one run; :func:`aco.exact.min_score_path`). The paper preset runs up to 100x100
(``--paper-max-size``). Targets (issue 9): robust <= 0.3 s on 50x50, <= 1.5 s on 100x100,
<= 5 s on 200x200. The machine is shared: its load is printed before and after; CPU time is less
sensitive to it than wall time. ``--profile`` adds a cProfile summary of one robust run on
50x50.

Usage: ``python benchmarks/aco_speed.py [--sizes 50 100 200] [--seeds 3] [--profile]``.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import sys
import time

import numpy as np

from aco.exact import min_score_path
from aco.grid import environment, load_map
from aco.iaca import IACA
from aco.mapgen import block_map

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from table1 import machine  # noqa: E402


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
    """Print the timings; returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--paper-max-size", type=int, default=100)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args(argv)
    print(f"machine at start: {machine()}")
    print("| map | preset | s per run, wall (CPU) | iterations | S gap % | exact min-S s |")
    print("|---|---|---|---|---|---|")
    for size in args.sizes:
        name, grid = speed_map(size)
        goal = (size - 1, size - 1)
        opt = min_score_path(grid, (0, 0), goal)
        for preset in ("robust", "paper"):
            if preset == "paper" and size > args.paper_max_size:
                continue
            wall, cpu, its, gaps, fails = [], [], [], [], 0
            for seed in range(args.seeds):
                t, c = time.perf_counter(), time.process_time()
                r = IACA(preset=preset).plan(grid, seed=seed)
                wall.append(time.perf_counter() - t)
                cpu.append(time.process_time() - c)
                its.append(r.iterations)
                if r.path:
                    gaps.append(100 * (r.score / opt.score - 1))
                else:
                    fails += 1
            gap = f"{round(statistics.mean(gaps), 2) + 0.0:.2f}" if gaps else "-"  # no "-0.00"
            if fails:
                gap += f" ({fails} failed)"
            print(f"| {name} | {preset} | {statistics.mean(wall):.2f} "
                  f"({statistics.mean(cpu):.2f}) | {statistics.mean(its):.0f} | {gap} | "
                  f"{opt.elapsed_s:.2f} |", flush=True)
    print(f"seeds 0-{args.seeds - 1}; machine at end: {machine()}")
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
