"""Prioritised multi-droplet routing with a repair loop, generic over the per-droplet router.

Nets are routed one after another through the :class:`~scheduler.view.Reservations`; each
routed droplet becomes an obstacle in space-time for the later ones. Droplets not yet routed
are held at their sources at cycle 0 so earlier ones keep clear of them. A 3-pin net routes
one droplet to the sink, then the other with a ``follow`` goal: it meets its mate's route
anywhere and rides along with it from the merge on.

When a net cannot be routed by the deadline the repair loop runs, within the work budget
(:mod:`scheduler.budget`: the router's counted work, so the result does not depend on the
machine or its load):

1. rip-up and reroute (concession): find the net's best route with only the waiting
   droplets in the way, rip up the routed nets that conflict with it, route the failed net,
   then route the ripped-up nets again (they concede the space they held);
2. after too many rip-ups, restart with a new order: the failed net moves to the front,
   then (orders already tried) random orders with it first, drawn from ``seed``;
3. a router that is not complete (the ant colony) also gets start stalls: the droplet waits
   ``k`` cycles at its source, then searches.

Where plain prioritised routing fails within ``forward_share`` of the budget (dense chips
where early droplets park in the others' way), the subproblem is also searched backwards
in time: droplets then depart as late as they can and all arrive by a common cycle.

A post-pass lowers the latest arrival: it asks for a solution with every arrival below the
best one, starting with the latest net first, until that fails or the lower bound (every
net alone on the chip) is met.

>>> from dmfb.model import Net, Problem, Subproblem
>>> from scheduler.astar import AStarRouter
>>> sub = Subproblem(1, (), (Net("a", ((0, 2),), (4, 2)), Net("b", ((2, 0),), (2, 4))))
>>> p = Problem("cross", 5, 5, (sub,), 20)
>>> sol = PrioritizedScheduler(AStarRouter()).solve(p, sub)
>>> sol.routed, sol.latest_arrival
(True, 8)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from dmfb.model import Cell, DropletRoute, Net, Problem, Rect, Subproblem, SubproblemSolution
from scheduler.astar import SearchStats, astar
from scheduler.base import DropletRouter, Goal
from scheduler.bounds import lower_bound
from scheduler.budget import WORK_PER_SECOND, Budget, OutOfBudget, default_seconds
from scheduler.view import Reservations, TimeExpandedView, cells_array

__all__ = ["PrioritizedScheduler", "Unit", "initial_order", "routes_conflict", "units_of"]


@dataclass(frozen=True)
class Unit:
    """One net to route: its index and its droplets' indices in the view (1 or 2)."""

    net: int
    droplets: tuple[int, ...]


def _dist(a: Cell, b: Cell) -> int:
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


BOOKKEEPING_CALL, BOOKKEEPING_DROPLET = 77, 8
"""Units the scheduler charges per router call besides the router's own work: its
bookkeeping around a call (reservations, holds, conflict checks against the routed nets),
a part per call and a part per droplet of the subproblem. Fitted to the CPU time outside the
router calls of the prioritised-only A* and IACA solvers on assays, Suite I and II files and
a dense chip (``benchmarks/calibrate_work.py --part scheduler``)."""


def bookkeeping(view: TimeExpandedView) -> int:
    """The scheduler's units per router call on ``view`` (:data:`BOOKKEEPING_CALL`)."""
    return round(BOOKKEEPING_CALL + BOOKKEEPING_DROPLET * len(view.droplets))


def units_of(view: TimeExpandedView) -> list[Unit]:
    """The nets of the view as units, in net order."""
    by_net: dict[int, list[int]] = {}
    for d, drop in enumerate(view.droplets):
        by_net.setdefault(drop.net_index, []).append(d)
    return [Unit(n, tuple(ds)) for n, ds in sorted(by_net.items())]


