"""Space-time A* and the reservation structure, against independent brute force.

* A* on an empty chip needs exactly the Manhattan distance;
* A* matches a breadth-first search over (cell, cycle) written here from the rules, for a
  fixed sink and for a merge with a net-mate's route (``follow``);
* with soft zones it matches a Dijkstra search over (cell, cycle) with the same costs;
* every route it returns passes the validator together with the routes it avoided;
* ``Reservations`` (masks and scalar queries) agree with the fluidic rules evaluated directly.
"""

from __future__ import annotations

import heapq
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmfb.model import DropletRoute, Net, Problem, Rect, Solution, Subproblem, SubproblemSolution
from dmfb.validate import validate
from scheduler.astar import AStarRouter, SearchStats, astar
from scheduler.base import Goal
from scheduler.view import STEPS, Reservations, TimeExpandedView

# -- independent statement of the rules --------------------------------------------------------


def _at(route, t):
    return route[min(t, len(route) - 1)]


def _near(a, b):
    return abs(a[0] - b[0]) <= 1 and abs(a[1] - b[1]) <= 1


def _free(view, d, cell, t, others):
    """Droplet d may be at cell at t: no other-net droplet near it at t-1, t, t+1."""
    me = view.droplets[d]
    for j, route in others.items():
        other = view.droplets[j]
        if other.net_index == me.net_index:
            continue
        for s in (t - 1, t, t + 1):
            if s < 0:
                continue
            c = _at(route, s)
            if not _near(c, cell):
                continue
            if me.net.to_waste and other.net.to_waste and me.sink == other.sink:
                sx, sy = me.sink
                if (
                    max(abs(cell[0] - sx), abs(cell[1] - sy)) <= 1
                    and max(abs(c[0] - sx), abs(c[1] - sy)) <= 1
                ):
                    continue
            return False
    return True


