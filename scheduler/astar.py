"""Space-time A* for one droplet: the classic per-droplet router of prioritised routing.

States are ``(cell, cycle)``; every move (four steps or a stall) costs one cycle, so the cost
of a state is its cycle and A* returns the earliest arrival the reservations allow. The
heuristic is exact on an empty chip and consistent:

* fixed sink: ``f = next_park(t + dist(cell, sink))``, the first cycle at or after the
  distance bound at which the sink can be held for good (a parked droplet nearby may keep
  it closed until later); ``dist`` is the BFS distance around blockages
  (:meth:`~scheduler.view.TimeExpandedView.distances`), Manhattan for any other cell;
* ``follow`` goal (merge with a net-mate's route ``m``): the earliest ``t' >= t`` with
  ``manhattan(cell, m[t']) <= t' - t``, the meeting time if nothing were in the way.

A droplet never passes over its sink: it may enter it only to stay (or, for a ``follow``
goal, to merge there). Ties go to the state nearer the goal, then to the lower state
index, so results are deterministic. States are encoded as ``t * width * height + x * height + y``.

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

from heapq import heappop, heappush

import numpy as np

from dmfb.model import Cell
from scheduler.base import Goal
from scheduler.view import Reservations, TimeExpandedView

__all__ = ["AStarRouter", "astar"]


class AStarRouter:
    """:class:`~scheduler.base.DropletRouter` running :func:`astar`.

    ``max_expansions`` bounds the work per call (None: unbounded; the deadline bounds it).
    """

    complete = True
    """A* finds a route whenever one exists (stalls included), so the scheduler need not
    try start stalls itself."""

    optimal = True
    """Each route it returns arrives as early as the reservations allow (the scheduler's
    lower bound on the latest arrival relies on it)."""

    name = "astar"

    def __init__(self, max_expansions: int | None = None):
        self.max_expansions = max_expansions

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
        return astar(view, res, d, start, t0, goal, deadline, max_expansions=self.max_expansions)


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
) -> list[Cell] | None:
    """Droplet ``d``'s earliest route from ``(start, t0)`` to ``goal`` by ``deadline``.

    Returns the cells at cycles ``t0..t_goal`` or None if there is none (or the expansion
    bound is hit). For a ``follow`` goal the route ends at the merge.
    """
    if deadline < t0:
        return None
    w, h = view.width, view.height
    ncell = w * h
    cycles = deadline + 1
    ok_arr = _time_slices(res.allowed_masks(d), cycles) & view.passable_mask(d)[None]
    ok = ok_arr.tobytes()
    c0 = start[0] * h + start[1]
    s0 = t0 * ncell + c0
    if not ok[s0]:
        return None
    sb = view.start_block(d)
    inblock = sb.reshape(-1).tolist() if sb is not None else None
    nbrs = view.neighbours()
    big = max(w + h, deadline) + 2
    span = cycles * ncell
    inf = cycles + 1
    gx, gy = goal.cell
    gc = gx * h + gy
    limit = max_expansions if max_expansions is not None else span + 1
    seen = bytearray(span)
    seen[s0] = 1
    parent: dict[int, int] = {}
    expansions = 0

    if goal.follow is not None:
        return _follow(
            view, ok, ok_arr, inblock, goal.follow, s0, c0, t0, gc, cycles, deadline, limit
        )

    if goal.park:
        col = res.park_column(d, goal.cell)
        if col.shape[0] < cycles:
            col = np.concatenate([col, np.repeat(col[-1:], cycles - col.shape[0])])
        park = col[:cycles] & ok_arr[:, gx, gy]
    else:
        park = ok_arr[:, gx, gy]
    far = 2 * cycles + big  # a distance past any deadline: unreachable
    # nxt[k]: the first cycle >= k at which the goal may be taken (inf past the deadline).
    nxt = [inf] * (4 * cycles + 3 * big)
    best = inf
    for k in range(cycles - 1, -1, -1):
        if park[k]:
            best = k
        nxt[k] = best
    if nxt[t0] > deadline:
        return None
    goal_at = park.tobytes()
    if goal.cell == view.droplets[d].sink:
        hnear = [far if v < 0 else v for v in view.distances(d)]
    else:
        hnear = [abs(x - gx) + abs(y - gy) for x in range(w) for y in range(h)]
    # From t_static on the masks no longer change (every routed droplet parked): there the
    # BFS distance over the open cells is a stronger, still consistent, heuristic, and it
    # cuts a hopeless search off at t_static instead of the deadline.
    t_static = _static_from(ok_arr)

    def static_h() -> list[int]:
        if t_static >= cycles:
            return hnear
        if not goal_at[t_static]:
            return [far] * ncell
        free = ok_arr[t_static].reshape(-1).tolist()
        dfin = view.bfs(free, inblock, gc)
        return [far if v < 0 else max(v, a) for v, a in zip(dfin, hnear, strict=True)]

    hfar = static_h() if t0 >= t_static else None
    if c0 == gc and not goal_at[t0]:
        return None
    h0 = (hfar if t0 >= t_static else hnear)[c0]
    f0 = nxt[t0 + h0]
    if f0 > deadline:
        return None
    # Among equal (f, h), prefer cells other routed droplets already use: fewer used cells.
    fresh = bytearray([1]) * ncell
    for r in res.routes.values():
        if len(r) > 1:
            for x, y in r:
                fresh[x * h + y] = 0
    heap = [((f0 * big + h0) * 2 + 1) * span + s0]
    while heap:
        s = heappop(heap) % span
        t = s // ncell
        c = s - t * ncell
        if c == gc and goal_at[t]:
            return _path(parent, s, s0, ncell, h)
        expansions += 1
        if expansions > limit:
            return None
        t1 = t + 1
        if t1 >= cycles:
            continue
        base = t1 * ncell
        if t1 >= t_static:
            if hfar is None and expansions > ncell:
                # Only a search that struggles pays for it. Every path to a state costs the
                # same (its cycle), so switching to a larger admissible h keeps A* optimal.
                hfar = static_h()
            hrow = hnear if hfar is None else hfar
        else:
            hrow = hnear
        for nc in nbrs[c]:
            ns = base + nc
            if seen[ns] or not ok[ns]:
                continue
            if nc == gc and not goal_at[t1]:
                continue  # a droplet that reaches its sink stays there (rule 10)
            if inblock is not None and inblock[nc] and not inblock[c]:
                continue
            hv = hrow[nc]
            nf = nxt[t1 + hv]
            if nf > deadline:
                continue
            seen[ns] = 1
            parent[ns] = s
            heappush(heap, ((nf * big + hv) * 2 + fresh[nc]) * span + ns)
    return None


def _follow(
    view: TimeExpandedView,
    ok: bytes,
    ok_arr: np.ndarray,
    inblock,
    follow: tuple[Cell, ...],
    s0: int,
    c0: int,
    t0: int,
    sink: int,
    cycles: int,
    deadline: int,
    limit: int,
) -> list[Cell] | None:
    """A* to a merge with the mate's route ``follow`` (see the module docstring)."""
    w, h = view.width, view.height
    ncell = w * h
    nbrs = view.neighbours()
    span = cycles * ncell
    inf = cycles + 1
    big = max(w + h, deadline) + 2
    last = len(follow) - 1
    fx = [follow[min(t, last)][0] for t in range(cycles)]
    fy = [follow[min(t, last)][1] for t in range(cycles)]
    tc = [fx[t] * h + fy[t] for t in range(cycles)]
    memo: dict[int, int] = {}

    def fval(c: int, t: int) -> int:
        key = t * ncell + c
        got = memo.get(key)
        if got is not None:
            return got
        x, y = divmod(c, h)
        out = inf
        for tp in range(t, cycles):
            if abs(x - fx[tp]) + abs(y - fy[tp]) <= tp - t:
                out = tp
                break
        memo[key] = out
        return out

    if c0 == sink and tc[t0] != c0:
        return None
    f0 = fval(c0, t0)
    if f0 > deadline:
        return None
    seen = bytearray(span)
    seen[s0] = 1
    parent: dict[int, int] = {}
    heap = [(f0 * big + f0 - t0) * span + s0]
    expansions = 0
    while heap:
        s = heappop(heap) % span
        t = s // ncell
        c = s - t * ncell
        if c == tc[t]:
            return _path(parent, s, s0, ncell, h)
        expansions += 1
        if expansions > limit:
            return None
        t1 = t + 1
        if t1 >= cycles:
            continue
        base = t1 * ncell
        for nc in nbrs[c]:
            ns = base + nc
            if seen[ns] or not ok[ns]:
                continue
            if nc == sink and tc[t1] != nc:
                continue  # entering the sink is only allowed as the merge
            if inblock is not None and inblock[nc] and not inblock[c]:
                continue
            nf = fval(nc, t1)
            if nf > deadline:
                continue
            seen[ns] = 1
            parent[ns] = s
            heappush(heap, (nf * big + nf - t1) * span + ns)
    return None
