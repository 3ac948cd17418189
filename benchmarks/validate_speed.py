"""Time the validator on whole assays: naive L-shaped routes (illegal ones too) per droplet.

Usage: ``python benchmarks/validate_speed.py [ASSAY ...]`` (default: all four assays).
Prints the assay, subproblems, droplets, violations found and the best of 5 timings.
"""

from __future__ import annotations

import platform
import sys
import time

from dmfb.io import load_problem
from dmfb.model import DropletRoute, Solution, SubproblemSolution
from dmfb.validate import validate


def l_route(src, dst):
    """x first, then y: a legal-step route that ignores every other droplet and block."""
    (x, y), (tx, ty) = src, dst
    out = [(x, y)]
    while x != tx:
        x += 1 if tx > x else -1
        out.append((x, y))
    while y != ty:
        y += 1 if ty > y else -1
        out.append((x, y))
    return out


def naive_solution(problem):
    """Every droplet on its L-shaped route, all subproblems marked routed."""
    subs = []
    for sub in problem.subproblems:
        drs = [
            DropletRoute(d.net.name, d.source, d.sink, l_route(d.source, d.sink))
            for d in sub.droplets()
        ]
        subs.append(SubproblemSolution(sub.index, True, drs))
    return Solution(problem.name, subs)


def main(names):
    print(
        f"# machine: {platform.processor() or platform.machine()}, python {sys.version.split()[0]}"
    )
    print("| assay | subproblems | droplets | violations | best of 5 (s) |")
    print("|---|---|---|---|---|")
    for name in names:
        problem = load_problem(name)
        sol = naive_solution(problem)
        best = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            vs = validate(problem, sol)
            best = min(best, time.perf_counter() - t0)
        drops = sum(len(s.droplets()) for s in problem.subproblems)
        print(f"| {name} | {len(problem.subproblems)} | {drops} | {len(vs)} | {best:.4f} |")


if __name__ == "__main__":
    main(sys.argv[1:] or ["in-vitro_1", "in-vitro_2", "protein_1", "protein_2"])
