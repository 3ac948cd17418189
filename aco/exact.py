"""Exact references: the yardsticks that tell how far an ant run is from the optimum.

* :func:`shortest_path` -- A* with the octile heuristic: the minimum length L.
* :func:`min_score_path` -- the exact minimum of ``S = x*L + y*T`` (eq. (9)) over all paths,
  by A* over states ``(cell, heading)`` (heading = label of the last move, 0 at the start).
* :func:`fewest_turns_shortest` -- among the shortest paths, one with the fewest turns
  (lexicographic ``(L, T)`` over the same states).

Turns are counted as :func:`aco.heuristics.count_turns` does: every change of heading.
Lengths are tracked as integer counts of orthogonal and diagonal steps, so equal lengths
compare equal exactly (``a + b*sqrt(2)`` is never equal for different ``(a, b)``).

The search is over walks; for ``y < 2x`` (the paper's ``x = y = 1`` included) an optimal walk
is a simple path, because cutting out a loop saves at least ``2x`` and adds at most one turn.

>>> import numpy as np
>>> grid = np.zeros((3, 4), dtype=bool)
>>> r = shortest_path(grid, (0, 0), (2, 3))
>>> round(r.length, 3)
3.828
>>> fewest_turns_shortest(grid, (0, 0), (2, 3)).turns
1
>>> min_score_path(grid, (0, 0), (0, 3)).path
[(0, 0), (0, 1), (0, 2), (0, 3)]
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass

from aco.grid import SQRT2, Cell, as_grid, check_endpoints, move_indices, octile
from aco.heuristics import MOVES8, count_turns, path_length, path_score


class Unreachable(ValueError):
    """The goal cannot be reached from the start under the chosen move rule."""


@dataclass(frozen=True)
class ExactResult:
    """One exact path with its length L, turns T, score S and the search's wall time."""

    path: list[Cell]
    length: float
    turns: int
    score: float
    expanded: int
    elapsed_s: float


def _moves(connectivity: int) -> list[tuple[int, int, int, bool]]:
    """Per-move data ``(k, dr, dc, diagonal)`` for the move rule."""
    return [
        (k, int(MOVES8[k][0]), int(MOVES8[k][1]), bool(MOVES8[k][0] and MOVES8[k][1]))
        for k in move_indices(connectivity)
    ]


def _search(grid, start, goal, x, y, lexicographic, corner_cutting, connectivity):
    """A* over ``(cell, heading)``; cost is ``x*L + y*T`` or the pair ``(L, T)``."""
    t0 = time.perf_counter()
    grid = as_grid(grid)
    start, goal = tuple(start), tuple(goal)
    check_endpoints(grid, start, goal)
    moves = _moves(connectivity)
    free = (~grid).tolist()  # list lookups are faster than numpy scalar indexing here
    h, w = grid.shape

    def est(r: int, c: int) -> tuple[int, int]:
        # the octile distance as exact (orthogonal, diagonal) step counts
        dr, dc = abs(r - goal[0]), abs(c - goal[1])
        return abs(dr - dc), min(dr, dc)

    # state = (r, c, heading); key: float (score) or (L, T); counts (n_orth, n_diag, turns)
    start_state = (start[0], start[1], 0)
    best: dict[tuple[int, int, int], tuple] = {start_state: (0, 0, 0)}
    parent: dict[tuple[int, int, int], tuple[int, int, int] | None] = {start_state: None}
    e_o, e_d = est(*start)
    h0 = e_o + e_d * SQRT2
    heap: list = [((h0, 0) if lexicographic else x * h0, 0, start_state)]
    tie = 0
    done: set[tuple[int, int, int]] = set()
    expanded = 0
    while heap:
        _f, _tie, state = heapq.heappop(heap)
        if state in done:
            continue
        done.add(state)
        expanded += 1
        r, c, head = state
        if (r, c) == goal:
            path = []
            s: tuple[int, int, int] | None = state
            while s is not None:
                path.append((s[0], s[1]))
                s = parent[s]
            path.reverse()
            length, turns = path_length(path), count_turns(path)
            return ExactResult(
                path, length, turns, float(path_score(length, turns, x, y)), expanded,
                time.perf_counter() - t0,
            )
        n_o, n_d, n_t = best[state]
        for k, dr, dc, diag in moves:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or not free[nr][nc]:
                continue
            if diag and not corner_cutting and not (free[r + dr][c] and free[r][c + dc]):
                continue
            nxt = (nr, nc, k + 1)
            if nxt in done:
                continue
            cand = (n_o + (not diag), n_d + diag, n_t + (head != 0 and head != k + 1))
            length = cand[0] + cand[1] * SQRT2
            if lexicographic:
                g = (length, cand[2])
            else:
                g = x * length + y * cand[2]
            old = best.get(nxt)
            if old is not None:
                old_len = old[0] + old[1] * SQRT2
                old_g = (old_len, old[2]) if lexicographic else x * old_len + y * old[2]
                if not g < old_g:
                    continue
            best[nxt] = cand
            parent[nxt] = state
            e_o, e_d = est(nr, nc)
            if lexicographic:
                # from integer totals, so equal f values are bit-identical floats
                f = ((cand[0] + e_o) + (cand[1] + e_d) * SQRT2, cand[2])
            else:
                f = g + x * (e_o + e_d * SQRT2)
            tie += 1
            heapq.heappush(heap, (f, tie, nxt))
    raise Unreachable(f"goal {goal} is unreachable from start {start}")