def initial_order(view: TimeExpandedView, units: list[Unit]) -> list[Unit]:
    """The droplet-order heuristic.

    Droplets that wait in place (source = sink) first, as they have no choice; then nets
    whose sink lies in no other net's way (the bounding box of its pins, grown by one);
    then by longest Manhattan distance first; then by net index.
    """
    boxes = {}
    for u in units:
        pins = [view.droplets[d].source for d in u.droplets] + [view.droplets[u.droplets[0]].sink]
        xs, ys = [p[0] for p in pins], [p[1] for p in pins]
        boxes[u.net] = (min(xs) - 1, min(ys) - 1, max(xs) + 1, max(ys) + 1)

    def key(u: Unit) -> tuple:
        sink = view.droplets[u.droplets[0]].sink
        dist = max(_dist(view.droplets[d].source, sink) for d in u.droplets)
        in_way = sum(
            1
            for v in units
            if v.net != u.net
            and boxes[v.net][0] <= sink[0] <= boxes[v.net][2]
            and boxes[v.net][1] <= sink[1] <= boxes[v.net][3]
        )
        return (dist > 0, in_way, -dist, u.net)

    return sorted(units, key=key)


def routes_conflict(view: TimeExpandedView, i: int, ri: list[Cell], j: int, rj: list[Cell]) -> bool:
    """True if droplets ``i`` and ``j`` on routes ``ri``, ``rj`` (parked after) break a rule."""
    kind = view.exempt_kind(i, j)
    if kind == "mate":
        return False  # one 3-pin net's droplets may always meet
    sx, sy = view.droplets[i].sink
    return _too_close(cells_array(ri), cells_array(rj), kind == "waste", sx, sy)


@njit(cache=True, nogil=True)
def _too_close(a, b, waste, sx, sy):  # pragma: no cover - compiled (the tests run it)
    """Do routes ``a``, ``b`` (``(L, 2)`` cells, parked after) come within one cell of each
    other at the same or adjacent cycles, other than where ``waste`` exempts them (both
    inside the 3 x 3 box of the waste sink ``(sx, sy)`` they share)?"""
    la, lb = a.shape[0], b.shape[0]
    n = max(la, lb) + 1
    for t in range(n):
        ax, ay = a[min(t, la - 1), 0], a[min(t, la - 1), 1]
        for s in range(max(t - 1, 0), min(t + 2, n)):
            bx, by = b[min(s, lb - 1), 0], b[min(s, lb - 1), 1]
            if abs(ax - bx) <= 1 and abs(ay - by) <= 1:
                if not (waste and max(abs(ax - sx), abs(ay - sy)) <= 1
                        and max(abs(bx - sx), abs(by - sy)) <= 1):
                    return True
    return False


def _impossible(view: TimeExpandedView) -> str:
    """Why no router can succeed, where it shows at a glance: two droplets of different nets
    side by side at cycle 0, or parked side by side for good at their sinks; else ""."""
    drops = view.droplets
    for i in range(len(drops)):
        for j in range(i + 1, len(drops)):
            a, b = drops[i], drops[j]
            if a.net_index == b.net_index:
                continue
            for what, ca, cb in (("sources", a.source, b.source), ("sinks", a.sink, b.sink)):
                if _dist(ca, cb) and max(abs(ca[0] - cb[0]), abs(ca[1] - cb[1])) > 1:
                    continue
                if not view.exempt(i, j, ca, cb):
                    na, nb = a.net.name, b.net.name
                    return f"the {what} of nets {na!r} and {nb!r} are adjacent: {ca}, {cb}"
    return ""


def _seconds(time_limit: float | None, view: TimeExpandedView) -> float:
    """The budget: ``time_limit``, or the default for the view's size."""
    if time_limit is not None:
        return time_limit
    return default_seconds(view.width, view.height, len(view.droplets))


def _hold(res: Reservations, view: TimeExpandedView, d: int, mode: str) -> None:
    """Hold a droplet not (or no longer) routed at its source: at cycle 0 only (``"start"``),
    or parked there until it is routed (``"wait"``)."""
    if mode == "wait":
        res.reserve(d, [view.droplets[d].source])
    else:
        res.hold(d, view.droplets[d].source)


