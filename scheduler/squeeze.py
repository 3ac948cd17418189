"""The squeeze: a lower latest arrival by routing through collisions, then removing them.

Hard reservations make a repair greedy: the first droplet re-inserted takes the best way
and the next must go round it. The squeeze relaxes that, as MAPF-LNS2 does (Li et al.,
AAAI 2022). Given a legal routing with latest arrival L, it asks for ``target`` (< L):

1. every droplet that arrives after ``target`` is re-routed to arrive by it, through as few
   cycles in other droplets' exclusion zones as it can (space-time A* with the other
   droplets' :attr:`~scheduler.view.Reservations.zone` as a soft zone; the chip's
   blockages stay hard): the routing now has *collisions* but meets the target;
2. while collisions remain and its rounds last (and the count fell within the last
   ``patience`` rounds), a colliding droplet and up to three
   droplets that pass within two cells of it at the same cycle are freed and re-routed the
   same way, one after the other in a random order; the repair is kept when the *weighted*
   collisions do not increase (plateaus are walked), else undone;
3. no collision left: a legal routing whose latest arrival is at most ``target``.

The weights are a breakout (Morris, AAAI 1993; guided local search): each round that does
not lower the collisions adds one to the weight of the space-time cells where collisions
stand; in the re-routes a cycle on a cell of weight w inside k other droplets' zones costs
k + w zones, and the count a repair is judged by weighs each of those zones 1 + w. A descent
stuck on one or two colliding pairs (most failures on Suite I's 24 x 24 chips) thus moves
them elsewhere instead of giving up (figures in the README and ``docs/scheduler.md``).

The collisions of droplet d are ``sum_t (zone[t, p_d(t)] - 1)``: how many other droplets'
zones (the 3x3 boxes round their cells at t-1, t, t+1, parked after arrival) cover d's cell,
summed over the cycles; zero for every droplet is exactly the static and dynamic rules.
Droplets of a 3-pin net, or bound for a waste reservoir, are exempt from some zones, which
this count does not know, so :func:`applies` leaves subproblems with such a net to the
other moves.

>>> from dmfb.model import Net, Problem, Subproblem
>>> from scheduler.budget import Budget
>>> from scheduler.view import Reservations, TimeExpandedView
>>> sub = Subproblem(1, (), (Net("a", ((0, 2),), (4, 2)), Net("b", ((2, 0),), (2, 4))))
>>> view = TimeExpandedView(Problem("cross", 5, 5, (sub,), 20), sub)
>>> slow = {0: [(0, 2)] * 6 + [(1, 2), (2, 2), (3, 2), (4, 2)],   # waits for b, arrives at 9
...         1: [(2, 0), (2, 1), (2, 2), (2, 3), (2, 4)]}
>>> res = Reservations(view)
>>> for d, r in slow.items():
...     res.reserve(d, r)
>>> got = squeeze(view, res, slow, 8, Budget(1.0), np.random.default_rng(0))
>>> max(len(r) - 1 for r in got.values()) <= 8
True
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dmfb.model import Cell
from scheduler.astar import SearchStats, astar
from scheduler.base import Goal
from scheduler.budget import Budget, OutOfBudget
from scheduler.view import Reservations, TimeExpandedView, positions

__all__ = ["PATIENCE", "PENALTY", "ROUND_WORK", "WEIGHT_CAP", "applies", "collisions",
           "squeeze"]

Routes = dict[int, list[Cell]]

PENALTY = 1000
"""Cycles one cycle in another droplet's zone costs: more than any route the LNS squeezes
(its deadline is the timing constraint or 4 x (width + height), under 1000 up to 124 x 124),
so a route through fewer collisions wins there and the length only breaks ties."""

ROUND_WORK, ROUND_WORK_DROPLET = 50, 4
"""Work units per squeeze round besides its routes and reservation updates, a part per round
and a part per droplet: the positions, the neighbourhood and the compiled collision count
(90-180 us a round on suite2/benchmark_6_minsik's 12 droplets to Suite I's 32; measured as a
squeeze's time outside its re-routes less its reservation updates' units)."""

SIZE = 3
"""The most droplets freed with a colliding one in a round (1 to this many, at random)."""

PATIENCE = 60
"""Rounds without fewer collisions after which a squeeze gives up (by default)."""

RADIUS = 2
"""Droplets within this many cells (Chebyshev) of a colliding one at one cycle are its
neighbourhood."""

WEIGHT_CAP = 100
"""The largest breakout weight of a space-time cell (keeps the route costs in int32)."""

WEIGHT_CELLS = 6000
"""Zone cells per work unit of adding the weights to the zone slices a re-route reads
(compiled, without a branch: 6600-9700 cells a microsecond on 24 x 24 to 48 x 48 chips; a
re-route's own A* units are far more)."""


def applies(view: TimeExpandedView) -> bool:
    """True if no net has two sources or a waste-reservoir sink (see module doc)."""
    return not any(view.may_be_exempt(d) for d in range(len(view.droplets)))


def collisions(
    res: Reservations, pos: np.ndarray, weight: np.ndarray | None = None
) -> np.ndarray:
    """Per droplet, the cycles-weighted count of other droplets' zones over its cells
    (``pos[d, t]`` its cell at cycle t, parked after arrival; ``res`` holds every route),
    each counted ``1 + weight[t, x, y]`` times when a breakout ``weight`` is given."""
    _, coll, weighed = _overlaps(res.zone, pos, _NO_WEIGHT if weight is None else weight, 1)
    return coll if weight is None else weighed


_NO_WEIGHT = np.zeros((0, 0, 0), dtype=np.int16)
"""The ``weight`` of :func:`_overlaps` before the breakout has weighed any cell."""


@njit(cache=True, nogil=True)
def _overlaps(zone, pos, weight, tail):  # pragma: no cover - compiled (the tests run it)
    """``(over, coll, weighed)``: ``over[d, t]``, how many other droplets' zones cover
    droplet d's cell at cycle t (the last slice of ``zone`` for later cycles); per droplet
    their sum ``coll`` and ``weighed``, the sum with each zone counted ``1 + weight`` at its
    space-time cell (``coll`` again if ``weight`` is empty; its last slice stands for later
    cycles too). The last column of ``pos`` stands for ``tail`` cycles (all droplets parked
    there)."""
    last = zone.shape[0] - 1
    drops, n = pos.shape[0], pos.shape[1]
    over = np.empty((drops, n), dtype=np.int64)
    coll = np.zeros(drops, dtype=np.int64)
    weighed = np.zeros(drops, dtype=np.int64)
    for d in range(drops):
        for t in range(n):
            s = min(t, last)
            x, y = pos[d, t, 0], pos[d, t, 1]
            o = zone[s, x, y] - 1
            over[d, t] = o
            times = tail if t == n - 1 else 1
            coll[d] += o * times
            if weight.shape[0] == 0:
                weighed[d] += times * o
            else:
                weighed[d] += times * o * (1 + weight[min(t, weight.shape[0] - 1), x, y])
    return over, coll, weighed


def squeeze(
    view: TimeExpandedView,
    res: Reservations,
    routes: Routes,
    target: int,
    budget: Budget,
    rng: np.random.Generator,
    rounds: int = 150,
    patience: int = PATIENCE,
) -> Routes | None:
    """A legal routing with latest arrival at most ``target``, or None (module doc): at
    most ``rounds`` rounds, and none after ``patience`` rounds without fewer collisions.

    ``res`` must hold ``routes`` and no other droplet (legal, every arrival and ``target`` at
    most the view's horizon, as in the LNS; or, to build a routing from none, every droplet
    waiting at its source for ``horizon + 2`` cycles, so that all are re-routed first: the
    LNS's feasibility first); it holds the answer afterwards, or ``routes`` again
    when None is returned or :class:`~scheduler.budget.OutOfBudget` is raised. Each re-route
    is charged its A* units (without the scheduler's per-call
    :data:`~scheduler.prioritized.BOOKKEEPING_CALL`: none of its bookkeeping surrounds these
    calls), each round :data:`ROUND_WORK` and :data:`ROUND_WORK_DROPLET` a droplet, and
    ``res``'s updates (``res.work``) as they are made, so that the budget ends where the work
    does (charged after the squeeze, its updates took 3 % past a 4.5 s budget on Suite I's
    24 x 24 files).
    """
    n = view.horizon + 2
    round_work = ROUND_WORK + ROUND_WORK_DROPLET * len(view.droplets)
    cur = dict(routes)
    empty = Reservations(view)  # the hard rules: the chip's blockages only
    weight: np.ndarray | None = None  # the breakout's, from the first round without a gain
    weighed = np.empty(0, dtype=res.zone.dtype)  # the zones with the weights, per re-route
    seen = res.work  # the reservation updates charged so far: each charge adds the new ones

    def charge(units: int) -> None:
        nonlocal seen
        units, seen = units + res.work - seen, res.work
        budget.charge(units)

    def settle() -> None:
        """Charge the last updates; a spent budget shows at the caller's next check."""
        try:
            charge(0)
        except OutOfBudget:
            pass

    def reroute(d: int, cycles: int | None = None) -> list[Cell] | None:
        """Droplet d's cheapest route by the target through the zones (and the weights);
        ``cycles``: the zone slices read, the last standing for all later ones."""
        nonlocal weighed
        stats = SearchStats()
        drop = view.droplets[d]
        soft = res.zone[:cycles]
        if weight is not None:
            if weighed.shape != soft.shape:
                weighed = np.empty_like(soft)
            soft = _add_weights(soft, weight[:cycles], weighed)
            charge(soft.size // WEIGHT_CELLS)
        try:
            return astar(view, empty, d, drop.source, 0, Goal(drop.sink), target,
                         soft_zone=soft, penalty=PENALTY, stats=stats)
        finally:
            charge(stats.units())  # the router's work alone: no scheduler bookkeeping here

    def restore() -> None:
        for d in cur:
            if cur[d] is not routes[d]:
                res.release(d)
                res.reserve(d, routes[d])

    try:
        for d in [d for d, r in cur.items() if len(r) - 1 > target]:
            res.release(d)
            r = reroute(d)
            if r is None:  # no way by the target even through the others
                res.reserve(d, routes[d])
                restore()
                return None
            res.reserve(d, r)
            cur[d] = r
        # Every route now ends by ``target``: from cycle target + 1 on all droplets are parked
        # and every zone, overlap and weight is the same each cycle, so one column (the last
        # of ``pos``, the last zone slice a re-route reads) stands for those ``tail`` cycles.
        # (So the re-routes' cost of staying for ever reads the tail's weights too, even
        # where the zone array has grown past ``n``; weights there come only from parked
        # droplets colliding at neighbouring sinks, which no squeeze can resolve.)
        m = min(n, target + 2)
        tail = n - m + 1
        pos = positions(cur, m)
        # over: the overlaps of ``pos`` (valid while ``res`` holds ``cur``); coll per droplet.
        over, coll, _ = _overlaps(res.zone, pos, _NO_WEIGHT, tail)
        total = weighted = int(coll.sum())
        best, calm = total, 0
        for _ in range(rounds):
            if total == 0:
                return cur
            if total < best:
                best, calm = total, 0
            calm += 1
            if calm > patience:
                break  # no fewer collisions for a while: give up early
            charge(round_work)
            bad = np.flatnonzero(coll > 0)
            d = int(bad[int(rng.integers(len(bad)))])
            close = (np.abs(pos - pos[d][None]).max(axis=2) <= RADIUS).any(axis=1)
            near = [int(j) for j in np.flatnonzero(close) if j != d]
            rng.shuffle(near)
            free = [d] + near[: int(rng.integers(1, SIZE + 1))]
            rng.shuffle(free)
            old = {j: cur[j] for j in free}
            for j in free:
                res.release(j)
            new: Routes = {}
            for j in free:
                r = reroute(j, m)
                if r is None:
                    break
                res.reserve(j, r)
                new[j] = r
            kept = False
            if len(new) == len(free):
                trial = pos.copy()
                for j, r in new.items():
                    trial[j] = positions({0: r}, m)[0]
                o, got, heavy = _overlaps(res.zone, trial,
                                          _NO_WEIGHT if weight is None else weight, tail)
                now = int(heavy.sum())
                if now <= weighted:
                    kept, gained = True, int(got.sum()) < total
                    cur.update(new)
                    pos, over, coll, total, weighted = trial, o, got, int(got.sum()), now
                    if gained:
                        continue
            if not kept:
                for j in new:
                    res.release(j)
                for j in free:
                    res.reserve(j, old[j])
            # No fewer collisions: weigh the cells where they stand (the breakout).
            if weight is None:
                weight = np.zeros(res.zone.shape, dtype=res.zone.dtype)
            hit, at = np.nonzero(over > 0)
            head = at < m - 1
            cells = (at[head], pos[hit[head], at[head], 0], pos[hit[head], at[head], 1])
            weight[cells] = np.minimum(weight[cells] + 1, WEIGHT_CAP)
            if not head.all():  # the parked tail's collisions weigh each of its cycles
                xs, ys = pos[hit[~head], m - 1, 0], pos[hit[~head], m - 1, 1]
                weight[m - 1 : n, xs, ys] = np.minimum(weight[m - 1 : n, xs, ys] + 1,
                                                       WEIGHT_CAP)
            weighted = int(_overlaps(res.zone, pos, weight, tail)[2].sum())
            charge(round_work)  # the weights and the weighted count: another round's
        if total == 0:
            return cur
        restore()
        return None
    except OutOfBudget:
        _settle(res, cur)
        restore()
        raise
    finally:
        settle()  # the updates since the last charge, those putting ``routes`` back included


@njit(cache=True, nogil=True)
def _add_weights(zone, weight, out):  # pragma: no cover - compiled (the tests run it)
    """``out = zone + weight * (zone > 0)`` in one pass; returns ``out``."""
    z, w, o = zone.reshape(-1), weight.reshape(-1), out.reshape(-1)
    for i in range(z.size):
        o[i] = z[i] + w[i] * (z[i] > 0)  # no branch: vectorised (10x a branch's speed)
    return out


def _settle(res: Reservations, cur: Routes) -> None:
    """After an interrupted round: every droplet of ``cur`` reserved on its ``cur`` route."""
    for d, r in cur.items():
        if d in res.routes and res.routes[d] != r:
            res.release(d)
        if d not in res.routes:
            res.reserve(d, r)
