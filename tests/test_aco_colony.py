"""Seeds reproduce; trapped ants backtrack (or are abandoned) and are counted; results agree."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aco.baselines import AntColonySystem, AntSystem
from aco.colony import walk
from aco.exact import Unreachable, min_score_path
from aco.grid import environment, parse_map
from aco.iaca import IACA

# a dead-end corridor along the top row; the only way is down the left column
POCKET = parse_map(
    """
    0 0 0 0 0
    0 1 1 1 1
    0 0 0 0 0
    """
)
ONLY_PATH = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (2, 3), (2, 4)]

SMALL = parse_map(
    """
    0 0 0 0 0 0 0 0
    0 1 1 0 0 1 1 0
    0 1 0 0 0 0 1 0
    0 0 0 1 1 0 0 0
    1 1 0 1 1 0 1 1
    0 0 0 0 0 0 0 0
    0 1 1 0 1 1 1 0
    0 0 0 0 0 0 0 0
    """
)


def planners(**kw):
    return [
        IACA(**kw),
        IACA(turn_mode="circular", deposit="iteration_best", pheromone="cell", **kw),
        AntSystem(**kw),
        AntSystem(heuristic="goal", **kw),
        AntColonySystem(**kw),
        AntColonySystem(heuristic="goal", **kw),
    ]


@pytest.mark.parametrize("planner", planners(n_ants=8, n_iterations=6))
def test_same_seed_same_result(planner):
    a = planner.plan(SMALL, seed=7).to_dict()
    b = planner.plan(SMALL, seed=7).to_dict()
    a.pop("elapsed_s"), b.pop("elapsed_s")
    assert a == b


@pytest.mark.parametrize("planner", planners(n_ants=8, n_iterations=10))
def test_results_are_consistent_and_never_beat_the_optimum(planner):
    r = planner.plan(SMALL, seed=1)
    assert r.path[0] == (0, 0) and r.path[-1] == (7, 7)
    opt = min_score_path(SMALL, (0, 0), (7, 7), x=r.x, y=r.y)
    assert r.score >= opt.score - 1e-9
    assert len(r.best_length_per_iteration) == r.iterations == 10
    # best-so-far never gets worse; the final best appears first at converged_iteration
    key = r.best_score_per_iteration if planner.minimise == "score" else (
        r.best_length_per_iteration)
    assert all(b <= a + 1e-12 for a, b in zip(key, key[1:], strict=False))
    c = r.converged_iteration
    assert key[c - 1] == pytest.approx(key[-1]) and (c == 1 or key[c - 2] > key[-1])
    assert r.best_turns_per_iteration[-1] == r.turns
    assert len(r.trapped_per_iteration) == 10


def test_trapped_ants_backtrack_out_of_the_pocket():
    env = environment(POCKET)
    flat = np.ones((env.n_cells, 8))
    w = walk(env, flat, flat, 40, np.random.default_rng(3))
    assert w.arrived.all()
    # about half the ants walk into the top corridor first; all of them got out again
    assert 5 <= w.trapped.sum() <= 35
    for a in range(40):
        assert w.path(a, env) == ONLY_PATH
    r = IACA(n_ants=20, n_iterations=5).plan(POCKET, seed=0)
    assert r.path == ONLY_PATH and r.trapped_ants > 0 and r.abandoned_ants == 0


def test_trapped_ants_abandoned_when_asked_and_counted():
    env = environment(POCKET)
    flat = np.ones((env.n_cells, 8))
    w = walk(env, flat, flat, 40, np.random.default_rng(3), trap="abandon")
    assert w.trapped.sum() > 0
    assert ((~w.arrived) == w.trapped).all()
    r = AntSystem(n_ants=20, n_iterations=5, trap="abandon").plan(POCKET, seed=0)
    assert r.abandoned_per_iteration == r.trapped_per_iteration
    assert r.abandoned_ants > 0 and r.path == ONLY_PATH


def test_step_budget_abandons_wanderers():
    r = IACA(n_ants=10, n_iterations=2, max_steps=3).plan(POCKET, seed=0)
    assert r.abandoned_ants == 20 and r.path == []
    with pytest.raises(ValueError):
        IACA(max_steps=0)


def test_bound_stops_ants_that_cannot_win():
    env = environment(POCKET)
    flat = np.ones((env.n_cells, 8))
    w = walk(env, flat, flat, 20, np.random.default_rng(0), bound=2.5)
    assert not w.arrived.any()  # the only path has length 6 > 2.5
    w = walk(env, flat, flat, 20, np.random.default_rng(0), bound=6.0)
    assert w.arrived.all()
    planner = IACA.paper(n_ants=8, n_iterations=6, deposit="iteration_best", prune=True)
    r = planner.plan(SMALL, seed=2)
    assert r.path[-1] == (7, 7) and r.abandoned_ants > 0


@pytest.mark.parametrize("planner", planners(n_ants=3, n_iterations=2))
def test_start_equals_goal(planner):
    r = planner.plan(SMALL, start=(2, 2), goal=(2, 2), seed=0)
    assert r.path == [(2, 2)] and r.length == 0 and r.turns == 0


def test_four_connected_paths_are_orthogonal():
    r = IACA(n_ants=6, n_iterations=4, connectivity=4).plan(SMALL, seed=0)
    steps = {(b[0] - a[0], b[1] - a[1]) for a, b in zip(r.path, r.path[1:], strict=False)}
    assert steps <= {(1, 0), (-1, 0), (0, 1), (0, -1)} and r.path[-1] == (7, 7)


def test_bad_parameters_and_unreachable_goal():
    with pytest.raises(ValueError):
        IACA(n_ants=0)
    with pytest.raises(ValueError):
        IACA(rho=1.5)
    with pytest.raises(ValueError):
        IACA(turn_mode="x")
    with pytest.raises(ValueError):
        AntSystem(heuristic="x")
    wall = parse_map("0 1 0\n0 1 0\n0 1 0")
    with pytest.raises(Unreachable):
        IACA(n_ants=2, n_iterations=1).plan(wall, seed=0)


@settings(max_examples=30, deadline=None)
@given(
    st.integers(0, 10_000), st.integers(2, 14), st.integers(2, 14), st.floats(0.0, 0.5),
    st.booleans(), st.sampled_from([4, 8]),
)
def test_moves_to_goal_is_a_breadth_first_search(seed, h, w, density, cut, conn):
    from collections import deque

    from aco.colony import moves_to_goal
    from aco.grid import neighbours

    grid = np.random.default_rng(seed).random((h, w)) < density
    grid[-1, -1] = False
    env = environment(grid, (0, 0) if not grid[0, 0] else (h - 1, w - 1), (h - 1, w - 1),
                      corner_cutting=cut, connectivity=conn)
    # a plain BFS backwards from the goal over the predecessors found with the move rule
    pred: dict = {}
    for r in range(h):
        for c in range(w):
            if not grid[r, c]:
                for nxt, _k, _d in neighbours(grid, (r, c), corner_cutting=cut,
                                              connectivity=conn):
                    pred.setdefault(nxt, []).append((r, c))
    dist = {env.goal: 0}
    queue = deque([env.goal])
    while queue:
        cell = queue.popleft()
        for p in pred.get(cell, []):
            if p not in dist:
                dist[p] = dist[cell] + 1
                queue.append(p)
    expected = [dist.get(env.cell(i), env.n_cells) for i in range(env.n_cells)]
    assert moves_to_goal(env).tolist() == expected


def test_iaca_heuristic_sits_in_a_padded_buffer():
    """IACA's heuristic array comes with the walk's parked row already after it, so the walk
    pads it without a copy (``aco.colony._padded_eta`` returns the buffer itself)."""
    from aco.colony import _PARK_ROW, _padded_eta, eta_buffer

    eta = eta_buffer(5)
    eta[:] = 2.0
    padded = _padded_eta(eta)
    assert padded is eta.base and padded.shape == (6, 8)
    assert (padded[-1] == _PARK_ROW).all() and (padded[:5] == 2.0).all()
    other = np.full((5, 8), 2.0)  # a plain array is padded by a copy
    assert _padded_eta(other).base is not other and (_padded_eta(other)[-1] == _PARK_ROW).all()
