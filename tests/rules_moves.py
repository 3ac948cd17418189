"""The move rule written from the benchmark description, for reference searches in tests.

A droplet steps to an orthogonal neighbour on the array (or stalls, with ``stall=True``); it
may not enter a blockage, except that a droplet starting inside a module may stay inside it
while it has never left (``inside``).
"""

from __future__ import annotations

from dmfb.model import Cell, Problem, Rect, Subproblem

STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def rule_moves(problem: Problem, sub: Subproblem, home: Rect | None, cell: Cell, inside: bool,
               stall: bool = False) -> list[tuple[Cell, bool]]:
    """The ``(next cell, still inside the home module)`` pairs the rule allows from ``cell``."""
    out = []
    for dx, dy in ((0, 0), *STEPS) if stall else STEPS:
        n = (cell[0] + dx, cell[1] + dy)
        if not problem.in_array(n):
            continue
        still = inside and home.contains(n)
        if sub.is_blocked(n) and not still:
            continue
        out.append((n, still))
    return out