def _reversed_view(problem: Problem, sub: Subproblem) -> TimeExpandedView | None:
    """The subproblem run backwards in time: each droplet starts at its sink and ends at its
    source. The fluidic rules are symmetric in time, so a reversed solution with common end
    ``T``, read backwards, is a forward one in which every droplet departs as late as it
    can and all arrive by ``T``. Each sink becomes a one-cell module its droplet may leave
    but never re-enter (forwards: it never passes over its sink before it arrives there).

    None where the reversal does not apply: 3-pin nets (merging would become splitting),
    waste reservoirs, droplets starting inside a module, or a source on another's sink.
    """
    sinks = {net.sink for net in sub.nets}
    for net in sub.nets:
        if net.is_three_pin or net.to_waste or net.sources[0] == net.sink:
            return None
        if sub.is_blocked(net.sources[0]) or net.sources[0] in sinks:
            return None
    nets = tuple(
        Net(net.name, (net.sink,), net.sources[0], net.source_names, net.sink_name)
        for net in sub.nets
    )
    blocks = sub.blocks + tuple(Rect(x, y, x, y, "sink") for x, y in sorted(sinks))
    rsub = Subproblem(sub.index, blocks, nets, sub.timing_constraint)
    return TimeExpandedView(problem, rsub)


def _unreverse(rview: TimeExpandedView, routes: dict[int, list[Cell]], t_star: int):
    """Forward routes from the reversed ones: cell at t = reversed cell at T - t."""
    out = {}
    for d, rev in routes.items():
        last = len(rev) - 1
        fwd = [rev[min(t_star - t, last)] for t in range(t_star + 1)]
        while len(fwd) > 1 and fwd[-2] == fwd[-1]:
            fwd.pop()  # parked at the sink: the route ends on arrival
        out[d] = fwd
    return out


