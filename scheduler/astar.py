"""Space-time A* for one droplet: the classic per-droplet router of prioritised routing.

States are ``(cell, cycle)``; every move (four steps or a stall) takes one cycle. One search
loop (:func:`astar`) serves three goals, each a small class that gives the start's rank, the
goal test and the rank of each move:

* fixed sink (:class:`~scheduler.base.Goal` with a cell): the cost of a state is its cycle,
  so A* returns the earliest arrival the reservations allow. The heuristic is
  ``f = next_park(t + dist(cell, sink))``, the first cycle at or after the distance bound at
  which the sink can be held for good (a parked droplet nearby may keep it closed until
  later); ``dist`` is the BFS distance around blockages
  (:meth:`~scheduler.view.TimeExpandedView.distances`), Manhattan for any other cell. Once
  every routed droplet is parked the masks no longer change, and a struggling search
  switches to the BFS distance over the open cells there (stronger, still consistent);
* ``follow`` goal (merge with a net-mate's route ``m``): the earliest ``t' >= t`` with
  ``manhattan(cell, m[t']) <= t' - t``, the meeting time if nothing were in the way;
* soft zones (``soft_zone``, e.g. another :attr:`~scheduler.view.Reservations.zone`): a
  fixed sink where each cycle spent in a counted zone costs ``penalty`` extra cycles (and
  parking in one costs its remaining cycles' worth, a zone that never ends 100 times more),
  so the route crosses them as little as possible; heuristic ``g + dist``.

A droplet never passes over its sink: it may enter it only to stay (or, for a ``follow``
goal, to merge there). Ties go to the state nearer the goal (soft zones: the cheaper one),
then, at a sink, to cells other routed droplets already use (fewer used cells), then to the
lower state index, so results are deterministic. States are encoded as
``t * width * height + x * height + y``.

Wherever it applies (a fixed sink, no ``max_expansions``, a droplet outside any start module)
:func:`astar` sweeps a wavefront instead (:mod:`scheduler.wavefront`, one array operation per
cycle rather than one heap operation per state): a route of the same cost (the same earliest
arrival; the same soft-zone cost), with its own ties; ``method="heap"`` forces the loop below.

Work (:class:`AStarRouter` ``work``, :mod:`scheduler.budget` units, ~1 us of the reference
machine): per heap-search call 70, per expansion 1, per pushed state 1, and one per 400 mask cells
built (the time slices of the open states, the static BFS, the merge heuristic's scans).
Fitted by least squares to the per-call CPU time of the calls the prioritised scheduler makes
on protein_1, in-vitro_1, suite1/test_12_12_2 and suite1/test_24_24_1 on the project VM
(2-core AMD EPYC); ``work / 1e6`` is then 0.7-1.4x the calls' CPU seconds there
(``benchmarks/ants_droplets.py --calibrate``).

>>> from dmfb.model import Net, Problem, Subproblem
>>> from scheduler.base import Goal
>>> from scheduler.view import Reservations, TimeExpandedView
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (3, 2)),))
>>> view = TimeExpandedView(Problem("p", 5, 5, (sub,), 20), sub)
>>> route = astar(view, Reservations(view), 0, (0, 0), 0, Goal((3, 2)), 20)
>>> len(route) - 1, route[0], route[-1]
(5, (0, 0), (3, 2))
"""

from __future__ import annotations

from dataclasses import dataclass
from heapq import heappop, heappush

import numpy as np

from dmfb.model import Cell
from scheduler.base import Goal
from scheduler.view import Reservations, TimeExpandedView
from scheduler.wavefront import cheapest_route, earliest_route, handles

__all__ = ["METHODS", "AStarRouter", "SearchStats", "astar"]

METHODS = ("auto", "heap")
"""How :func:`astar` searches: the wavefront where it applies, or always the heap."""

_W_CALL = 70
"""Work units per call of the heap search (the open-state slices and goal tables aside; a
call the wavefront serves charges its own, :mod:`scheduler.wavefront`)."""
_W_EXPANSION = 1
"""Work units per expanded state."""
_W_PUSH = 1
"""Work units per state pushed on the heap (its rank computed)."""
_CELLS_PER_UNIT = 400
"""Mask cells built (time slices, static BFS, merge-heuristic scans) per work unit."""


