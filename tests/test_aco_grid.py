"""Map loading and the move rule: no diagonal through corners by default, never onto obstacles."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from aco.colony import walk
from aco.grid import (
    MapError,
    as_grid,
    bundled_maps,
    environment,
    is_legal_move,
    load_map,
    neighbour_table,
    neighbours,
    parse_map,
)
from aco.heuristics import MOVES8
from aco.iaca import IACA

maps = arrays(bool, st.tuples(st.integers(2, 6), st.integers(2, 6)), elements=st.booleans())


def test_parse_map_and_errors():
    assert parse_map("0 1\n1 0\n").tolist() == [[False, True], [True, False]]
    assert parse_map("01\n10").tolist() == [[False, True], [True, False]]
    with pytest.raises(MapError, match="ragged"):
        parse_map("0 0\n0\n")
    with pytest.raises(MapError, match="not 0 or 1") as exc:
        parse_map("0 0\n0 2\n", source="m.txt")
    assert exc.value.line == 2 and str(exc.value).startswith("m.txt:2:")
    with pytest.raises(MapError, match="empty"):
        parse_map("\n\n")
    with pytest.raises(MapError):
        as_grid(np.array([[0, 3]]))


def test_bundled_maps_load_and_are_reachable():
    from aco.exact import is_reachable

    names = bundled_maps()
    assert {"g20_classic_weilei001", "paperlike_30x30", "paperlike_50x50"} <= set(names)
    for name, size in [("paperlike_30x30", 30), ("paperlike_50x50", 50)]:
        grid = load_map(name)
        assert grid.shape == (size, size)
        assert 0.25 <= grid.mean() <= 0.35
        assert is_reachable(grid, (0, 0), (size - 1, size - 1))
    with pytest.raises(MapError, match="no such map"):
        load_map("no-such-map")


def test_corner_rule_by_hand():
    grid = parse_map("0 1\n0 0")
    # (0,0) -> (1,1) passes the obstacle corner at (0,1)
    assert not is_legal_move(grid, (0, 0), 3)
    assert is_legal_move(grid, (0, 0), 3, corner_cutting=True)
    assert [c for c, _, _ in neighbours(grid, (1, 0))] == [(0, 0), (1, 1)]
    assert [c for c, _, _ in neighbours(grid, (0, 0), connectivity=4)] == [(1, 0)]


@settings(max_examples=60, deadline=None)
@given(maps, st.booleans(), st.sampled_from([4, 8]))
def test_neighbour_table_matches_the_rule(grid, cut, conn):
    nbr = neighbour_table(grid, corner_cutting=cut, connectivity=conn)
    h, w = grid.shape
    for r in range(h):
        for c in range(w):
            for k in range(8):
                j = nbr[r * w + c, k]
                legal = (
                    not grid[r, c]
                    and (conn == 8 or k % 2 == 0)
                    and is_legal_move(grid, (r, c), k, corner_cutting=cut)
                )
                assert (j != h * w) == legal
                if legal:
                    tr, tc = r + MOVES8[k][0], c + MOVES8[k][1]
                    assert j == tr * w + tc and not grid[tr, tc]
                    if k % 2 == 1 and not cut:
                        assert not grid[tr, c] and not grid[r, tc]


@settings(max_examples=30, deadline=None)
@given(maps, st.booleans(), st.integers(0, 2**16))
def test_ant_paths_are_legal_and_simple(grid, cut, seed):
    grid = grid.copy()
    grid[0, 0] = grid[-1, -1] = False
    from aco.exact import is_reachable

    goal = (grid.shape[0] - 1, grid.shape[1] - 1)
    if not is_reachable(grid, (0, 0), goal, corner_cutting=cut):
        return
    r = IACA(n_ants=5, n_iterations=3, corner_cutting=cut).plan(grid, seed=seed)
    env = environment(grid, corner_cutting=cut)
    w = walk(env, np.ones((env.n_cells, 8)), np.ones((env.n_cells, 8)), 6,
             np.random.default_rng(seed))
    paths = [r.path] + [w.path(a, env) for a in range(6) if w.arrived[a]]
    for path in paths:
        assert path[0] == (0, 0) and path[-1] == goal
        assert len(set(path)) == len(path)
        for (r0, c0), (r1, c1) in zip(path, path[1:], strict=False):
            k = [tuple(m) for m in MOVES8.tolist()].index((r1 - r0, c1 - c0))
            assert is_legal_move(grid, (r0, c0), k, corner_cutting=cut)


def test_generator_reproduces_the_bundled_maps(tmp_path):
    from aco.mapgen import main as mapgen

    assert mapgen(["--out", str(tmp_path)]) == 0
    for size in (30, 50):
        name = f"paperlike_{size}x{size}"
        assert (tmp_path / f"{name}.txt").read_text().splitlines() == [
            " ".join("1" if v else "0" for v in row) for row in load_map(name)
        ]
