"""A droplet's earliest route by a space-time wavefront: breadth-first search one cycle at a time.

Every move takes one cycle, so the earliest arrival is found by sweeping the set of cells a
droplet can occupy at each cycle: ``reach[t+1] = grow(reach[t]) & open[t+1]``, where ``grow``
adds the four neighbours (a stall keeps the cell) and ``open`` is the
:class:`~scheduler.view.Reservations` mask. The first cycle at which the sink is reached and
can be held for good is the earliest arrival, the same one space-time A* finds; the route is
read back through the stored sweeps. A search costs the same whatever the congestion, where
A* pays per expanded state in Python.

Read back, a route prefers (from the sink backwards) cells that other routed droplets already
use, so the solution uses fewer cells; then a stall, then the four steps in
:data:`~scheduler.view.STEPS` order. The choice is deterministic.

Handled here: a fixed sink (``Goal(cell)``, with or without ``park``), plain
(:func:`earliest_route`) or with soft zones (:func:`cheapest_route`, min-plus: a cost per
cell and cycle). A ``follow`` goal (a 3-pin merge) and droplets starting inside a blockage
are left to the heap search of :func:`scheduler.astar.astar`.

Both sweeps run thousands of times a case (the LNS repairs, the squeezes, the cell polish),
so both are compiled with numba: one loop per cycle over the box of cells still within reach
of the start (and, for the min-plus sweep, of the sink by the deadline), where numpy would
make several calls over the whole array per cycle.

Work (:mod:`scheduler.budget` units, added to :class:`~scheduler.astar.SearchStats`
``sweep_units``): a part per call, per sweep, per cell of the sweeps' boxes and per cycle
read back, fitted to the calls' time (about a microsecond a unit on the project VM).

>>> from dmfb.model import Net, Problem, Subproblem
>>> from scheduler.base import Goal
>>> from scheduler.view import Reservations, TimeExpandedView
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (3, 2)),))
>>> view = TimeExpandedView(Problem("p", 5, 5, (sub,), 20), sub)
>>> route = earliest_route(view, Reservations(view), 0, (0, 0), 0, Goal((3, 2)), 20)
>>> len(route) - 1, route[0], route[-1]
(5, (0, 0), (3, 2))
"""

from __future__ import annotations

import threading
import weakref
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from dmfb.model import Cell
from scheduler.base import Goal
from scheduler.view import STEPS, Reservations, TimeExpandedView

if TYPE_CHECKING:
    from scheduler.astar import SearchStats

__all__ = ["cheapest_route", "earliest_route", "handles"]

_W_REACH_CALL, _W_REACH_SWEEP, _REACH_CELLS, _W_REACH_BACK = 25, 0.23, 256, 0.41
"""A breadth-first search (:func:`earliest_route`, compiled): 25 units a call, 0.23 a sweep,
one per 256 cells of the sweeps' boxes and 0.41 a cycle read back."""
_W_DP_CALL, _W_DP, _CELLS_DP, _BOX_DP = 53, 0.95, 222, 851
"""A min-plus search (:func:`cheapest_route`, compiled): 53 units a call, 0.95 a sweep, one
per 222 cells it computes (those of its box within reach of the start and of the sink,
Manhattan) and one per 851 cells of the box (those it only marks unreachable).

Both are fitted to the time of the calls the default solvers make (A* + LNS and IACA + LNS;
the squeezes, the cell polish and the LNS repairs) on Suite I and dense chips on the project
VM (AMD EPYC); ``benchmarks/calibrate_work.py`` refits them and prints work over time per
benchmark. A call the wavefront serves pays no heap-search call units
(:class:`~scheduler.astar.SearchStats`)."""
_MASK_CELLS = 400
"""Mask cells per unit where a droplet's masks of every cycle must be built (net-mates, waste
partners; as :mod:`scheduler.astar` counts them)."""


def handles(view: TimeExpandedView, d: int, goal: Goal) -> bool:
    """True if :func:`earliest_route` can search this goal for droplet ``d``."""
    return goal.follow is None and view.start_block(d) is None


