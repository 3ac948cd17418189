"""The DMFB domain: chip model, benchmark readers and writers, validator, metrics, pictures.

>>> from dmfb.model import Net, Subproblem
>>> Subproblem(1, (), (Net("n", ((0, 0),), (3, 0)),)).droplets()[0].sink
(3, 0)
"""

from dmfb.errors import InputError, RoutingError
from dmfb.model import (
    Cell,
    Droplet,
    DropletRoute,
    Net,
    Problem,
    Rect,
    Solution,
    Subproblem,
    SubproblemSolution,
)

__all__ = [
    "Cell",
    "Droplet",
    "DropletRoute",
    "InputError",
    "Net",
    "Problem",
    "Rect",
    "RoutingError",
    "Solution",
    "Subproblem",
    "SubproblemSolution",
]
