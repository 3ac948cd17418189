"""The cell polish: fewer used cells at a fixed latest arrival.

Once the search meets its lower bound only the used cells (the distinct cells of all routes,
the sources and sinks aside) can still improve. The polish re-routes a few nets at a time
around the fixed others, each droplet by space-time A* by the latest arrival where a cycle
on a cell no route uses costs :data:`CELL_PENALTY` cycles more (the soft zones of
:func:`scheduler.astar.astar`), and keeps a change when the objective is not worse:

1. each net alone, the one with the most cells of its own first, while a pass gains;
2. then a net and the one or two nets whose routes come closest to it in space-time, in a
   random order, until ``patience`` x nets such moves in a row gained nothing.

Every net takes part, 3-pin nets included: the farther droplet (or the one that starts on
the sink) goes first, the other over as few new cells as it can with its mate's cells free,
and where it meets its mate on the way it rides along from there (a merge). Every A* call
and reservation update is charged to the work budget (:mod:`scheduler.budget`).

>>> from dmfb.model import Net, Problem, Subproblem
>>> from scheduler.astar import AStarRouter
>>> from scheduler.lns import LNSSolver
>>> from scheduler.prioritized import PrioritizedScheduler
>>> nets = (Net("a", ((0, 0),), (6, 0)), Net("b", ((0, 2),), (6, 2)))
>>> sub = Subproblem(1, (), nets)
>>> p = Problem("two", 7, 7, (sub,), 30)
>>> sol = LNSSolver(PrioritizedScheduler(AStarRouter())).solve(p, sub)
>>> sol.latest_arrival, used_cells(sol.droplets)
(6, 10)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from dmfb.model import Cell, DropletRoute
from scheduler.astar import SearchStats, astar
from scheduler.base import Goal
from scheduler.budget import Budget, OutOfBudget
from scheduler.prioritized import BOOKKEEPING, Unit
from scheduler.view import Reservations, TimeExpandedView, positions

__all__ = ["CELL_PENALTY", "polish_cells", "used_cells"]

CELL_PENALTY = 4
"""Cycles a step onto a cell no other route uses costs in the cell polish (A*'s soft zone)."""

Routes = dict[int, list[Cell]]


def used_cells(droplets: Sequence[DropletRoute]) -> int:
    """Distinct cells of the routes, the sources and sinks aside."""
    pins = {d.source for d in droplets} | {d.sink for d in droplets}
    return len({c for d in droplets for c in d.route} - pins)


def pins_of(view: TimeExpandedView) -> set[Cell]:
    """The sources and sinks of the view (not counted as used cells)."""
    return {drop.source for drop in view.droplets} | {drop.sink for drop in view.droplets}


class _Polish:
    """One polish: the routes, their objective, and the moves that change them."""

    def __init__(self, view, res, routes, units, objective, budget, rng, stats):
        self.view, self.res, self.routes = view, res, routes
        self.units = [u for u in units if any(len(routes[d]) > 1 for d in u.droplets)]
        self.objective, self.budget, self.rng, self.stats = objective, budget, rng, stats
        self.key = objective(routes)
        self.latest = max(len(r) - 1 for r in routes.values())
        self.pins = pins_of(view)
        self.seen = res.work

    def charge(self) -> None:
        """Charge the reservation updates since the last charge (``res`` holds ``routes``)."""
        used, self.seen = self.res.work - self.seen, self.res.work
        self.budget.charge(used)

    def own(self) -> dict[Unit, int]:
        """Each net's cells no other net uses."""
        counts: dict[Cell, int] = {}
        mine = {u: set().union(*(self.routes[d] for d in u.droplets)) - self.pins
                for u in self.units}
        for cells in mine.values():
            for c in cells:
                counts[c] = counts.get(c, 0) + 1
        return {u: sum(counts[c] == 1 for c in cells) for u, cells in mine.items()}

    def attempt(self, free: list[Unit]) -> bool:
        """Re-route the nets ``free`` in this order; True if the objective improved."""
        self.stats["polish"] = self.stats.get("polish", 0) + 1
        new = self.reroute(free)
        if new is None:
            self.charge()
            return False
        new_key = self.objective(new)
        if new_key > self.key:
            for d in (d for u in free for d in u.droplets):
                self.res.release(d)
                self.res.reserve(d, self.routes[d])
            self.charge()
            return False
        better = new_key < self.key
        self.routes, self.key = new, new_key
        self.charge()
        return better

    def reroute(self, free: list[Unit]) -> Routes | None:
        """The nets ``free`` re-routed in turn over as few new cells as they can (``res``
        holds the new routes), or None (``res`` as before, also when the budget runs out)."""
        res, view = self.res, self.view
        freed = [d for u in free for d in u.droplets]
        for d in freed:
            res.release(d)
            res.hold(d, view.droplets[d].source)  # the later ones must still get away
        new = dict(self.routes)
        # Free cells: the pins and the cells of every route that stays; each re-routed
        # droplet's new route frees its cells for the next.
        zone = np.ones((1, view.width, view.height), dtype=np.int16)
        fixed = set(freed)
        for cells in [list(self.pins)] + [r for j, r in new.items() if j not in fixed]:
            xy = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
            zone[0, xy[:, 0], xy[:, 1]] = 0
        done: list[int] = []

        def undo() -> None:
            for j in freed:
                res.release(j)
                res.reserve(j, self.routes[j])

        try:
            for u in free:
                for d in self._droplet_order(u):
                    path = self._cheapest(d, zone)
                    if path is None:
                        undo()
                        return None
                    mate = [j for j in u.droplets if j != d and j in done]
                    if mate:
                        path = _merged(path, new[mate[0]])
                    res.release(d)
                    new[d] = path
                    res.reserve(d, path)
                    done.append(d)
                    xy = np.asarray(path, dtype=np.int64).reshape(-1, 2)
                    zone[0, xy[:, 0], xy[:, 1]] = 0
        except OutOfBudget:
            undo()
            raise
        return new

    def _droplet_order(self, u: Unit) -> list[int]:
        """A 3-pin net's droplets: one on the sink first (it only waits), else the farther."""
        if len(u.droplets) == 1:
            return list(u.droplets)
        drops = self.view.droplets

        def far(d: int) -> tuple:
            src, sink = drops[d].source, drops[d].sink
            return (src != sink, -abs(src[0] - sink[0]) - abs(src[1] - sink[1]), d)

        return sorted(u.droplets, key=far)

    def _cheapest(self, d: int, zone: np.ndarray) -> list[Cell] | None:
        """Droplet ``d``'s route by the latest arrival over as few cycles in ``zone`` as it
        can (``d`` held at its source in ``res``), its work charged."""
        self.res.release(d)
        stats = SearchStats()
        drop = self.view.droplets[d]
        try:
            return astar(self.view, self.res, d, drop.source, 0, Goal(drop.sink), self.latest,
                         soft_zone=zone, penalty=CELL_PENALTY, stats=stats)
        finally:
            self.res.hold(d, drop.source)
            self.budget.charge(BOOKKEEPING * stats.units())

    def near(self, u: Unit, k: int) -> list[Unit]:
        """Net ``u`` and the ``k`` nets whose routes come closest to it (ties at random)."""
        pos = positions(self.routes, self.latest + 1)
        mine = pos[list(u.droplets)]  # (m, T, 2)
        gaps = []
        for v in self.units:
            if v is u:
                continue
            theirs = pos[list(v.droplets)]
            gap = np.abs(mine[:, None] - theirs[None]).max(axis=3).min()
            gaps.append(float(gap) + float(self.rng.random()))
        order = np.argsort(gaps, kind="stable")[:k]
        others = [v for v in self.units if v is not u]
        return [u] + [others[i] for i in order]

    def run(self, patience: int) -> bool:
        """The passes and the neighbourhood moves; True if the budget ran out."""
        try:
            for _ in range(2):
                mine = self.own()
                order = sorted((u for u in self.units if mine[u]),
                               key=lambda u: (-mine[u], u.net))
                gains = [self.attempt([u]) for u in order]  # every net tried, gain or not
                if not any(gains):
                    break
            n = len(self.units)
            misses = 0
            while n > 1 and misses < patience * n:
                self.budget.check()
                u = self.units[int(self.rng.integers(n))]
                k = 1 if n == 2 else int(self.rng.integers(1, 3))
                free = self.near(u, k)
                free = [free[i] for i in self.rng.permutation(len(free))]
                misses = 0 if self.attempt(free) else misses + 1
        except OutOfBudget:
            return True  # ``res`` holds ``routes`` again
        return False


def _merged(path: list[Cell], mate: list[Cell]) -> list[Cell]:
    """``path`` up to its first meeting with ``mate`` (parked after arrival), then riding
    along with it: the droplets of a 3-pin net stay together once they meet."""
    for t in range(len(path) - 1):  # once ``path`` is parked on the sink the mate joins it
        if path[t] == mate[min(t, len(mate) - 1)]:
            return path[:t] + list(mate[t:]) if t < len(mate) else path[: t + 1]
    return path


def polish_cells(
    view: TimeExpandedView,
    res: Reservations,
    routes: Routes,
    units: list[Unit],
    objective: Callable[[Routes], tuple],
    budget: Budget,
    rng: np.random.Generator,
    *,
    patience: int = 2,
    stats: dict[str, int] | None = None,
) -> tuple[Routes, tuple, bool]:
    """Fewer used cells at the routes' latest arrival (module doc): the best routes, their
    ``objective`` and whether the budget ran out. ``res`` holds ``routes`` on entry and the
    routes returned on exit; the polish charges its reservation updates itself."""
    polish = _Polish(view, res, routes, units, objective, budget, rng,
                     {} if stats is None else stats)
    if not polish.units:
        return routes, polish.key, False
    spent = polish.run(patience)
    return polish.routes, polish.key, spent
