"""The one lower bound on a subproblem's latest arrival, and the per-droplet distances behind it.

Both come from the view's single BFS (:meth:`scheduler.view.TimeExpandedView.bfs`), other
droplets ignored:

* ``droplet_distances(view, d)`` gives, per cell, the fewest cycles from droplet ``d``'s source
  to it (``fwd``) and from it to the droplet's sink (``bwd``); the exact routers keep a state
  ``(c, t)`` only where ``fwd[c] <= t <= horizon - bwd[c]`` (the droplet's space-time cone).
* ``lower_bound(problem, sub)`` is the largest single-droplet shortest distance: no routing
  of ``sub`` has every droplet parked earlier. None if some droplet can never reach its sink.

Why one BFS serves both directions: moves are symmetric except that a droplet may leave the
module it starts in but never enter a blockage. Backwards (to the sink) that is the view's rule
as it is. Forwards (from the source) the start module can be left open both ways: a module is
a rectangle, so a shortest path never needs to leave and re-enter it (the in-module Manhattan
path between the two cells is no longer), and a distance in the symmetric graph is a distance
of a legal route.

>>> from dmfb.model import Net, Problem, Rect, Subproblem
>>> sub = Subproblem(1, (Rect(1, 0, 1, 2),), (Net("a", ((0, 0),), (2, 0)),))
>>> p = Problem("p", 3, 4, (sub,), 20)
>>> lower_bound(p, sub)
8
>>> fwd, bwd = droplet_distances(TimeExpandedView(p, sub), 0)
>>> int(fwd[0, 3]), int(bwd[0, 3]), bool(fwd[1, 0] == UNREACHABLE)
(3, 5, True)
"""

from __future__ import annotations

import numpy as np

from dmfb.model import Problem, Subproblem
from scheduler.view import TimeExpandedView

__all__ = ["UNREACHABLE", "droplet_distances", "lower_bound"]

UNREACHABLE = 1 << 30
"""The distance of a cell a droplet can never use."""


def _as_grid(view: TimeExpandedView, dist: list[int]) -> np.ndarray:
    grid = np.asarray(dist, dtype=np.int64).reshape(view.width, view.height)
    grid[grid < 0] = UNREACHABLE
    return grid


def droplet_distances(view: TimeExpandedView, d: int) -> tuple[np.ndarray, np.ndarray]:
    """``(fwd, bwd)``: per cell ``[x, y]``, droplet ``d``'s fewest cycles from its source and to
    its sink around blockages, other droplets ignored (``UNREACHABLE``: never)."""
    drop = view.droplets[d]
    h = view.height
    bwd = _as_grid(view, view.distances(d))
    free = view.passable_mask(d).reshape(-1)
    sx, sy = drop.source
    if not view.in_array(drop.source):
        fwd = np.full((view.width, h), UNREACHABLE, dtype=np.int64)
    else:
        # The start module open both ways (see the module docstring); moves are symmetric.
        fwd = _as_grid(view, view.bfs(free, None, sx * h + sy))
    return fwd, bwd


def lower_bound(
    problem: Problem, sub: Subproblem, view: TimeExpandedView | None = None
) -> int | None:
    """The largest single-droplet shortest distance (None if some droplet cannot reach its sink).

    ``view``: reuse one already built for ``sub`` (its cached distances included).
    """
    if view is None:
        view = TimeExpandedView(problem, sub, horizon=0)
    best = 0
    h = view.height
    for d, drop in enumerate(view.droplets):
        if not (view.in_array(drop.source) and view.in_array(drop.sink)):
            return None
        far = view.distances(d)[drop.source[0] * h + drop.source[1]]
        if far < 0:
            return None
        best = max(best, far)
    return best
