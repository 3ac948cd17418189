"""Multi-droplet routing over a time-expanded view of a subproblem.

>>> from dmfb.model import Net, Problem, Subproblem
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (3, 0)),))
>>> route(Problem("p", 4, 4, (sub,), 20), router="astar").routed
True
"""

from scheduler.api import ROUTERS, route, route_subproblem
from scheduler.astar import AStarRouter, astar
from scheduler.base import DropletRouter, Goal, SubproblemSolver
from scheduler.campaign import batch
from scheduler.lns import LNSSolver
from scheduler.prioritized import PrioritizedScheduler
from scheduler.solvers import SOLVERS, make_solver
from scheduler.view import Reservations, TimeExpandedView

__all__ = [
    "ROUTERS",
    "SOLVERS",
    "AStarRouter",
    "DropletRouter",
    "Goal",
    "LNSSolver",
    "PrioritizedScheduler",
    "Reservations",
    "SubproblemSolver",
    "TimeExpandedView",
    "astar",
    "batch",
    "make_solver",
    "route",
    "route_subproblem",
]