class PrioritizedScheduler:
    """Routes a subproblem net by net with ``router``, repairing failures (module doc).

    * ``time_limit``: the work budget for one subproblem in reference seconds (see
      :mod:`scheduler.budget`), repair and post-pass included (None: 4.5, grown with cells
      x droplets past 48 x 48 x 48, see :func:`~scheduler.budget.default_seconds`); counted
      work, not a clock, so the result is the same on any machine and under any load;
    * ``wall_cap``: a wall-clock safety net in seconds (None: off); the result's reason says
      when it fired;
    * ``seed``: for the random orders of the repair loop (and nothing else);
    * ``post_pass``: run the post-pass that lowers the latest arrival; it gives up after
      ``improve_tries`` failed searches for one cycle less (None: the number of nets, at
      least 3);
    * ``max_rips``: rip-ups per net before the loop restarts with a new order;
    * ``max_restarts``: orders tried before giving up (besides the time limit);
    * ``max_start_stalls``: start stalls tried for a router that is not complete;
    * ``reverse``: when the forward search fails within ``forward_share`` of the time limit,
      route the time-reversed subproblem (latest departures, see :func:`_reversed_view`).
    """

    name = "prioritized"

    def __init__(
        self,
        router: DropletRouter,
        *,
        time_limit: float | None = None,
        wall_cap: float | None = None,
        seed: int = 0,
        post_pass: bool = True,
        max_rips: int = 3,
        max_restarts: int = 10_000,
        max_start_stalls: int = 4,
        reverse: bool = True,
        forward_share: float = 0.4,
        improve_tries: int | None = None,
    ):
        self.router = router
        if time_limit is not None and not time_limit > 0:
            raise ValueError(f"time_limit must be positive, not {time_limit}")
        self.time_limit = None if time_limit is None else float(time_limit)
        if not 0 <= forward_share <= 1:
            raise ValueError(f"forward_share must be in [0, 1], not {forward_share}")
        for name, v in (("max_rips", max_rips), ("max_restarts", max_restarts),
                        ("max_start_stalls", max_start_stalls)):
            if v < 0:
                raise ValueError(f"{name} must be >= 0, not {v}")
        if improve_tries is not None and improve_tries < 1:
            raise ValueError(f"improve_tries must be >= 1, not {improve_tries}")
        self.wall_cap = wall_cap
        self.seed = seed
        self.post_pass = post_pass
        self.max_rips = max_rips
        self.max_restarts = max_restarts
        self.max_start_stalls = max_start_stalls
        self.reverse = reverse
        self.forward_share = forward_share
        self.improve_tries = improve_tries
        self.stats: dict[str, int] = {}
        self._budget = Budget(0.0)
        self._bookkeeping = True

    def get_params(self) -> dict:
        """The constructor parameters (scikit-learn style); ``router`` is the router object."""
        names = ("router time_limit wall_cap seed post_pass max_rips max_restarts "
                 "max_start_stalls reverse forward_share improve_tries").split()
        return {n: getattr(self, n) for n in names}

    # -- one droplet, one net ---------------------------------------------------------------

    def _route_droplet(
        self, view: TimeExpandedView, res: Reservations, d: int, goal: Goal, deadline: int
    ) -> list[Cell] | None:
        start = view.droplets[d].source
        path = self._call(view, res, d, start, 0, goal, deadline)
        if path is not None or self.router.complete:
            return path
        for k in range(1, self.max_start_stalls + 1):
            if k > deadline or not res.allowed(d, start, k - 1):
                break
            path = self._call(view, res, d, start, k, goal, deadline)
            if path is not None:
                return [start] * k + path
        return None

    def _call(self, view, res, d, start, t0, goal, deadline) -> list[Cell] | None:
        """One router call, its work charged to the budget."""
        self.stats["calls"] = self.stats.get("calls", 0) + 1
        w0 = self.router.work
        try:
            return self.router(view, res, d, start, t0, goal, deadline)
        finally:
            own = bookkeeping(view) if self._bookkeeping else 0
            self._budget.charge(self.router.work - w0 + own)

    def _route_unit(
        self, view: TimeExpandedView, res: Reservations, u: Unit, deadline: int,
        mode: str = "start",
    ) -> dict[int, list[Cell]] | None:
        """Route net ``u`` in ``res`` (its droplets' holds released) and reserve it; on failure
        its droplets are held again as ``mode`` says (see :meth:`_hold`)."""
        self._budget.check()
        for d in u.droplets:
            if d in res.routes:
                res.release(d)
        sink = view.droplets[u.droplets[0]].sink
        out = None
        if len(u.droplets) == 1:
            d = u.droplets[0]
            r = self._route_droplet(view, res, d, Goal(sink), deadline)
            if r is not None:
                res.reserve(d, r)
                out = {d: r}
        else:
            a, b = u.droplets
            # A droplet that starts on the sink goes first (it only waits there); otherwise
            # the farther droplet first, so the nearer one can meet it on its way.
            firsts = sorted(
                (a, b),
                key=lambda d: (
                    view.droplets[d].source != sink,
                    -_dist(view.droplets[d].source, sink),
                    d,
                ),
            )
            for first in firsts:
                second = b if first == a else a
                ra = self._route_droplet(view, res, first, Goal(sink), deadline)
                if ra is None:
                    continue
                res.reserve(first, ra)
                # Either meet the mate on its way and ride along, or go to the sink on one's
                # own and merge there: whichever arrives first, then adds fewer cells.
                options = []
                rb = self._route_droplet(view, res, second, Goal(sink, follow=tuple(ra)), deadline)
                if rb is not None:
                    options.append(list(rb) + list(ra[len(rb) :]))
                rb = self._route_droplet(view, res, second, Goal(sink), deadline)
                if rb is not None:
                    options.append(list(rb))
                if not options:
                    res.release(first)
                    continue
                used = set(ra)
                rb = min(options, key=lambda r: (max(len(r), len(ra)), len(set(r) - used)))
                res.reserve(second, rb)
                out = {first: ra, second: rb}
                break
        if out is None:
            for d in u.droplets:
                _hold(res, view, d, mode)
        return out

    def _soft(
        self, view: TimeExpandedView, alone: Reservations, zone: np.ndarray, d: int, cap: int
    ) -> list[Cell] | None:
        """Droplet ``d``'s route through as few of ``zone``'s cycles as it can (space-time A*
        with soft zones), its work charged."""
        stats = SearchStats()
        src, sink = view.droplets[d].source, view.droplets[d].sink
        try:
            return astar(view, alone, d, src, 0, Goal(sink), cap, soft_zone=zone, stats=stats)
        finally:
            self._budget.charge(stats.units())

    def route_unit(
        self, view: TimeExpandedView, res: Reservations, u: Unit, deadline: int, budget: Budget,
        bookkeeping: bool = True,
    ) -> dict[int, list[Cell]] | None:
        """Route net ``u`` around what ``res`` holds and reserve it (None: no route by
        ``deadline``, ``res`` unchanged but for the holds), charging ``budget`` the router's
        work and, with ``bookkeeping``, the scheduler's own per call (a caller that charges
        ``res.work`` and its own checks passes False)."""
        saved = self._budget, self._bookkeeping
        self._budget, self._bookkeeping = budget, bookkeeping
        try:
            return self._route_unit(view, res, u, deadline)
        finally:
            self._budget, self._bookkeeping = saved

    # -- the repair loop --------------------------------------------------------------------

    def _attempt(
        self,
        view: TimeExpandedView,
        units: list[Unit],
        order: list[Unit],
        deadline: int,
        mode: str = "start",
    ) -> tuple[dict[int, list[Cell]] | None, Unit | None, str]:
        """Route in ``order`` with rip-up and reroute; returns (routes, None, "") or the net
        that could not be placed and why. ``mode`` says how waiting droplets are held."""
        res = Reservations(view)
        for d in range(len(view.droplets)):
            _hold(res, view, d, mode)
        routes: dict[int, list[Cell]] = {}
        placed: dict[int, Unit] = {}
        rank = {u.net: k for k, u in enumerate(order)}
        pending = list(order)
        rips: dict[int, int] = {}
        after: dict[int, set[int]] = {}
        while pending:
            u = pending.pop(0)
            got = self._route_unit(view, res, u, deadline, mode)
            if got is not None:
                routes.update(got)
                placed[u.net] = u
                continue
            if mode == "wait":
                # First let the waiting droplets in the way go before u, keeping the routed.
                # The nets u was moved ahead of keep waiting at their sources; the other
                # waiting droplets are held at cycle 0 only (in place in res, undone below).
                stay = {d for v in units if v.net in after.get(u.net, ()) for d in v.droplets}
                loose = [
                    d
                    for d in range(len(view.droplets))
                    if d not in routes and d not in stay and d not in u.droplets
                ]
                for d in loose:
                    res.release(d)
                    res.hold(d, view.droplets[d].source)
                way = self._route_unit(view, res, u, deadline, "start")
                for d in u.droplets:
                    res.release(d)
                    _hold(res, view, d, mode)
                for d in loose:
                    res.release(d)
                    _hold(res, view, d, mode)
                if way is not None and rips.get(u.net, 0) < self.max_rips:
                    waiting = self._in_way(view, u, way, pending)
                    if waiting:
                        rips[u.net] = rips.get(u.net, 0) + 1
                        for v in waiting:
                            after.setdefault(v.net, set()).update({u.net}, after.get(u.net, ()))
                        rest = [v for v in pending if v not in waiting]
                        pending = waiting + [u] + rest
                        continue
            # Concession: the net's own best route with only the waiting droplets around.
            alone = Reservations(view)
            for d, drop in enumerate(view.droplets):
                if d not in u.droplets:
                    alone.hold(d, drop.source)
            ideal = self._route_unit(view, alone, u, deadline, "start")
            if ideal is not None and len(u.droplets) == 1 and placed:
                # Prefer the route through as few routed droplets' zones as possible, so the
                # rip-up disturbs little.
                d = u.droplets[0]
                alone.release(d)
                res.release(d)
                # Detours beyond twice the direct arrival are not worth the search.
                cap = min(deadline, 2 * len(ideal[d]) + 10)
                soft = self._soft(view, alone, res.zone, d, cap)
                _hold(res, view, d, mode)
                alone.reserve(d, ideal[d])
                if soft is not None:
                    ideal = {d: soft}
            if ideal is None:
                return None, u, f"no route by cycle {deadline} even with the other nets ripped up"
            if rips.get(u.net, 0) >= self.max_rips:
                return None, u, "blocked by routed nets (rip-up limit reached)"
            rips[u.net] = rips.get(u.net, 0) + 1
            blockers = [
                v
                for v in placed.values()
                if any(
                    routes_conflict(view, i, ideal[i], j, routes[j])
                    for i in u.droplets
                    for j in v.droplets
                )
            ]
            waiting = []
            if mode == "wait":
                # Droplets still parked at their sources in the way go first.
                waiting = self._in_way(view, u, ideal, pending)
            if not blockers and not waiting:
                return None, u, "no route found"
            self.stats["rips"] = self.stats.get("rips", 0) + len(blockers)
            for v in blockers:
                for d in v.droplets:
                    res.release(d)
                    _hold(res, view, d, mode)
                    del routes[d]
                del placed[v.net]
            rest = [v for v in pending if v not in waiting]
            pending = waiting + [u] + sorted(blockers, key=lambda v: rank[v.net]) + rest
        return routes, None, ""

    @staticmethod
    def _in_way(
        view: TimeExpandedView, u: Unit, way: dict[int, list[Cell]], pending: list[Unit]
    ) -> list[Unit]:
        """The waiting nets whose droplets, parked at their sources, block ``way``."""
        return [
            v
            for v in pending
            if any(
                routes_conflict(view, i, way[i], j, [view.droplets[j].source])
                for i in u.droplets
                for j in v.droplets
            )
        ]

    def _search(
        self,
        view: TimeExpandedView,
        units: list[Unit],
        order: list[Unit],
        deadline: int,
        rng: np.random.Generator,
        max_restarts: int,
        state: dict | None = None,
    ) -> tuple[dict[int, list[Cell]] | None, list[Unit], str]:
        """Restart :meth:`_attempt` with new orders until one routes every net.

        Each order is tried with waiting droplets held at cycle 0 only, then held parked at
        their sources until routed (which settles droplets queued in a corridor). A ``state``
        dict lets a search cut off by the budget resume where it stopped."""
        state = {} if state is None else state
        tried: set[tuple[int, ...]] = state.setdefault("tried", set())
        fails: dict[int, int] = state.setdefault("fails", {})
        order = state.get("order", order)
        reason = ""
        for _ in range(max(1, max_restarts // 2)):
            state["order"] = order
            tried.add(tuple(u.net for u in order))
            failed = None
            for mode in ("start", "wait"):
                self.stats["restarts"] = self.stats.get("restarts", 0) + 1
                routes, failed, why = self._attempt(view, units, order, deadline, mode)
                if routes is not None:
                    return routes, order, ""
                reason = f"net {view.sub.nets[failed.net].name!r}: {why}"
                if why.startswith("no route by cycle"):
                    return None, order, reason
            fails[failed.net] = fails.get(failed.net, 0) + 1
            rest = [v for v in order if v.net != failed.net]
            nxt = [failed] + rest
            tries = 0
            while tuple(v.net for v in nxt) in tried and tries < 20:
                # Random orders, nets that failed often drawn towards the front.
                keys = {v.net: rng.random() / (1 + fails.get(v.net, 0)) for v in units}
                nxt = sorted(units, key=lambda v: keys[v.net])
                tries += 1
            order = nxt
        return None, order, reason

    # -- the whole subproblem ---------------------------------------------------------------

    def solve(
        self,
        problem: Problem,
        sub: Subproblem,
        deadline: int | None = None,
        budget: Budget | None = None,
        horizon: int | None = None,
        post_until: float | None = None,
        give_up: float | None = None,
    ) -> SubproblemSolution:
        """Route every net of ``sub`` by ``deadline``, which defaults to (and is capped at)
        the view's horizon: the timing constraint, or ``4 * (width + height)`` cycles where
        that is looser (``horizon`` overrides it). ``budget``: the work budget to draw on
        (None: ``time_limit``); ``post_until``: the post-pass stops once this share of it is
        spent (the first solution may use all of it); ``give_up``: no first solution is
        searched for once this share is spent (None: the whole budget)."""
        view = TimeExpandedView(problem, sub, horizon=horizon)
        if budget is None:
            budget = Budget(_seconds(self.time_limit, view), self.wall_cap)
        self._budget = budget
        self.stats = {}
        deadline = view.horizon if deadline is None else min(deadline, view.horizon)
        out = SubproblemSolution(index=sub.index, routed=False, status="failed")
        out.bound = lower_bound(problem, sub, view)
        reason = _impossible(view)
        if reason or out.bound is None:
            out.status = "infeasible"
            out.reason = reason or "a droplet cannot reach its sink"
            return out
        best, reason = self._solve_view(problem, sub, view, deadline, out.bound, post_until,
                                        give_up)
        out.work = budget.spent / WORK_PER_SECOND
        if best is None:
            out.reason = reason or "no route found"
            if (give_up is not None and budget.spent >= give_up * budget.limit
                    and "given up" not in out.reason):
                out.reason += f"; given up at {give_up:.0%} of the work budget"
            return out
        out.routed, out.status = True, "feasible"
        for d, drop in enumerate(view.droplets):
            out.droplets.append(DropletRoute(drop.net.name, drop.source, drop.sink, best[d]))
        return out

    def _solve_view(
        self,
        problem: Problem,
        sub: Subproblem,
        view: TimeExpandedView,
        deadline: int,
        bound: int,
        post_until: float | None = None,
        give_up: float | None = None,
    ) -> tuple[dict[int, list[Cell]] | None, str]:
        """Forward search, then (where it applies) the reversed one, then the post-pass."""
        budget = self._budget

        def until(share: float | None) -> Budget:
            # A stage's budget, ending at ``share`` of the whole (None: all of it) or at
            # ``give_up``; a fresh child per stage, as a child counts only its own charges.
            if give_up is not None:
                share = give_up if share is None else min(share, give_up)
            return budget if share is None else budget.until(share)

        units = units_of(view)
        rng = np.random.default_rng(self.seed)
        order = initial_order(view, units)
        rview = _reversed_view(problem, sub) if self.reverse else None
        forward: dict = {}
        best, reason = None, ""
        # Leave budget for the reversed search should the forward one fail.
        self._budget = until(self.forward_share if rview is not None else None)
        try:
            best, order, reason = self._search(
                view, units, order, deadline, rng, self.max_restarts, forward
            )
        except OutOfBudget:
            reason = reason or "forward search out of budget"
        self._budget = budget  # the forward share is spent; the rest is the whole budget's
        try:
            bound = max(bound, self._single_bound(view, units))
            if best is None and rview is not None:
                # The reversed search until 80% of the budget, then forwards again.
                self._budget = until(0.8)
                try:
                    best, why = self._solve_reversed(rview, bound, deadline, rng)
                finally:
                    self._budget = budget
                reason = reason if best is not None or not why else f"{reason}; reversed: {why}"
                if best is None:
                    self._budget = until(None)
                    best, order, _ = self._search(
                        view, units, order, deadline, rng, self.max_restarts, forward
                    )
            if best is not None and self.post_pass:
                self._budget = budget if post_until is None else budget.until(post_until)
                best, order = self._improve(view, units, order, best, rng, rview, bound)
        except OutOfBudget as exc:
            if best is None:
                spent = f"{exc}" if budget.wall_fired else (
                    f"work budget of {budget.seconds:g} s exhausted" if give_up is None else
                    f"given up at {give_up:.0%} of the work budget of {budget.seconds:g} s")
                reason = f"{reason}; {spent}" if reason else spent
        finally:
            self._budget = budget
        return best, reason

    def _solve_reversed(
        self, rview: TimeExpandedView, bound: int, deadline: int, rng: np.random.Generator
    ) -> tuple[dict[int, list[Cell]] | None, str]:
        """Route the time-reversed subproblem for a common arrival ``T`` from ``bound`` up:
        every droplet leaves its source as late as it can (see :func:`_reversed_view`)."""
        units = units_of(rview)
        order = initial_order(rview, units)
        step = max(1, bound // 10)
        lo, hi = bound, deadline
        found: dict[int, list[Cell]] | None = None
        t_star = lo
        why = ""
        while t_star <= hi:
            self.stats["reversed"] = self.stats.get("reversed", 0) + 1
            try:
                got, order, why = self._search(rview, units, order, t_star, rng, 4)
            except OutOfBudget:
                break
            if got is not None:
                found = _unreverse(rview, got, t_star)
                hi = t_star - 1
                if t_star - step < lo or step == 1:
                    break
                t_star -= step - 1  # step back between the last failure and success
                step = 1
                continue
            lo = t_star + 1
            t_star += step
        return found, why

    def _single_bound(self, view: TimeExpandedView, units: list[Unit]) -> int:
        """With an ``optimal`` router: the latest of the 3-pin nets' arrivals each alone on
        the chip (a lower bound that sees their merges); else 0. A lone droplet's arrival
        alone is its BFS distance, which :func:`~scheduler.bounds.lower_bound` takes."""
        bound = 0
        if not self.router.optimal:
            return bound
        for u in units:
            if len(u.droplets) == 1:
                continue
            res = Reservations(view)
            got = self._route_unit(view, res, u, view.horizon)
            if got is not None:
                bound = max(bound, max(len(r) - 1 for r in got.values()))
        return bound

    def _improve(
        self,
        view: TimeExpandedView,
        units: list[Unit],
        order: list[Unit],
        best: dict[int, list[Cell]],
        rng: np.random.Generator,
        rview: TimeExpandedView | None = None,
        bound: int | None = None,
    ) -> tuple[dict[int, list[Cell]], list[Unit]]:
        """Lower the latest arrival while the budget lasts (the post-pass).

        Asks for every arrival by ``T - k`` (latest nets first in the order; forwards, then
        reversed where that applies), ``k`` a quarter of the gap to the lower bound, then
        single cycles; stops at the first target neither finds, or at the bound."""
        if bound is None:
            bound = max(lower_bound(view.problem, view.sub, view) or 0,
                        self._single_bound(view, units))
        latest = max(len(r) - 1 for r in best.values())
        step = max(1, (latest - bound) // 4)
        restarts = max(2, min(len(units), 8))
        misses = 0
        tries = self.improve_tries if self.improve_tries is not None else max(3, len(units))
        while latest > bound:
            target = max(bound, latest - step)
            late = [u for u in order if max(len(best[d]) - 1 for d in u.droplets) == latest]
            trial = late + [u for u in order if u not in late]
            self.stats["improve"] = self.stats.get("improve", 0) + 1
            try:
                got, trial, _ = self._search(view, units, trial, target, rng, restarts)
                if got is None and rview is not None:
                    runits = units_of(rview)
                    rorder = initial_order(rview, runits)
                    rgot, _, _ = self._search(rview, runits, rorder, target, rng, 4)
                    if rgot is not None:
                        got, trial = _unreverse(rview, rgot, target), order
            except OutOfBudget:
                break
            if got is None:
                if step == 1:
                    misses += 1
                    if misses >= tries:
                        break
                    # Try again from a shuffled order (the rng has moved on).
                    order = [order[k] for k in rng.permutation(len(order))]
                step = 1
                continue
            misses = 0
            best, order = got, trial
            latest = max(len(r) - 1 for r in best.values())
        return best, order
