"""The time-expanded view of a subproblem that every router searches.

A state is ``(cell, cycle)``; a move is one of the four orthogonal steps or a stall. The
:class:`Reservations` hold the exclusion zones of droplets already routed, so a router asks
"may droplet d be at cell c at cycle t?" in O(1), or for a whole cycle as a numpy mask.

The fluidic rules enforced (the validator checks them independently):

* static: droplets i, j of different nets at cycle t have ``|dx| >= 2 or |dy| >= 2``;
* dynamic: i at t+1 against j at t, both ways round. Together, droplet i at cycle t must
  keep out of the 3x3 zones around j's cells at t-1, t and t+1;
* droplets of one 3-pin net are exempt from each other (they merge);
* two droplets bound for the same waste reservoir are exempt while both lie in the 3x3 box
  around it (rule 11 of the assay description);
* a droplet that arrived stays at its sink and keeps constraining others.

>>> from dmfb.model import Net, Problem, Subproblem
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (4, 0)), Net("b", ((0, 4),), (4, 4))))
>>> view = TimeExpandedView(Problem("p", 5, 5, (sub,), 20), sub)
>>> res = Reservations(view)
>>> res.reserve(0, [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)])
>>> res.allowed(1, (1, 1), 1), res.allowed(1, (1, 3), 1)
(False, True)
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import chain

import numpy as np
from numba import njit

from dmfb.model import Cell, Droplet, Problem, Subproblem

STEPS: tuple[Cell, ...] = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))
"""Stall first, then the four orthogonal steps."""


_NEIGHBOURS: dict[tuple[int, int], list[tuple[int, ...]]] = {}
"""Neighbour tables by array size (they depend on nothing else)."""

_BFS_CACHE: dict[tuple, list[int]] = {}
"""Distance maps by (width, height, free cells, start module, target): see
:meth:`TimeExpandedView.bfs`."""
_BFS_CACHE_CELLS = 12_000_000
"""Map cells kept before the table starts again (324 maps of 192 x 192, about 250 MB as
Python lists; the views hold most of them anyway)."""
_BFS_CACHED = 0
"""Map cells the table holds now."""

_NEIGHBOUR_ARRAYS: dict[tuple[int, int], np.ndarray] = {}
"""The same as numpy arrays of the four steps (see :meth:`TimeExpandedView.bfs`)."""


class TimeExpandedView:
    """Cells, moves and droplets of one subproblem, with a horizon in cycles.

    ``horizon`` defaults to the subproblem's timing constraint, or, where there is none or
    it is very loose (the suites' bound is 500-2000), to ``4 * (width + height)``.
    """

    def __init__(self, problem: Problem, sub: Subproblem, horizon: int | None = None):
        self.problem = problem
        self.sub = sub
        self.width = problem.width
        self.height = problem.height
        self.deadline = problem.deadline(sub)
        if horizon is None:
            loose = 4 * (self.width + self.height)
            horizon = loose if self.deadline is None else min(self.deadline, loose)
        self.horizon = int(horizon)
        self.droplets: list[Droplet] = sub.droplets()
        blocked = np.zeros((self.width, self.height), dtype=bool)
        for b in sub.blocks:
            blocked[max(b.x1, 0) : b.x2 + 1, max(b.y1, 0) : b.y2 + 1] = True
        self.blocked = blocked
        """``blocked[x, y]``: the cell lies in a blockage."""
        self._neighbours: list[tuple[int, ...]] | None = None
        self._distances: dict[int, list[int]] = {}

    def pin_mask(self) -> np.ndarray:
        """``mask[x, y]``: the cell is a droplet's source or sink (a pin)."""
        mask = np.zeros((self.width, self.height), dtype=bool)
        for drop in self.droplets:
            mask[drop.source] = mask[drop.sink] = True
        return mask

    def in_array(self, cell: Cell) -> bool:
        """True if ``cell`` lies on the array."""
        return 0 <= cell[0] < self.width and 0 <= cell[1] < self.height

    def start_block(self, d: int) -> np.ndarray | None:
        """Mask of the blockage droplet ``d`` starts in (a droplet leaving a module), or None."""
        src = self.droplets[d].source
        for b in self.sub.blocks:
            if b.contains(src):
                mask = np.zeros_like(self.blocked)
                mask[b.x1 : b.x2 + 1, b.y1 : b.y2 + 1] = True
                return mask
        return None

    def passable(self, d: int, cell: Cell, prev: Cell | None = None) -> bool:
        """May droplet ``d`` stand on ``cell`` (on the array, not in a blockage)?

        A droplet that starts inside a blockage may stay in it only while it has never left:
        ``prev`` must itself be blocked (the caller's path so far was all inside).
        """
        if not self.in_array(cell):
            return False
        if not self.blocked[cell]:
            return True
        if prev is None or not self.blocked[prev]:
            return False
        mask = self.start_block(d)
        return mask is not None and bool(mask[cell]) and bool(mask[prev])

    def passable_mask(self, d: int) -> np.ndarray:
        """``mask[x, y]``: cells droplet ``d`` may stand on (its own start blockage included).

        Entering the start blockage from outside stays illegal; routers check that move.
        """
        start = self.start_block(d)
        return ~self.blocked if start is None else ~self.blocked | start

    def distances(self, d: int) -> list[int]:
        """Per flat cell ``x * height + y``: the fewest moves from it to droplet ``d``'s sink
        around blockages, other droplets ignored (``-1``: unreachable). Cached and shared
        with other views: do not modify the list."""
        got = self._distances.get(d)
        if got is not None:
            return got
        h = self.height
        ok = self.passable_mask(d).reshape(-1)
        start = self.start_block(d)
        inblock = start.reshape(-1) if start is not None else None
        sx, sy = self.droplets[d].sink
        dist = self.bfs(ok, inblock, sx * h + sy)
        self._distances[d] = dist
        return dist

    def bfs(self, free: Sequence, inblock: Sequence | None, target: int) -> list[int]:
        """Fewest moves from each flat cell to flat cell ``target`` over the ``free`` cells
        (``-1``: unreachable); moves out of the start module ``inblock`` are legal, moves
        into it from outside are not. The list is shared (a table of recent answers serves
        every view): do not modify it."""
        n = self.width * self.height
        free_a = np.asarray(free, dtype=bool).reshape(-1)
        block_a = None if inblock is None else np.asarray(inblock, dtype=bool).reshape(-1)
        # A pure function of its arguments, asked again for each view of one chip (the
        # solvers' views, the ant router's maps): answered from a shared table. Callers only
        # read the list.
        key = (self.width, self.height, free_a.tobytes(),
               None if block_a is None else block_a.tobytes(), int(target))
        got = _BFS_CACHE.get(key)
        if got is not None:
            return got
        global _BFS_CACHED
        if _BFS_CACHED + n > _BFS_CACHE_CELLS:
            _BFS_CACHE.clear()
            _BFS_CACHED = 0
        out = _BFS_CACHE[key] = self._bfs(free_a, block_a, int(target))
        _BFS_CACHED += n
        return out

    def _bfs(self, free: np.ndarray, inblock: np.ndarray | None, target: int) -> list[int]:
        n = self.width * self.height
        # Level by level in numpy (distances in a graph are unique, so any breadth-first
        # order gives the same list); the extra last entry is the off-array sentinel.
        dist = np.full(n + 1, -1, dtype=np.int64)
        open_ = np.zeros(n + 1, dtype=bool)
        open_[:n] = free
        if not open_[target]:
            return dist[:n].tolist()
        nb = self._neighbour_array()
        block = None
        if inblock is not None:
            block = np.zeros(n + 1, dtype=bool)
            block[:n] = inblock
        dist[target] = 0
        open_[target] = False
        frontier = np.array([target], dtype=np.int64)
        level = 0
        while frontier.size:
            level += 1
            cand = nb[frontier]
            if block is not None:
                # u -> v must be a legal move: no entering the start block from outside.
                cand = np.where(block[frontier][:, None] & ~block[cand], n, cand)
            cand = cand.reshape(-1)
            cand = np.unique(cand[open_[cand]])
            open_[cand] = False
            dist[cand] = level
            frontier = cand
        return dist[:n].tolist()

    def _neighbour_array(self) -> np.ndarray:
        """``nb[c]``: the four orthogonal neighbours of flat cell ``c`` (``width * height``
        where off the array)."""
        key = (self.width, self.height)
        got = _NEIGHBOUR_ARRAYS.get(key)
        if got is None:
            w, h = key
            x, y = np.divmod(np.arange(w * h, dtype=np.int64), h)
            cols = []
            for dx, dy in STEPS[1:]:
                nx, ny = x + dx, y + dy
                on = (nx >= 0) & (nx < w) & (ny >= 0) & (ny < h)
                cols.append(np.where(on, nx * h + ny, w * h))
            got = _NEIGHBOUR_ARRAYS[key] = np.stack(cols, axis=1)
        return got

    def neighbours(self) -> list[tuple[int, ...]]:
        """For each flat cell index ``x * height + y``: the flat indices of :meth:`moves`."""
        if self._neighbours is None:
            key = (self.width, self.height)
            if key not in _NEIGHBOURS:
                h = self.height
                _NEIGHBOURS[key] = [
                    tuple(nx * h + ny for nx, ny in self.moves((x, y)))
                    for x in range(self.width)
                    for y in range(self.height)
                ]
            self._neighbours = _NEIGHBOURS[key]
        return self._neighbours

    def moves(self, cell: Cell) -> list[Cell]:
        """The cells reachable in one cycle: stall, then the four neighbours on the array."""
        x, y = cell
        out = []
        for dx, dy in STEPS:
            nxt = (x + dx, y + dy)
            if self.in_array(nxt):
                out.append(nxt)
        return out

    def may_be_exempt(self, d: int) -> bool:
        """True if droplet ``d``'s net has a mate (3-pin) or is bound for a waste reservoir:
        some other droplets' zones may then not count for it (see :meth:`exempt_kind`)."""
        net = self.droplets[d].net
        return net.is_three_pin or net.to_waste

    def exempt_kind(self, i: int, j: int) -> str | None:
        """Why droplets ``i`` and ``j`` may come close: ``"mate"`` (one 3-pin net: always),
        ``"waste"`` (bound for one waste reservoir: inside its 3x3 box), or None."""
        di, dj = self.droplets[i], self.droplets[j]
        if di.net_index == dj.net_index:
            return "mate"
        if di.net.to_waste and dj.net.to_waste and di.sink == dj.sink:
            return "waste"
        return None

    def exempt(self, i: int, j: int, ci: Cell, cj: Cell) -> bool:
        """True if droplets ``i`` and ``j`` at cells ``ci``, ``cj`` need not keep apart."""
        kind = self.exempt_kind(i, j)
        if kind == "waste":
            sx, sy = self.droplets[i].sink
            return (
                max(abs(ci[0] - sx), abs(ci[1] - sy)) <= 1
                and max(abs(cj[0] - sx), abs(cj[1] - sy)) <= 1
            )
        return kind == "mate"


def _near(a: Cell, b: Cell) -> bool:
    return abs(a[0] - b[0]) <= 1 and abs(a[1] - b[1]) <= 1


def cells_array(route: Sequence[Cell]) -> np.ndarray:
    """``route`` as an ``(L, 2)`` int64 array (twice as fast as ``np.asarray`` on a list of
    tuples)."""
    flat = np.fromiter(chain.from_iterable(route), dtype=np.int64, count=2 * len(route))
    return flat.reshape(-1, 2)


def positions(
    routes: dict[int, list[Cell]], n: int, out: np.ndarray | None = None
) -> np.ndarray:
    """``pos[d, t]``: droplet ``d``'s cell at cycles ``0..n-1`` (parked after arrival; droplets
    ``0..len(routes)-1``, each route at most ``n`` cells); with ``out``, only the rows of the
    droplets in ``routes`` are written into it."""
    if out is None:
        out = np.empty((len(routes), n, 2), dtype=np.int64)
    for d, r in routes.items():
        a = cells_array(r)
        out[d, : len(a)] = a
        out[d, len(a):] = a[-1]
    return out


UPDATE_WORK = 10
"""Work units of one reservation update besides its cells (see :attr:`Reservations.work`)."""
UPDATE_CELLS = 4
"""Route cells per work unit of a reservation update."""

_OFFSETS = np.array([(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)], dtype=np.int64)


class Reservations:
    """Exclusion zones imposed by routed droplets, over cycles 0..horizon+1.

    ``zone[t, x, y]`` counts the routed droplets whose 3x3 zone at t-1, t or t+1 covers
    ``(x, y)``; beyond the array's last cycle every routed droplet is parked, so later
    cycles read the last slice. A route reserved with ``park=False`` (a droplet that waits at
    its source until it is routed itself) ends with its last entry instead.
    """

    def __init__(self, view: TimeExpandedView):
        self.view = view
        self.routes: dict[int, list[Cell]] = {}
        self.parked: dict[int, bool] = {}
        self._cells: dict[int, np.ndarray] = {}  # each route's cells as an (L, 2) array
        self.zone = np.zeros((view.horizon + 2, view.width, view.height), dtype=np.int16)
        self._version = 0
        self._masks: dict[int, tuple[int, np.ndarray]] = {}
        self._parks: dict[int, tuple[int, np.ndarray]] = {}
        self.used_counts = np.zeros((view.width, view.height), dtype=np.int32)
        """``used_counts[x, y]``: how many routes (holds aside) visit the cell, kept by reserve
        and release; read only."""
        self._seen = np.zeros((view.width, view.height), dtype=np.int64)
        self._stamp = 0  # ``_seen == _stamp``: the cells :meth:`_count` has met in this call
        self.work = 0
        """Work of the updates so far (:mod:`scheduler.budget` units): each reserve or release
        of a route of L cells ``UPDATE_WORK + L // UPDATE_CELLS`` (the updates are compiled:
        14-45 us a reserve-and-release pair measured on 24 x 24 to 48 x 48 chips for
        L = 10-100, 12-20 us an update inside the squeezes of 24 x 24 and 32 x 32 chips)."""

    @property
    def cycles(self) -> int:
        """How many cycles the zone array holds (the last one stands for all later)."""
        return self.zone.shape[0]

    def _grow(self, cycles: int) -> None:
        if cycles <= self.cycles:
            return
        # Re-apply rather than repeat the last slice: un-parked holds must not be extended.
        self.zone = np.zeros((cycles, self.view.width, self.view.height), dtype=np.int16)
        self._stale()
        for d, pos in self._cells.items():
            _zone_add(self.zone, pos, self.parked[d], +1)

    def _points(self, route: Sequence[Cell], park: bool, n: int, keep: np.ndarray | None = None):
        """Flat indices into an array shaped like ``zone`` (cycles < n) of the cells the route
        covers at cycles < its length (repeats included), and the parked tail:
        ``(idx, sink_or_None, first_tail_cycle)``."""
        w, h = self.view.width, self.view.height
        pos = cells_array(route)
        length = len(pos)
        m = min(n, length if park else length + 1)
        t = np.arange(m, dtype=np.int64)
        ts, cs = [], []
        for off in (-1, 0, 1):
            s = t + off
            ok = s >= 0
            if not park:
                ok &= s < length
            s = np.minimum(s[ok], length - 1)
            if keep is not None:
                k = keep[s]
                ts.append(t[ok][k])
                cs.append(pos[s[k]])
            else:
                ts.append(t[ok])
                cs.append(pos[s])
        tt = np.concatenate(ts)
        cc = np.concatenate(cs)
        xs = cc[:, 0][:, None] + _OFFSETS[:, 0][None, :]
        ys = cc[:, 1][:, None] + _OFFSETS[:, 1][None, :]
        tt = np.broadcast_to(tt[:, None], xs.shape)
        inside = (xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)
        # Not deduplicated: the dense cover is set, not added to.
        idx = (tt[inside] * w + xs[inside]) * h + ys[inside]
        sink = None
        if park and length < n and (keep is None or keep[length - 1]):
            sink = (int(pos[-1, 0]), int(pos[-1, 1]))
        return idx, sink, length

    def _stale(self) -> None:
        """The zones changed: drop the cached masks (each is cycles x cells bytes, and a big
        chip would otherwise hold one per droplet ever asked for)."""
        self._version += 1
        self._masks.clear()
        self._parks.clear()

    def _apply(self, pos: np.ndarray, sign: int, park: bool) -> None:
        """Add ``sign`` x the zones of the route of cells ``pos`` (and, for a route that moves,
        its used cells)."""
        self._stale()
        self._stamp += 1
        _update(self.zone, self.used_counts, pos, park, sign, self._seen, self._stamp)

    def _cover(
        self, route: Sequence[Cell], park: bool, n: int, keep: np.ndarray | None = None
    ) -> np.ndarray:
        """Dense ``cover[t, x, y]`` of one route's zones for cycles < n."""
        w, h = self.view.width, self.view.height
        cover = np.zeros((n, w, h), dtype=bool)
        idx, sink, first = self._points(route, park, n, keep)
        cover.reshape(-1)[idx] = True
        if sink is not None:
            x, y = sink
            cover[first:, max(x - 1, 0) : min(x + 2, w), max(y - 1, 0) : min(y + 2, h)] = True
        return cover

    def reserve(self, d: int, route: Sequence[Cell], park: bool = True) -> None:
        """Add droplet ``d``'s route (it stays at its last cell afterwards unless not ``park``)."""
        if d in self.routes:
            raise ValueError(f"droplet {d} is already reserved; release it first")
        if not route:
            raise ValueError(f"empty route for droplet {d}")
        self._grow(len(route) + 2)
        self.work += UPDATE_WORK + len(route) // UPDATE_CELLS
        self.routes[d] = list(route)
        self.parked[d] = park
        pos = self._cells[d] = cells_array(route)  # kept for the release
        self._apply(pos, +1, park)

    def hold(self, d: int, cell: Cell) -> None:
        """Reserve droplet ``d`` at ``cell`` at cycle 0 only (it waits there, not yet routed)."""
        self.reserve(d, [cell], park=False)

    def release(self, d: int) -> list[Cell]:
        """Remove droplet ``d``'s route (rip-up); returns it."""
        route = self.routes.pop(d)
        park = self.parked.pop(d)
        self.work += UPDATE_WORK + len(route) // UPDATE_CELLS
        self._apply(self._cells.pop(d), -1, park)
        return route

    def _positions(self, j: int, t: int) -> list[Cell]:
        route = self.routes[j]
        n = len(route)
        if self.parked[j]:
            return [route[min(s, n - 1)] for s in (t - 1, t, t + 1) if s >= 0]
        return [route[s] for s in (t - 1, t, t + 1) if 0 <= s < n]

    def _exempt_count(self, d: int, cell: Cell, t: int) -> int:
        """How many of the zones covering ``cell`` at ``t`` come from exempt droplets."""
        count = 0
        for j in self.routes:
            if j == d:
                continue
            hits = [c for c in self._positions(j, t) if _near(c, cell)]
            if hits and all(self.view.exempt(d, j, cell, c) for c in hits):
                count += 1
        return count

    def _unreserved(self, d: int) -> None:
        if d in self.routes:
            raise ValueError(f"droplet {d} is reserved; release it before routing it again")

    def allowed(self, d: int, cell: Cell, t: int) -> bool:
        """May droplet ``d`` be at ``cell`` at cycle ``t`` given the routed droplets?"""
        self._unreserved(d)
        z = int(self.zone[min(t, self.cycles - 1), cell[0], cell[1]])
        if z == 0:
            return True
        if not self.view.may_be_exempt(d):
            return False
        return z == self._exempt_count(d, cell, t)

    def allowed_masks(self, d: int) -> np.ndarray:
        """``masks[t, x, y]`` for every cycle ``t < cycles`` (the last stands for all later).

        The same as :meth:`allowed` cell by cell (blockages ignored), computed with numpy and
        cached until the reservations change. Do not modify the returned array.
        """
        return self._cached(d)

    def allowed_at(self, d: int, cycles: np.ndarray | slice) -> np.ndarray:
        """``allowed_masks(d)[cycles]`` (cycles below :attr:`cycles`, an index array or a
        slice), a new array; for a droplet with no net-mate or waste partner only those
        slices of the zone counts are read (a big chip's masks of every cycle take hundreds
        of MB)."""
        self._unreserved(d)
        if not self.view.may_be_exempt(d):
            return self.zone[cycles] == 0
        return self._cached(d)[cycles].copy()

    def allowed_into(
        self, d: int, first: int, stop: int, out: np.ndarray,
        box: tuple[slice, slice] = (slice(None), slice(None)),
    ) -> None:
        """Write ``allowed_masks(d)[first:stop]`` (its cells in ``box``, a pair of slices)
        into ``out`` (``stop`` at most :attr:`cycles`) without building the masks of every
        cycle for a droplet with no net-mate or waste partner."""
        self._unreserved(d)
        if stop > self.cycles:
            raise ValueError(f"cycles up to {stop} asked, {self.cycles} held")
        if not self.view.may_be_exempt(d):
            np.equal(self.zone[first:stop, box[0], box[1]], 0, out=out)
        else:
            np.copyto(out, self._cached(d)[first:stop, box[0], box[1]])

    def closed_into(self, d: int, t: int, out: np.ndarray, rows: slice = slice(None)) -> None:
        """Write into ``out`` whether droplet ``d`` may NOT be at ``(x, y)`` at cycle ``t``
        (:meth:`allowed_mask` negated, blockages ignored) for the rows ``x`` in ``rows``,
        without a new array."""
        self._unreserved(d)
        t = min(t, self.cycles - 1)
        if not self.view.may_be_exempt(d):
            np.not_equal(self.zone[t, rows], 0, out=out)
        else:
            np.logical_not(self._cached(d)[t, rows], out=out)

    def park_masks(self, d: int) -> np.ndarray:
        """``park[t, x, y]``: droplet ``d`` may be at ``(x, y)`` from cycle ``t`` on for good."""
        ok = self._cached(d)
        hit = self._parks.get(d)
        if hit is not None and hit[0] == self._version:
            return hit[1]
        park = np.logical_and.accumulate(ok[::-1], axis=0)[::-1]
        self._parks[d] = (self._version, park)
        return park

    def park_column(self, d: int, cell: Cell) -> np.ndarray:
        """``park[t]``: droplet ``d`` may be at ``cell`` from cycle ``t`` on for good
        (one column of :meth:`park_masks`, far cheaper)."""
        if not self.view.may_be_exempt(d):
            self._unreserved(d)
            return _clear_from(self.zone, cell[0], cell[1])
        col = self.allowed_column(d, cell)
        return np.logical_and.accumulate(col[::-1])[::-1]

    def allowed_column(self, d: int, cell: Cell) -> np.ndarray:
        """``ok[t]``: may droplet ``d`` be at ``cell`` at cycle ``t``? (every cycle held)"""
        self._unreserved(d)
        if not self.view.may_be_exempt(d):
            return self.zone[:, cell[0], cell[1]] == 0
        return self._cached(d)[:, cell[0], cell[1]]

    def mask_cost(self, d: int) -> int:
        """Cells the next :meth:`allowed_masks` ``(d)`` computes: 0 when cached, or for a
        droplet with no net-mate or waste partner (its masks are zone slices), else every
        cycle's cells once, and once more per exempt route it subtracts."""
        if not self.view.may_be_exempt(d):
            return 0
        hit = self._masks.get(d)
        if hit is not None and hit[0] == self._version:
            return 0
        return self.zone.size * (1 + len(self._partners(d)))

    def _partners(self, d: int) -> list[tuple[int, str]]:
        """The routed droplets droplet ``d`` is exempt from, each with its kind (see
        :meth:`TimeExpandedView.exempt_kind`)."""
        kinds = ((j, self.view.exempt_kind(d, j)) for j in self.routes if j != d)
        return [(j, kind) for j, kind in kinds if kind is not None]

    def used_cells(self) -> set[Cell]:
        """The cells the routed droplets' routes visit (holds at a source left out): a route
        through them adds no cell to the solution's used cells."""
        return {(int(x), int(y)) for x, y in np.argwhere(self.used_counts)}

    def _cached(self, d: int) -> np.ndarray:
        self._unreserved(d)
        hit = self._masks.get(d)
        if hit is not None and hit[0] == self._version:
            return hit[1]
        n = self.cycles
        if self.view.may_be_exempt(d):
            z = self.zone.astype(np.int32)
            z -= self._exempt_cover(d, n)
            ok = z == 0
        else:
            ok = self.zone == 0
        self._masks[d] = (self._version, ok)
        return ok

    def _exempt_cover(self, d: int, n: int) -> np.ndarray:
        """How many covering zones at each (t, x, y) are exempt for droplet ``d``."""
        view = self.view
        out = np.zeros((n, view.width, view.height), dtype=np.int32)
        for j, kind in self._partners(d):
            route, park = self.routes[j], self.parked[j]
            if kind == "mate":
                out += self._cover(route, park, n)
            else:
                sx, sy = view.droplets[d].sink
                pos = cells_array(route)
                in_box = (np.abs(pos[:, 0] - sx) <= 1) & (np.abs(pos[:, 1] - sy) <= 1)
                if not in_box.any():
                    continue
                cover_in = self._cover(route, park, n, in_box)
                cover_out = self._cover(route, park, n, ~in_box)
                box = np.zeros((view.width, view.height), dtype=bool)
                box[max(sx - 1, 0) : sx + 2, max(sy - 1, 0) : sy + 2] = True
                out += cover_in & ~cover_out & box[None]
        return out

    def allowed_mask(self, d: int, t: int) -> np.ndarray:
        """``mask[x, y]``: may droplet ``d`` be at ``(x, y)`` at cycle ``t``? (ignores blockages)

        For a droplet with no net-mate or waste-reservoir partner this reads one slice of the
        zone counts, without building the masks of every cycle."""
        self._unreserved(d)
        if not self.view.may_be_exempt(d):
            return self.zone[min(t, self.cycles - 1)] == 0
        return self.allowed_masks(d)[min(t, self.cycles - 1)].copy()

    def can_park(self, d: int, cell: Cell, t: int) -> bool:
        """May droplet ``d`` arrive at ``cell`` at ``t`` and stay there for good?"""
        return bool(self.park_column(d, cell)[min(t, self.cycles - 1)])


@njit(cache=True, nogil=True)
def _zone_add(zone, pos, park, sign):  # pragma: no cover - compiled (the tests run it)
    """Add ``sign`` to ``zone[t]`` over the union of the 3x3 boxes round the route's cells
    at t-1, t and t+1 (``pos``: its ``(L, 2)`` cells; parked: the last cell for ever after;
    not parked: nothing past its end); each space-time cell once, as a droplet counts once."""
    n, w, h = zone.shape
    length = pos.shape[0]
    m = min(n, length if park else length + 1)
    cx = np.empty(3, dtype=np.int64)
    cy = np.empty(3, dtype=np.int64)
    for t in range(m):
        k = 0
        for s in range(t - 1, t + 2):
            if s < 0 or (not park and s >= length):
                continue
            s = min(s, length - 1)
            cx[k], cy[k] = pos[s, 0], pos[s, 1]
            k += 1
        for i in range(k):
            for x in range(max(cx[i] - 1, 0), min(cx[i] + 2, w)):
                for y in range(max(cy[i] - 1, 0), min(cy[i] + 2, h)):
                    seen = False
                    for j in range(i):
                        if abs(x - cx[j]) <= 1 and abs(y - cy[j]) <= 1:
                            seen = True
                            break
                    if not seen:
                        zone[t, x, y] += sign
    if park and length < n:
        sx, sy = pos[length - 1, 0], pos[length - 1, 1]
        for t in range(length, n):
            for x in range(max(sx - 1, 0), min(sx + 2, w)):
                for y in range(max(sy - 1, 0), min(sy + 2, h)):
                    zone[t, x, y] += sign


@njit(cache=True, nogil=True)
def _clear_from(zone, x, y):  # pragma: no cover - compiled (the tests run it)
    """``out[t]``: is ``zone[s, x, y]`` 0 at every cycle ``s >= t``?"""
    n = zone.shape[0]
    out = np.empty(n, dtype=np.bool_)
    ok = True
    for t in range(n - 1, -1, -1):
        ok = ok and zone[t, x, y] == 0
        out[t] = ok
    return out


@njit(cache=True, nogil=True)
def _update(zone, used, pos, park, sign, seen, stamp):  # pragma: no cover - compiled
    """One route's reserve or release in one compiled call: its zones (:func:`_zone_add`) and,
    for a route that moves, its used cells (:func:`_count_add`)."""
    _zone_add(zone, pos, park, sign)
    if pos.shape[0] > 1:
        _count_add(used, pos, sign, seen, stamp)


@njit(cache=True, nogil=True)
def _count_add(used, pos, sign, seen, stamp):  # pragma: no cover - compiled
    """Add ``sign`` to ``used`` once on each distinct cell of ``pos`` (``seen`` marks the
    cells met, with this call's ``stamp``)."""
    for i in range(pos.shape[0]):
        x, y = pos[i, 0], pos[i, 1]
        if seen[x, y] != stamp:
            seen[x, y] = stamp
            used[x, y] += sign
