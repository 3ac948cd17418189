"""The IACA per-droplet router (scheduler.ants), judged by the validator, A* and hand counts.

The router declares itself ``complete`` and ``optimal``, so wherever A* (itself checked
against a BFS from the rules in test_sched_astar.py) finds a route the ants must find one
arriving at the same cycle, and where A* finds none the ants must return None too.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aco.heuristics import count_turns
from dmfb.model import DropletRoute, Net, Problem, Rect, Solution, Subproblem, SubproblemSolution
from dmfb.validate import validate
from scheduler.ants import AntRouter, _Colony
from scheduler.astar import AStarRouter
from scheduler.base import Goal
from scheduler.prioritized import PrioritizedScheduler
from scheduler.view import Reservations, TimeExpandedView


def _legal_steps(view, res, d, path, t0):
    for t, (a, b) in enumerate(zip(path, path[1:], strict=False), start=t0):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) <= 1
        assert view.passable(d, b, a)
        assert res.allowed(d, b, t + 1)


@st.composite
def chips(draw):
    """A random small chip with a few blockages and 2..4 two-pin nets apart from each other."""
    w = draw(st.integers(6, 9))
    h = draw(st.integers(6, 9))
    blocks = []
    for _ in range(draw(st.integers(0, 3))):
        x = draw(st.integers(1, w - 3))
        y = draw(st.integers(1, h - 3))
        blocks.append(Rect(x, y, x + draw(st.integers(0, 1)), y + draw(st.integers(0, 1))))
    probe = Subproblem(1, tuple(blocks), ())
    free = [(x, y) for x in range(w) for y in range(h) if not probe.is_blocked((x, y))]
    pins = draw(st.lists(st.sampled_from(free), min_size=4, max_size=8, unique=True))
    nets, used = [], []
    for k in range(0, len(pins) - 1, 2):
        s, t = pins[k], pins[k + 1]
        if any(max(abs(p[0] - q[0]), abs(p[1] - q[1])) <= 2 for p in (s, t) for q in used):
            continue
        used += [s, t]
        nets.append(Net(f"n{len(nets)}", (s,), t))
    sub = Subproblem(1, tuple(blocks), tuple(nets))
    return Problem("rand", w, h, (sub,), 30)


@settings(max_examples=25, deadline=None)
@given(chips(), st.integers(0, 3))
def test_ant_routes_are_legal_one_by_one(problem, seed):
    """Droplets routed one after another: a route wherever A* has one, at A*'s arrival, every
    step legal; the validator accepts the lot. A droplet with no route stays unrouted."""
    sub = problem.subproblems[0]
    view = TimeExpandedView(problem, sub)
    res = Reservations(view)
    router, exact = AntRouter(seed=seed), AStarRouter()
    routes = []
    for d, drop in enumerate(view.droplets):
        path = router(view, res, d, drop.source, 0, Goal(drop.sink), 30)
        want = exact(view, res, d, drop.source, 0, Goal(drop.sink), 30)
        assert (path is None) == (want is None)  # complete
        if path is None:
            continue
        assert len(path) == len(want)  # optimal
        assert path[0] == drop.source and path[-1] == drop.sink
        _legal_steps(view, res, d, path, 0)
        res.reserve(d, path)
        routes.append(DropletRoute(drop.net.name, drop.source, drop.sink, path))
    assert routes  # not vacuous: the first droplet always has one (blockages never enclose)
    # Validate the routed nets (the unrouted ones are left out of the problem).
    names = {r.net for r in routes}
    part = Subproblem(sub.index, sub.blocks, tuple(n for n in sub.nets if n.name in names))
    sol = Solution(problem.name, [SubproblemSolution(sub.index, True, routes)])
    assert validate(Problem(problem.name, problem.width, problem.height, (part,), 30), sol) == []


@settings(max_examples=10, deadline=None)
@given(chips())
def test_scheduler_with_ants_is_accepted_by_validator(problem):
    """Through the prioritised scheduler: a routed subproblem always validates, a failure
    says why; each net alone is routed exactly when A* routes it, at A*'s arrival."""
    sub = problem.subproblems[0]
    out = PrioritizedScheduler(AntRouter(seed=0), time_limit=2.0).solve(problem, sub, 30)
    if out.routed:
        assert validate(problem, Solution(problem.name, [out])) == []
    else:
        assert out.reason
    for net in sub.nets:
        alone = Subproblem(sub.index, sub.blocks, (net,))
        one = Problem(problem.name, problem.width, problem.height, (alone,), 30)
        ants = PrioritizedScheduler(AntRouter(seed=0), time_limit=2.0).solve(one, alone, 30)
        exact = PrioritizedScheduler(AStarRouter(), time_limit=2.0).solve(one, alone, 30)
        assert ants.routed == exact.routed
        if ants.routed:
            assert ants.latest_arrival == exact.latest_arrival
            assert validate(one, Solution(problem.name, [ants])) == []


