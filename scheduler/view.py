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

import numpy as np

from dmfb.model import Cell, Droplet, Problem, Subproblem

STEPS: tuple[Cell, ...] = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))
"""Stall first, then the four orthogonal steps."""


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

    def moves(self, cell: Cell) -> list[Cell]:
        """The cells reachable in one cycle: stall, then the four neighbours on the array."""
        x, y = cell
        out = []
        for dx, dy in STEPS:
            nxt = (x + dx, y + dy)
            if self.in_array(nxt):
                out.append(nxt)
        return out

    def exempt(self, i: int, j: int, ci: Cell, cj: Cell) -> bool:
        """True if droplets ``i`` and ``j`` at cells ``ci``, ``cj`` need not keep apart."""
        di, dj = self.droplets[i], self.droplets[j]
        if di.net_index == dj.net_index:
            return True
        if di.net.to_waste and dj.net.to_waste and di.sink == dj.sink:
            sx, sy = di.sink
            return (
                max(abs(ci[0] - sx), abs(ci[1] - sy)) <= 1
                and max(abs(cj[0] - sx), abs(cj[1] - sy)) <= 1
            )
        return False


def _near(a: Cell, b: Cell) -> bool:
    return abs(a[0] - b[0]) <= 1 and abs(a[1] - b[1]) <= 1


class Reservations:
    """Exclusion zones imposed by routed droplets, over cycles 0..horizon+1.

    ``zone[t, x, y]`` counts the routed droplets whose 3x3 zone at t-1, t or t+1 covers
    ``(x, y)``; beyond the array's last cycle every routed droplet is parked, so later
    cycles read the last slice.
    """

    def __init__(self, view: TimeExpandedView):
        self.view = view
        self.routes: dict[int, list[Cell]] = {}
        self.zone = np.zeros((view.horizon + 2, view.width, view.height), dtype=np.int16)

    @property
    def cycles(self) -> int:
        """How many cycles the zone array holds (the last one stands for all later)."""
        return self.zone.shape[0]

    def _grow(self, cycles: int) -> None:
        if cycles <= self.cycles:
            return
        extra = np.repeat(self.zone[-1:], cycles - self.cycles, axis=0)
        self.zone = np.concatenate([self.zone, extra], axis=0)

    def _apply(self, route: Sequence[Cell], sign: int) -> None:
        w, h = self.view.width, self.view.height
        n = self.cycles
        for t in range(n):
            cells = {route[min(s, len(route) - 1)] for s in (t - 1, t, t + 1) if s >= 0}
            for x, y in cells:
                self.zone[t, max(x - 1, 0) : min(x + 2, w), max(y - 1, 0) : min(y + 2, h)] += sign

    def reserve(self, d: int, route: Sequence[Cell]) -> None:
        """Add droplet ``d``'s route (it stays at its last cell afterwards)."""
        if d in self.routes:
            raise ValueError(f"droplet {d} is already reserved; release it first")
        self._grow(len(route) + 2)
        self.routes[d] = list(route)
        self._apply(route, +1)

    def release(self, d: int) -> list[Cell]:
        """Remove droplet ``d``'s route (rip-up); returns it."""
        route = self.routes.pop(d)
        self._apply(route, -1)
        return route

    def _exempt_count(self, d: int, cell: Cell, t: int) -> int:
        """How many of the zones covering ``cell`` at ``t`` come from exempt droplets."""
        count = 0
        for j, route in self.routes.items():
            if j == d:
                continue
            near = [route[min(s, len(route) - 1)] for s in (t - 1, t, t + 1) if s >= 0]
            hits = [c for c in near if _near(c, cell)]
            if hits and all(self.view.exempt(d, j, cell, c) for c in hits):
                count += 1
        return count

    def _has_mates(self, d: int) -> bool:
        drop = self.view.droplets[d]
        return drop.net.is_three_pin or drop.net.to_waste

    def allowed(self, d: int, cell: Cell, t: int) -> bool:
        """May droplet ``d`` be at ``cell`` at cycle ``t`` given the routed droplets?"""
        if d in self.routes:
            raise ValueError(f"droplet {d} is reserved; release it before routing it again")
        z = int(self.zone[min(t, self.cycles - 1), cell[0], cell[1]])
        if z == 0:
            return True
        if not self._has_mates(d):
            return False
        return z == self._exempt_count(d, cell, t)

    def allowed_mask(self, d: int, t: int) -> np.ndarray:
        """``mask[x, y]``: may droplet ``d`` be at ``(x, y)`` at cycle ``t``? (ignores blockages)"""
        mask = self.zone[min(t, self.cycles - 1)] == 0
        if self._has_mates(d):
            for x, y in zip(*np.nonzero(~mask), strict=True):
                if self.allowed(d, (int(x), int(y)), t):
                    mask[x, y] = True
        return mask

    def can_park(self, d: int, cell: Cell, t: int) -> bool:
        """May droplet ``d`` arrive at ``cell`` at ``t`` and stay there for good?"""
        return all(self.allowed(d, cell, s) for s in range(t, max(t + 2, self.cycles)))