def _moves(view, d, cell):
    x, y = cell
    for nxt in ((x, y), (x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
        if view.in_array(nxt) and view.passable(d, nxt, cell):
            yield nxt


def _bfs_earliest(view, d, free, done, deadline):
    """The earliest cycle at which a walk of droplet ``d`` from its source at 0 over states
    ``free(cell, t)`` is ``done(cell, t)``, or None; it may enter its sink only there."""
    src, sink = view.droplets[d].source, view.droplets[d].sink
    if not view.passable(d, src, src) or not free(src, 0):
        return None
    if done(src, 0):
        return 0
    if src == sink:
        return None  # a droplet on its sink stays there
    seen = {(src, 0)}
    queue = deque([(src, 0)])
    while queue:
        cell, t = queue.popleft()
        if t >= deadline:
            continue
        for nxt in _moves(view, d, cell):
            if (nxt, t + 1) in seen or not free(nxt, t + 1):
                continue
            if done(nxt, t + 1):
                return t + 1
            if nxt == sink:
                continue  # may not pass over its own sink
            seen.add((nxt, t + 1))
            queue.append((nxt, t + 1))
    return None


def _bfs_arrival(view, d, others, deadline):
    """The earliest arrival of droplet d among ``others`` (parked after their ends), or None."""
    settle = max((len(r) for r in others.values()), default=0) + 2
    dst = view.droplets[d].sink

    def parks(cell, t):
        return cell == dst and all(
            _free(view, d, dst, u, others) for u in range(t, max(t, settle) + 1)
        )

    return _bfs_earliest(view, d, lambda c, t: _free(view, d, c, t, others), parks, deadline)


def _reserved(problem, walks):
    """The subproblem, its view and reservations holding ``walks`` (parked after)."""
    sub = problem.subproblems[0]
    view = TimeExpandedView(problem, sub)
    res = Reservations(view)
    for j, r in walks.items():
        res.reserve(j, r)
    return sub, view, res


# -- strategies --------------------------------------------------------------------------------


@st.composite
def chips_with_routes(draw, max_side=7):
    """A tiny chip, one droplet to route (index 0) and 0-2 others on random walks."""
    w = draw(st.integers(3, max_side))
    h = draw(st.integers(3, max_side))
    cells = [(x, y) for x in range(w) for y in range(h)]
    blocks = []
    if draw(st.booleans()):
        x, y = draw(st.sampled_from(cells))
        blocks.append(Rect(x, y, min(x + draw(st.integers(0, 1)), w - 1), y))
    blocked = {c for b in blocks for c in b.cells()}
    free = [c for c in cells if c not in blocked]
    n_other = draw(st.integers(0, 2))
    picks = draw(st.lists(st.sampled_from(free), min_size=2 + n_other, max_size=2 + n_other))
    waste = draw(st.booleans())
    nets = [Net("d", (picks[0],), picks[1], sink_name="W" if waste else "")]
    walks = {}
    for k in range(n_other):
        start = picks[2 + k]
        route = [start]
        for _ in range(draw(st.integers(0, 6))):
            x, y = route[-1]
            dx, dy = draw(st.sampled_from(((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))))
            nxt = (x + dx, y + dy)
            if nxt in free:
                route.append(nxt)
        # Another droplet bound for the same waste reservoir now and then.
        same_waste = waste and draw(st.booleans()) and route[-1] != picks[1]
        sink = picks[1] if same_waste else route[-1]
        if same_waste:
            route = route + [picks[1]] if _near(route[-1], picks[1]) else route
            sink = route[-1]
        nets.append(Net(f"o{k}", (start,), sink, sink_name="W" if same_waste else ""))
        walks[k + 1] = route
    sub = Subproblem(1, tuple(blocks), tuple(nets))
    return Problem("t", w, h, (sub,), timing_constraint=draw(st.integers(4, 16))), walks


# -- tests -------------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 12),
    st.integers(1, 12),
    st.data(),
)
def test_empty_chip_takes_manhattan_distance(w, h, data):
    src = (data.draw(st.integers(0, w - 1)), data.draw(st.integers(0, h - 1)))
    dst = (data.draw(st.integers(0, w - 1)), data.draw(st.integers(0, h - 1)))
    sub = Subproblem(1, (), (Net("a", (src,), dst),))
    view = TimeExpandedView(Problem("p", w, h, (sub,), 40), sub)
    route = astar(view, Reservations(view), 0, src, 0, Goal(dst), 40)
    dist = abs(src[0] - dst[0]) + abs(src[1] - dst[1])
    assert route is not None and len(route) - 1 == dist
    assert route[0] == src and route[-1] == dst
    assert all(
        abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(route, route[1:], strict=False)
    )


@settings(max_examples=150, deadline=None)
@given(chips_with_routes())
def test_astar_matches_bfs_and_the_validator(case):
    problem, walks = case
    sub, view, res = _reserved(problem, walks)
    deadline = problem.timing_constraint
    route = AStarRouter()(view, res, 0, sub.nets[0].sources[0], 0, Goal(sub.nets[0].sink), deadline)
    expect = _bfs_arrival(view, 0, walks, deadline)
    if expect is None:
        assert route is None
        return
    assert route is not None and len(route) - 1 == expect
    routes = [DropletRoute("d", route[0], sub.nets[0].sink, route)]
    for j, r in walks.items():
        net = sub.nets[j]
        routes.append(DropletRoute(net.name, net.sources[0], net.sink, r))
    sol = Solution("t", [SubproblemSolution(1, True, routes)])
    # The random walks may break rules among themselves (not A*'s doing): only the routed
    # droplet's own violations count.
    bad = [v for v in validate(problem, sol) if any(lbl.startswith("d@") for lbl in v.droplets)]
    assert bad == []


@settings(max_examples=120, deadline=None)
@given(chips_with_routes(max_side=6))
def test_reservations_agree_with_the_rules(case):
    problem, walks = case
    sub, view, res = _reserved(problem, walks)
    masks = res.allowed_masks(0)
    for t in range(res.cycles + 2):
        for x in range(view.width):
            for y in range(view.height):
                want = _free(view, 0, (x, y), t, walks)
                assert res.allowed(0, (x, y), t) == want
                assert bool(masks[min(t, res.cycles - 1), x, y]) == want
    # The zone counts droplets, once each (the 3-pin and waste exemptions compare counts).
    for t in range(res.cycles):
        for x in range(view.width):
            for y in range(view.height):
                near = sum(
                    any(max(abs(r[min(s, len(r) - 1)][0] - x),
                            abs(r[min(s, len(r) - 1)][1] - y)) <= 1
                        for s in (t - 1, t, t + 1) if s >= 0)
                    for r in walks.values())
                assert res.zone[t, x, y] == near
    # Rip-up restores the empty state exactly.
    for j in list(walks):
        res.release(j)
    assert not res.zone.any()


def test_hold_covers_cycle_zero_only():
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (4, 0)), Net("b", ((2, 0),), (2, 4))))
    view = TimeExpandedView(Problem("p", 5, 5, (sub,), 20), sub)
    res = Reservations(view)
    res.hold(1, (2, 0))
    assert not res.allowed(0, (1, 0), 0) and not res.allowed(0, (1, 0), 1)
    assert res.allowed(0, (1, 0), 2) and res.allowed(0, (2, 0), 3)