@dataclass
class SearchStats:
    """Counters over :func:`astar` calls (the work :class:`AStarRouter` charges)."""

    calls: int = 0
    expansions: int = 0
    pushes: int = 0
    cells: int = 0
    """Mask cells built: time slices of the open states, static BFS, merge-heuristic scans."""
    sweep_calls: int = 0
    """Calls the wavefront served (charged their own per-call part, in ``sweep_units``)."""
    sweep_units: int = 0
    """Work of the wavefront sweeps (:mod:`scheduler.wavefront`), already in units."""

    def add(self, other: SearchStats) -> None:
        """Add ``other``'s counts to these."""
        self.calls += other.calls
        self.sweep_calls += other.sweep_calls
        self.expansions += other.expansions
        self.pushes += other.pushes
        self.cells += other.cells
        self.sweep_units += other.sweep_units

    def units(self) -> int:
        """The work of these counts in :mod:`scheduler.budget` units (module doc)."""
        return (
            (self.calls - self.sweep_calls) * _W_CALL
            + self.expansions * _W_EXPANSION
            + self.pushes * _W_PUSH
            + self.cells // _CELLS_PER_UNIT
            + self.sweep_units
        )


class AStarRouter:
    """:class:`~scheduler.base.DropletRouter` running :func:`astar`.

    ``max_expansions`` bounds the expansions per call (None: unbounded, the deadline bounds
    the search); with a bound the router is no longer ``complete``. ``method``: see
    :func:`astar` (``"auto"``: the wavefront wherever it applies).
    """

    name = "astar"

    optimal = True
    """Each route it returns arrives as early as the reservations allow (the scheduler's
    lower bound on the latest arrival relies on it)."""

    def __init__(self, *, max_expansions: int | None = None, method: str = "auto"):
        if max_expansions is not None and (
            isinstance(max_expansions, bool) or int(max_expansions) != max_expansions
            or max_expansions < 1
        ):
            raise ValueError(
                f"max_expansions must be a positive integer or None, not {max_expansions!r}"
            )
        if method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
        self.max_expansions = None if max_expansions is None else int(max_expansions)
        self.method = method
        self.complete = self.max_expansions is None
        """Without an expansion bound A* finds a route whenever one exists (stalls included),
        so the scheduler need not try start stalls itself."""
        self.stats = SearchStats()
        self.work = 0
        """Work of all calls so far, in :mod:`scheduler.budget` units (module doc)."""

    def get_params(self) -> dict:
        """The constructor parameters (scikit-learn style)."""
        return {"max_expansions": self.max_expansions, "method": self.method}

    def __repr__(self) -> str:
        return f"AStarRouter(max_expansions={self.max_expansions!r}, method={self.method!r})"

    def __call__(
        self,
        view: TimeExpandedView,
        res: Reservations,
        d: int,
        start: Cell,
        t0: int,
        goal: Goal,
        deadline: int,
    ) -> list[Cell] | None:
        """Droplet ``d``'s earliest route to ``goal``, or None."""
        call = SearchStats()
        try:
            return astar(
                view, res, d, start, t0, goal, deadline,
                max_expansions=self.max_expansions, stats=call, method=self.method,
            )
        finally:
            self.stats.add(call)
            self.work += call.units()


def _time_slices(arr: np.ndarray, cycles: int) -> np.ndarray:
    """``arr`` cut or padded (repeating the last slice) to ``cycles`` slices."""
    if arr.shape[0] >= cycles:
        return arr[:cycles]
    extra = np.repeat(arr[-1:], cycles - arr.shape[0], axis=0)
    return np.concatenate([arr, extra], axis=0)


def _static_from(ok_arr: np.ndarray) -> int:
    """The first cycle from which every slice equals the last one (all droplets parked)."""
    differs = (ok_arr != ok_arr[-1]).reshape(ok_arr.shape[0], -1).any(axis=1)
    idx = np.flatnonzero(differs)
    return int(idx[-1]) + 1 if idx.size else 0


def _path(parent: dict[int, int], s: int, s0: int, ncell: int, h: int) -> list[Cell]:
    out = []
    while True:
        x, y = divmod(s % ncell, h)
        out.append((x, y))
        if s == s0:
            break
        s = parent[s]
    out.reverse()
    return out


