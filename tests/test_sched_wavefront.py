"""The wavefront search against the heap A* (earliest arrival, soft-zone cost) and the rules."""

from __future__ import annotations

import numpy as np
import pytest

from dmfb.model import WASTE, Net, Problem, Rect, Subproblem
from scheduler.astar import SearchStats, astar
from scheduler.base import Goal
from scheduler.view import Reservations, TimeExpandedView
from scheduler.wavefront import cheapest_route, earliest_route, handles


def _random_case(seed: int):
    """A small chip with a few blocks and droplets, some of them routed (by the heap A*)."""
    rng = np.random.default_rng(seed)
    w, h = int(rng.integers(5, 10)), int(rng.integers(5, 10))
    blocks = []
    for _ in range(int(rng.integers(0, 3))):
        x, y = int(rng.integers(1, w - 2)), int(rng.integers(1, h - 2))
        blocks.append(Rect(x, y, x + int(rng.integers(0, 2)), y + int(rng.integers(0, 2))))
    blocked = {(x, y) for b in blocks for x in range(b.x1, b.x2 + 1) for y in range(b.y1, b.y2 + 1)}
    free = [(x, y) for x in range(w) for y in range(h) if (x, y) not in blocked]
    picks = rng.permutation(len(free))
    nets, used = [], []
    for k in picks:
        c = free[int(k)]
        if all(max(abs(c[0] - u[0]), abs(c[1] - u[1])) > 2 for u in used):
            used.append(c)
        if len(used) == 8:
            break
    for i in range(len(used) // 2):
        nets.append(Net(f"n{i}", (used[2 * i],), used[2 * i + 1]))
    sub = Subproblem(1, tuple(blocks), tuple(nets))
    view = TimeExpandedView(Problem("rand", w, h, (sub,), 40), sub)
    res = Reservations(view)
    for d in range(len(view.droplets)):
        res.hold(d, view.droplets[d].source)
    # Route all but the last droplet one after another (the heap search is the reference).
    for d in range(len(view.droplets) - 1):
        res.release(d)
        r = astar(view, res, d, view.droplets[d].source, 0, Goal(view.droplets[d].sink), 40,
                  method="heap")
        res.reserve(d, r if r is not None else [view.droplets[d].source], park=r is not None)
    last = len(view.droplets) - 1
    res.release(last)
    return view, res, last, rng


def _legal(view, res, d, route, t0=0, park=True):
    drop = view.droplets[d]
    assert route[-1] == drop.sink
    for k, c in enumerate(route):
        assert view.in_array(c) and not view.blocked[c]
        assert res.allowed(d, c, t0 + k)
        if k < len(route) - 1:
            assert c != drop.sink  # never passes over its sink
    for a, b in zip(route, route[1:], strict=False):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) <= 1
    if park:
        assert res.can_park(d, drop.sink, t0 + len(route) - 1)


def _soft_cost(route, t0, zone, penalty, sink, deadline):
    """The cost the docstrings define, computed cell by cell."""
    last = zone.shape[0] - 1
    cost = sum(int(zone[min(t0 + k, last)][c]) * penalty for k, c in enumerate(route))
    cost += len(route) - 1
    arrival = t0 + len(route) - 1
    cost += sum(int(zone[min(t, last)][sink]) for t in range(arrival, deadline + 1)) * penalty
    return cost + int(zone[last][sink]) * penalty * 100


@pytest.mark.parametrize("seed", range(40))
def test_earliest_arrival_matches_the_heap_search(seed):
    view, res, d, rng = _random_case(seed)
    drop = view.droplets[d]
    for park in (True, False):
        for deadline, t0 in ((40, 0), (int(rng.integers(3, 15)), 0), (40, 3)):
            goal = Goal(drop.sink, park=park)
            assert handles(view, d, goal)
            heap = astar(view, res, d, drop.source, t0, goal, deadline, method="heap")
            wave = earliest_route(view, res, d, drop.source, t0, goal, deadline)
            assert (heap is None) == (wave is None)
            if wave is not None:
                assert len(wave) == len(heap) and wave[0] == drop.source
                _legal(view, res, d, wave, t0=t0, park=park)


@pytest.mark.parametrize("seed", range(40))
def test_soft_zone_cost_matches_the_heap_search(seed):
    view, res, d, rng = _random_case(seed)
    drop = view.droplets[d]
    cycles = int(rng.integers(1, 30))
    zone = rng.integers(0, 3, size=(cycles, view.width, view.height)).astype(np.int16)
    penalty = int(rng.integers(1, 9))
    deadline = int(rng.integers(5, 40))
    goal = Goal(drop.sink)
    t0 = int(rng.integers(0, 3))
    heap = astar(view, res, d, drop.source, t0, goal, deadline, soft_zone=zone, penalty=penalty,
                 method="heap")
    stats = SearchStats()
    wave = cheapest_route(view, res, d, drop.source, t0, goal, deadline, zone, penalty,
                          stats=stats)
    assert (heap is None) == (wave is None)
    if wave is not None:
        assert stats.sweep_units > 0
        _legal(view, res, d, wave, t0=t0)
        assert t0 + len(wave) - 1 <= deadline
        assert _soft_cost(wave, t0, zone, penalty, drop.sink, deadline) == _soft_cost(
            heap, t0, zone, penalty, drop.sink, deadline)


