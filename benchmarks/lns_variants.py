"""Two LNS variants measured against the default on the twelve 24 x 24 and 32 x 32 Suite I chips,
kept so that the README's figures for them can be reproduced; neither is adopted.

* ``conflict``: a conflict-based stage in the manner of MAPF-LNS2 before the default search.
  The target is one cycle below the latest arrival; the droplets arriving later are re-routed
  by space-time A* with every other droplet's exclusion zones as *soft* (a cycle in one costs
  ``target + 1`` cycles, more than any detour), so a repair never fails; then, while any pair
  of droplets conflicts, a conflicting droplet, its conflict partners and its nearest
  neighbours (``size`` in all) are re-routed the same way in a random order, and the result is
  kept when the number of conflicting pairs does not grow. At zero conflicts the routes are a
  valid solution at the target and the target drops again. The first solution gets 10 % of the
  budget (``initial_share``), the stage runs until 90 %, the default search has the rest.
* ``mix``: the default search with each repair done by the A* or by the IACA per-droplet
  router at random (half each).

Usage::

    python benchmarks/lns_variants.py --variant default --seed 0
    python benchmarks/lns_variants.py --variant conflict --seed 0 [--time-limit 20]
    python benchmarks/lns_variants.py --variant mix --seed 1 suite1/test_24_24_6

Prints, per file, the latest arrival, the first solution's, the CP-SAT optimum and the CPU
seconds, then the sums over the files routed and valid (and how many those are); every
solution is validated by the independent validator before it counts. Each run appends its
lines to ``benchmarks/results/lns_variants.md`` (``--out``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import cpsat_optima, machine  # noqa: E402

from dmfb.io import atomic_write_text, bundled_names, load_problem  # noqa: E402
from dmfb.validate import ILLEGAL_RULES, validate  # noqa: E402
from scheduler import make_solver  # noqa: E402
from scheduler.api import route  # noqa: E402
from scheduler.astar import AStarRouter, SearchStats, astar  # noqa: E402
from scheduler.base import Goal  # noqa: E402
from scheduler.budget import OutOfBudget  # noqa: E402
from scheduler.lns import LNSSolver  # noqa: E402
from scheduler.polish import CALL_FACTOR  # noqa: E402
from scheduler.prioritized import PrioritizedScheduler, units_of  # noqa: E402
from scheduler.view import Reservations, positions  # noqa: E402


def conflicting_pairs(routes: dict, n: int) -> np.ndarray:
    """``conf[i, j]``: droplets i and j break the static or dynamic rule at a cycle < n."""
    pos = positions(routes, n)
    conf = np.zeros((len(routes), len(routes)), dtype=bool)
    for off in (-1, 0, 1):
        a = pos[:, max(0, -off): n - max(0, off)]
        b = pos[:, max(0, off): n - max(0, -off)]
        conf |= (np.abs(a[:, None] - b[None, :]).max(axis=3) <= 1).any(axis=2)
    np.fill_diagonal(conf, False)
    return conf | conf.T


class ConflictLNS(LNSSolver):
    """The default search after a conflict-based makespan descent (module doc)."""

    def __init__(self, scheduler: PrioritizedScheduler, *, size: int = 6,
                 stage_until: float = 0.9, **kw) -> None:
        kw.setdefault("initial_share", 0.1)
        super().__init__(scheduler, **kw)
        self.size = size
        self.stage_until = stage_until

    def _search(self, view, routes, deadline, bound, budget):
        plain = all(len(u.droplets) == 1 for u in units_of(view)) and not any(
            d.net.to_waste for d in view.droplets)  # the soft zones ignore the exemptions
        if plain:
            self._best = dict(routes)
            try:
                self._descend(view, routes, bound, budget.until(self.stage_until))
            except OutOfBudget:
                pass
            routes = self._best
        return super()._search(view, routes, deadline, bound, budget)

    def _descend(self, view, routes, bound, budget) -> None:
        rng = np.random.default_rng(self.seed + 7)
        empty = Reservations(view)
        n = len(view.droplets)
        latest = max(len(r) - 1 for r in routes.values())
        while latest > bound:
            target = latest - 1
            cur = {d: list(r) for d, r in self._best.items()}
            soft = Reservations(view)
            for d, r in cur.items():
                soft.reserve(d, r)
            late = [d for d, r in cur.items() if len(r) - 1 > target]
            if not self._reroute(view, empty, soft, cur, late, target, budget):
                return
            conf = conflicting_pairs(cur, target + 2)
            budget.charge(n * n * target // 50)
            while conf.any():
                budget.check()
                bad = np.flatnonzero(conf.any(axis=1))
                a = int(bad[rng.integers(len(bad))])
                mates = [int(m) for m in rng.permutation(np.flatnonzero(conf[a]))]
                free = [a] + mates[: self.size - 1]
                if len(free) < self.size:
                    pos = positions(cur, target + 1)
                    near = np.abs(pos - pos[a][None]).max(axis=2).min(axis=1)
                    for j in np.argsort(near + rng.random(n) * 0.5, kind="stable"):
                        if len(free) >= self.size:
                            break
                        if int(j) not in free:
                            free.append(int(j))
                order = [free[i] for i in rng.permutation(len(free))]
                new = dict(cur)
                ok = self._reroute(view, empty, soft, new, order, target, budget)
                if ok:
                    new_conf = conflicting_pairs(new, target + 2)
                    budget.charge(n * n * target // 50)
                if ok and new_conf.sum() <= conf.sum():
                    cur, conf = new, new_conf
                else:
                    for d in order:
                        if d in soft.routes:
                            soft.release(d)
                        soft.reserve(d, cur[d])
            self._best = cur
            latest = max(len(r) - 1 for r in cur.values())

    def _reroute(self, view, empty, soft, routes, order, target, budget) -> bool:
        """Re-route ``order`` in turn with soft zones by ``target`` (``routes`` and ``soft``
        updated); False if one has no route at all (then the rest stay held)."""
        for d in order:
            soft.release(d)
            soft.hold(d, view.droplets[d].source)  # still at its source at cycle 0
        for d in order:
            soft.release(d)
            drop = view.droplets[d]
            stats = SearchStats()
            try:
                path = astar(view, empty, d, drop.source, 0, Goal(drop.sink), target,
                             soft_zone=soft.zone, penalty=target + 1, stats=stats)
            finally:
                budget.charge(CALL_FACTOR * stats.units())
            if path is None:
                soft.hold(d, drop.source)
                return False
            routes[d] = list(path)
            soft.reserve(d, routes[d])
        return True


class MixLNS(LNSSolver):
    """The default search, each repair by the A* or the IACA router at random."""

    def __init__(self, scheduler: PrioritizedScheduler, *, p_astar: float = 0.5, **kw) -> None:
        super().__init__(scheduler, **kw)
        params = scheduler.get_params()
        params.pop("router")
        self.other = PrioritizedScheduler(AStarRouter(), **params)
        self.p_astar = p_astar
        self._pick = np.random.default_rng(self.seed + 11)

    def _repair(self, view, res, routes, free, key, deadline, rng, budget):
        main = self.scheduler
        if self._pick.random() < self.p_astar:
            self.scheduler = self.other
        try:
            return super()._repair(view, res, routes, free, key, deadline, rng, budget)
        finally:
            self.scheduler = main


def main() -> None:
    """Route the files with one variant and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--variant", choices=("default", "conflict", "mix"), default="default")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=None)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"
                                          / "lns_variants.md"))
    args = ap.parse_args()
    names = args.names or [n for n in bundled_names()
                           if n.startswith(("suite1/test_24", "suite1/test_32"))]
    optima = cpsat_optima()
    lines = [f"variant {args.variant}, seed {args.seed}, time limit {args.time_limit}; "
             f"{machine()}"]
    print(lines[0], flush=True)
    total = best = counted = 0
    for name in names:
        problem = load_problem(name)
        solver = make_solver("iaca", seed=args.seed, time_limit=args.time_limit)
        if args.variant != "default":
            cls = ConflictLNS if args.variant == "conflict" else MixLNS
            solver = cls(solver.scheduler, seed=args.seed, time_limit=args.time_limit)
        cpu = time.process_time()
        sol = route(problem, solver)
        cpu = time.process_time() - cpu
        sub = sol.subproblems[0]
        bad = [v for v in validate(problem, sol) if v.rule in ILLEGAL_RULES]
        opt = optima[name]["subproblems"][0]["T"] if name in optima else None
        first = solver.first.latest_arrival if solver.first and solver.first.routed else None
        lines.append(f"{name:24s} T={sub.latest_arrival} first={first} opt={opt} "
                     f"valid={not bad} cpu={cpu:.2f}")
        print(lines[-1], flush=True)
        if sub.routed and not bad and opt:
            total += sub.latest_arrival
            best += opt
            counted += 1
    lines.append(f"sum T {total}, sum of optima {best}, over {counted} of {len(names)} files")
    print(lines[-1])
    out = Path(args.out)
    old = out.read_text() if out.exists() else ""
    atomic_write_text(out, old + "\n".join(["```", *lines, "```", ""]) + "\n")


if __name__ == "__main__":
    from dmfb.errors import InputError

    try:
        main()
    except InputError as exc:  # a bad name: one line, exit 2
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
