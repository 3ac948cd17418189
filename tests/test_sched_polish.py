"""The cell polish: legal (the validator), the latest arrival kept, never more used cells
(counted by dmfb.metrics), deterministic, within its budget."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmfb.io import load_problem
from dmfb.metrics import subproblem_metrics
from dmfb.model import WASTE, DropletRoute, Net, Problem, Subproblem, SubproblemSolution
from dmfb.validate import validate_subproblem
from scheduler.astar import AStarRouter
from scheduler.budget import Budget
from scheduler.lns import _objective
from scheduler.polish import _merged, polish_cells
from scheduler.prioritized import PrioritizedScheduler, units_of
from scheduler.view import Reservations, TimeExpandedView


def _first(p: Problem, sub: Subproblem) -> dict[int, list]:
    """The prioritised scheduler's routes (the polish's starting point in these tests)."""
    sol = PrioritizedScheduler(AStarRouter()).solve(p, sub)
    assert sol.routed, sol.reason
    return {d: list(r.route) for d, r in enumerate(sol.droplets)}


def _polish(p, sub, routes, seed=0, seconds=5.0, units=None):
    """Polish ``routes``: (new routes, the reservations after, whether the budget ran out)."""
    view = TimeExpandedView(p, sub)
    res = Reservations(view)
    for d, r in routes.items():
        res.reserve(d, r)
    latest = max(len(r) - 1 for r in routes.values())

    def objective(r):
        return _objective(view, r, view.horizon, latest)

    new, key, spent = polish_cells(view, res, dict(routes), units or units_of(view), objective,
                                   Budget(seconds), np.random.default_rng(seed))
    assert key == objective(new)
    return new, res, spent


def _solution(sub: Subproblem, routes) -> SubproblemSolution:
    drops = sub.droplets()
    out = SubproblemSolution(index=sub.index, routed=True)
    out.droplets = [DropletRoute(drops[d].net.name, drops[d].source, drops[d].sink, routes[d])
                    for d in range(len(drops))]
    return out


def _cells(sub, routes) -> int:
    return subproblem_metrics(_solution(sub, routes), sub).used_cells


def _check(p, sub, before, after, res):
    """Legal, the latest arrival no later, by the same one no more cells (at the lower bound,
    where the LNS polishes, it cannot be earlier: see the last test), and ``res`` holds the
    routes returned."""
    assert validate_subproblem(p, sub, _solution(sub, after).droplets) == []
    latest = [max(map(len, r.values())) for r in (before, after)]
    assert latest[1] < latest[0] or _cells(sub, after) <= _cells(sub, before)
    assert latest[1] <= latest[0]
    assert res.routes == after
    # Nothing else drifted: the zones, park flags and used cells of reservations built afresh
    # from the returned routes.
    fresh = Reservations(res.view)
    for d, r in after.items():
        fresh.reserve(d, r, park=res.parked[d])
    n = min(res.cycles, fresh.cycles)
    assert np.array_equal(res.zone[:n], fresh.zone[:n])
    assert res.parked == fresh.parked
    assert res.used_cells() == fresh.used_cells()


# Subproblems of in-vitro_1 with 3-pin nets (1, 2, 5), nets bound for waste (6, 9).
CASES = [("in-vitro_1", 1), ("in-vitro_1", 2), ("in-vitro_1", 5), ("in-vitro_1", 6),
         ("in-vitro_1", 9)]


@pytest.mark.parametrize("name,index", CASES)
def test_polish_is_legal_keeps_the_latest_arrival_and_is_deterministic(name, index):
    p = load_problem(name)
    sub = p.subproblem(index)
    before = _first(p, sub)
    after, res, spent = _polish(p, sub, before)
    assert not spent
    _check(p, sub, before, after, res)
    again, _, _ = _polish(p, sub, before)
    assert again == after


def test_three_pin_nets_take_part():
    """On in-vitro_1's subproblems with 3-pin nets the polish saves cells, and more than
    the same polish moving only the single-droplet nets."""
    p = load_problem("in-vitro_1")
    total = {"before": 0, "singles": 0, "all": 0}
    moved = False
    for index in (1, 2, 5):
        sub = p.subproblem(index)
        before = _first(p, sub)
        units = units_of(TimeExpandedView(p, sub))
        singles, _, _ = _polish(p, sub, before, units=[u for u in units if len(u.droplets) == 1])
        after, res, _ = _polish(p, sub, before)
        _check(p, sub, before, after, res)
        moved |= any(after[d] != before[d] for u in units if len(u.droplets) == 2
                     for d in u.droplets)
        total["before"] += _cells(sub, before)
        total["singles"] += _cells(sub, singles)
        total["all"] += _cells(sub, after)
    assert moved
    assert total["all"] < total["singles"] <= total["before"]


def test_polish_stops_within_a_small_budget_and_keeps_what_it_has():
    p = load_problem("in-vitro_1")
    sub = p.subproblem(1)
    before = _first(p, sub)
    after, res, spent = _polish(p, sub, before, seconds=0.002)
    assert spent
    _check(p, sub, before, after, res)


def test_merged_rides_along_from_the_first_meeting():
    mate = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)]
    # Meets the mate at cycle 2 and parts again: from the meeting on it rides along.
    assert _merged([(2, 2), (2, 1), (2, 0), (2, 1), (3, 1), (4, 1), (4, 0)], mate) == [
        (2, 2), (2, 1), (2, 0), (3, 0), (4, 0)]
    # Parked on the sink before the mate arrives: unchanged (they meet there).
    assert _merged([(4, 2), (4, 1), (4, 0)], mate) == [(4, 2), (4, 1), (4, 0)]
    # Reaches the sink when the mate has already parked there.
    assert _merged([(6, 1), (5, 1), (5, 0), (4, 0)], [(4, 1), (4, 0)]) == [
        (6, 1), (5, 1), (5, 0), (4, 0)]
    # Never meets before its sink: unchanged.
    assert _merged([(2, 2), (3, 2), (4, 2), (4, 1), (4, 0)], mate) == [
        (2, 2), (3, 2), (4, 2), (4, 1), (4, 0)]


def _random_problem(seed: int, n: int = 8) -> Problem:
    """Nets on an n x n chip: some 3-pin, two bound for one waste reservoir."""
    rng = np.random.default_rng(seed)
    cells = [(int(x), int(y)) for x in range(n) for y in range(n)]
    picked: list[tuple[int, int]] = []
    for k in rng.permutation(len(cells)):
        c = cells[k]
        if all(max(abs(c[0] - o[0]), abs(c[1] - o[1])) >= 2 for o in picked):
            picked.append(c)
    nets, k = [], 0
    waste = picked.pop()
    for i in range(2):
        nets.append(Net(f"w{i}", (picked[k],), waste, sink_name=WASTE))
        k += 1
    while k + 3 <= len(picked) and len(nets) < 6:
        if rng.random() < 0.5:
            nets.append(Net(f"m{k}", (picked[k], picked[k + 1]), picked[k + 2]))
            k += 3
        else:
            nets.append(Net(f"n{k}", (picked[k],), picked[k + 1]))
            k += 2
    return Problem(f"rand{seed}", n, n, (Subproblem(1, (), tuple(nets)),), 40)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(0, 3))
def test_polish_on_random_chips_with_3_pin_and_waste_nets(seed, polish_seed):
    p = _random_problem(seed)
    sub = p.subproblems[0]
    sol = PrioritizedScheduler(AStarRouter(), time_limit=0.2).solve(p, sub)
    if not sol.routed:
        return  # nothing to polish
    before = {d: list(r.route) for d, r in enumerate(sol.droplets)}
    after, res, _ = _polish(p, sub, before, seed=polish_seed)
    _check(p, sub, before, after, res)
    assert _polish(p, sub, before, seed=polish_seed)[0] == after


def test_in_the_lns_the_latest_arrival_stays_at_the_bound():
    """The LNS solver polishes at the proven latest arrival: the same with and without the
    polish, no more cells with it, and the same routes for the same seed."""
    from scheduler.lns import LNSSolver

    p = load_problem("in-vitro_1")
    for index in (2, 5):
        sub = p.subproblem(index)
        plain = LNSSolver(PrioritizedScheduler(AStarRouter()), polish=0).solve(p, sub)
        polished = LNSSolver(PrioritizedScheduler(AStarRouter())).solve(p, sub)
        for sol in (plain, polished):
            assert sol.routed and sol.latest_arrival == sol.bound
            assert validate_subproblem(p, sub, sol.droplets) == []
        assert polished.latest_arrival == plain.latest_arrival
        used = [subproblem_metrics(s, sub).used_cells for s in (plain, polished)]
        assert used[1] <= used[0]
        again = LNSSolver(PrioritizedScheduler(AStarRouter())).solve(p, sub)
        assert [r.route for r in again.droplets] == [r.route for r in polished.droplets]
