"""A droplet's earliest route by a space-time wavefront: breadth-first search one cycle at a time.

Every move takes one cycle, so the earliest arrival is found by sweeping the set of cells a
droplet can occupy at each cycle: ``reach[t+1] = grow(reach[t]) & open[t+1]``, where ``grow``
adds the four neighbours (a stall keeps the cell) and ``open`` is the
:class:`~scheduler.view.Reservations` mask. The first cycle at which the sink is reached and
can be held for good is the earliest arrival, the same one space-time A* finds; the route is
read back through the stored sweeps. Each sweep is a handful of numpy operations on one
``width x height`` array, so a search costs the same whatever the congestion, where A* pays
per expanded state in Python.

Read back, a route prefers (from the sink backwards) cells that other routed droplets already
use, so the solution uses fewer cells; then a stall, then the four steps in
:data:`~scheduler.view.STEPS` order. The choice is deterministic.

Handled here: a fixed sink (``Goal(cell)``, with or without ``park``), plain
(:func:`earliest_route`) or with soft zones (:func:`cheapest_route`). A ``follow`` goal (a
3-pin merge) and droplets starting inside a blockage are left to the heap search of
:func:`scheduler.astar.astar`.

Work (:mod:`scheduler.budget` units, added to :class:`~scheduler.astar.SearchStats`
``sweep_units``): per sweep a fixed part and one unit per so many cells (numpy's call overhead
dominates small chips, the cells big ones), per cycle read back a few; measured on the project
VM for 12 x 12 to 192 x 192 arrays (about a microsecond a unit).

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
from typing import TYPE_CHECKING

import numpy as np

from dmfb.model import Cell
from scheduler.base import Goal
from scheduler.view import STEPS, Reservations, TimeExpandedView

if TYPE_CHECKING:
    from scheduler.astar import SearchStats

__all__ = ["cheapest_route", "earliest_route", "handles"]

_W_SWEEP, _CELLS_SWEEP = 8, 1000
"""A breadth-first sweep: 8 units, plus one per 1000 cells (7.5 us at 12 x 12, 39 us at 192)."""
_W_DP, _CELLS_DP = 10, 150
"""A min-plus sweep: 10 units, plus one per 150 cells (10 us at 12 x 12, 53 us at 96).