def test_auto_uses_the_wavefront_only_where_it_applies():
    # Droplet 0 starts inside a module: the heap search serves it.
    sub = Subproblem(1, (Rect(0, 0, 1, 1),), (Net("a", ((0, 0),), (5, 5)),))
    view = TimeExpandedView(Problem("m", 7, 7, (sub,), 30), sub)
    assert not handles(view, 0, Goal((5, 5)))
    stats = SearchStats()
    route = astar(view, Reservations(view), 0, (0, 0), 0, Goal((5, 5)), 30, stats=stats)
    assert len(route) - 1 == 10 and stats.sweep_units == 0 and stats.expansions > 0
    with pytest.raises(ValueError, match="start blockage"):
        earliest_route(view, Reservations(view), 0, (0, 0), 0, Goal((5, 5)), 30)
    # A follow goal (a 3-pin merge) too.
    assert not handles(view, 0, Goal((5, 5), follow=((5, 5),)))


def test_no_route_when_the_sink_is_never_free():
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (4, 0)), Net("b", ((4, 4),), (4, 1))))
    view = TimeExpandedView(Problem("p", 5, 5, (sub,), 20), sub)
    res = Reservations(view)
    res.reserve(1, [(4, 4), (4, 3), (4, 2), (4, 1)])  # b parks next to a's sink for good
    assert earliest_route(view, res, 0, (0, 0), 0, Goal((4, 0)), 20) is None
    assert astar(view, res, 0, (0, 0), 0, Goal((4, 0)), 20, method="heap") is None
    zone = np.zeros((1, 5, 5), dtype=np.int16)
    assert cheapest_route(view, res, 0, (0, 0), 0, Goal((4, 0)), 20, zone, 4) is None


def test_masks_of_droplets_with_mates_are_charged_and_blocked_goals_refused():
    # Two droplets bound for one waste reservoir are exempt near it: the second one's masks
    # of every cycle must be built, and the sweep charges that work.
    a = Net("a", ((0, 0),), (6, 3), sink_name=WASTE)
    b = Net("b", ((0, 6),), (6, 3), sink_name=WASTE)
    sub = Subproblem(1, (), (a, b))
    view = TimeExpandedView(Problem("w", 7, 7, (sub,), 30), sub)
    assert view.droplets[0].net.to_waste and view.droplets[1].net.to_waste
    res = Reservations(view)
    res.reserve(0, astar(view, res, 0, (0, 0), 0, Goal((6, 3)), 30, method="heap"))
    assert res.mask_cost(1) == res.zone.size * 2  # every cycle, once more for the partner
    stats = SearchStats()
    route = earliest_route(view, res, 1, (0, 6), 0, Goal((6, 3)), 30, stats=stats)
    assert route is not None  # the sweep's mask mode: the partner's zone is open near the sink
    assert route == _plain_earliest(view, res, 1, (0, 6), 0, (6, 3), 30, True)
    assert res.mask_cost(1) == 0  # cached now
    assert stats.sweep_units >= res.zone.size * 2 // 400
    # A goal inside a blockage is never reached, as with the heap search.
    blocked = Subproblem(1, (Rect(3, 3, 3, 3),), (Net("c", ((0, 0),), (5, 5)),))
    bview = TimeExpandedView(Problem("b", 7, 7, (blocked,), 30), blocked)
    bres = Reservations(bview)
    assert astar(bview, bres, 0, (0, 0), 0, Goal((3, 3)), 30, method="heap") is None
    assert earliest_route(bview, bres, 0, (0, 0), 0, Goal((3, 3)), 30) is None
    zone = np.zeros((1, 7, 7), dtype=np.int16)
    assert cheapest_route(bview, bres, 0, (0, 0), 0, Goal((3, 3)), 30, zone, 2) is None


def _plain_earliest(view, res, d, start, t0, sink, deadline, park):
    """The earliest route by breadth-first sets of cells, read back with the module's rule
    (from the sink backwards: the first reached predecessor in STEPS order that another route
    uses, else the first): the reference for the compiled sweep."""
    from scheduler.view import STEPS

    def goal_ok(t):
        return res.can_park(d, sink, t) if park else res.allowed(d, sink, t)

    if not res.allowed(d, start, t0):
        return None
    if start == sink:
        return [start] if goal_ok(t0) else None
    layers = [{start}]
    for t in range(t0 + 1, deadline + 1):
        prev = layers[-1]
        if goal_ok(t) and any((sink[0] + dx, sink[1] + dy) in prev for dx, dy in STEPS):
            break
        layers.append({
            (x, y) for x in range(view.width) for y in range(view.height)
            if (x, y) != sink and not view.blocked[x, y] and res.allowed(d, (x, y), t)
            and any((x + dx, y + dy) in prev for dx, dy in STEPS)})
        if not layers[-1]:
            return None
    else:
        return None
    used = res.used_counts
    route, (x, y) = [sink], sink
    for reach in reversed(layers):
        options = [(x + dx, y + dy) for dx, dy in STEPS if (x + dx, y + dy) in reach]
        x, y = next((c for c in options if used[c] > 0), options[0])
        route.append((x, y))
    return route[::-1]


@pytest.mark.parametrize("seed", range(30))
def test_earliest_route_is_the_plain_breadth_first_route(seed, monkeypatch):
    import scheduler.wavefront as wf

    view, res, d, rng = _random_case(seed)
    drop = view.droplets[d]
    if seed % 3 == 0:  # too few kept layers: the long-search path (fresh layers) too
        monkeypatch.setattr(wf, "_BUFFER_BYTES", 1)
    empty = Reservations(view)  # no route reserved: the sweep's open mode
    for park in (True, False):
        for deadline, t0 in ((40, 0), (int(rng.integers(3, 15)), 0), (40, 3)):
            goal = Goal(drop.sink, park=park)
            for r in (res, empty):
                wave = earliest_route(view, r, d, drop.source, t0, goal, deadline)
                assert wave == _plain_earliest(view, r, d, drop.source, t0, drop.sink,
                                               deadline, park)