@settings(max_examples=20, deadline=None)
@given(
    st.tuples(st.integers(0, 9), st.integers(0, 9)),
    st.tuples(st.integers(0, 9), st.integers(0, 9)),
    st.integers(0, 100),
)
def test_empty_chip_manhattan_optimal(src, dst, seed):
    sub = Subproblem(1, (), (Net("a", (src,), dst),))
    view = TimeExpandedView(Problem("e", 10, 10, (sub,), 20), sub)
    path = AntRouter(seed=seed)(view, Reservations(view), 0, src, 0, Goal(dst), 20)
    assert path is not None and path[-1] == dst
    assert len(path) - 1 == abs(src[0] - dst[0]) + abs(src[1] - dst[1])


def _random_shortest_turns(rng, dx, dy):
    steps = ["x"] * dx + ["y"] * dy
    rng.shuffle(steps)
    return sum(a != b for a, b in zip(steps, steps[1:], strict=False))


def test_turning_term_prefers_straight_routes():
    """On an open chip the ants turn far less than random shortest paths (6.4 turns on average)."""
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (7, 6)),))
    view = TimeExpandedView(Problem("e", 9, 9, (sub,), 20), sub)
    rng = np.random.default_rng(0)
    random_turns = np.mean([_random_shortest_turns(rng, 7, 6) for _ in range(400)])
    ant_turns = []
    for seed in range(12):
        path = AntRouter(seed=seed, greedy_ant=False)(
            view, Reservations(view), 0, (0, 0), 0, Goal((7, 6)), 20
        )
        assert len(path) - 1 == 13
        ant_turns.append(count_turns(path))
    assert np.mean(ant_turns) < 0.7 * random_turns
    greedy = AntRouter(seed=0, greedy_ant=True)(
        view, Reservations(view), 0, (0, 0), 0, Goal((7, 6)), 20
    )
    assert count_turns(greedy) == 1  # the greedy first ant goes straight, turns once


def test_same_calls_same_routes_and_work():
    """No clock: two routers with the same seed give the same routes and the same work."""
    sub = Subproblem(
        1, (Rect(3, 2, 4, 5),), (Net("a", ((0, 0),), (8, 7)), Net("b", ((8, 0),), (0, 7)))
    )
    p = Problem("s", 9, 9, (sub,), 30)

    def once():
        r = AntRouter(seed=7)
        out = PrioritizedScheduler(r, time_limit=1.0).solve(p, sub, 30)
        return [d.route for d in out.droplets], r.work, r.stats.calls

    first = once()
    assert first[1] > 0 and first[2] > 0
    assert once() == first


