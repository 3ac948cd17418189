"""Measure the IACA per-droplet router (scheduler.ants) on the four assays against A* and CP-SAT.

For each assay and router (A*, IACA with cell pheromone, IACA with cell x cycle pheromone):
subproblems routed (validator-checked), how many subproblems reach the CP-SAT optimum of the
latest arrival (where CP-SAT proves one), the summed latest arrival against the summed
optimum, used cells, wall time and, for the ants, how often a call failed (returned None)
or stopped at the lower bound. ``--per-droplet`` also runs A* beside the ants on every
per-droplet call (same state) and counts how often the ants' arrival is A*'s earliest one.
``--suite`` times Suite I/II files (the issue's < 5 s per case target); ``--suite-table suite1
suite2`` prints one row per case: IACA routed / latest T / CPU s, A* (unless ``--no-astar``),
the peer's best and the CP-SAT optimum or bound from ``--optima``.

CP-SAT optima are cached in a JSON file (``--cache``), computed once with ``--cpsat-limit``.

Run: ``.venv/bin/python benchmarks/ants_assays.py [--bench protein_1 ...] [--per-droplet]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings

from dmfb.io import load_problem
from dmfb.metrics import subproblem_metrics
from dmfb.model import Solution
from dmfb.validate import validate
from scheduler.ants import AntRouter
from scheduler.api import DEFAULT_TIME_LIMIT
from scheduler.astar import AStarRouter
from scheduler.prioritized import PrioritizedScheduler

ASSAYS = ("in-vitro_1", "in-vitro_2", "protein_1", "protein_2")


class _Compare:
    """Runs A* beside the ants on each call (same state); returns the ants' route."""

    complete = False

    def __init__(self, ants: AntRouter):
        self.ants = ants
        self.astar = AStarRouter()
        self.calls = self.same = self.later = self.missed = self.found_only_ants = 0
        self.extra = 0

    def __call__(self, view, res, d, start, t0, goal, deadline):
        p = self.ants(view, res, d, start, t0, goal, deadline)
        q = self.astar(view, res, d, start, t0, goal, deadline)
        self.calls += 1
        if p is None and q is not None:
            self.missed += 1
        elif p is not None and q is None:
            self.found_only_ants += 1
        elif p is not None:
            if len(p) == len(q):
                self.same += 1
            else:
                self.later += 1
                self.extra += len(p) - len(q)
        return p


def cpsat_optima(names, cache: str, limit: float) -> dict:
    """``{bench: {index: [status, latest, bound]}}``, from the cache or computed."""
    from scheduler.cpsat import solve_subproblem

    data = {}
    if os.path.exists(cache):
        with open(cache) as f:
            data = json.load(f)
    changed = False
    for name in names:
        if name in data:
            continue
        p = load_problem(name)
        rows = {}
        for sub in p.subproblems:
            s = solve_subproblem(p, sub, time_limit=limit, workers=1)
            rows[str(sub.index)] = [s.status, s.latest_arrival if s.routed else None, s.bound]
            print(f"  cpsat {name} {sub.index}: {s.status} {rows[str(sub.index)][1]}", flush=True)
        data[name] = rows
        changed = True
    if changed:
        tmp = cache + ".tmp"
        with open(tmp, "w") as f:
            json.dump(data, f, indent=1)
        os.replace(tmp, cache)
    return data


def run(problem, router, seed: int, limit: float | None = None) -> tuple[Solution, float]:
    """Route every subproblem of ``problem`` as ``scheduler.route`` does; (solution, wall s)."""
    name = "astar" if isinstance(router, AStarRouter) else "iaca"
    limit = DEFAULT_TIME_LIMIT[name] if limit is None else limit
    subs = []
    t = time.perf_counter()
    for sub in problem.subproblems:
        sched = PrioritizedScheduler(router, time_limit=limit, seed=seed)
        subs.append(sched.solve(problem, sub, problem.deadline(sub)))
    return Solution(problem.name, subs, router=name, seed=seed), time.perf_counter() - t


def suite_table(specs, limit, overrides, astar: bool, optima: str) -> None:
    """Per case: IACA (cell pheromone, seed 0) routed / latest T / CPU s, A*, peer, CP-SAT."""
    from dmfb.io import bundled_names

    peers = {}
    here = os.path.dirname(__file__)
    with open(os.path.join(here, "data", "peers.json")) as f:
        peers = json.load(f)["peers"]
    opt = {}
    if os.path.exists(optima):
        with open(optima) as f:
            for k, v in json.load(f).get("runs", {}).items():
                s0 = v["subproblems"][0]
                opt[k] = (s0["T"] if s0["status"] == "optimal" else None, s0.get("bound"))
    names = []
    for spec in specs:
        if spec in ("suite1", "suite2"):
            names += [n for n in bundled_names() if n.startswith(spec + "/")]
        else:
            names.append(spec)
    limit = DEFAULT_TIME_LIMIT["iaca"] if limit is None else limit
    print(f"\nsuite table: scheduler budget {limit:g} s CPU per case, seed 0")
    print("| case | IACA routed | IACA T | IACA CPU s | valid | A* T | A* CPU s | peer best T "
          "| CP-SAT opt (bound) |")
    print("|---|---|---|---|---|---|---|---|---|")
    tot = worst = 0.0
    for name in names:
        p = load_problem(name)
        sol, _ = run(p, AntRouter(pheromone="cell", **overrides), 0, limit)
        bad = validate(p, sol)
        s = sol.subproblems[0]
        tot += s.cpu_time
        worst = max(worst, s.cpu_time)
        a_t = a_cpu = "-"
        if astar:
            asol, _ = run(p, AStarRouter(), 0, limit)
            a = asol.subproblems[0]
            a_t = a.latest_arrival if a.routed else "FAIL"
            a_cpu = f"{a.cpu_time:.2f}"
        peer = peers.get(name, {}).get("best_T", "-")
        o = opt.get(name)
        o_s = "-" if o is None else f"{o[0] if o[0] is not None else '-'} ({o[1]})"
        print(f"| {name.split('/')[-1]} | {int(s.routed)}/1 | "
              f"{s.latest_arrival if s.routed else '-'} | {s.cpu_time:.2f} | "
              f"{'yes' if not bad else 'NO'} | {a_t} | {a_cpu} | {peer} | {o_s} |", flush=True)
    print(f"\nIACA CPU {tot:.1f} s in all, worst case {worst:.2f} s")