class _Space:
    """The open states of droplet ``d`` up to ``deadline``, flat ``t * ncell + c``."""

    def __init__(
        self, view: TimeExpandedView, res: Reservations, d: int, deadline: int,
        stats: SearchStats,
    ):
        self.view, self.d, self.deadline = view, d, deadline
        self.w, self.h = view.width, view.height
        self.ncell = self.w * self.h
        self.cycles = deadline + 1
        self.span = self.cycles * self.ncell
        self.ok_arr = _time_slices(res.allowed_masks(d), self.cycles) & view.passable_mask(d)[None]
        self.ok = self.ok_arr.tobytes()
        sb = view.start_block(d)
        self.inblock = sb.reshape(-1).tolist() if sb is not None else None
        self.nbrs = view.neighbours()
        self.big = max(self.w + self.h, deadline) + 2
        """Above any heuristic value of a pushed state."""
        self.stats = stats
        stats.cells += self.span


class _SinkGoal:
    """Reach ``goal.cell`` (and hold it for good if ``goal.park``) as early as possible."""

    def __init__(self, sp: _Space, res: Reservations, goal: Goal):
        self.sp = sp
        view, d, cycles = sp.view, sp.d, sp.cycles
        gx, gy = goal.cell
        self.gc = gx * sp.h + gy
        if goal.park:
            park = _time_slices(res.park_column(d, goal.cell), cycles) & sp.ok_arr[:, gx, gy]
        else:
            park = sp.ok_arr[:, gx, gy]
        self.goal_at = park.tobytes()
        self.far = 2 * cycles + sp.big  # a distance past any deadline: unreachable
        inf = cycles + 1
        # nxt[k]: the first cycle >= k at which the goal may be taken (inf past the deadline).
        self.nxt = nxt = [inf] * (4 * cycles + 3 * sp.big)
        best = inf
        for k in range(cycles - 1, -1, -1):
            if park[k]:
                best = k
            nxt[k] = best
        if goal.cell == view.droplets[d].sink:
            self.hnear = [self.far if v < 0 else v for v in view.distances(d)]
        else:
            self.hnear = [abs(x - gx) + abs(y - gy) for x in range(sp.w) for y in range(sp.h)]
        self.t_static = _static_from(sp.ok_arr)
        self.hfar: list[int] | None = None
        # Among equal (f, h), prefer cells other routed droplets already use: fewer used cells.
        self.fresh = bytearray((res.used_counts == 0).astype(np.uint8).tobytes())
        self.base = 2 * sp.big

    def _static_h(self) -> list[int]:
        """From ``t_static`` on: the BFS distance over the open cells (at least ``hnear``)."""
        sp, ts = self.sp, self.t_static
        if ts >= sp.cycles:
            return self.hnear
        if not self.goal_at[ts]:
            return [self.far] * sp.ncell
        sp.stats.cells += 4 * sp.ncell
        free = sp.ok_arr[ts].reshape(-1)
        dfin = sp.view.bfs(free, sp.inblock, self.gc)
        return [self.far if v < 0 else max(v, a) for v, a in zip(dfin, self.hnear, strict=True)]

    def _row(self, t: int, expansions: int) -> list[int]:
        if t < self.t_static:
            return self.hnear
        if self.hfar is None and expansions > self.sp.ncell:
            # Only a search that struggles pays for it. Every path to a state costs the same
            # (its cycle), so switching to a larger admissible h keeps A* optimal.
            self.hfar = self._static_h()
        return self.hnear if self.hfar is None else self.hfar

    def first(self, c0: int, t0: int) -> tuple[int, int, int] | None:
        """``(g, f, tie)`` of the start, or None if the goal is out of reach."""
        if (c0 == self.gc and not self.goal_at[t0]) or self.nxt[t0] > self.sp.deadline:
            return None
        if t0 >= self.t_static:
            self.hfar = self._static_h()
        h0 = self._row(t0, 0)[c0]
        f0 = self.nxt[t0 + h0]
        return None if f0 > self.sp.deadline else (0, f0, h0 * 2 + 1)

    def reached(self, c: int, t: int) -> bool:
        """True at the goal."""
        return c == self.gc and self.goal_at[t]

    def rank(self, nc: int, t1: int, g: int, expansions: int) -> tuple[int, int, int] | None:
        """``(g, f, tie)`` of the move to ``nc`` at ``t1``, or None if it leads nowhere."""
        if nc == self.gc and not self.goal_at[t1]:
            return None  # a droplet that reaches its sink stays there (rule 10)
        hv = (self.hnear if t1 < self.t_static else self._row(t1, expansions))[nc]
        nf = self.nxt[t1 + hv]
        return None if nf > self.sp.deadline else (g + 1, nf, hv * 2 + self.fresh[nc])