def test_seed_reproduces():
    sub = Subproblem(
        1, (Rect(3, 2, 4, 5),), (Net("a", ((0, 0),), (8, 7)), Net("b", ((8, 0),), (0, 7)))
    )
    p = Problem("s", 9, 9, (sub,), 30)

    def once(seed):
        view = TimeExpandedView(p, sub)
        res = Reservations(view)
        r = AntRouter(seed=seed, greedy_ant=False, n_ants=6)
        a = r(view, res, 0, (0, 0), 0, Goal((8, 7)), 30)
        res.reserve(0, a)
        return a, r(view, res, 1, (8, 0), 0, Goal((0, 7)), 30)

    assert once(5) == once(5)


def _crossing():
    """A plus-shaped corridor; droplet 0 runs down the column through the junction."""
    blocks = (Rect(0, 3, 2, 4), Rect(4, 3, 6, 4), Rect(0, 0, 2, 1), Rect(4, 0, 6, 1))
    nets = (Net("down", ((3, 4),), (3, 0)), Net("across", ((0, 2),), (6, 2)))
    sub = Subproblem(1, blocks, nets)
    return Problem("plus", 7, 5, (sub,), 30), sub


def test_droplet_waits_for_another_with_a_stall():
    problem, sub = _crossing()
    view = TimeExpandedView(problem, sub)
    res = Reservations(view)
    res.reserve(0, [(3, 4), (3, 3), (3, 2), (3, 1), (3, 0)])
    path = AntRouter(seed=0)(view, res, 1, (0, 2), 0, Goal((6, 2)), 30)
    assert path is not None
    assert any(a == b for a, b in zip(path, path[1:], strict=False))  # a stall
    exact = AStarRouter()(view, res, 1, (0, 2), 0, Goal((6, 2)), 30)
    assert len(path) == len(exact) > 7  # the earliest arrival, later than the free 6
    _legal_steps(view, res, 1, path, 0)
    routes = [
        DropletRoute("down", (3, 4), (3, 0), res.routes[0]),
        DropletRoute("across", (0, 2), (6, 2), path),
    ]
    assert validate(problem, Solution("plus", [SubproblemSolution(1, True, routes)])) == []


def test_both_pheromone_modes_and_three_pin_net_validate():
    net = Net("m", ((0, 0), (6, 0)), (3, 5))
    other = Net("o", ((0, 6),), (6, 6))
    sub = Subproblem(1, (Rect(2, 2, 4, 3),), (net, other))
    p = Problem("tri", 7, 7, (sub,), 20)
    for mode in ("edge", "edge-time"):
        out = PrioritizedScheduler(AntRouter(pheromone=mode), time_limit=5).solve(p, sub, 20)
        assert out.routed
        assert validate(p, Solution("tri", [out])) == []


def test_failure_returns_none_and_is_counted():
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (5, 5)),))
    view = TimeExpandedView(Problem("f", 6, 6, (sub,), 20), sub)
    r = AntRouter()
    assert r(view, Reservations(view), 0, (0, 0), 0, Goal((5, 5)), 9) is None
    assert r.stats.failures == 1 and r.stats.calls == 1


def test_parameters():
    """get_params() is exactly the constructor's keywords, and round-trips."""
    import inspect

    r = AntRouter(n_ants=4, pheromone="edge-time", tau_ratio=0.1, direction="paper")
    params = r.get_params()
    assert list(params) == list(inspect.signature(AntRouter).parameters)
    assert params["n_ants"] == 4 and params["tau_ratio"] == 0.1 and "edge-time" in repr(r)
    assert AntRouter(**params).get_params() == params
    assert AntRouter().get_params()["direction"] == "power"


@pytest.mark.parametrize(
    "bad",
    [
        {"pheromone": "cell"},
        {"turn_mode": "diagonal"},
        {"direction": "scaled"},
        {"n_ants": -5},
        {"n_ants": 0},
        {"n_iterations": 1.5},
        {"patience": 0},
        {"tau_ratio": 20},
        {"tau_ratio": 0},
        {"rho": 0},
    ],
)
def test_bad_parameters_name_themselves(bad):
    (name,) = bad
    with pytest.raises(ValueError, match=name):
        AntRouter(**bad)
    with pytest.raises(TypeError):
        AntRouter(ants=4)  # the old name is gone