def earliest_route(
    view: TimeExpandedView,
    res: Reservations,
    d: int,
    start: Cell,
    t0: int,
    goal: Goal,
    deadline: int,
    *,
    stats: SearchStats | None = None,
) -> list[Cell] | None:
    """Droplet ``d``'s earliest route from ``(start, t0)`` to ``goal.cell`` by ``deadline``
    (the cells at cycles ``t0..arrival``), or None; ``stats`` gets the work."""
    w, h = view.width, view.height
    spent = _check(view, res, d, goal, "earliest_route", t0, deadline)
    if spent is None:
        return None
    spent += _W_REACH_CALL
    try:
        col = _goal_column(view, res, d, start, t0, goal)
        if col is None:
            return None
        last = len(col) - 1
        if start == goal.cell:
            return [start] if col[min(t0, last)] else None
        sx, sy = goal.cell
        x0, y0 = start
        through = _through(view, goal.cell)[0]
        mode, closed = _closed(view, res, d)
        args = (closed, mode, through, t0, deadline, x0, y0, sx, sy, np.ascontiguousarray(col))
        cycles = deadline - t0 + 1
        layers = _bool_buffer(cycles, w, h)
        arrival, sweeps, boxed = _reach(*args, layers)
        if arrival == _MORE:  # a long search: all its layers afresh (counted once, as one)
            layers = np.empty((cycles, w, h), dtype=np.bool_)
            arrival, sweeps, boxed = _reach(*args, layers)
        spent += round(_W_REACH_SWEEP * sweeps + boxed / _REACH_CELLS)
        if arrival < 0:
            return None
        n = arrival - t0
        spent += round(_W_REACH_BACK * n)
        path = _reach_back(layers, n, x0, y0, sx, sy, res.used_counts, _MOVES)
        return [tuple(c) for c in path.tolist()]
    finally:
        if stats is not None:
            stats.sweep_units += spent


def _check(
    view: TimeExpandedView, res: Reservations, d: int, goal: Goal, name: str, t0: int,
    deadline: int,
) -> int | None:
    """Refuse a goal the sweeps do not handle; None if the deadline is already past, else
    the units of the masks the search will build (counted before :func:`_goal_column` builds
    and caches them)."""
    if not handles(view, d, goal):
        raise ValueError(f"{name} handles a fixed sink outside any start blockage")
    if deadline < t0:
        return None
    return res.mask_cost(d) // _MASK_CELLS


def _through(view: TimeExpandedView, sink: Cell) -> tuple[np.ndarray, np.ndarray]:
    """The cells a droplet bound for ``sink`` may pass (off the blockages, and never over its
    own sink: the sink is only ever a route's last cell), and their complement padded by a
    closed border, flat; kept per view and sink (read-only), as the sweeps ask for them on
    every call."""
    kept = _THROUGH.get(view)
    if kept is None:
        kept = _THROUGH[view] = {}
    hit = kept.get(sink)
    if hit is None:
        through = ~view.blocked
        through[sink] = False
        off = np.ones((view.width + 2, view.height + 2), dtype=np.bool_)
        off[1:-1, 1:-1] = ~through
        hit = kept[sink] = (through, off.reshape(-1))
        for a in hit:
            a.flags.writeable = False
    return hit


_THROUGH: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Per view: :func:`_through`'s arrays by sink."""


def _closed(view: TimeExpandedView, res: Reservations, d: int) -> tuple[int, np.ndarray]:
    """What the reservations close to droplet ``d``, for the compiled sweeps: nothing (no
    route reserved, as in the squeezes), the zone counts, or the masks of every cycle of a
    droplet with a net-mate or waste partner (some zones do not count for it)."""
    if not res.routes:
        return _OPEN, res.zone
    if not view.may_be_exempt(d):
        return _ZONE, res.zone
    return _MASK, res.allowed_masks(d)