These two were timed on the bare sweep; whole calls (masks, read-back) took 0.9-1.7 us per
unit charged on 12 x 12 to 96 x 96 chips of this VM. Charging the whole calls (13 + cells/1100
and 30 + cells/100) left the IACA solver unable to route suite1/test_24_24_4 within the default
budget and its summed latest arrival over the twelve 24/32 files worse on seeds 1-2 (570 / 566
against 560 / 559), so the cheaper charges stay."""
_W_BACK = 4
"""Units per cycle read back (a Python step over five moves)."""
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
    try:
        col = _goal_column(view, res, d, start, t0, goal)
        if col is None:
            return None
        last = len(col) - 1
        if start == goal.cell:
            return [start] if col[min(t0, last)] else None
        sx, sy = goal.cell
        x0, y0 = start
        through = _through(view, goal.cell)
        grid = np.zeros((w + 2, h + 2), dtype=bool)
        inner = grid[1:-1, 1:-1]
        inner[x0, y0] = True
        sweeps = [inner.copy()]
        arrival = None
        grown = np.empty((w, h), dtype=bool)
        for t in range(t0 + 1, deadline + 1):
            np.logical_or(inner, grid[:-2, 1:-1], out=grown)
            grown |= grid[2:, 1:-1]
            grown |= grid[1:-1, :-2]
            grown |= grid[1:-1, 2:]
            spent += _W_SWEEP + w * h // _CELLS_SWEEP
            if grown[sx, sy] and col[min(t, last)]:
                arrival = t
                break
            np.logical_and(grown, res.allowed_mask(d, t), out=inner)
            inner &= through
            if not inner.any():
                return None
            sweeps.append(inner.copy())
        if arrival is None:
            return None
        spent += _W_BACK * len(sweeps)
        return _read_back(res, sweeps, goal.cell)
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


def _through(view: TimeExpandedView, sink: Cell) -> np.ndarray:
    """The cells a droplet may pass: off the blockages, and never over its own sink (the sink
    is only ever a route's last cell)."""
    through = ~view.blocked
    through[sink] = False
    return through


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


def _read_back(res: Reservations, sweeps: list[np.ndarray], sink: Cell) -> list[Cell]:
    """The route through ``sweeps`` (one per cycle from the start on) that ends at ``sink``
    one cycle after the last sweep."""
    used = res.used_cells()
    out = [sink]
    x, y = sink
    for k in range(len(sweeps) - 1, -1, -1):
        reach = sweeps[k]
        w, h = reach.shape
        best = None
        for dx, dy in STEPS:
            px, py = x + dx, y + dy
            if 0 <= px < w and 0 <= py < h and reach[px, py]:
                if (px, py) in used:
                    best = (px, py)
                    break
                if best is None:
                    best = (px, py)
        x, y = best
        out.append(best)
    out.reverse()
    return out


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
    by one min-plus sweep per cycle. None if there is no route."""
    w, h = view.width, view.height
    spent = _check(view, res, d, goal, "cheapest_route", t0, deadline)
    if spent is None:
        return None
    pool: _Layers | None = None
    try:
        col = _goal_column(view, res, d, start, t0, goal)
        if col is None:
            return None
        last = len(col) - 1
        zlast = soft_zone.shape[0] - 1
        sx, sy = goal.cell
        x0, y0 = start
        # park[t]: holding the sink from cycle t to the deadline, then 100 x the zone that
        # never ends (A*'s accounting, so that both find routes of one cost).
        zs = soft_zone[np.minimum(np.arange(deadline + 1), zlast), sx, sy].astype(np.int64)
        forever = int(soft_zone[zlast, sx, sy]) * penalty * 100
        park = np.cumsum(zs[::-1])[::-1] * penalty + forever
        big = np.int32(1 << 30)
        through = _through(view, goal.cell)
        if start == goal.cell:
            return [start] if col[min(t0, last)] else None
        # The costs of a cycle on the padded grid, flattened (row stride hp): the four
        # neighbours of flat cell k are k -+ 1 and k -+ hp, so a sweep is a few ufuncs over
        # one contiguous run [lo, hi) of cells (numpy is several times slower on the strided
        # 2-d slices). The run holds border cells too; they stay closed, so always big.
        hp = h + 2
        lo, hi = hp + 1, w * hp + h + 1
        pool = _Layers((w + 2) * hp)
        cur = pool.take()
        cur.fill(big)
        cur[(x0 + 1) * hp + y0 + 1] = int(soft_zone[min(t0, zlast), x0, y0]) * penalty
        layers = [cur.reshape(w + 2, hp)[1:-1, 1:-1]]
        ks = (sx + 1) * hp + sy + 1 - lo
        best, best_t = big, None
        # A zone of one slice (the cell polish's) costs the same every cycle: one step array.
        fixed = _run(1 + soft_zone[0].astype(np.int32) * penalty, lo, hi, 1) if zlast == 0 \
            else None
        # Else the step costs of the swept rows, written each cycle into one padded buffer
        # (borders 1, as _run pads them; a closed border is big whatever its step).
        steps = None if fixed is not None else np.ones((w + 2, hp), dtype=np.int32)
        low = np.empty(hi - lo, dtype=np.int32)
        closed = _Closed(res, d, through, lo, hi, big)
        for t in range(t0 + 1, deadline + 1):
            if t - t0 >= best:
                break  # every later arrival costs at least its cycles
            # Only the rows within t - t0 moves of the start can be reached: the sweep runs
            # over them (every other cell of the layer is big, as the full sweep leaves it).
            xa, xb = max(0, x0 - (t - t0)), min(w - 1, x0 + (t - t0))
            a, b = (xa + 1) * hp + 1, (xb + 1) * hp + h + 1
            win = low[a - lo : b - lo]
            np.minimum(cur[a:b], cur[a - 1 : b - 1], out=win)
            np.minimum(win, cur[a + 1 : b + 1], out=win)
            np.minimum(win, cur[a - hp : b - hp], out=win)
            np.minimum(win, cur[a + hp : b + hp], out=win)
            spent += _W_DP + w * h // _CELLS_DP
            if steps is None:
                step = fixed[a - lo : b - lo]
            else:
                rows = steps[1 + xa : 2 + xb, 1:-1]
                rows[...] = soft_zone[min(t, zlast), xa : xb + 1]
                rows *= penalty
                rows += 1
                step = steps.reshape(-1)[a:b]
            if xa <= sx <= xb and low[ks] < big and col[min(t, last)]:
                total = int(low[ks]) + 1 + int(zs[t] * penalty + park[t])
                if total < best:
                    best, best_t = total, t
            # low + step where open and reached, else big (a finite cost stays far below big,
            # so the clip leaves it alone).
            # Computed in ``low`` (in cache), then copied once into the kept layer.
            np.maximum(win, closed.at(t, xa, xb), out=win)
            np.add(win, step, out=win)
            np.minimum(win, big, out=win)
            if win.min() >= big:
                break
            new = pool.take()
            new[:a] = big
            new[b:] = big
            new[a:b] = win
            cur = new
            layers.append(new.reshape(w + 2, hp)[1:-1, 1:-1])
        if best_t is None:
            return None
        spent += _W_BACK * (best_t - t0)
        return _cost_back(res, layers[: best_t - t0], goal.cell, soft_zone, penalty, t0)
    finally:
        if pool is not None:
            pool.close()
        if stats is not None:
            stats.sweep_units += spent


def _run(a: np.ndarray, lo: int, hi: int, border) -> np.ndarray:
    """The cells ``lo..hi-1`` of ``a[..., x, y]`` padded by one cell of ``border`` and
    flattened (the layout of :func:`cheapest_route`'s sweeps)."""
    w, h = a.shape[-2:]
    out = np.full(a.shape[:-2] + (w + 2, h + 2), border, dtype=a.dtype)
    out[..., 1:-1, 1:-1] = a
    return out.reshape(a.shape[:-2] + (-1,))[..., lo:hi]


class _Closed:
    """``at(t)``: ``big`` on the cells droplet ``d`` may not enter at cycle ``t`` (closed by
    the reservations, off ``through`` or on the border), 0 elsewhere, int32 in
    :func:`_run`'s layout, written into one buffer (read it before the next call). A
    ``maximum`` with it closes the cells: a masked copy is several times slower."""

    def __init__(self, res: Reservations, d: int, through: np.ndarray, lo: int, hi: int,
                 big: np.int32):
        self.res, self.d, self.big = res, d, big
        w, h = through.shape
        self.off = _run(~through, lo, hi, True)
        # Without reservations (the squeeze's) nothing more is closed.
        self.fixed = not res.routes
        self.buf = np.ones((w + 2) * (h + 2), dtype=bool)
        self.inner = self.buf.reshape(w + 2, h + 2)[1:-1, 1:-1]
        self.run = self.buf[lo:hi]
        self.out = np.multiply(self.off, big, dtype=np.int32)

    def at(self, t: int, xa: int, xb: int) -> np.ndarray:
        """The closed cells at cycle ``t`` on rows ``xa..xb`` (their part of the run; read
        only, valid until the next call)."""
        h = self.inner.shape[1]
        # The run's part: flat (xa + 1) * (h + 2) + 1 ... (xb + 1) * (h + 2) + h, less lo.
        a, b = xa * (h + 2), xb * (h + 2) + h
        if self.fixed:
            return self.out[a:b]
        self.res.closed_into(self.d, t, self.inner[xa : xb + 1], slice(xa, xb + 1))
        run, out = self.run[a:b], self.out[a:b]
        np.logical_or(run, self.off[a:b], out=run)
        # 0/1 to 0/big in two same-type passes (a bool times int32 pass is slower).
        np.copyto(out, run.view(np.uint8), casting="unsafe")
        np.multiply(out, self.big, out=out)
        return out


_POOL = threading.local()
"""Per thread: cost layers kept between :func:`cheapest_route` calls (fresh arrays of a big
chip's size cost more in page faults than the sweep that fills them)."""
_POOL_BYTES = 64 << 20
"""At most this many bytes of layers kept."""


class _Layers:
    """The cost layers of one :func:`cheapest_route` call: flat padded arrays of ``size``
    int32, the first ones taken from the thread's pool."""

    def __init__(self, size: int):
        pool = getattr(_POOL, "layers", None)
        if getattr(_POOL, "busy", False):
            pool = None  # a nested call (none today) gets fresh arrays
        elif pool is None or pool[0] != size:
            pool = _POOL.layers = (size, [])
        self.size = size
        self.pool = None if pool is None else pool[1]
        self.keep = _POOL_BYTES // (4 * size)
        self.used = 0
        if self.pool is not None:
            _POOL.busy = True

    def take(self) -> np.ndarray:
        """A layer to fill (its old contents are garbage)."""
        pool, k = self.pool, self.used
        self.used += 1
        if pool is None:
            return np.empty(self.size, dtype=np.int32)
        if k < len(pool):
            return pool[k]
        arr = np.empty(self.size, dtype=np.int32)
        if len(pool) < self.keep:
            pool.append(arr)
        return arr

    def close(self) -> None:
        """The call is over: its layers may be reused."""
        if self.pool is not None:
            _POOL.busy = False
            self.pool = None


def _cost_back(
    res: Reservations, layers: list[np.ndarray], sink: Cell, soft_zone: np.ndarray,
    penalty: int, t0: int,
) -> list[Cell]:
    """The cheapest route through the cost ``layers`` (cycles ``t0..``), ending at ``sink``."""
    used = res.used_cells()
    zlast = soft_zone.shape[0] - 1
    out = [sink]
    x, y = sink
    # The sink's predecessor: any cheapest neighbour in the last layer.
    target = None
    for k in range(len(layers) - 1, -1, -1):
        layer = layers[k]
        w, h = layer.shape
        if target is None:
            cands = [(x + dx, y + dy) for dx, dy in STEPS
                     if 0 <= x + dx < w and 0 <= y + dy < h]
            low = min(int(layer[c]) for c in cands)
            picks = [c for c in cands if int(layer[c]) == low]
        else:
            picks = [(x + dx, y + dy) for dx, dy in STEPS
                     if 0 <= x + dx < w and 0 <= y + dy < h
                     and int(layer[x + dx, y + dy]) == target]
        best = next((c for c in picks if c in used), picks[0])
        x, y = best
        out.append(best)
        t = t0 + k
        target = int(layer[x, y]) - 1 - int(soft_zone[min(t, zlast), x, y]) * penalty
    out.reverse()
    return out