@settings(max_examples=15, deadline=None)
@given(chips(), st.integers(0, 5))
def test_lookahead_fails_exactly_when_astar_does(problem, tight):
    """With the lookahead the ants return None only if no route exists (A* finds none)."""
    sub = problem.subproblems[0]
    view = TimeExpandedView(problem, sub)
    res = Reservations(view)
    ants, exact = AntRouter(seed=0), AStarRouter()
    for d, drop in enumerate(view.droplets):
        deadline = abs(drop.source[0] - drop.sink[0]) + abs(drop.source[1] - drop.sink[1])
        deadline += tight
        p = ants(view, res, d, drop.source, 0, Goal(drop.sink), deadline)
        q = exact(view, res, d, drop.source, 0, Goal(drop.sink), deadline)
        assert (p is None) == (q is None)
        if p is None:
            continue  # proven: no route by this deadline (A* agrees); the next droplet
        assert len(p) == len(q)  # optimal: A*'s earliest arrival
        _legal_steps(view, res, d, p, 0)
        res.reserve(d, p)


def test_droplet_leaves_the_module_it_starts_in():
    sub = Subproblem(1, (Rect(0, 0, 2, 2),), (Net("out", ((1, 1),), (5, 4)),))
    p = Problem("mod", 7, 6, (sub,), 20)
    out = PrioritizedScheduler(AntRouter(), time_limit=2).solve(p, sub, 20)
    assert out.routed and out.latest_arrival == 7
    assert validate(p, Solution("mod", [out])) == []


def test_declared_capabilities():
    r = AntRouter()
    assert r.complete and r.optimal and r.name == "iaca" and r.work == 0


@settings(max_examples=15, deadline=None)
@given(chips(), st.booleans())
def test_tight_window_gives_astars_earliest_arrival(problem, greedy_stop):
    """With ``tight`` every route arrives at A*'s earliest arrival (around held routes)."""
    sub = problem.subproblems[0]
    view = TimeExpandedView(problem, sub)
    res = Reservations(view)
    ants = AntRouter(seed=1, greedy_stop=greedy_stop)
    exact = AStarRouter()
    for d, drop in enumerate(view.droplets):
        p = ants(view, res, d, drop.source, 0, Goal(drop.sink), 30)
        q = exact(view, res, d, drop.source, 0, Goal(drop.sink), 30)
        assert (p is None) == (q is None)
        if p is None:
            continue
        assert len(p) == len(q)
        _legal_steps(view, res, d, p, 0)
        res.reserve(d, p)


def test_tight_merge_meets_the_mate_earliest():
    """A 3-pin net's second droplet meets its mate's route as early as A* does."""
    net = Net("m", ((0, 0), (6, 0)), (3, 5))
    sub = Subproblem(1, (Rect(2, 2, 4, 3),), (net,))
    view = TimeExpandedView(Problem("tri", 7, 7, (sub,), 20), sub)
    res = Reservations(view)
    first = AStarRouter()(view, res, 0, (0, 0), 0, Goal((3, 5)), 20)
    res.reserve(0, first)
    goal = Goal((3, 5), follow=tuple(first))
    p = AntRouter(seed=0)(view, res, 1, (6, 0), 0, goal, 20)
    q = AStarRouter()(view, res, 1, (6, 0), 0, goal, 20)
    assert p is not None and len(p) == len(q)