def _goal_column(
    view: TimeExpandedView, res: Reservations, d: int, start: Cell, t0: int, goal: Goal
) -> np.ndarray | None:
    """``col[t]``: may droplet ``d`` take its goal at cycle ``t`` (and hold it, with
    ``goal.park``)? None if the search cannot start: the start or the goal in a blockage (the
    heap search never reaches such a goal either), or the start closed at ``t0``. One slice of
    the reservations per sweep follows: no masks of every cycle are built."""
    if view.blocked[goal.cell] or view.blocked[start]:
        return None
    col = res.park_column(d, goal.cell) if goal.park else res.allowed_column(d, goal.cell)
    if not res.allowed_column(d, start)[min(t0, len(col) - 1)]:
        return None
    return col


def cheapest_route(
    view: TimeExpandedView,
    res: Reservations,
    d: int,
    start: Cell,
    t0: int,
    goal: Goal,
    deadline: int,
    soft_zone: np.ndarray,
    penalty: int,
    *,
    stats: SearchStats | None = None,
) -> list[Cell] | None:
    """Droplet ``d``'s cheapest route to ``goal.cell`` by ``deadline`` where each cycle costs
    1 and each cycle in a zone counted by ``soft_zone[t, x, y]`` costs ``penalty`` more per
    count (parking in one: its cycles' worth up to the deadline, a zone that never ends 100
    times more): the cost :func:`scheduler.astar.astar` minimises with ``soft_zone``, found
    by one min-plus sweep per cycle (:func:`_min_plus`, compiled). None if there is no route."""
    w, h = view.width, view.height
    spent = _check(view, res, d, goal, "cheapest_route", t0, deadline)
    if spent is None:
        return None
    spent += _W_DP_CALL
    try:
        col = _goal_column(view, res, d, start, t0, goal)
        if col is None:
            return None
        if start == goal.cell:
            return [start] if col[min(t0, len(col) - 1)] else None
        zlast = soft_zone.shape[0] - 1
        sx, sy = goal.cell
        # park[t]: holding the sink from cycle t to the deadline, then 100 x the zone that
        # never ends (A*'s accounting, so that both find routes of one cost).
        zs = soft_zone[np.minimum(np.arange(deadline + 1), zlast), sx, sy].astype(np.int64)
        forever = int(soft_zone[zlast, sx, sy]) * penalty * 100
        park = np.cumsum(zs[::-1])[::-1] * penalty + forever
        off = _through(view, goal.cell)[1]  # the border and what ``through`` bars
        mode, closed = _closed(view, res, d)
        soft = np.ascontiguousarray(soft_zone)
        args = (soft, penalty, off, closed, mode, t0, deadline, start[0],
                start[1], sx, sy, np.ascontiguousarray(col), zs, park)
        cycles, cells = deadline - t0 + 1, (w + 2) * (h + 2)
        layers = _buffer(cycles, cells)
        best_t, sweeps, swept, boxed = _min_plus(*args, layers)
        if best_t == _MORE:  # a long search: all its layers afresh (counted once, as one)
            layers = np.empty((cycles, cells), dtype=np.int32)
            best_t, sweeps, swept, boxed = _min_plus(*args, layers)
        spent += round(_W_DP * sweeps + swept / _CELLS_DP + boxed / _BOX_DP)
        if best_t < 0:
            return None
        path = _cost_back(layers, best_t - t0, w, h, sx, sy, soft, penalty, t0,
                          res.used_counts, _MOVES)
        return [tuple(c) for c in path.tolist()]  # Python ints, ~9x faster than per item
    finally:
        if stats is not None:
            stats.sweep_units += spent


_OPEN, _ZONE, _MASK = 0, 1, 2
"""How the compiled sweeps read ``closed`` (:func:`_closed`): nothing closed, closed where the
zone count is not 0, closed where the allowed mask is False."""

_BIG = 1 << 30
"""The cost of an unreachable state (a finite cost stays far below it)."""

_MORE = -2
"""What :func:`_min_plus` and :func:`_reach` return for the arrival when ``out`` holds too few
layers."""

