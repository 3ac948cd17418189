"""Each formula of the paper on hand-computed cases, and the update rules on one-ant runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aco.baselines import AntSystem
from aco.colony import walk
from aco.grid import environment
from aco.heuristics import (
    count_turns,
    direction_term,
    improved_heuristic,
    path_length,
    path_score,
    turn_label,
    turning_term,
)
from aco.iaca import IACA

S2 = math.sqrt(2.0)


def test_turn_labels_clockwise_from_north():
    assert [turn_label(*m) for m in [(-1, 0), (-1, 1), (0, 1), (1, 1)]] == [1, 2, 3, 4]
    assert [turn_label(*m) for m in [(1, 0), (1, -1), (0, -1), (-1, -1)]] == [5, 6, 7, 8]


def test_direction_term_eq7():
    # i = (0, 0), g = (3, 4): d_ig = 5; j = (1, 1) diagonal: d_ij = sqrt 2, d_jg = sqrt(4 + 9)
    assert direction_term(5.0, S2, math.sqrt(13)) == pytest.approx(5 / (S2 + math.sqrt(13)))
    assert direction_term(5.0, 1.0, 4.0) == pytest.approx(1.0)  # on the straight line


def test_turning_term_eq7_paper_and_circular():
    assert turning_term(3, 3) == 1.0  # straight on
    assert turning_term(3, 4) == pytest.approx(7 / 8)
    assert turning_term(1, 5) == pytest.approx(1 / 2)  # reversal
    assert turning_term(8, 1) == pytest.approx(1 / 8)  # the printed formula's wrap-around
    assert turning_term(8, 1, mode="circular") == pytest.approx(7 / 8)
    assert turning_term(2, 7, mode="circular") == pytest.approx(1 - 3 / 8)
    assert turning_term(0, 6) == 1.0  # first step: no previous move
    with pytest.raises(ValueError):
        turning_term(1, 2, mode="nope")


def test_improved_heuristic_eq6_and_score_eq9():
    assert improved_heuristic(5.0, 1.0, 4.0, 3, 4) == pytest.approx(1 + 7 / 8)
    assert path_score(10.0, 3) == 13.0
    assert path_score(10.0, 3, x=2.0, y=0.5) == 21.5


def test_length_and_turns_of_a_path():
    path = [(0, 0), (0, 1), (1, 2), (2, 3), (2, 4), (3, 4)]
    assert path_length(path) == pytest.approx(2 + 2 * S2 + 1)
    assert count_turns(path) == 3


def test_iaca_heuristic_table_matches_eq6():
    grid = np.zeros((4, 5), dtype=bool)
    env = environment(grid, (0, 0), (3, 4))
    planner = IACA.paper(beta=1.0)
    eta = planner._heuristic(env).reshape(env.n_cells, 9, 8)
    i = env.flat((1, 1))
    d_ig = math.hypot(2, 3)
    # move 3 (SE, label 4) after a move E (label 3): phi from (1,1) to (2,2), gamma 7/8
    phi = d_ig / (S2 + math.hypot(1, 2))
    assert eta[i, 3, 3] == pytest.approx(phi + 7 / 8)
    # move 0 (N, label 1) after a NW move (label 8): the paper's wrap-around gives 1/8
    phi_n = d_ig / (1 + math.hypot(3, 3))
    assert eta[i, 8, 0] == pytest.approx(phi_n + 1 / 8)
    # the first step has gamma = 1
    assert eta[i, 0, 0] == pytest.approx(phi_n + 1)


def corridor():
    """A 1x4 corridor: every ant takes the same 3-step straight path (L=3, T=0)."""
    return np.zeros((1, 4), dtype=bool)


def test_iaca_update_eq5_eq8_eq10_on_a_corridor():
    grid = corridor()
    p = IACA.paper(n_ants=2, n_iterations=1, rho=0.1, Q=10.0, tau_ratio=0.01)
    env = environment(grid)
    tau = p._initial_tau(env)
    w = walk(env, tau, p._heuristic(env), 2, np.random.default_rng(0), heading_dependent=True)
    length, turns = w.lengths_and_turns()
    assert list(length) == [3.0, 3.0] and list(turns) == [0, 0]
    score = length + turns

    class Best:
        path, score, edges = [(0, 0)], 3.0, None

    p._update(env, tau, w, length, turns, score, Best)
    # used edges: 0.9 * 1 + 2 ants * 10 / 3; tau_max = 2 * 10 / (0.1 * 3) = 66.7, so unclipped
    used = [env.flat((0, c)) for c in range(3)]
    assert tau[used, 2] == pytest.approx(0.9 + 20 / 3)
    # unused edges evaporate to 0.9, above tau_min = 0.667
    assert tau[used, 6] == pytest.approx(0.9)
    p2 = IACA.paper(n_ants=2, tau_limits=(0.95, 5.0))
    tau2 = p2._initial_tau(env)
    p2._update(env, tau2, w, length, turns, score, Best)
    assert tau2[used, 2] == pytest.approx(5.0) and tau2[used, 6] == pytest.approx(0.95)


def test_as_deposit_is_q_over_length():
    grid = corridor()
    p = AntSystem(n_ants=1, rho=0.5, Q=6.0)
    env = environment(grid)
    tau = p._initial_tau(env)
    w = walk(env, tau, p._heuristic(env), 1, np.random.default_rng(0))
    length, turns = w.lengths_and_turns()
    p._update(env, tau, w, length, turns, length + turns, None)
    assert tau[env.flat((0, 1)), 2] == pytest.approx(0.5 + 6.0 / 3.0)
    assert tau[env.flat((0, 1)), 6] == pytest.approx(0.5)


def test_iaca_finds_the_straight_line_on_an_empty_map():
    r = IACA(n_ants=20, n_iterations=10).plan(np.zeros((6, 6), dtype=bool), seed=0)
    assert r.path == [(i, i) for i in range(6)]
    assert r.turns == 0 and r.length == pytest.approx(5 * S2)


@pytest.mark.parametrize(
    ("direction", "phi"),
    [
        # from (0, 0) east to (0, 1), goal (2, 2): d_ig = 2 sqrt 2, d_ij = 1, d_jg = sqrt 5
        ("paper", 2 * S2 / (1 + math.sqrt(5))),
        ("power", (2 * S2 / (1 + math.sqrt(5))) ** (2 * S2)),
        ("progress", (1 + (2 * S2 - math.sqrt(5)) / 1) / 2),
    ],
)
def test_iaca_direction_variants_by_hand(direction, phi):
    env = environment(np.zeros((3, 3), dtype=bool))
    eta = IACA.paper(beta=1.0, direction=direction)._heuristic(env)
    # row cell 0 * 9 + label 0 (first step: gamma = 1), move k = 2 (east)
    assert eta[0, 2] == pytest.approx(phi + 1.0)
    # "progress": straight at the goal (diagonal SE) scores 1, the first step gamma 1 on top
    if direction == "progress":
        assert eta[0, 3] == pytest.approx(2.0)
    with pytest.raises(ValueError):
        IACA(direction="x")
