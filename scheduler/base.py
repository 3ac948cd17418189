"""The interface every per-droplet router implements, and the goal it searches for.

A per-droplet router finds one droplet's route through the time-expanded view, around the
droplets already held in the :class:`~scheduler.view.Reservations`. The prioritised
scheduler calls it droplet after droplet; A* and the ant colony are two implementations.

>>> g = Goal(cell=(3, 0))
>>> g.target(5), g.follow is None
((3, 0), True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from dmfb.model import Cell, Problem, Subproblem, SubproblemSolution
from scheduler.view import Reservations, TimeExpandedView


@dataclass(frozen=True)
class Goal:
    """Where a droplet's search ends.

    * ``cell`` with ``park=True``: reach ``cell`` and be able to stay there for good (a sink).
    * ``follow``: a time-indexed route ``follow[t]`` of a net-mate (the other droplet of a
      3-pin net); the search ends at a state ``(follow[t], t)``, the merge, after which the
      droplet rides along with its mate. ``cell`` is then the mate's sink.
    """

    cell: Cell
    park: bool = True
    follow: tuple[Cell, ...] | None = None

    def target(self, t: int) -> Cell:
        """The cell the search heads for at cycle ``t`` (for the heuristic)."""
        if self.follow is None:
            return self.cell
        return self.follow[min(t, len(self.follow) - 1)]

    def reached(self, res: Reservations, d: int, cell: Cell, t: int) -> bool:
        """True if droplet ``d`` at ``(cell, t)`` has reached the goal."""
        if self.follow is not None:
            return cell == self.follow[min(t, len(self.follow) - 1)]
        if cell != self.cell:
            return False
        return not self.park or res.can_park(d, cell, t)


class DropletRouter(Protocol):
    """Finds droplet ``d``'s route from ``(start, t0)`` to ``goal`` by cycle ``deadline``.

    Returns the cells at cycles ``t0, t0+1, ..., t_arrival`` (first entry ``start``), every
    state allowed by ``res`` and passable in ``view``; or None if none was found. The route
    must not enter the droplet's sink before its last entry (a droplet that reaches its sink
    stays there). For a ``follow`` goal the route ends at the merge; the scheduler appends
    the mate's remaining cells.

    Everything the scheduler relies on is declared here:

    * ``name``: the router's short name (``"astar"``, ``"iaca"``);
    * ``complete``: a None means no route exists by the deadline (so the scheduler need not
      retry with start stalls);
    * ``optimal``: every route arrives as early as the reservations allow (so single-droplet
      routes give the scheduler a lower bound);
    * ``work``: the work done by all calls so far, in :mod:`scheduler.budget` units
      (deterministic: the same calls give the same count on any machine);
    * ``get_params()``: the constructor parameters.
    """

    name: str
    complete: bool
    optimal: bool
    work: int

    def get_params(self) -> dict:
        """The constructor parameters (scikit-learn style)."""
        ...

    def __call__(
        self,
        view: TimeExpandedView,
        res: Reservations,
        d: int,
        start: Cell,
        t0: int,
        goal: Goal,
        deadline: int,
    ) -> list[Cell] | None: ...


class SubproblemSolver(Protocol):
    """Routes a whole subproblem: the seam every multi-droplet solver shares.

    ``solve`` returns a :class:`~dmfb.model.SubproblemSolution` with ``bound`` (a proven
    lower bound on the latest arrival) and ``work`` (the deterministic work spent, in
    reference seconds) filled in; ``routed=False`` with a ``reason`` where it found nothing.
    Implemented by :class:`~scheduler.prioritized.PrioritizedScheduler`,
    :class:`~scheduler.lns.LNSSolver` and :class:`~scheduler.cpsat.CPSATSolver`; built by
    :func:`scheduler.solvers.make_solver`.
    """

    name: str

    def get_params(self) -> dict:
        """The constructor parameters (scikit-learn style)."""
        ...

    def solve(self, problem: Problem, sub: Subproblem) -> SubproblemSolution:
        """Route every net of ``sub``."""
        ...
