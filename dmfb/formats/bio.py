"""Export a routed subproblem to BioViz's ``.bio`` format (agra-uni-bremen/BioViz).

Sections ``grid`` / ``blockages`` / ``nets`` / ``routes``, each closed by ``end``, with
1-indexed cells ``(x,y)`` (ours are 0-indexed, both with the origin bottom-left). A 3-pin
net lists both source droplets: ``5 (5,3), 6 (1,10) -> (11,12)``. Routes are padded at the
sink to a common length, since in our model a droplet that arrived stays on the chip.

>>> from dmfb.model import *
>>> p = Problem("t", 4, 3, (Subproblem(1, (Rect(1, 1, 2, 1),), (Net("a", ((0, 0),), (3, 0)),)),))
>>> s = Solution("t", [SubproblemSolution(1, True, [
...     DropletRoute("a", (0, 0), (3, 0), [(0, 0), (1, 0), (2, 0), (3, 0)])])])
>>> print(write_bio(p, s, 1, comment=False))
grid
(1,1) (4,3)
end
blockages
(2,2) (3,2)
end
nets
1 (1,1) -> (4,1)
end
routes
1 (1,1) (2,1) (3,1) (4,1)
end
<BLANKLINE>
"""

from __future__ import annotations

from dmfb.errors import InputError
from dmfb.model import Cell, Problem, Solution


def _pos(cell: Cell) -> str:
    return f"({cell[0] + 1},{cell[1] + 1})"


def write_bio(problem: Problem, solution: Solution, index: int, *, pad: bool = True,
              comment: bool = True) -> str:
    """The ``.bio`` text of subproblem ``index`` of ``problem`` routed by ``solution``.

    Raises :class:`InputError` if the subproblem is missing, unrouted, or a droplet has no
    route in the solution.
    """
    try:
        sub = problem.subproblem(index)
    except KeyError as exc:
        raise InputError(str(exc.args[0])) from None
    routed = [s for s in solution.subproblems if s.index == index]
    if not routed:
        raise InputError(f"the solution for {solution.problem} has no subproblem {index}")
    sol = routed[0]
    if not sol.routed:
        raise InputError(f"subproblem {index} was not routed"
                         + (f" ({sol.reason})" if sol.reason else ""))
    routes = {}
    for d in sol.droplets:
        routes.setdefault((d.net, d.source), d.route)
    droplets = sub.droplets()
    chosen = []
    for d in droplets:
        route = routes.get((d.net.name, d.source))
        if not route:
            raise InputError(f"subproblem {index}: the solution has no route for net "
                             f"{d.net.name} from {d.source}")
        chosen.append(route)
    length = max((len(r) for r in chosen), default=0)
    out = []
    if comment:
        out.append(f"# {problem.name} subproblem {index}"
                   + (f", routed by {solution.router}" if solution.router else ""))
    out += ["grid", f"{_pos((0, 0))} {_pos((problem.width - 1, problem.height - 1))}", "end"]
    if sub.blocks:
        out.append("blockages")
        out += [f"{_pos((b.x1, b.y1))} {_pos((b.x2, b.y2))}" for b in sub.blocks]
        out.append("end")
    if droplets:
        out.append("nets")
        ids = {(d.net_index, d.source_index): n for n, d in enumerate(droplets, start=1)}
        for i, net in enumerate(sub.nets):
            srcs = ", ".join(f"{ids[(i, k)]} {_pos(c)}" for k, c in enumerate(net.sources))
            out.append(f"{srcs} -> {_pos(net.sink)}")
        out.append("end")
        out.append("routes")
        for n, route in enumerate(chosen, start=1):
            cells = list(route) + [route[-1]] * (length - len(route) if pad else 0)
            out.append(f"{n} " + " ".join(_pos(c) for c in cells))
        out.append("end")
    return "\n".join(out) + "\n"


__all__ = ["write_bio"]