def _zone_by_hand(res, w, h):
    """``zone[t, x, y]`` from the rules: the droplets whose cell at t-1, t or t+1 is within
    one step (a parked route stays on its last cell; an unparked one ends with it)."""
    zone = np.zeros((res.cycles, w, h), dtype=int)
    for j, route in res.routes.items():
        for t in range(res.cycles):
            cells = [route[min(s, len(route) - 1)] for s in (t - 1, t, t + 1)
                     if s >= 0 and (res.parked[j] or s < len(route))]
            for x in range(w):
                for y in range(h):
                    zone[t, x, y] += any(_near(c, (x, y)) for c in cells)
    return zone


@settings(max_examples=40, deadline=None)
@given(st.integers(3, 6), st.integers(3, 6), st.integers(1, 5), st.data())
def test_zone_counts_survive_any_reserve_release_hold_sequence(w, h, horizon, data):
    """The zone indices kept for a release (and re-applied when the array grows) never go
    stale: after every update the counts equal the rules' recount, and releasing all empties
    the zone."""
    nets = tuple(Net(f"n{i}", ((0, 0),), (w - 1, h - 1)) for i in range(4))
    sub = Subproblem(1, (), nets)
    view = TimeExpandedView(Problem("z", w, h, (sub,), None), sub, horizon=horizon)
    res = Reservations(view)
    cell = st.tuples(st.integers(0, w - 1), st.integers(0, h - 1))
    step = st.sampled_from(STEPS)
    for _ in range(data.draw(st.integers(1, 12))):
        d = data.draw(st.integers(0, 3))
        if d in res.routes:
            res.release(d)
        elif data.draw(st.booleans()):
            res.hold(d, data.draw(cell))
        else:
            # Routes up to 4 x the horizon long: reserving one grows the zone array.
            route = [data.draw(cell)]
            for dx, dy in data.draw(st.lists(step, max_size=4 * horizon + 3)):
                x, y = route[-1]
                route.append((min(max(x + dx, 0), w - 1), min(max(y + dy, 0), h - 1)))
            res.reserve(d, route, park=data.draw(st.booleans()))
        assert (res.zone == _zone_by_hand(res, w, h)).all()
    for d in list(res.routes):
        res.release(d)
    assert not res.zone.any()


def test_follow_goal_merges_on_the_mates_route():
    net = Net("m", ((0, 0), (0, 4)), (6, 2))
    sub = Subproblem(1, (), (net,))
    view = TimeExpandedView(Problem("p", 7, 5, (sub,), 20), sub)
    res = Reservations(view)
    mate = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (5, 0), (6, 0), (6, 1), (6, 2)]
    res.reserve(0, mate)
    route = astar(view, res, 1, (0, 4), 0, Goal((6, 2), follow=tuple(mate)), 20)
    merge = len(route) - 1
    assert route[-1] == mate[min(merge, len(mate) - 1)]
    # Meeting needs at least half the initial gap; A* is optimal on an empty chip.
    assert merge == min(
        t for t in range(21) if abs(mate[min(t, 8)][0]) + abs(mate[min(t, 8)][1] - 4) <= t
    )


def test_no_route_when_the_sink_is_held_for_good():
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (4, 0)), Net("b", ((4, 2),), (4, 1))))
    view = TimeExpandedView(Problem("p", 5, 5, (sub,), 20), sub)
    res = Reservations(view)
    res.reserve(1, [(4, 2), (4, 1)])
    assert astar(view, res, 0, (0, 0), 0, Goal((4, 0)), 20) is None


def test_droplet_leaves_its_start_block_but_never_reenters():
    blocks = (Rect(0, 0, 1, 4),)
    sub = Subproblem(1, blocks, (Net("a", ((0, 2),), (4, 2)),))
    view = TimeExpandedView(Problem("p", 5, 5, (sub,), 20), sub)
    route = astar(view, Reservations(view), 0, (0, 2), 0, Goal((4, 2)), 20)
    assert route is not None and len(route) - 1 == 4
    outside = [k for k, c in enumerate(route) if not view.blocked[c]]
    assert all(not view.blocked[route[k]] for k in range(outside[0], len(route)))


