"""The cell polish: fewer used cells at a fixed latest arrival.

Once the search meets its lower bound only the used cells (the distinct cells of all routes,
the sources and sinks aside) can still improve. The polish re-routes a few nets at a time
around the fixed others, each droplet by space-time A* by the latest arrival where a cycle
on a cell no route uses costs :data:`CELL_PENALTY` cycles more (the soft zones of
:func:`scheduler.astar.astar`), and keeps a change when the objective is not worse:

1. each net alone, the one with the most cells of its own first, while a pass gains (two
   passes at most);
2. then a net and the one or two nets whose routes come closest to it in space-time, in a
   random order, until ``patience`` x nets such moves in a row gained nothing.

Every net takes part, 3-pin nets included: one droplet goes first (in the passes both ways
round, the farther one first; in the moves either, at random; one that starts on the sink
only waits there), the other over as few new cells as it can with its mate's cells free, and
where it meets its mate on the way it rides along from there (a merge). A new cell that a
droplet still to be re-routed in the same move could pass by the latest arrival costs
:data:`SHARE_DISCOUNT` less, so that ties go to cells the next droplets may share. Every A*
call, reservation update and move is charged to the work budget (:mod:`scheduler.budget`).

A 3-pin net whose droplets go their own ways round the chip (14 cells) is polished into one
that meets at cycle 2 and rides along to the sink (8 cells), by the same latest arrival:

>>> from dmfb.model import Net, Problem, Subproblem
>>> from scheduler.prioritized import units_of
>>> sub = Subproblem(1, (), (Net("m", ((0, 0), (0, 4)), (6, 2)),))
>>> view = TimeExpandedView(Problem("merge", 7, 5, (sub,), 30), sub)
>>> routes = {0: [(x, 0) for x in range(7)] + [(6, 1), (6, 2)],
...           1: [(x, 4) for x in range(7)] + [(6, 3), (6, 2)]}
>>> res = Reservations(view)
>>> for d, r in routes.items():
...     res.reserve(d, r)
>>> def objective(r):  # (latest arrival, used cells)
...     return max(len(x) - 1 for x in r.values()), len(set().union(*r.values()) - pins_of(view))
>>> objective(routes)
(8, 14)
>>> new, key, spent = polish_cells(view, res, routes, units_of(view), objective, Budget(1.0),
...                                np.random.default_rng(0))
>>> key, new[1][:4]
((8, 8), [(0, 4), (0, 3), (0, 2), (1, 2)])
>>> new[0][2:] == new[1][2:]
True
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dmfb.model import Cell
from scheduler.astar import SearchStats, astar
from scheduler.base import Goal
from scheduler.budget import Budget, OutOfBudget
from scheduler.prioritized import Unit
from scheduler.view import Reservations, TimeExpandedView, cells_array, positions

__all__ = ["CELL_PENALTY", "MOVE_WORK", "PARTNERS", "SHARE_DISCOUNT", "pins_of", "polish_cells"]

CELL_PENALTY = 4
"""Cycles each cycle on a cell no other route uses costs extra in the cell polish (A*'s soft
zone; 8, 16 and 50 gave the same cells on in-vitro_1 before 3-pin nets took part)."""

MOVE_WORK = 100
"""Work units charged per move besides its A* calls and reservation updates: choosing the
nets and comparing the objectives (about 0.1 ms a move on in-vitro_1 and protein_1)."""

CALL_FACTOR = 2
"""The polish charges each of its A* calls this many times its units (the nets' holds and
the soft zone around a call; not refitted since the wavefront's charges were)."""

SHARE_DISCOUNT = 2
"""Of :data:`CELL_PENALTY`, what a new cell costs less where a droplet still to be re-routed
in the same move could pass it by the latest arrival (0: no discount)."""

PARTNERS = 2
"""The most nets moved with the chosen one (1: pairs only; over the four assays with IACA and
A*, seeds 0-2, pairs only gave 5903 / 5915 / 5923 cells against 5902 / 5914 / 5920)."""

Routes = dict[int, list[Cell]]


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
        self.pin_mask = view.pin_mask()
        self.seen = res.work
        self._pos, self._pos_of = None, None  # positions of the routes they were taken of
        # reach[d]: the cells droplet d could pass by the latest arrival (Manhattan).
        xs, ys = np.ogrid[: view.width, : view.height]
        self.reach = [
            abs(xs - a[0]) + abs(ys - a[1]) + abs(xs - b[0]) + abs(ys - b[1]) <= self.latest
            for a, b in ((drop.source, drop.sink) for drop in view.droplets)
        ]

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

    def attempt(self, free: list[Unit], flip: frozenset[int] = frozenset()) -> bool:
        """Re-route the nets ``free`` in this order (the 3-pin nets in ``flip`` with their
        droplets the other way round); True if the objective improved."""
        self.stats["polish"] = self.stats.get("polish", 0) + 1
        self.budget.charge(MOVE_WORK)
        new = self.reroute(free, flip)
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

    def reroute(self, free: list[Unit], flip: frozenset[int] = frozenset()) -> Routes | None:
        """The nets ``free`` re-routed in turn over as few new cells as they can (``res``
        holds the new routes), or None (``res`` as before, also when the budget runs out)."""
        res, view = self.res, self.view
        freed = [d for u in free for d in u.droplets]
        for d in freed:
            res.release(d)
            res.hold(d, view.droplets[d].source)  # the later ones must still get away
        new = dict(self.routes)
        # New cells: all but the pins and the cells of every route that stays (``res`` holds
        # those, and holds at the sources count no cell); each re-routed droplet's new route
        # takes its cells out for the next.
        fresh = (res.used_counts == 0) & ~self.pin_mask
        seq = [(u, d) for u in free
               for d in (self._droplet_order(u)[::-1] if u.net in flip
                         else self._droplet_order(u))]
        done: list[int] = []

        def undo() -> None:
            for j in freed:
                if j in res.routes:  # held, or re-routed already
                    res.release(j)
                res.reserve(j, self.routes[j])

        try:
            for k, (u, d) in enumerate(seq):
                zone = fresh * np.int16(CELL_PENALTY)
                if SHARE_DISCOUNT and k + 1 < len(seq):
                    # A new cell a droplet still to come could reach by the latest arrival
                    # costs a little less: ties go to the cells the next ones may share.
                    later = np.any([self.reach[j] for _, j in seq[k + 1:]], axis=0)
                    zone -= (fresh & later) * np.int16(SHARE_DISCOUNT)
                path = self._cheapest(d, zone[None])
                if path is None:
                    undo()
                    return None
                mate = [j for j in u.droplets if j != d and j in done]
                if mate:
                    path = _merged(path, new[mate[0]])
                new[d] = path
                res.reserve(d, path)
                done.append(d)
                xy = cells_array(path)
                fresh[xy[:, 0], xy[:, 1]] = False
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
        can, its work charged; ``d``, held at its source in ``res``, is released, and held
        again if there is no route."""
        self.res.release(d)
        stats = SearchStats()
        drop = self.view.droplets[d]
        path = None
        try:
            path = astar(self.view, self.res, d, drop.source, 0, Goal(drop.sink), self.latest,
                         soft_zone=zone, penalty=1, stats=stats)
            return path
        finally:
            if path is None:
                self.res.hold(d, drop.source)
            self.budget.charge(CALL_FACTOR * stats.units())

    def near(self, u: Unit, k: int) -> list[Unit]:
        """Net ``u`` and the ``k`` nets whose routes come closest to it (ties at random)."""
        if self._pos_of is not self.routes:  # the routes changed since the last positions
            if self._pos is None:
                self._pos = positions(self.routes, self.latest + 1)
            else:  # a move replaces the lists of the routes it changes
                moved = {d: r for d, r in self.routes.items() if r is not self._pos_of[d]}
                positions(moved, self.latest + 1, out=self._pos)
            self._pos_of = self.routes
        pos = self._pos
        mine = pos[list(u.droplets)]  # (m, T, 2)
        # Per droplet, its closest approach (Chebyshev, at one cycle) to any of u's droplets.
        close = np.abs(mine[:, None] - pos[None]).max(axis=3).min(axis=(0, 2))
        others = [v for v in self.units if v is not u]
        gaps = np.array([close[list(v.droplets)].min() for v in others], dtype=float)
        gaps += self.rng.random(len(others))
        order = np.argsort(gaps, kind="stable")[:k]
        return [u] + [others[i] for i in order]

    def run(self, patience: int) -> bool:
        """The passes and the neighbourhood moves; True if the budget ran out."""
        try:
            for _ in range(2):
                mine = self.own()
                order = sorted((u for u in self.units if mine[u]),
                               key=lambda u: (-mine[u], u.net))
                # Every net tried, gain or not; a 3-pin net both ways round.
                gains = [self.attempt([u], flip) for u in order
                         for flip in (frozenset(), frozenset({u.net}))[: len(u.droplets)]]
                if not any(gains):
                    break
            n = len(self.units)
            misses = 0
            while n > 1 and misses < patience * n:
                self.budget.check()
                u = self.units[int(self.rng.integers(n))]
                k = int(self.rng.integers(1, min(PARTNERS, n - 1) + 1))
                free = self.near(u, k)
                free = [free[i] for i in self.rng.permutation(len(free))]
                flip = frozenset(v.net for v in free
                                 if len(v.droplets) == 2 and self.rng.random() < 0.5)
                misses = 0 if self.attempt(free, flip) else misses + 1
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
