"""Speed of the single-robot planners: IACA with the paper's settings and the exact references.

Prints, for the bundled 20x20, 30x30 and 50x50 maps, the wall and CPU time of IACA (50 ants, 200
iterations; seeds 0-2) and of the three exact searches (best of 5), then a cProfile summary of
one IACA run on 50x50 (where the time goes). Target: IACA <= 1.5 s on 50x50 on a 2-core
machine; the exact references in milliseconds. Wall times depend on the machine's load, which
is printed alongside; the process CPU time is less sensitive to it.

Usage: ``python benchmarks/aco_speed.py [--seeds 3] [--no-profile]``.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import sys
import time

from aco.colony import walk
from aco.exact import fewest_turns_shortest, min_score_path, shortest_path
from aco.grid import default_endpoints, load_map
from aco.iaca import IACA

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from table1 import MAPS, machine  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Print the timings; returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--no-profile", action="store_true")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    for size, name in MAPS:
        grid = load_map(name)
        s, g = default_endpoints(grid)
        exact = {f.__name__: min(f(grid, s, g).elapsed_s for _ in range(5)) * 1e3
                 for f in (shortest_path, fewest_turns_shortest, min_score_path)}
        times, cpu = [], []
        for seed in range(args.seeds):
            t, c = time.perf_counter(), time.process_time()
            r = IACA().plan(grid, seed=seed)
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        steps = IACA().step_limit(grid)
        print(f"{size} {name}: IACA {statistics.mean(times):.2f} s wall per run "
              f"(min {min(times):.2f}; CPU time {statistics.mean(cpu):.2f} s), "
              f"seeds 0-{args.seeds - 1}, step budget {steps} (last run "
              f"L {r.length:.2f} T {r.turns}); exact ms: "
              + ", ".join(f"{k} {v:.1f}" for k, v in exact.items()))
    if not args.no_profile:
        grid = load_map("paperlike_50x50")
        prof = cProfile.Profile()
        prof.enable()
        IACA().plan(grid, seed=0)
        prof.disable()
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(8)
        print("\ncProfile of one IACA run on 50x50 (tottime = time in the function itself;")
        print(f"numpy indexing inside {walk.__name__}() counts as its own time):")
        print("\n".join(out.getvalue().splitlines()[:24]))
    print(f"machine at end: {machine()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