def test_deterministic():
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (7, 7)), Net("b", ((7, 0),), (0, 7))))
    view = TimeExpandedView(Problem("p", 8, 8, (sub,), 30), sub)
    res = Reservations(view)
    res.reserve(1, [(7, 0), (6, 0), (5, 0), (5, 1), (5, 2), (4, 2), (4, 3), (3, 3)])
    runs = {tuple(astar(view, res, 0, (0, 0), 0, Goal((7, 7)), 30)) for _ in range(3)}
    assert len(runs) == 1


# -- one A* for the three goals ---------------------------------------------------------------


def _legal(view, res, d, route, t0=0):
    """Every state of ``route`` (from cycle t0) is allowed and every move legal."""
    assert res.allowed(d, route[0], t0) and view.passable(d, route[0], route[0])
    for t, (a, b) in enumerate(zip(route, route[1:], strict=False), start=t0):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) <= 1
        assert view.passable(d, b, a) and res.allowed(d, b, t + 1)


@st.composite
def merges(draw):
    """A tiny chip, a 3-pin net (droplet 0 on a random walk, droplet 1 to route) and maybe
    another net's droplet on a random walk."""
    w, h = draw(st.integers(3, 6)), draw(st.integers(3, 6))
    cells = [(x, y) for x in range(w) for y in range(h)]
    a, b, sink, c = draw(st.lists(st.sampled_from(cells), min_size=4, max_size=4, unique=True))

    def walk(start):
        route = [start]
        for _ in range(draw(st.integers(0, 7))):
            x, y = route[-1]
            dx, dy = draw(st.sampled_from(((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))))
            if 0 <= x + dx < w and 0 <= y + dy < h:
                route.append((x + dx, y + dy))
        return route

    mate = walk(a)
    nets = [Net("m", (a, b), sink)]
    walks = {0: mate}
    if draw(st.booleans()):
        other = walk(c)
        nets.append(Net("o", (c,), other[-1]))
        walks[2] = other
    sub = Subproblem(1, (), tuple(nets))
    return Problem("f", w, h, (sub,), 20), walks


@settings(max_examples=120, deadline=None)
@given(merges())
def test_follow_goal_matches_bfs(case):
    """The merge A* finds the earliest state on the mate's route, as a BFS from the rules."""
    problem, walks = case
    sub, view, res = _reserved(problem, walks)
    mate, sink, deadline = walks[0], sub.nets[0].sink, 14
    src = sub.nets[0].sources[1]
    goal = Goal(sink, follow=tuple(mate))

    def merged(cell, t):
        return cell == mate[min(t, len(mate) - 1)]

    want = _bfs_earliest(view, 1, lambda c, t: res.allowed(1, c, t), merged, deadline)
    route = astar(view, res, 1, src, 0, goal, deadline)
    if want is None:
        assert route is None
        return
    assert route is not None and len(route) - 1 == want
    assert merged(route[-1], want) and sink not in route[:-1]
    _legal(view, res, 1, route)


def _soft_costs(view, hard, soft_zone, d, deadline, penalty):
    """Per state cost of being there, and the cost of parking at the sink from cycle t."""
    cycles = deadline + 1
    z = soft_zone[np.minimum(np.arange(cycles), soft_zone.shape[0] - 1)].astype(int)
    sx, sy = view.droplets[d].sink
    park = [penalty * int(z[t:, sx, sy].sum()) + penalty * 100 * int(soft_zone[-1, sx, sy])
            for t in range(cycles)]
    return z * penalty, park


def _dijkstra(view, hard, soft_zone, d, deadline, penalty):
    """The least cost of a legal route to the sink by ``deadline`` (cycles + penalties)."""
    cost, park = _soft_costs(view, hard, soft_zone, d, deadline, penalty)
    src, sink = view.droplets[d].source, view.droplets[d].sink
    if view.blocked[src] and view.start_block(d) is None or not hard.allowed(d, src, 0):
        return None
    if src == sink and not hard.can_park(d, src, 0):
        return None  # waiting in place: it must be able to stay there for good
    start = int(cost[0][src])
    heap, best = [(start, 0, src)], {(src, 0): start}
    while heap:
        g, t, cell = heapq.heappop(heap)
        if best[(cell, t)] != g:
            continue
        if cell == sink:
            return g  # entered only where it can stay, its parking cost paid on entry
        if t >= deadline:
            continue
        for nxt in _moves(view, d, cell):
            if not hard.allowed(d, nxt, t + 1):
                continue
            ng = g + 1 + int(cost[t + 1][nxt])
            if nxt == sink:
                if not hard.can_park(d, nxt, t + 1):
                    continue
                ng += park[t + 1]
            if ng < best.get((nxt, t + 1), 1 << 60):
                best[(nxt, t + 1)] = ng
                heapq.heappush(heap, (ng, t + 1, nxt))
    return None


