"""Presets, early stop, the distance field and the local search, checked independently.

The distance field against A* (:func:`aco.exact.shortest_path`); the local search against the
exact minimum of S (it may never beat it) and against the path it started from (it may never
worsen it); paths against the move rule (:func:`aco.grid.is_legal_move`).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aco.colony import _path_stats
from aco.exact import Unreachable, min_score_path, shortest_path
from aco.grid import environment, is_legal_move
from aco.heuristics import MOVES8
from aco.iaca import IACA, PAPER, PRESETS
from aco.localsearch import rays, straighten
from dmfb.cli import main


def legal(grid, path) -> bool:
    """Every step of ``path`` is a legal move and no cell repeats."""
    if len(set(path)) != len(path):
        return False
    for (r0, c0), (r1, c1) in zip(path, path[1:], strict=False):
        k = [tuple(m) for m in MOVES8.tolist()].index((r1 - r0, c1 - c0))
        if not is_legal_move(grid, (r0, c0), k):
            return False
    return True


maps = st.builds(
    lambda seed, size, density: np.random.default_rng(seed).random((size, size)) < density,
    st.integers(0, 10_000), st.integers(4, 12), st.floats(0.0, 0.35),
)


def test_paper_preset_is_the_printed_algorithm():
    p = IACA.paper().get_params()
    assert p["preset"] == "paper"
    for key in ("n_ants", "n_iterations", "alpha", "beta", "rho", "Q", "turn_mode",
                "direction", "deposit", "local_search", "patience"):
        assert p[key] == PAPER[key]
    assert (p["n_ants"], p["n_iterations"], p["beta"], p["rho"], p["Q"]) == (50, 200, 6, 0.1, 10)
    assert p["direction"] == "paper" and p["turn_mode"] == "paper" and p["deposit"] == "all"


def test_default_preset_and_get_params_round_trip():
    assert IACA().get_params()["preset"] == "robust" == IACA.robust().preset
    for name in PRESETS:
        params = IACA(preset=name, beta=3.0).get_params()
        assert IACA(**params).get_params() == params and params["beta"] == 3.0
    with pytest.raises(ValueError, match="preset"):
        IACA(preset="nope")
    with pytest.raises(ValueError, match="tau_ratio"):
        IACA(tau_ratio=2.0)


def test_patience_stops_and_says_why():
    grid = np.zeros((8, 8), dtype=bool)
    r = IACA(n_ants=5, n_iterations=100, patience=3).plan(grid, seed=0)
    assert r.stop_reason == "patience" and r.iterations == r.converged_iteration + 3
    assert len(r.best_score_per_iteration) == r.iterations
    d = r.to_dict()
    assert d["stop_reason"] == "patience" and d["preset"] == "robust"
    r = IACA.paper(n_ants=5, n_iterations=4).plan(grid, seed=0)
    assert r.stop_reason == "n_iterations" and r.iterations == 4


@settings(max_examples=25, deadline=None)
@given(maps, st.data())
def test_distance_field_is_the_shortest_length(grid, data):
    env = environment(grid, (0, 0), (grid.shape[0] - 1, grid.shape[1] - 1)) if not (
        grid[0, 0] or grid[-1, -1]) else None
    if env is None:
        return
    free = np.flatnonzero(~grid.ravel())
    cell = env.cell(int(data.draw(st.sampled_from(free.tolist()))))
    try:
        expected = shortest_path(grid, cell, env.goal).length
    except Unreachable:
        expected = np.inf
    assert env.field[env.flat(cell)] == pytest.approx(expected)


@settings(max_examples=25, deadline=None)
@given(maps, st.integers(0, 100))
def test_local_search_never_worsens_and_never_beats_the_optimum(grid, seed):
    grid[:2, :2] = False
    grid[-2:, -2:] = False
    env = environment(grid)
    if not np.isfinite(env.field[0]):
        return
    ant = IACA.paper(n_ants=3, n_iterations=1).plan(grid, seed=seed)
    if not ant.path:
        return
    cells = [env.flat(c) for c in ant.path]
    out = straighten(cells, env, rays(env))
    path = [env.cell(c) for c in out]
    length, turns, _ = _path_stats(env, np.array(out))
    assert path[0] == ant.path[0] and path[-1] == ant.path[-1] and legal(grid, path)
    assert length + turns <= ant.score + 1e-9
    assert length + turns >= min_score_path(grid, (0, 0), env.goal).score - 1e-9


@settings(max_examples=15, deadline=None)
@given(maps, st.integers(0, 100))
def test_robust_paths_are_legal_and_not_below_the_optimum(grid, seed):
    grid[:2, :2] = False
    grid[-2:, -2:] = False
    try:
        opt = min_score_path(grid, (0, 0), (grid.shape[0] - 1, grid.shape[1] - 1))
    except Unreachable:
        return
    r = IACA(n_ants=10, n_iterations=20).plan(grid, seed=seed)
    assert legal(grid, r.path) and r.score >= opt.score - 1e-9


def test_robust_finds_the_optimum_where_the_paper_preset_does_not():
    rng = np.random.default_rng(7)
    grid = rng.random((20, 20)) < 0.25
    grid[:3, :3] = grid[-3:, -3:] = False
    opt = min_score_path(grid, (0, 0), (19, 19)).score
    robust = IACA(n_iterations=40).plan(grid, seed=0).score
    paper = IACA.paper(n_iterations=40).plan(grid, seed=0).score
    assert robust == pytest.approx(opt) and paper > opt + 1


def test_cli_preset_patience_json(capsys):
    rc = main(["plan", "g20_classic_weilei001", "--json", "--ants", "8", "--patience", "2"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0 and data["preset"] == "robust" and data["stop_reason"] == "patience"
    assert data["iterations"] == data["converged_iteration"] + 2
    rc = main(["plan", "g20_classic_weilei001", "--json", "--preset", "paper", "--ants", "8",
               "--iterations", "3"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0 and data["preset"] == "paper" and data["params"]["direction"] == "paper"
    assert data["stop_reason"] == "n_iterations" and data["iterations"] == 3


def test_lookahead_multiplies_eta_by_the_straight_run():
    grid = np.zeros((3, 6), dtype=bool)
    env = environment(grid)
    plain = IACA(lookahead=0)._heuristic(env).reshape(env.n_cells, 9, 8)
    ahead = IACA(lookahead=10)._heuristic(env).reshape(env.n_cells, 9, 8)
    i = env.flat((1, 0))
    # from (1, 0): 5 free cells east (move 2), 1 north (move 0); by hand (1 + run / 10) ** 2
    assert ahead[i, 0, 2] / plain[i, 0, 2] == pytest.approx(1.5**2)
    assert ahead[i, 0, 0] / plain[i, 0, 0] == pytest.approx(1.1**2)


def test_plan_result_round_trips_through_its_dict():
    """PlanResult.from_dict(to_dict()) gives back the same figures and curves."""
    from aco.iaca import IACA
    from aco.result import PlanResult

    grid = np.zeros((8, 8), dtype=int)
    grid[2:6, 4] = 1
    r = IACA(n_ants=6, n_iterations=4).plan(grid, seed=3)
    back = PlanResult.from_dict(r.to_dict())
    assert back.to_dict() == r.to_dict()
    assert back.path == r.path and back.length == r.length