def test_cropped_tables_give_the_whole_chips_routes(monkeypatch):
    """The colony's tables cut to the box a walk can reach by its window give the routes,
    failures and memo-free choices of the tables of the whole chip (droplets routed one after
    another around the earlier ones, on chips where most boxes are smaller than the chip)."""
    import scheduler.ants as ants_mod

    real_box = ants_mod._box
    cropped = []

    def counting_box(*args):
        got = real_box(*args)
        cropped.append(got is not None)
        return got

    rng = np.random.default_rng(7)
    for k in range(6):
        n = 16
        blocks = tuple(Rect(x, y, x + 1, y + int(rng.integers(0, 2)))
                       for x, y in rng.integers(2, n - 3, size=(4, 2)))
        probe = Subproblem(1, blocks, ())
        free = [(x, y) for x in range(n) for y in range(n) if not probe.is_blocked((x, y))]
        picks = [free[i] for i in rng.permutation(len(free))]
        pins: list = []
        for c in picks:
            if all(max(abs(c[0] - p[0]), abs(c[1] - p[1])) > 2 for p in pins):
                pins.append(c)
            if len(pins) == 12:
                break
        nets = tuple(Net(f"n{i}", (pins[2 * i],), pins[2 * i + 1]) for i in range(len(pins) // 2))
        problem = Problem(f"crop{k}", n, n, (Subproblem(1, blocks, nets),), 60)
        sub = problem.subproblems[0]
        routes = []
        for boxed in (True, False):
            monkeypatch.setattr(ants_mod, "_box", counting_box if boxed else lambda *a: None)
            view = TimeExpandedView(problem, sub)
            res = Reservations(view)
            router = AntRouter(seed=k)
            got = []
            for d, drop in enumerate(view.droplets):
                p = router(view, res, d, drop.source, 0, Goal(drop.sink), 60)
                got.append(p)
                if p is not None:
                    res.reserve(d, p)
            routes.append(got)
        assert routes[0] == routes[1]
    assert sum(cropped) >= len(cropped) // 2  # most calls ran on a box


@pytest.mark.parametrize("params", [{}, {"pheromone": "edge-time"}, {"alpha": 1.5, "n_ants": 5}])
def test_compiled_walk_is_the_numpy_walk(monkeypatch, params):
    """Every colony walk of a scheduler run (modules to leave, both pheromone tables, alpha
    other than 1) returns what the numpy steps (the implementation the compiled walk
    replaced, kept for the time-dependent heuristic) return from the same random state."""
    import copy

    import scheduler.ants as ants_mod

    real = ants_mod._Colony.walk
    walks = []

    def same(col, bound, tau, rng, greedy):
        twin = copy.deepcopy(rng)
        got = real(col, bound, tau, rng, greedy)
        want = real(col, bound, None if tau is None else tau.copy(), twin, greedy, True)
        assert (got is None) == (want is None)
        if got is not None:
            for a, b in zip(got, want, strict=True):
                assert np.array_equal(a, b)
        assert twin.random() == copy.deepcopy(rng).random()  # the same draws used
        return got

    def both(col, bound, tau, rng, greedy):
        if col.W is None:
            return real(col, bound, tau, rng, greedy)
        # A walk that reaches the window's end ends the colony's call, so its pheromone
        # tables are seldom used: each walk is also tried on random ones of both shapes.
        for shape in ((col.n_cells, 5), (bound - col.t0 + 1, col.n_cells, 5)):
            pher = np.random.default_rng(len(walks)).uniform(0.1, 2.0, shape)
            for g in (greedy, not greedy):  # later iterations walk without the greedy ant
                same(col, bound, pher, np.random.default_rng(len(walks)), g)
        got = same(col, bound, tau, rng, greedy)
        walks.append(got is not None)
        return got

    monkeypatch.setattr(ants_mod._Colony, "walk", both)
    blocks = (Rect(0, 0, 2, 2), Rect(5, 3, 6, 4), Rect(9, 8, 10, 9))
    nets = (Net("out", ((1, 1),), (11, 4)), Net("a", ((0, 6),), (8, 0)),
            Net("b", ((11, 11),), (3, 9)), Net("c", ((6, 11),), (6, 0)))
    sub = Subproblem(1, blocks, nets)
    p = Problem("walks", 12, 12, (sub,), 40)
    out = PrioritizedScheduler(AntRouter(seed=3, greedy_stop=False, **params),
                               time_limit=1).solve(p, sub, 40)
    assert out.routed and validate(p, Solution("walks", [out])) == []
    assert len(walks) > 5 and any(walks)


@pytest.mark.parametrize("alpha", [1.0, 2.0, 0.5, -1.0, 0.0, 1.5, 3.7])
def test_compiled_power_is_numpys(alpha):
    """The compiled walk's ``tau ** alpha`` is numpy's to the last bit, whose exponents 2, 0.5
    and -1 are a square, a square root and a reciprocal (``pow`` differs in the last bit)."""
    from scheduler.ants import _power

    x = np.random.default_rng(5).uniform(0.05, 3.0, 4000)
    assert np.array_equal(np.array([_power(v, alpha) for v in x]), x**alpha)


class _Tables:
    """The tables :meth:`scheduler.ants._Colony.walk` reads, drawn at random on a padded
    6 x 6 grid: open and start-block states, weights, the start and the targets."""

    def __init__(self, rng, steps, n_ants, alpha, blocks):
        from types import SimpleNamespace

        from scheduler.ants import AntStats

        self.h2, n = 8, 64
        inner = np.zeros((8, 8), dtype=bool)
        inner[1:-1, 1:-1] = True
        inner = inner.reshape(-1)
        self._open = (rng.random((steps + 1, n)) < 0.7) & inner
        self._block = (rng.random((steps + 1, n)) < 0.5) & inner if blocks else None
        self.inside = (rng.random(n) < 0.4) & inner if blocks else None
        self.r = SimpleNamespace(n_ants=n_ants, alpha=alpha, stats=AntStats())
        self.t0, self.off = 0, np.array([0, 8, -8, 1, -1], dtype=np.int64)
        self.start = int(rng.choice(np.flatnonzero(inner)))
        self.target = rng.choice(np.flatnonzero(inner), steps + 1)
        self.W = np.round(rng.uniform(0.0, 2.0, (5, n, 5)), 1)  # rounded: ties for the greedy ant

    def masks(self, bound):
        return self._open, self._block

    _steps = _Colony._steps  # the numpy lock-step that ``walk(..., numpy_steps=True)`` runs


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6))
def test_compiled_walk_on_random_tables(seed):
    """Random open states (many dead ends, so ants die on padding cell 0), start blocks,
    weights with ties, pheromone of both shapes or none: the compiled walk is the numpy one."""
    import copy

    rng = np.random.default_rng(seed)
    steps = int(rng.integers(1, 12))
    tab = _Tables(rng, steps, int(rng.integers(1, 9)), float(rng.choice([1.0, 2.0, 0.5, 1.5])),
                  bool(rng.random() < 0.6))
    tau = [None, rng.uniform(0.1, 2.0, (64, 5)),
           rng.uniform(0.1, 2.0, (int(rng.integers(1, steps + 2)), 64, 5))][int(rng.integers(3))]
    greedy = bool(rng.random() < 0.5)
    # The goal at the window's end: a cell where some ant of this very walk ends (the dead
    # ants' padding cell 0 too), so that arrived ants' paths are compared, not only "none".
    for cell in rng.permutation(64):
        tab.target[steps] = cell
        if _Colony.walk(tab, steps, tau, np.random.default_rng(seed + 1), greedy, True):
            break
    walk_rng = np.random.default_rng(seed + 1)
    twin = copy.deepcopy(walk_rng)
    got = _Colony.walk(tab, steps, tau, walk_rng, greedy)
    want = _Colony.walk(tab, steps, tau, twin, greedy, True)
    assert (got is None) == (want is None)
    if got is not None:
        for a, b in zip(got, want, strict=True):
            assert np.array_equal(a, b)