@settings(max_examples=120, deadline=None)
@given(chips_with_routes(max_side=6), st.sampled_from([1, 8]))
def test_soft_zones_match_dijkstra(case, penalty):
    """With soft zones A* returns a least-cost route (cycles + penalties), as Dijkstra."""
    problem, walks = case
    sub = problem.subproblems[0]
    view = TimeExpandedView(problem, sub)
    hard, soft = Reservations(view), Reservations(view)
    for j, r in walks.items():
        (soft if j == 1 else hard).reserve(j, r)
    deadline = problem.timing_constraint
    src, sink = sub.nets[0].sources[0], sub.nets[0].sink
    route = astar(view, hard, 0, src, 0, Goal(sink), deadline, soft_zone=soft.zone,
                  penalty=penalty)
    want = _dijkstra(view, hard, soft.zone, 0, deadline, penalty)
    if want is None:
        assert route is None
        return
    assert route is not None and route[0] == src and route[-1] == sink
    _legal(view, hard, 0, route)
    cost, park = _soft_costs(view, hard, soft.zone, 0, deadline, penalty)
    got = len(route) - 1 + sum(int(cost[t][c]) for t, c in enumerate(route))
    assert got + (park[len(route) - 1] if len(route) > 1 else 0) == want
    # Without a penalty the soft search is the plain one: the earliest arrival.
    plain = astar(view, hard, 0, src, 0, Goal(sink), deadline)
    assert len(plain) <= len(route)


def test_soft_zone_detour():
    """A droplet goes round a soft zone when the detour costs less than the penalty."""
    sub = Subproblem(1, (), (Net("a", ((0, 2),), (6, 2)), Net("b", ((3, 2),), (3, 2))))
    view = TimeExpandedView(Problem("p", 7, 7, (sub,), 30), sub)
    hard, soft = Reservations(view), Reservations(view)
    soft.reserve(1, [(3, 2)])  # parked in the middle of the straight way
    route = astar(view, hard, 0, (0, 2), 0, Goal((6, 2)), 30, soft_zone=soft.zone)
    assert len(route) - 1 == 10  # round the 3x3 zone: 4 cycles more than the straight 6
    assert all(max(abs(x - 3), abs(y - 2)) > 1 for x, y in route)
    assert astar(view, hard, 0, (0, 2), 0, Goal((6, 2)), 30) == [(k, 2) for k in range(7)]
    with pytest.raises(ValueError):
        astar(view, hard, 0, (0, 2), 0, Goal((6, 2), follow=((6, 2),)), 30, soft_zone=soft.zone)


def test_router_declares_its_work_and_params():
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (7, 7)),))
    view = TimeExpandedView(Problem("p", 8, 8, (sub,), 30), sub)
    r = AStarRouter()
    assert r.name == "astar" and r.complete and r.optimal and r.work == 0
    assert r.get_params() == {"max_expansions": None, "method": "auto"}
    assert AStarRouter(**r.get_params()).get_params() == r.get_params()
    r(view, Reservations(view), 0, (0, 0), 0, Goal((7, 7)), 30)
    first = r.work
    r(view, Reservations(view), 0, (0, 0), 0, Goal((7, 7)), 30)
    assert first > 0 and r.work == 2 * first  # deterministic: the same call, the same work
    stats = SearchStats()
    astar(view, Reservations(view), 0, (0, 0), 0, Goal((7, 7)), 30, stats=stats)
    # The wavefront served it: its own units, no heap-search call units.
    assert stats.units() == first == stats.sweep_units and stats.sweep_calls == stats.calls == 1
    heap = SearchStats()
    astar(view, Reservations(view), 0, (0, 0), 0, Goal((7, 7)), 30, stats=heap, method="heap")
    assert heap.expansions >= 14 and heap.sweep_units == heap.sweep_calls == 0
    assert heap.units() >= 70 + 14
    with pytest.raises(ValueError, match="method"):
        AStarRouter(method="dfs")
    bounded = AStarRouter(max_expansions=3)
    assert not bounded.complete and bounded.optimal
    assert bounded(view, Reservations(view), 0, (0, 0), 0, Goal((7, 7)), 30) is None
    for bad in (0, -5, 2.5, True):
        with pytest.raises(ValueError, match="max_expansions"):
            AStarRouter(max_expansions=bad)