class _SoftGoal(_SinkGoal):
    """A fixed sink where each cycle in a zone of ``soft_zone`` costs ``penalty`` cycles."""

    def __init__(
        self, sp: _Space, res: Reservations, goal: Goal, soft_zone: np.ndarray, penalty: int
    ):
        super().__init__(sp, res, goal)
        zone = _time_slices(soft_zone, sp.cycles).astype(np.int64)
        self.cost = (zone.reshape(-1) * penalty).tolist()
        gx, gy = goal.cell
        forever = int(soft_zone[-1, gx, gy]) * penalty * 100
        self.park_cost = (np.cumsum(zone[::-1, gx, gy])[::-1] * penalty + forever).tolist()
        # Keys (g + h) * base + g: base bounds every g.
        self.base = sp.cycles * (1 + int(zone.max(initial=0)) * penalty) + self.park_cost[0] + 1
        sp.stats.cells += 2 * zone.size

    def first(self, c0: int, t0: int) -> tuple[int, int, int] | None:
        """``(g, f, tie)`` of the start, or None if the goal is out of reach."""
        h0 = self.hnear[c0]
        if (c0 == self.gc and not self.goal_at[t0]) or t0 + h0 > self.sp.deadline:
            return None
        g0 = self.cost[t0 * self.sp.ncell + c0]
        return g0, g0 + h0, g0

    def rank(self, nc: int, t1: int, g: int, expansions: int) -> tuple[int, int, int] | None:
        """``(g, f, tie)`` of the move to ``nc`` at ``t1``, or None if it leads nowhere."""
        hv = self.hnear[nc]
        if t1 + hv > self.sp.deadline:
            return None
        ng = g + 1 + self.cost[t1 * self.sp.ncell + nc]
        if nc == self.gc:
            if not self.goal_at[t1]:
                return None  # a droplet that reaches its sink stays there (rule 10)
            ng += self.park_cost[t1]
        return ng, ng + hv, ng


class _FollowGoal:
    """Meet the net-mate's route ``goal.follow`` as early as possible (the merge)."""

    def __init__(self, sp: _Space, goal: Goal):
        self.sp = sp
        h, cycles = sp.h, sp.cycles
        follow = goal.follow
        last = len(follow) - 1
        self.fx = [follow[min(t, last)][0] for t in range(cycles)]
        self.fy = [follow[min(t, last)][1] for t in range(cycles)]
        self.tc = [self.fx[t] * h + self.fy[t] for t in range(cycles)]
        self.sink = goal.cell[0] * h + goal.cell[1]
        self.memo: dict[int, int] = {}
        self.base = sp.big

    def _meet(self, c: int, t: int) -> int:
        """The earliest cycle the mate's route can be met from ``c`` at ``t`` (Manhattan)."""
        key = t * self.sp.ncell + c
        got = self.memo.get(key)
        if got is not None:
            return got
        x, y = divmod(c, self.sp.h)
        fx, fy = self.fx, self.fy
        out = self.sp.cycles + 1
        for tp in range(t, self.sp.cycles):
            if abs(x - fx[tp]) + abs(y - fy[tp]) <= tp - t:
                out = tp
                break
        self.sp.stats.cells += min(out, self.sp.cycles) - t + 1
        self.memo[key] = out
        return out

    def first(self, c0: int, t0: int) -> tuple[int, int, int] | None:
        """``(g, f, tie)`` of the start, or None if the goal is out of reach."""
        if c0 == self.sink and self.tc[t0] != c0:
            return None
        f0 = self._meet(c0, t0)
        return None if f0 > self.sp.deadline else (0, f0, f0 - t0)

    def reached(self, c: int, t: int) -> bool:
        """True at the merge."""
        return c == self.tc[t]

    def rank(self, nc: int, t1: int, g: int, expansions: int) -> tuple[int, int, int] | None:
        """``(g, f, tie)`` of the move to ``nc`` at ``t1``, or None if it leads nowhere."""
        if nc == self.sink and self.tc[t1] != nc:
            return None  # entering the sink is only allowed as the merge
        nf = self._meet(nc, t1)
        return None if nf > self.sp.deadline else (g + 1, nf, nf - t1)