def main() -> None:
    """Print the measured table (markdown)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", nargs="*", default=list(ASSAYS))
    ap.add_argument("--seeds", type=int, nargs="*", default=[0])
    ap.add_argument("--cache", default="/tmp/dmfb_cpsat_assay_optima.json")
    ap.add_argument("--cpsat-limit", type=float, default=30.0)
    ap.add_argument("--no-cpsat", action="store_true")
    ap.add_argument("--per-droplet", action="store_true")
    ap.add_argument("--modes", nargs="*", default=["cell", "cell-time"])
    ap.add_argument("--suite", nargs="*", default=[], help="suite files/names to time")
    ap.add_argument("--param", nargs="*", default=[], help="AntRouter overrides k=v")
    ap.add_argument("--no-astar", action="store_true", help="skip the A* rows")
    ap.add_argument("--suite-table", nargs="*", default=[],
                    help="per-case table: suite1, suite2 or case names (IACA cell vs A*, peer)")
    ap.add_argument("--optima", default="benchmarks/results/cpsat_optimum.json",
                    help="CP-SAT results JSON for the suite table's optimum column")
    ap.add_argument("--time-limit", type=float, default=None,
                    help="scheduler seconds per subproblem (default: scheduler.api's)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    overrides = {}
    for kv in args.param:
        k, v = kv.split("=")
        overrides[k] = v if k in ("turn_mode", "pheromone") else float(v)
        if k in ("ants", "iterations", "patience"):
            overrides[k] = int(float(v))
    print(f"machine: {platform.node()} {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cpus; seeds {args.seeds}; AntRouter overrides {overrides}")
    opt = {} if args.no_cpsat else cpsat_optima(args.bench, args.cache, args.cpsat_limit)
    print()
    print("| bench | router | seed | routed | = CP-SAT opt | sum T | sum opt T | gap | "
          "sum cells | wall s | ant calls / failed / at LB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.bench:
        p = load_problem(name)
        rows = opt.get(name, {})
        configs = [] if args.no_astar else [("astar", None)]
        configs += [(f"iaca-{m}", m) for m in args.modes]
        for label, mode in configs:
            for seed in args.seeds if mode else [0]:
                if mode is None:
                    router = AStarRouter()
                    ants = None
                else:
                    ants = AntRouter(**{"pheromone": mode, "seed": seed, **overrides})
                    router = _Compare(ants) if args.per_droplet else ants
                sol, wall = run(p, router, seed, args.time_limit)
                bad = validate(p, sol)
                routed = sum(s.routed for s in sol.subproblems)
                eq = n_opt = 0
                sum_t = sum_opt = cells = 0
                for s in sol.subproblems:
                    m = subproblem_metrics(s, p.subproblem(s.index))
                    cells += m.used_cells or 0
                    sum_t += m.latest_arrival or 0
                    row = rows.get(str(s.index))
                    if row and row[0] == "optimal":
                        n_opt += 1
                        sum_opt += row[1]
                        eq += int(s.routed and m.latest_arrival == row[1])
                gap = f"{100 * (sum_t - sum_opt) / sum_opt:.1f}%" if sum_opt else "-"
                st = ants.stats if ants else None
                antcol = f"{st.calls} / {st.failures} / {st.lower_bound_hits}" if st else "-"
                routed_s = f"{routed}/{len(sol.subproblems)}" + (" INVALID" if bad else "")
                print(f"| {name} | {label} | {seed if mode else '-'} | {routed_s} | "
                      f"{eq}/{n_opt} | {sum_t} | {sum_opt or '-'} | {gap} | {cells} | "
                      f"{wall:.2f} | {antcol} |", flush=True)
                if args.per_droplet and mode:
                    c = router
                    print(f"|  | per-droplet vs A* | | calls {c.calls}: same arrival {c.same}, "
                          f"later {c.later} (+{c.extra} cycles), ants None where A* found "
                          f"{c.missed} | | | | | | | |")
    if args.suite_table:
        suite_table(args.suite_table, args.time_limit, overrides, not args.no_astar, args.optima)
    for spec in args.suite:
        p = load_problem(spec)
        rows = [] if args.no_astar else [("astar", None)]
        for label, mode in rows + [(f"iaca-{m}", m) for m in args.modes]:
            router = AStarRouter() if mode is None else AntRouter(pheromone=mode, **overrides)
            sol, wall = run(p, router, 0, args.time_limit)
            bad = validate(p, sol)
            s = sol.subproblems[0]
            print(f"| {spec} | {label} | 0 | {int(s.routed)}/1{' INVALID' if bad else ''} | | "
                  f"{s.latest_arrival if s.routed else '-'} | | | "
                  f"{subproblem_metrics(s, p.subproblems[0]).used_cells} | {wall:.2f} "
                  f"(CPU {s.cpu_time:.2f}) | |", flush=True)


if __name__ == "__main__":
    main()