_MOVES = np.array(STEPS, dtype=np.int64)
""":data:`~scheduler.view.STEPS` as an array, passed to the compiled read-back (a compiled
function caches the globals of other modules it reads, whatever becomes of them)."""

_BUFFERS = threading.local()
"""Per thread: the layers kept between calls (fresh arrays of a big chip's size cost more in
page faults than the sweeps that fill them)."""
_BUFFER_BYTES = 64 << 20
"""At most this many bytes of layers kept."""


def _bool_buffer(cycles: int, w: int, h: int) -> np.ndarray:
    """Up to ``cycles`` reach layers of ``w x h`` for :func:`_reach`, kept per thread as
    :func:`_buffer` keeps the cost layers."""
    rows = min(cycles, max(2, _BUFFER_BYTES // (w * h)))
    buf = getattr(_BUFFERS, "reach", None)
    if buf is None or buf.shape[1:] != (w, h) or buf.shape[0] < rows:
        buf = _BUFFERS.reach = np.empty((rows, w, h), dtype=np.bool_)
    return buf[:rows]


def _buffer(cycles: int, cells: int) -> np.ndarray:
    """Up to ``cycles`` layers of ``cells`` int32 to fill (old contents are garbage): the
    thread's kept ones, at most :data:`_BUFFER_BYTES` (a search that needs more asks
    :func:`_min_plus` again with a fresh array of them all). Hold it only for one call."""
    rows = min(cycles, max(2, _BUFFER_BYTES // (4 * cells)))
    buf = getattr(_BUFFERS, "layers", None)
    if buf is None or buf.shape[1] != cells or buf.shape[0] < rows:
        buf = _BUFFERS.layers = np.empty((rows, cells), dtype=np.int32)
    return buf[:rows]


@njit(cache=True, nogil=True)
def _min_plus(soft, penalty, off, closed, mode, t0, deadline, x0, y0, sx, sy, col, zs, park,
              out):  # pragma: no cover - compiled (the tests run it, coverage cannot see it)
    """The sweeps of :func:`cheapest_route` into ``out[k]`` (cycle ``t0 + k``, the padded
    grid flattened, row stride ``h + 2``): (the cheapest arrival cycle or -1, sweeps made,
    cells swept, cells of the boxes)."""
    w, h = soft.shape[1], soft.shape[2]
    zlast, clast, last = soft.shape[0] - 1, closed.shape[0] - 1, col.shape[0] - 1
    hp = h + 2
    big = _BIG
    cur = out[0]
    cur[:] = big
    cur[(x0 + 1) * hp + y0 + 1] = soft[min(t0, zlast), x0, y0] * penalty
    ks = (sx + 1) * hp + sy + 1
    best, best_t, sweeps, swept, boxed = big, -1, 0, 0, 0
    for t in range(t0 + 1, deadline + 1):
        if t - t0 >= best:
            break  # every later arrival costs at least its cycles
        if t - t0 >= out.shape[0]:
            return _MORE, sweeps, swept, boxed
        sweeps += 1
        # Only the cells within t - t0 moves of the start, and within deadline - t moves of
        # the sink, can lie on a route: the sweep covers the box that holds them.
        r0, r1 = t - t0, deadline - t
        xa, xb = max(0, x0 - r0, sx - r1), min(w - 1, x0 + r0, sx + r1)
        ya, yb = max(0, y0 - r0, sy - r1), min(h - 1, y0 + r0, sy + r1)
        boxed += max(0, xb - xa + 1) * max(0, yb - ya + 1)
        new = out[t - t0]
        # Big on the box's ring, two cells wide: all that the next sweep and the read-back
        # read outside the box (the next box lies within one cell of this one).
        for px in range(max(0, xa - 1), min(w + 1, xb + 3) + 1):
            row = px * hp
            if xa + 1 <= px <= xb + 1:
                new[row + max(0, ya - 1) : row + ya + 1] = big
                new[row + yb + 2 : row + min(h + 1, yb + 3) + 1] = big
            else:
                new[row + max(0, ya - 1) : row + min(h + 1, yb + 3) + 1] = big
        tz, tc = min(t, zlast), min(t, clast)
        if xa <= sx <= xb and ya <= sy <= yb and col[min(t, last)]:
            m = min(cur[ks], cur[ks - 1], cur[ks + 1], cur[ks - hp], cur[ks + hp])
            if m < big:
                total = m + 1 + zs[t] * penalty + park[t]
                if total < best:
                    best, best_t = total, t
        reached = False
        for x in range(xa, xb + 1):
            base = (x + 1) * hp + 1
            # Of the row, only the cells within r0 moves (Manhattan) of the start and r1 of
            # the sink can lie on a route; the rest of the box stays unreachable.
            ra, rb = r0 - abs(x - x0), r1 - abs(x - sx)
            yc, yd = max(ya, y0 - ra, sy - rb), min(yb, y0 + ra, sy + rb)
            if yd < yc:
                new[base + ya : base + yb + 1] = big
                continue
            new[base + ya : base + yc] = big
            new[base + yd + 1 : base + yb + 1] = big
            swept += yd - yc + 1
            for y in range(yc, yd + 1):
                k = base + y
                m = min(cur[k], cur[k - 1], cur[k + 1], cur[k - hp], cur[k + hp])
                v = m + 1 + soft[tz, x, y] * penalty
                shut = off[k] or (mode == _ZONE and closed[tc, x, y] != 0) or (
                    mode == _MASK and not closed[tc, x, y])
                if shut or v >= big:
                    v = big
                new[k] = v
                reached |= v < big
        if not reached:
            break
        cur = new
    return best_t, sweeps, swept, boxed


@njit(cache=True, nogil=True)
def _cost_back(out, n, w, h, sx, sy, soft, penalty, t0, used, moves
               ):  # pragma: no cover - compiled (the tests run it, coverage cannot see it)
    """The cheapest route through the layers ``out[:n]`` of :func:`_min_plus` ending at the
    sink one cycle after the last, as an ``(n + 1, 2)`` array from the start: from the sink
    backwards, the first of the cheapest predecessors in ``moves`` order (:data:`_MOVES`)
    that another route already uses, else the first."""
    hp = h + 2
    zlast = soft.shape[0] - 1
    ok = np.empty(moves.shape[0], dtype=np.bool_)
    path = np.empty((n + 1, 2), dtype=np.int64)
    path[n, 0], path[n, 1] = sx, sy
    x, y = sx, sy
    target = -1
    for k in range(n - 1, -1, -1):
        layer = out[k]
        if target < 0:  # the sink's predecessor: any cheapest neighbour
            target = _BIG
            for i in range(moves.shape[0]):
                px, py = x + moves[i, 0], y + moves[i, 1]
                if 0 <= px < w and 0 <= py < h:
                    target = min(target, layer[(px + 1) * hp + py + 1])
        for i in range(moves.shape[0]):
            px, py = x + moves[i, 0], y + moves[i, 1]
            ok[i] = 0 <= px < w and 0 <= py < h and layer[(px + 1) * hp + py + 1] == target
        x, y = _pick(x, y, ok, used, moves)
        path[k, 0], path[k, 1] = x, y
        target = layer[(x + 1) * hp + y + 1] - 1 - soft[min(t0 + k, zlast), x, y] * penalty
    return path


@njit(cache=True, nogil=True)
def _grown(prev, x, y, pa, pb, qa, qb):  # pragma: no cover - compiled
    """Is ``(x, y)`` or one of its four neighbours set in ``prev``, read only inside the box
    ``[pa, pb] x [qa, qb]`` (outside it the layer holds garbage)?"""
    if pa <= x <= pb and qa <= y <= qb and prev[x, y]:
        return True
    if pa <= x - 1 <= pb and qa <= y <= qb and prev[x - 1, y]:
        return True
    if pa <= x + 1 <= pb and qa <= y <= qb and prev[x + 1, y]:
        return True
    if pa <= x <= pb and qa <= y - 1 <= qb and prev[x, y - 1]:
        return True
    return pa <= x <= pb and qa <= y + 1 <= qb and prev[x, y + 1]


@njit(cache=True, nogil=True)
def _reach(closed, mode, through, t0, deadline, x0, y0, sx, sy, col, out
           ):  # pragma: no cover - compiled (the tests run it, coverage cannot see it)
    """The breadth-first sweeps of :func:`earliest_route` into ``out[k]`` (cycle ``t0 + k``),
    each over the box of cells within ``k`` steps (Chebyshev) of the start, the only cells
    it can reach; what lies outside that box is left as garbage. Returns (the arrival cycle,
    -1 if none, or :data:`_MORE`; sweeps made; cells of their boxes)."""
    w, h = through.shape
    clast, last = closed.shape[0] - 1, col.shape[0] - 1
    out[0, x0, y0] = True
    sweeps, boxed = 0, 0
    for t in range(t0 + 1, deadline + 1):
        k = t - t0
        if k >= out.shape[0]:
            return _MORE, sweeps, boxed
        sweeps += 1
        prev = out[k - 1]
        pa, pb = max(0, x0 - k + 1), min(w - 1, x0 + k - 1)
        qa, qb = max(0, y0 - k + 1), min(h - 1, y0 + k - 1)
        if col[min(t, last)] and _grown(prev, sx, sy, pa, pb, qa, qb):
            return t, sweeps, boxed
        xa, xb = max(0, x0 - k), min(w - 1, x0 + k)
        ya, yb = max(0, y0 - k), min(h - 1, y0 + k)
        boxed += (xb - xa + 1) * (yb - ya + 1)
        new = out[k]
        tc = min(t, clast)
        alive = False
        for x in range(xa, xb + 1):
            for y in range(ya, yb + 1):
                v = through[x, y] and _grown(prev, x, y, pa, pb, qa, qb)
                if v and mode == _ZONE:
                    v = closed[tc, x, y] == 0
                elif v and mode == _MASK:
                    v = closed[tc, x, y]
                new[x, y] = v
                alive |= v
        if not alive:
            return -1, sweeps, boxed
    return -1, sweeps, boxed


@njit(cache=True, nogil=True)
def _reach_back(out, n, x0, y0, sx, sy, used, moves
                ):  # pragma: no cover - compiled (the tests run it, coverage cannot see it)
    """The route through the layers ``out[:n]`` of :func:`_reach` ending at the sink one cycle
    after the last, as an ``(n + 1, 2)`` array from the start: from the sink backwards, the
    first reached predecessor in ``moves`` order that another route already uses, else the
    first."""
    w, h = out.shape[1], out.shape[2]
    ok = np.empty(moves.shape[0], dtype=np.bool_)
    path = np.empty((n + 1, 2), dtype=np.int64)
    path[n, 0], path[n, 1] = sx, sy
    x, y = sx, sy
    for k in range(n - 1, -1, -1):
        pa, pb = max(0, x0 - k), min(w - 1, x0 + k)
        qa, qb = max(0, y0 - k), min(h - 1, y0 + k)
        for i in range(moves.shape[0]):
            px, py = x + moves[i, 0], y + moves[i, 1]
            ok[i] = pa <= px <= pb and qa <= py <= qb and out[k, px, py]
        x, y = _pick(x, y, ok, used, moves)
        path[k, 0], path[k, 1] = x, y
    return path


@njit(cache=True, nogil=True)
def _pick(x, y, ok, used, moves):  # pragma: no cover - compiled
    """The read-backs' rule: of the predecessors ``(x, y) + moves[i]`` with ``ok[i]``, the
    first that another route uses, else the first."""
    bx, by = -1, -1
    for i in range(moves.shape[0]):
        if ok[i]:
            px, py = x + moves[i, 0], y + moves[i, 1]
            if used[px, py] > 0:
                return px, py
            if bx < 0:
                bx, by = px, py
    return bx, by