def astar(
    view: TimeExpandedView,
    res: Reservations,
    d: int,
    start: Cell,
    t0: int,
    goal: Goal,
    deadline: int,
    *,
    max_expansions: int | None = None,
    soft_zone: np.ndarray | None = None,
    penalty: int = 8,
    stats: SearchStats | None = None,
    method: str = "auto",
) -> list[Cell] | None:
    """Droplet ``d``'s cheapest route from ``(start, t0)`` to ``goal`` by ``deadline``.

    Without ``soft_zone`` the cheapest is the earliest arrival; with it (a ``zone[t, x, y]``
    count array, e.g. another :class:`Reservations`' ``zone``; fixed sinks only) each cycle
    in a counted zone costs ``penalty`` cycles more. Returns the cells at cycles
    ``t0..t_goal`` (for a ``follow`` goal the route ends at the merge), or None if there is
    none by the deadline or ``max_expansions`` is reached. ``stats`` collects the counts.
    ``method``: ``"auto"`` sweeps the wavefront (:mod:`scheduler.wavefront`, a route of the
    same cost, found one cycle at a time) wherever it applies (a fixed sink, no
    ``max_expansions``, no start module), else runs the heap search; ``"heap"`` always runs
    the heap search.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
    stats = SearchStats() if stats is None else stats
    stats.calls += 1
    if deadline < t0:
        return None
    if method == "auto" and max_expansions is None and handles(view, d, goal):
        # The wavefront reads one slice of the reservations per sweep (in its sweep units).
        stats.sweep_calls += 1
        if soft_zone is None:
            return earliest_route(view, res, d, start, t0, goal, deadline, stats=stats)
        return cheapest_route(view, res, d, start, t0, goal, deadline, soft_zone, penalty,
                              stats=stats)
    sp = _Space(view, res, d, deadline, stats)
    if goal.follow is not None:
        if soft_zone is not None:
            raise ValueError("soft_zone applies to a fixed sink, not to a follow goal")
        spec: _SinkGoal | _FollowGoal = _FollowGoal(sp, goal)
    elif soft_zone is not None:
        spec = _SoftGoal(sp, res, goal, soft_zone, penalty)
    else:
        spec = _SinkGoal(sp, res, goal)
    limit = sp.span + 1 if max_expansions is None else max_expansions
    return _search(sp, spec, start, t0, limit)


def _search(
    sp: _Space, spec: _SinkGoal | _FollowGoal, start: Cell, t0: int, limit: int
) -> list[Cell] | None:
    """The A* loop: pops by ``(f, tie, g, state)``; a state is expanded once."""
    ncell, span, ok, nbrs, inblock = sp.ncell, sp.span, sp.ok, sp.nbrs, sp.inblock
    c0 = start[0] * sp.h + start[1]
    s0 = t0 * ncell + c0
    got = spec.first(c0, t0) if ok[s0] else None
    if got is None:
        return None
    g0, f0, q0 = got
    base, rank = spec.base, spec.rank
    cost = {s0: g0}
    parent: dict[int, int] = {}
    done = bytearray(span)
    heap = [(f0 * base + q0) * span + s0]
    expansions = pushes = 0
    try:
        while heap:
            s = heappop(heap) % span
            if done[s]:
                continue  # a stale entry (soft zones: a cheaper one came first)
            done[s] = 1
            t, c = divmod(s, ncell)
            if spec.reached(c, t):
                return _path(parent, s, s0, ncell, sp.h)
            expansions += 1
            if expansions > limit:
                return None
            if t + 1 >= sp.cycles:
                continue
            t1, g = t + 1, cost[s]
            for nc in nbrs[c]:
                ns = t1 * ncell + nc
                if done[ns] or not ok[ns]:
                    continue
                if inblock is not None and inblock[nc] and not inblock[c]:
                    continue  # no entering the start module from outside
                r = rank(nc, t1, g, expansions)
                if r is None or cost.get(ns, r[0] + 1) <= r[0]:
                    continue
                cost[ns] = r[0]
                parent[ns] = s
                pushes += 1
                heappush(heap, (r[1] * base + r[2]) * span + ns)
        return None
    finally:
        sp.stats.expansions += expansions
        sp.stats.pushes += pushes
