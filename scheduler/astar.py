"""Space-time A* for one droplet: the classic per-droplet router of prioritised routing.

States are ``(cell, cycle)``; every move (four steps or a stall) costs one cycle, so the cost
of a state is its cycle and A* returns the earliest arrival the reservations allow. The
heuristic is exact on an empty chip and consistent:

* fixed sink: ``f = next_park(t + manhattan(cell, sink))``, the first cycle at or after the
  Manhattan bound at which the sink can be held for good (a parked droplet nearby may keep
  it closed until later);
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
    inblock = sb.tobytes() if sb is not None else None
    nbrs = view.neighbours()
    big = max(w + h, deadline) + 2
    span = cycles * ncell
    inf = cycles + 1

    if goal.follow is None:
        gx, gy = goal.cell
        gc = gx * h + gy
        if goal.park:
            park = _time_slices(res.park_masks(d), cycles)[:, gx, gy] & ok_arr[:, gx, gy]
        else:
            park = ok_arr[:, gx, gy]
        # nxt[k]: the first cycle >= k at which the goal may be taken (inf past the deadline).
        nxt = [inf] * (cycles + big + 2)
        best = inf
        for k in range(cycles - 1, -1, -1):
            if park[k]:
                best = k
            nxt[k] = best
        if nxt[t0] > deadline:
            return None
        goal_at = park.tobytes()
        hcell = [abs(x - gx) + abs(y - gy) for x in range(w) for y in range(h)]

        def fval(c: int, t: int) -> int:
            return nxt[t + hcell[c]]

        def done(c: int, t: int) -> bool:
            return c == gc and goal_at[t] == 1

    else:
        follow = goal.follow
        last = len(follow) - 1
        tc = [follow[min(t, last)][0] * h + follow[min(t, last)][1] for t in range(cycles)]
        fx = [follow[min(t, last)][0] for t in range(cycles)]
        fy = [follow[min(t, last)][1] for t in range(cycles)]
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

        def done(c: int, t: int) -> bool:
            return c == tc[t]

        hcell = None

    def hval(c: int, t: int) -> int:
        if hcell is not None:
            return hcell[c]
        return fval(c, t) - t

    sink_c = goal.cell[0] * h + goal.cell[1]
    if c0 == sink_c and not done(c0, t0):
        return None
    f0 = fval(c0, t0)
    if f0 > deadline:
        return None
    seen = bytearray(span)
    seen[s0] = 1
    parent: dict[int, int] = {}
    heap = [((f0 * big + hval(c0, t0)) * span + s0)]
    expansions = 0
    limit = max_expansions if max_expansions is not None else span + 1
    while heap:
        key = heappop(heap)
        s = key % span
        t, c = divmod(s, ncell)
        if done(c, t):
            out = []
            while True:
                x, y = divmod(s % ncell, h)
                out.append((x, y))
                if s == s0:
                    break
                s = parent[s]
            out.reverse()
            return out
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
            if inblock is not None and inblock[nc] and not inblock[c]:
                continue
            if nc == sink_c and not done(nc, t1):
                continue  # a droplet that reaches its sink stays there (rule 10)
            nf = fval(nc, t1)
            if nf > deadline:
                continue
            seen[ns] = 1
            parent[ns] = s
            heappush(heap, (nf * big + hval(nc, t1)) * span + ns)
    return None
