"""The exact references against brute-force enumeration of all simple paths on tiny maps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from aco.exact import (
    Unreachable,
    fewest_turns_shortest,
    is_reachable,
    min_score_path,
    shortest_path,
)
from aco.grid import neighbours
from aco.heuristics import count_turns, path_length


def all_simple_paths(grid, start, goal, cut):
    """Every simple path from start to goal, by plain depth-first enumeration."""
    out, stack = [], [(start, [start])]
    while stack:
        cell, path = stack.pop()
        if cell == goal:
            out.append(path)
            continue
        for nxt, _k, _d in neighbours(grid, cell, corner_cutting=cut):
            if nxt not in path:
                stack.append((nxt, path + [nxt]))
    return out


# at most 12 cells: a free 4x4 king graph already has millions of simple corner-to-corner paths
tiny = arrays(
    bool, st.tuples(st.integers(1, 4), st.integers(2, 4)).filter(lambda s: s[0] * s[1] <= 12),
    elements=st.sampled_from([False, False, True]),
)


@settings(max_examples=80, deadline=None)
@given(tiny, st.booleans(), st.sampled_from([0.0, 0.5, 1.0, 1.5]))
def test_exact_against_brute_force(grid, cut, y):
    grid = grid.copy()
    start, goal = (0, 0), (grid.shape[0] - 1, grid.shape[1] - 1)
    grid[start] = grid[goal] = False
    paths = all_simple_paths(grid, start, goal, cut)
    if not paths:
        assert not is_reachable(grid, start, goal, corner_cutting=cut)
        with pytest.raises(Unreachable):
            min_score_path(grid, start, goal, corner_cutting=cut)
        return
    lengths = [path_length(p) for p in paths]
    best_l = min(lengths)
    sp = shortest_path(grid, start, goal, corner_cutting=cut)
    assert sp.length == pytest.approx(best_l)
    fewest = min(count_turns(p) for p, v in zip(paths, lengths, strict=True)
                 if math.isclose(v, best_l))
    ft = fewest_turns_shortest(grid, start, goal, corner_cutting=cut)
    assert ft.length == pytest.approx(best_l) and ft.turns == fewest
    best_s = min(v + y * count_turns(p) for p, v in zip(paths, lengths, strict=True))
    ms = min_score_path(grid, start, goal, y=y, corner_cutting=cut)
    assert ms.score == pytest.approx(best_s)
    for r in (sp, ft, ms):  # the returned paths are real paths of the map
        assert any(r.path == p for p in paths)


def test_exact_by_hand():
    grid = np.zeros((3, 3), dtype=bool)
    grid[1, 1] = True
    # no corner cutting: around the block, 4 orthogonal steps, 1 turn
    r = fewest_turns_shortest(grid, (0, 0), (2, 2))
    assert r.length == 4 and r.turns == 1
    r = shortest_path(grid, (0, 0), (2, 2), corner_cutting=True)
    assert r.length == pytest.approx(1 + math.sqrt(2) + 1)
    # y large: prefer fewer turns over length (7-step detour with 1 turn doesn't exist here)
    assert min_score_path(grid, (0, 0), (2, 2), y=10.0).turns == 1
