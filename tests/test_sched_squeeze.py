"""The squeeze (collision repair): legal answers by the validator, state restored otherwise."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from dmfb.model import WASTE, DropletRoute, Net, Problem, Rect, Subproblem
from dmfb.validate import validate_subproblem
from scheduler.astar import AStarRouter, astar
from scheduler.base import Goal
from scheduler.bounds import lower_bound
from scheduler.budget import Budget, OutOfBudget
from scheduler.lns import LNSSolver
from scheduler.prioritized import PrioritizedScheduler, routes_conflict
from scheduler.squeeze import PATIENCE, applies, collisions, squeeze
from scheduler.view import Reservations, TimeExpandedView, positions

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from scale import hard_chip  # noqa: E402


def _chip(seed: int, n: int = 9, nets: int = 5):
    """A small crowded chip: sources on the boundary, sinks inside, a block or two."""
    rng = np.random.default_rng(seed)
    blocks = []
    for _ in range(int(rng.integers(0, 3))):
        x, y = int(rng.integers(2, n - 3)), int(rng.integers(2, n - 3))
        blocks.append(Rect(x, y, x + int(rng.integers(0, 2)), y + int(rng.integers(0, 2))))
    blocked = {(x, y) for b in blocks for x in range(b.x1, b.x2 + 1) for y in range(b.y1, b.y2 + 1)}
    ring = [(x, 0) for x in range(0, n, 2)] + [(x, n - 1) for x in range(0, n, 2)]
    ring += [(0, y) for y in range(2, n - 2, 2)] + [(n - 1, y) for y in range(2, n - 2, 2)]
    ring = sorted(set(ring))
    pins = [ring[int(i)] for i in rng.permutation(len(ring))[:nets]]
    inner = [(x, y) for x in range(1, n - 1) for y in range(1, n - 1) if (x, y) not in blocked]
    sinks = []
    for k in rng.permutation(len(inner)):
        c = inner[int(k)]
        if all(max(abs(c[0] - p[0]), abs(c[1] - p[1])) >= 2 for p in pins + sinks):
            sinks.append(c)
        if len(sinks) == len(pins):
            break
    pairs = zip(pins, sinks, strict=False)
    nets_ = tuple(Net(f"n{i}", (s,), t) for i, (s, t) in enumerate(pairs))
    sub = Subproblem(1, tuple(blocks), nets_)
    return Problem(f"sq{seed}", n, n, (sub,), 60), sub


def _first(problem, sub):
    sol = PrioritizedScheduler(AStarRouter(), time_limit=1.0).solve(problem, sub)
    if not sol.routed:
        return None
    return {d: list(r.route) for d, r in enumerate(sol.droplets)}


def _slow(problem, sub):
    """A legal but slow routing: each droplet leaves once the one before it has arrived,
    keeping clear of the droplets still waiting at their sources (None if one cannot)."""
    view = TimeExpandedView(problem, sub)
    res = Reservations(view)
    for d, drop in enumerate(view.droplets):
        res.reserve(d, [drop.source])  # waiting there for good until routed
    routes, t0 = {}, 0
    for d, drop in enumerate(view.droplets):
        res.release(d)
        r = astar(view, res, d, drop.source, t0, Goal(drop.sink), view.horizon)
        if r is None:
            return None
        routes[d] = [drop.source] * t0 + list(r)
        res.reserve(d, routes[d])
        t0 = len(routes[d]) - 1
    return routes


def _reserved(view, routes):
    res = Reservations(view)
    for d, r in routes.items():
        res.reserve(d, r)
    return res


def _legal(problem, sub, view, routes):
    drops = [DropletRoute(view.droplets[d].net.name, view.droplets[d].source,
                          view.droplets[d].sink, routes[d]) for d in sorted(routes)]
    return validate_subproblem(problem, sub, drops)


@pytest.mark.parametrize("seed", range(24))
def test_squeeze_answers_are_legal_or_restore_the_reservations(seed):
    problem, sub = _chip(seed)
    view = TimeExpandedView(problem, sub)
    routes = _slow(problem, sub) if seed % 2 else _first(problem, sub)
    if routes is None:
        pytest.skip("no first solution")
    assert _legal(problem, sub, view, routes) == []
    latest = max(len(r) - 1 for r in routes.values())
    bound = lower_bound(problem, sub, view)
    for target in range(latest - 1, bound - 2, -1):
        res = _reserved(view, routes)
        before = res.zone.copy()
        got = squeeze(view, res, routes, target, Budget(5.0), np.random.default_rng(seed))
        if got is None:
            # Nothing changed: the reservations hold the routes that came in.
            assert np.array_equal(res.zone, before)
            assert res.routes == routes
            break
        assert target >= bound  # below the lower bound no routing exists
        assert max(len(r) - 1 for r in got.values()) <= target
        assert _legal(problem, sub, view, got) == []
        assert np.array_equal(res.zone, _reserved(view, got).zone)
        routes = got
    # Below the lower bound: always None (a droplet cannot arrive in time even alone).
    res = _reserved(view, routes)
    before = res.zone.copy()
    assert squeeze(view, res, routes, bound - 1, Budget(5.0), np.random.default_rng(0)) is None
    assert np.array_equal(res.zone, before)


def test_squeeze_out_of_budget_leaves_the_routes_reserved():
    for seed in range(40):
        problem, sub = _chip(seed, n=10, nets=6)
        view = TimeExpandedView(problem, sub)
        routes = _first(problem, sub)
        if routes is None:
            continue
        latest = max(len(r) - 1 for r in routes.values())
        res = _reserved(view, routes)
        before = res.zone.copy()
        try:
            squeeze(view, res, routes, latest - 1, Budget(0.002), np.random.default_rng(seed))
        except OutOfBudget:
            assert np.array_equal(res.zone, before)
            assert res.routes == routes
            return
    pytest.fail("no case ran out of its budget")


@pytest.mark.parametrize("seed", [10, 12])
def test_squeeze_out_of_budget_at_any_point_leaves_the_routes_reserved(seed):
    """Run out at many points of a squeeze (its first re-routes and its repair rounds)."""
    problem, sub = _chip(seed)
    view = TimeExpandedView(problem, sub)
    routes = _first(problem, sub)
    latest = max(len(r) - 1 for r in routes.values())
    for target in (latest - 1, latest - 2, latest - 3):
        full = Budget(50.0)
        expected = squeeze(view, _reserved(view, routes), routes, target, full,
                           np.random.default_rng(seed))
        raised = 0
        for k in range(1, 21):
            res = _reserved(view, routes)
            before = res.zone.copy()
            budget = _Watching(full.spent * k // 21 / 1e6, res)
            try:
                got = squeeze(view, res, routes, target, budget, np.random.default_rng(seed))
            except OutOfBudget:
                raised += 1
                assert res.routes == routes
                assert np.array_equal(res.zone, before)
            else:
                # Done within the budget but for its last updates' charge: the full answer,
                # and the budget shows spent.
                assert got == expected and budget.exhausted
            # Every reservation update was charged, those putting the routes back included.
            assert budget.seen_work == res.work
        assert raised >= 15


class _Watching(Budget):
    """A budget that notes ``res.work`` at each charge."""

    def __init__(self, seconds, res):
        super().__init__(seconds)
        self.res, self.seen_work = res, None

    def charge(self, units):
        self.seen_work = self.res.work
        super().charge(units)


@pytest.mark.parametrize("seed", range(30))
def test_collisions_are_zero_exactly_when_no_pair_breaks_a_rule(seed):
    problem, sub = _chip(seed)
    view = TimeExpandedView(problem, sub)
    rng = np.random.default_rng(seed)
    # Random walks (not legal routes in general) from the sources.
    routes = {}
    for d, drop in enumerate(view.droplets):
        cells = [drop.source]
        for _ in range(int(rng.integers(0, 12))):
            x, y = cells[-1]
            nxt = [(x + dx, y + dy) for dx, dy in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))]
            opts = [c for c in nxt if view.in_array(c)]
            cells.append(opts[int(rng.integers(len(opts)))])
        routes[d] = cells
    res = _reserved(view, routes)
    n = view.horizon + 2
    pos = positions(routes, n)
    coll = collisions(res, pos)
    for i in routes:
        hit = any(routes_conflict(view, i, routes[i], j, routes[j]) for j in routes if j != i)
        assert (coll[i] > 0) == hit


def test_applies_only_without_mates_or_waste_partners():
    problem, sub = _chip(0)
    assert applies(TimeExpandedView(problem, sub))
    three = Subproblem(1, (), (Net("m", ((0, 0), (0, 6)), (6, 3)), Net("b", ((6, 0),), (3, 6))))
    assert not applies(TimeExpandedView(Problem("m", 7, 7, (three,), 40), three))
    waste = Subproblem(1, (), (Net("w", ((0, 0),), (6, 3), sink_name=WASTE),
                               Net("b", ((6, 0),), (3, 6))))
    assert not applies(TimeExpandedView(Problem("w", 7, 7, (waste,), 40), waste))


def test_lns_squeezes_validly_and_deterministically_and_checks_its_parameters():
    squeezed = 0
    for seed in range(1, 4):
        problem = hard_chip(12, seed)
        sub = problem.subproblems[0]
        for rounds in (0, 150):
            # No whole-chip CP-SAT stage, so the LNS itself must bring the arrival down.
            runs = [LNSSolver(PrioritizedScheduler(AStarRouter()), time_limit=0.5,
                              exact_share=0, squeeze_rounds=rounds, seed=seed)
                    for _ in range(2)]
            sols = [s.solve(problem, sub) for s in runs]
            assert all(s.routed for s in sols)
            assert [r.route for r in sols[0].droplets] == [r.route for r in sols[1].droplets]
            assert validate_subproblem(problem, sub, sols[0].droplets) == []
            assert sols[0].latest_arrival >= sols[0].bound
            squeezed += runs[0].stats.get("squeeze", 0)
            if rounds == 0:
                assert "squeeze" not in runs[0].stats
    assert squeezed > 0
    with pytest.raises(ValueError, match="squeeze_rounds"):
        LNSSolver(PrioritizedScheduler(AStarRouter()), squeeze_rounds=-1)
    with pytest.raises(ValueError, match="squeeze_every"):
        LNSSolver(PrioritizedScheduler(AStarRouter()), squeeze_every=0)


@pytest.mark.parametrize("seed", range(10))
def test_weighted_collisions_count_each_zone_one_plus_its_weight(seed):
    problem, sub = _chip(seed)
    view = TimeExpandedView(problem, sub)
    rng = np.random.default_rng(seed)
    # Collisions on purpose: every droplet routed alone on the chip.
    routes = {d: astar(view, Reservations(view), d, drop.source, 0, Goal(drop.sink),
                       view.horizon) for d, drop in enumerate(view.droplets)}
    res = _reserved(view, routes)
    pos = positions(routes, view.horizon + 2)
    assert (collisions(res, pos) > 0).any()
    weight = rng.integers(0, 5, size=res.zone.shape).astype(res.zone.dtype)
    got = collisions(res, pos, weight)
    # By hand, cycle by cycle and droplet by droplet.
    for d in routes:
        want = 0
        for t in range(pos.shape[1]):
            x, y = pos[d, t]
            tt = min(t, res.cycles - 1)
            want += (int(res.zone[tt, x, y]) - 1) * (1 + int(weight[tt, x, y]))
        assert got[d] == want
    assert np.array_equal(collisions(res, pos, np.zeros_like(weight)), collisions(res, pos))
    assert np.array_equal(got > 0, collisions(res, pos) > 0)


def test_a_failed_squeeze_makes_the_next_one_longer(monkeypatch):
    """After a squeeze that fails, the next gets twice the rounds and patience (up to
    SQUEEZE_GROW times); after one that succeeds, the base again; after one that ran out of
    its share of the budget, as many."""
    import scheduler.lns as lns

    base, failed, grown = 150, 0, 0
    for seed in range(1, 4):
        calls = []

        def recorded(view, res, routes, target, budget, rng, rounds, patience=PATIENCE,
                     calls=calls):
            calls.append([rounds, patience, "out of budget"])
            got = squeeze(view, res, routes, target, budget, rng, rounds, patience)
            calls[-1][2] = got is not None
            return got

        monkeypatch.setattr(lns, "squeeze", recorded)
        problem = hard_chip(16, seed)
        LNSSolver(PrioritizedScheduler(AStarRouter()), time_limit=1.0, exact_share=0,
                  seed=seed).solve(problem, problem.subproblems[0])
        assert calls and calls[0][0] == base
        for (rounds, patience, ok), (nxt, _, _) in zip(calls, calls[1:], strict=False):
            assert patience == rounds * 2 // 5
            if ok == "out of budget":  # of its share: the next one is as long
                assert nxt == rounds
                continue
            assert nxt == (base if ok else min(2 * rounds, lns.SQUEEZE_GROW * base))
            failed += not ok
        grown += max(r for r, _, _ in calls) > base
    assert failed and grown  # the rule was exercised
