"""Per-droplet quality of the IACA router against space-time A*, on recorded routing states.

The prioritised scheduler is run with A* on the given benchmarks; every per-droplet call it
makes (the reservations at that moment, the droplet, its goal and deadline) is recorded
together with A*'s route, the earliest arrival. Then each AntRouter configuration routes the
same calls, and we count: same arrival as A*, later (and by how many cycles in all), no
route where A* found one, and the used-cell difference on equal arrivals (new cells that no
reserved route or pin uses; negative = fewer than A*), with the ants' CPU time and work.

``--calibrate`` checks the routers' work units (:mod:`scheduler.budget`) instead: it runs the
prioritised scheduler with each router on the benchmarks and prints, per benchmark, the CPU
seconds the router calls took and ``router.work / 1e6`` (which should be close to it).

Run: ``.venv/bin/python benchmarks/ants_droplets.py --bench in-vitro_1 protein_1 \
--config "{}" "{'pheromone': 'edge-time'}"``, or
``.venv/bin/python benchmarks/ants_droplets.py --calibrate --bench protein_1 suite1/test_24_24_1``
"""

from __future__ import annotations

import argparse
import ast
import sys
import time
import warnings
from pathlib import Path

from dmfb.io import load_problem
from scheduler.ants import AntRouter
from scheduler.astar import AStarRouter
from scheduler.prioritized import PrioritizedScheduler
from scheduler.view import Reservations

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402


def record(names, limit: int, time_limit: float) -> list:
    """Run the A* scheduler on ``names``; returns up to ``limit`` calls per benchmark."""
    states = []

    class Recorder:
        name = "astar"
        complete = optimal = True

        def __init__(self):
            self.astar = AStarRouter()
            self.out = []

        @property
        def work(self) -> int:
            return self.astar.work

        def get_params(self) -> dict:
            return self.astar.get_params()

        def __call__(self, view, res, d, start, t0, goal, deadline):
            q = self.astar(view, res, d, start, t0, goal, deadline)
            if len(self.out) < limit:
                held = {j: (list(r), res.parked[j]) for j, r in res.routes.items()}
                self.out.append((view, held, d, start, t0, goal, deadline, q))
            return q

    for name in names:
        p = load_problem(name)
        rec = Recorder()
        for sub in p.subproblems:
            PrioritizedScheduler(rec, time_limit=time_limit).solve(p, sub, p.deadline(sub))
        states += rec.out
    return states


def _known(view, res) -> set:
    known = {c for r in res.routes.values() for c in r}
    for dr in view.droplets:
        known |= {dr.source, dr.sink}
    return known


def evaluate(states, params: dict) -> dict:
    """Route every recorded call with ``AntRouter(**params)``; the counts against A*."""
    router = AntRouter(**params)
    out = dict(calls=0, same=0, later=0, extra=0, missed=0, cells=0)
    seconds = 0.0
    for view, held, d, start, t0, goal, deadline, q in states:
        res = Reservations(view)
        for j, (r, park) in held.items():
            res.reserve(j, r, park)
        t = time.process_time()
        p = router(view, res, d, start, t0, goal, deadline)
        seconds += time.process_time() - t
        if q is None:
            continue
        out["calls"] += 1
        if p is None:
            out["missed"] += 1
        elif len(p) == len(q):
            out["same"] += 1
            known = _known(view, res)
            out["cells"] += len(set(p) - known) - len(set(q) - known)
        else:
            out["later"] += 1
            out["extra"] += len(p) - len(q)
    out["seconds"] = round(seconds, 2)
    out["work"] = round(router.work / 1e6, 2)
    out["iterations"] = router.stats.iterations
    return out


class _Timed:
    """A router with the process CPU time of its calls measured (for ``--calibrate``)."""

    def __init__(self, router):
        self.router = router
        self.name = router.name
        self.complete = router.complete
        self.optimal = router.optimal
        self.cpu = 0.0

    @property
    def work(self) -> int:
        """The router's work."""
        return self.router.work

    def get_params(self) -> dict:
        """The router's parameters."""
        return self.router.get_params()

    def __call__(self, *args):
        t = time.process_time()
        try:
            return self.router(*args)
        finally:
            self.cpu += time.process_time() - t


def calibrate(names, time_limit: float, configs: list[dict]) -> None:
    """Per benchmark and router: CPU seconds of the router calls against ``work / 1e6``."""
    print("| benchmark | router | calls CPU s | work / 1e6 | work / CPU |")
    print("|---|---|---|---|---|")
    routers = [("astar", AStarRouter, {})] + [("iaca", AntRouter, c) for c in configs]
    for name in names:
        p = load_problem(name)
        for label, cls, params in routers:
            timed = _Timed(cls(**params))
            for sub in p.subproblems:
                PrioritizedScheduler(timed, time_limit=time_limit).solve(p, sub, p.deadline(sub))
            work = timed.work / 1e6
            print(f"| {name} | {label} {params or ''} | {timed.cpu:.3f} | {work:.3f} | "
                  f"{work / max(timed.cpu, 1e-9):.2f} |", flush=True)


def main() -> None:
    """Record the states, then print one markdown row per configuration."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", nargs="*", default=["in-vitro_1", "in-vitro_2", "protein_1",
                                                    "protein_2"])
    ap.add_argument("--limit", type=int, default=400, help="calls recorded per benchmark")
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--config", nargs="*", default=["{}"], help="AntRouter kwargs (dicts)")
    ap.add_argument("--calibrate", action="store_true",
                    help="compare the routers' work units with their CPU time")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    print(f"machine: {machine()}; benchmarks {args.bench}; "
          f"scheduler budget {args.time_limit:g} s")
    configs = [ast.literal_eval(c) for c in args.config]
    if args.calibrate:
        calibrate(args.bench, args.time_limit, configs)
        return
    states = record(args.bench, args.limit, args.time_limit)
    print(f"{len(states)} recorded calls\n")
    print("| AntRouter params | A* routed | same arrival | later (+cycles) | none | "
          "cells vs A* | CPU s | work / 1e6 | iterations |")
    print("|---|---|---|---|---|---|---|---|---|")
    astar = AStarRouter()
    cpu = 0.0
    for view, held, d, start, t0, goal, deadline, _ in states:
        res = Reservations(view)
        for j, (r, park) in held.items():
            res.reserve(j, r, park)
        t = time.process_time()
        astar(view, res, d, start, t0, goal, deadline)
        cpu += time.process_time() - t
    print(f"| A* (same calls) | | | | | | {cpu:.2f} | "
          f"{astar.work / 1e6:.2f} | |")
    for params in configs:
        r = evaluate(states, params)
        print(f"| `{params}` | {r['calls']} | {r['same']} | {r['later']} (+{r['extra']}) | "
              f"{r['missed']} | {r['cells']:+d} | {r['seconds']} | {r['work']} | "
              f"{r['iterations']} |", flush=True)


if __name__ == "__main__":
    main()
