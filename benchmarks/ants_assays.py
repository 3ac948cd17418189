"""Measure the IACA per-droplet router (scheduler.ants) on the four assays against A* and CP-SAT.

For each assay and router (A*, IACA with edge pheromone, IACA with edge x cycle pheromone):
subproblems routed (validator-checked), how many subproblems reach the CP-SAT optimum of the
latest arrival (where CP-SAT proves one), the summed latest arrival against the summed
optimum, used cells, wall time, the router's work (``router.work / 1e6``, budget seconds)
and, for the ants, how often a call failed (returned None) or stopped at the lower bound.
``--per-droplet`` also runs A* beside the ants on every per-droplet call (same state) and
counts how often the ants' arrival is A*'s earliest one.
``--suite-table suite1 suite2`` (or case names) prints one row per case: IACA routed /
latest T / CPU s, A* (unless ``--no-astar``), the peer's best and the CP-SAT optimum or
bound. CP-SAT figures come from ``--optima`` (``benchmarks/results/cpsat_optimum.json``,
written by ``benchmarks/cpsat_optimum.py``).

Run: ``.venv/bin/python benchmarks/ants_assays.py [--bench protein_1 ...] [--per-droplet]
[--param n_ants=32 greedy_stop=True]``
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import sys
import time
import warnings
from pathlib import Path

from dmfb.io import load_problem
from dmfb.metrics import subproblem_metrics
from dmfb.model import Solution
from dmfb.validate import validate
from scheduler.ants import AntRouter
from scheduler.api import DEFAULT_TIME_LIMIT
from scheduler.astar import AStarRouter
from scheduler.prioritized import PrioritizedScheduler

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import OPTIMA, machine  # noqa: E402
from _common import cpsat_optima as cpsat_runs  # noqa: E402

ASSAYS = ("in-vitro_1", "in-vitro_2", "protein_1", "protein_2")


class _Compare:
    """Runs A* beside the ants on each call (same state); returns the ants' route and charges
    the ants' work only, so the scheduler runs as with the ants alone."""

    name = "iaca"
    complete = AntRouter.complete
    optimal = AntRouter.optimal

    def __init__(self, ants: AntRouter):
        self.ants = ants
        self.astar = AStarRouter()
        self.calls = self.same = self.later = self.missed = self.found_only_ants = 0
        self.extra = 0

    @property
    def work(self) -> int:
        """The ants' work (A*'s is not charged)."""
        return self.ants.work

    def get_params(self) -> dict:
        """The ants' parameters."""
        return self.ants.get_params()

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


def cpsat_optima(names, path: str) -> dict:
    """``{bench: {index: [status, latest, bound]}}`` from the CP-SAT results JSON at ``path``."""
    runs = cpsat_runs(path)
    return {
        name: {
            str(s["index"]): [s["status"], s.get("T"), s.get("bound")]
            for s in runs[name]["subproblems"]
        }
        for name in names
        if name in runs
    }


def run(problem, router, seed: int, limit: float | None = None) -> tuple[Solution, float]:
    """Route every subproblem of ``problem`` as ``scheduler.route`` does; (solution, wall s).
    Each subproblem's ``cpu_time`` is set to the process CPU seconds it took."""
    limit = DEFAULT_TIME_LIMIT[router.name] if limit is None else limit
    subs = []
    t = time.perf_counter()
    for sub in problem.subproblems:
        sched = PrioritizedScheduler(router, time_limit=limit, seed=seed)
        cpu = time.process_time()
        out = sched.solve(problem, sub, problem.deadline(sub))
        out.cpu_time = time.process_time() - cpu
        subs.append(out)
    return Solution(problem.name, subs, router=router.name, seed=seed), time.perf_counter() - t


def suite_table(specs, limit, overrides, astar: bool, optima: str) -> None:
    """Per case: IACA (edge pheromone, seed 0) routed / latest T / CPU s, A*, peer, CP-SAT."""
    from dmfb.io import bundled_names

    peers = {}
    here = os.path.dirname(__file__)
    with open(os.path.join(here, "data", "peers.json")) as f:
        peers = json.load(f)["peers"]
    opt = {}
    for k, v in cpsat_runs(optima).items():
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
        sol, _ = run(p, AntRouter(**{"pheromone": "edge", **overrides}), 0, limit)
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


def assay_row(p, label: str, router, ants: AntRouter | None, seed: int, rows: dict,
              limit: float | None) -> str:
    """One markdown row of the assay table: ``router`` (``ants`` inside, if any) on ``p``."""
    sol, wall = run(p, router, seed, limit)
    bad = validate(p, sol)
    routed = sum(s.routed for s in sol.subproblems)
    eq = n_opt = sum_t = sum_opt = cells = 0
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
    out = (f"| {p.name} | {label} | {seed if ants else '-'} | {routed_s} | {eq}/{n_opt} | "
           f"{sum_t} | {sum_opt or '-'} | {gap} | {cells} | {wall:.2f} | "
           f"{router.work / 1e6:.2f} | {antcol} |")
    if isinstance(router, _Compare):
        c = router
        out += (f"\n|  | per-droplet vs A* | | calls {c.calls}: same arrival {c.same}, "
                f"later {c.later} (+{c.extra} cycles), ants None where A* found "
                f"{c.missed} | | | | | | | | |")
    return out


def main() -> None:
    """Print the measured tables (markdown)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", nargs="*", default=list(ASSAYS))
    ap.add_argument("--seeds", type=int, nargs="*", default=[0])
    ap.add_argument("--no-cpsat", action="store_true", help="no CP-SAT columns")
    ap.add_argument("--per-droplet", action="store_true")
    ap.add_argument("--modes", nargs="*", default=["edge", "edge-time"],
                    help="AntRouter pheromone modes to run")
    ap.add_argument("--param", nargs="*", default=[],
                    help="AntRouter overrides k=v (Python literals, e.g. greedy_stop=True)")
    ap.add_argument("--no-astar", action="store_true", help="skip the A* rows")
    ap.add_argument("--suite-table", nargs="*", default=[],
                    help="per-case table: suite1, suite2 or case names (IACA vs A*, peer)")
    ap.add_argument("--optima", default=str(OPTIMA),
                    help="CP-SAT results JSON (benchmarks/cpsat_optimum.py) for the optima")
    ap.add_argument("--time-limit", type=float, default=None,
                    help="scheduler seconds per subproblem (default: scheduler.api's)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    overrides = {}
    for kv in args.param:
        k, v = kv.split("=", 1)
        try:
            overrides[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            overrides[k] = v  # a bare word: a string option such as direction=paper
    print(f"machine: {machine()}; seeds {args.seeds}; AntRouter overrides {overrides}")
    opt = {} if args.no_cpsat else cpsat_optima(args.bench, args.optima)
    print()
    print("| bench | router | seed | routed | = CP-SAT opt | sum T | sum opt T | gap | "
          "sum cells | wall s | router work s | ant calls / failed / at LB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.bench:
        p = load_problem(name)
        rows = opt.get(name, {})
        if not args.no_astar:
            print(assay_row(p, "astar", AStarRouter(), None, 0, rows, args.time_limit))
        for mode in args.modes:
            for seed in args.seeds:
                ants = AntRouter(**{"pheromone": mode, "seed": seed, **overrides})
                router = _Compare(ants) if args.per_droplet else ants
                print(assay_row(p, f"iaca-{mode}", router, ants, seed, rows, args.time_limit),
                      flush=True)
    if args.suite_table:
        suite_table(args.suite_table, args.time_limit, overrides, not args.no_astar, args.optima)


if __name__ == "__main__":
    main()
