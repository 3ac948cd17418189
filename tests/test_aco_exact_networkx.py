"""The exact references against networkx's Dijkstra on graphs built here, independently."""

import math

import networkx as nx
import pytest

from aco.exact import min_score_path, shortest_path
from aco.grid import bundled_maps, default_endpoints, load_map

STEPS = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]


def _legal(grid, r, c, dr, dc, corner_cutting):
    h, w = grid.shape
    nr, nc = r + dr, c + dc
    if not (0 <= nr < h and 0 <= nc < w) or grid[r, c] or grid[nr, nc]:
        return False
    return corner_cutting or not (dr and dc) or not (grid[r + dr, c] or grid[r, c + dc])


def cell_graph(grid, corner_cutting):
    g = nx.DiGraph()
    h, w = grid.shape
    for r in range(h):
        for c in range(w):
            for dr, dc in STEPS:
                if _legal(grid, r, c, dr, dc, corner_cutting):
                    g.add_edge((r, c), (r + dr, c + dc), weight=math.hypot(dr, dc))
    return g


def heading_graph(grid, start, goal):
    """States (cell, heading); a change of heading costs one turn (x = y = 1)."""
    g = nx.DiGraph()
    h, w = grid.shape
    for r in range(h):
        for c in range(w):
            for k_in in [None, *range(8)]:
                for k, (dr, dc) in enumerate(STEPS):
                    if _legal(grid, r, c, dr, dc, False):
                        turn = 0 if k_in is None or k_in == k else 1
                        g.add_edge(
                            ((r, c), k_in), ((r + dr, c + dc), k), weight=math.hypot(dr, dc) + turn
                        )
    for k in range(8):
        g.add_edge((goal, k), "goal", weight=0.0)
    return g


@pytest.mark.parametrize("name", [m for m in bundled_maps() if "50x50" not in m])
@pytest.mark.parametrize("corner_cutting", [False, True])
def test_shortest_length_equals_networkx(name, corner_cutting):
    grid = load_map(name)
    start, goal = default_endpoints(grid)
    g = cell_graph(grid, corner_cutting)
    expected = nx.dijkstra_path_length(g, start, goal)
    got = shortest_path(grid, start, goal, corner_cutting=corner_cutting)
    assert got.length == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("name", ["g20_classic_weilei001", "g20_winsleo_mapC"])
def test_min_score_equals_networkx(name):
    grid = load_map(name)
    start, goal = default_endpoints(grid)
    expected = nx.dijkstra_path_length(heading_graph(grid, start, goal), (start, None), "goal")
    assert min_score_path(grid, start, goal).score == pytest.approx(expected, abs=1e-9)