def min_score_path(
    grid,
    start: Cell,
    goal: Cell,
    *,
    x: float = 1.0,
    y: float = 1.0,
    corner_cutting: bool = False,
    connectivity: int = 8,
) -> ExactResult:
    """The exact minimum of ``S = x*L + y*T`` (eq. (9)) from start to goal."""
    if x <= 0 or y < 0:
        raise ValueError("need x > 0 and y >= 0")
    return _search(grid, start, goal, x, y, False, corner_cutting, connectivity)


def fewest_turns_shortest(
    grid, start: Cell, goal: Cell, *, corner_cutting: bool = False, connectivity: int = 8
) -> ExactResult:
    """A shortest path with the fewest turns among all shortest paths (score uses x=y=1)."""
    return _search(grid, start, goal, 1.0, 1.0, True, corner_cutting, connectivity)


def shortest_path(
    grid, start: Cell, goal: Cell, *, corner_cutting: bool = False, connectivity: int = 8
) -> ExactResult:
    """A shortest path by A* over cells with the octile heuristic (score uses x=y=1).

    Ties in length are broken arbitrarily, so its turn count is *not* the fewest; see
    :func:`fewest_turns_shortest` for that.
    """
    t0 = time.perf_counter()
    grid = as_grid(grid)
    start, goal = tuple(start), tuple(goal)
    check_endpoints(grid, start, goal)
    moves = _moves(connectivity)
    free = (~grid).tolist()
    h, w = grid.shape
    dist = {start: 0.0}
    parent: dict[Cell, Cell | None] = {start: None}
    heap = [(octile(start, goal), 0, start)]
    tie = 0
    done: set[Cell] = set()
    while heap:
        _f, _t, cell = heapq.heappop(heap)
        if cell in done:
            continue
        done.add(cell)
        if cell == goal:
            path = []
            node: Cell | None = cell
            while node is not None:
                path.append(node)
                node = parent[node]
            path.reverse()
            length, turns = path_length(path), count_turns(path)
            return ExactResult(
                path, length, turns, float(path_score(length, turns)), len(done),
                time.perf_counter() - t0,
            )
        r, c = cell
        for _k, dr, dc, diag in moves:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or not free[nr][nc]:
                continue
            if diag and not corner_cutting and not (free[r + dr][c] and free[r][c + dc]):
                continue
            g = dist[cell] + (SQRT2 if diag else 1.0)
            nxt = (nr, nc)
            if g < dist.get(nxt, math.inf) - 1e-12:
                dist[nxt] = g
                parent[nxt] = cell
                tie += 1
                heapq.heappush(heap, (g + octile(nxt, goal), tie, nxt))
    raise Unreachable(f"goal {goal} is unreachable from start {start}")


def is_reachable(
    grid, start: Cell, goal: Cell, *, corner_cutting: bool = False, connectivity: int = 8
) -> bool:
    """Whether any path joins start and goal under the move rule."""
    try:
        shortest_path(grid, start, goal, corner_cutting=corner_cutting, connectivity=connectivity)
    except Unreachable:
        return False
    return True
