"""The prioritised scheduler and ``scheduler.route``, judged by the validator.

Whatever the scheduler produces on random small chips must pass :func:`dmfb.validate.validate`;
hand-made cases check crossings, 3-pin merges, queues in a corridor and failures.
"""

from __future__ import annotations

import importlib.util

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmfb.errors import InputError
from dmfb.model import Net, Problem, Rect, Solution, Subproblem
from dmfb.validate import ILLEGAL_RULES, validate
from scheduler import PrioritizedScheduler, route
from scheduler.astar import AStarRouter


def _illegal(problem, solution):
    return [v for v in validate(problem, solution) if v.rule in ILLEGAL_RULES]


def _solve(problem, **kw):
    sub = problem.subproblems[0]
    kw.setdefault("time_limit", 2.0)
    ss = PrioritizedScheduler(AStarRouter(), **kw).solve(problem, sub, problem.deadline(sub))
    return ss, Solution(problem.name, [ss], router="astar")


def _far(a, b):
    return max(abs(a[0] - b[0]), abs(a[1] - b[1])) >= 2


@st.composite
def small_problems(draw):
    """5x5..9x9 chips, a blockage or two, 1-4 nets with pins kept apart; some 3-pin nets
    and some bound for one waste reservoir."""
    w = draw(st.integers(5, 9))
    h = draw(st.integers(5, 9))
    blocks = []
    for _ in range(draw(st.integers(0, 2))):
        x = draw(st.integers(0, w - 2))
        y = draw(st.integers(0, h - 2))
        blocks.append(Rect(x, y, x + draw(st.integers(0, 1)), y + draw(st.integers(0, 1))))
    blocked = {c for b in blocks for c in b.cells()}
    free = [(x, y) for x in range(w) for y in range(h) if (x, y) not in blocked]
    sources: list = []
    sinks: list = []
    nets = []
    waste = draw(st.sampled_from(free))
    for k in range(draw(st.integers(1, 4))):
        pins = 2 if draw(st.integers(0, 3)) else 3
        srcs = []
        for _ in range(pins - 1):
            options = [c for c in free if all(_far(c, s) for s in sources)]
            if not options:
                break
            c = draw(st.sampled_from(options))
            srcs.append(c)
            sources.append(c)
        if not srcs:
            break
        to_waste = draw(st.integers(0, 4)) == 0
        if to_waste:
            sink, name = waste, "W"
        else:
            options = [c for c in free if all(_far(c, s) for s in sinks)]
            if not options:
                break
            sink, name = draw(st.sampled_from(options)), ""
        sinks.append(sink)
        nets.append(Net(f"n{k}", tuple(srcs), sink, sink_name=name))
    if not nets:
        nets.append(Net("n0", (free[0],), free[-1]))
    sub = Subproblem(1, tuple(blocks), tuple(nets))
    return Problem("rand", w, h, (sub,), timing_constraint=draw(st.integers(10, 30)))


@settings(max_examples=80, deadline=None)
@given(small_problems())
def test_whatever_the_scheduler_produces_the_validator_accepts(problem):
    ss, sol = _solve(problem, time_limit=0.25)
    if ss.routed:
        assert _illegal(problem, sol) == []
        assert ss.latest_arrival <= problem.timing_constraint
    else:
        assert ss.reason and ss.droplets == []


@settings(max_examples=60, deadline=None)
@given(small_problems())
def test_time_reversed_search_is_accepted_too(problem):
    # forward_share=0: the forward search gets no time, so the reversed one does the work
    # (where it applies: 2-pin nets, no waste reservoir).
    ss, sol = _solve(problem, time_limit=0.25, forward_share=0.0, post_pass=False)
    if ss.routed:
        assert _illegal(problem, sol) == []


def test_two_droplets_that_must_cross_one_gives_way():
    sub = Subproblem(1, (), (Net("a", ((0, 2),), (4, 2)), Net("b", ((2, 0),), (2, 4))))
    p = Problem("cross", 5, 5, (sub,), timing_constraint=20)
    ss, sol = _solve(p)
    assert ss.routed and _illegal(p, sol) == []
    # Both cannot go straight through the middle at once: one waits or goes round.
    assert ss.latest_arrival > 4


def test_three_pin_net_merges_on_a_tiny_chip():
    net = Net("mix", ((0, 0), (0, 4)), (4, 2))
    other = Net("o", ((4, 4),), (4, 4))  # waits in place next to the path
    sub = Subproblem(1, (), (net, other))
    p = Problem("merge", 5, 7, (sub,), timing_constraint=20)
    ss, sol = _solve(p)
    assert ss.routed and _illegal(p, sol) == []
    a, b = ss.droplets[0].route, ss.droplets[1].route
    meet = next(
        t for t in range(max(len(a), len(b))) if a[min(t, len(a) - 1)] == b[min(t, len(b) - 1)]
    )
    for t in range(meet, max(len(a), len(b))):
        assert a[min(t, len(a) - 1)] == b[min(t, len(b) - 1)]


def test_queue_in_a_corridor_leaves_in_order():
    # Corridor x = 2, y = 2..7; three droplets inside or below it must leave upwards in turn.
    blocks = (Rect(0, 2, 1, 7), Rect(3, 2, 4, 7))
    nets = (
        Net("top", ((2, 6),), (4, 10)),
        Net("mid", ((2, 3),), (0, 10)),
        Net("low", ((2, 0),), (2, 5)),
    )
    p = Problem("corridor", 5, 11, (Subproblem(1, blocks, nets),), timing_constraint=40)
    ss, sol = _solve(p)
    assert ss.routed and _illegal(p, sol) == []


def test_unreachable_in_time_is_reported():
    sub = Subproblem(1, (), (Net("far", ((0, 0),), (7, 7)),))
    p = Problem("late", 8, 8, (sub,), timing_constraint=10)
    ss, sol = _solve(p)
    assert not ss.routed and "cycle 10" in ss.reason
    assert [v.rule for v in validate(p, sol)] == ["unrouted"]


def test_route_api_dispatch_and_determinism():
    subs = tuple(
        Subproblem(k, (), (Net("a", ((0, 0),), (5, 3)), Net("b", ((5, 0),), (0, 3))))
        for k in (1, 2)
    )
    p = Problem("two", 6, 6, subs, timing_constraint=20)
    seen = []
    sol = route(p, router="astar", seed=3, progress=lambda done, total, s: seen.append(done))
    assert sol.routed and sol.router == "astar" and sol.seed == 3 and seen == [1, 2]
    assert all(s.cpu_time >= 0 and s.status in ("feasible", "optimal") for s in sol.subproblems)
    assert _illegal(p, sol) == []
    again = route(p, router="astar", seed=3)
    assert [d.route for d in again.subproblems[0].droplets] == [
        d.route for d in sol.subproblems[0].droplets
    ]
    only = route(p, router="astar", subproblems=[2])
    assert [s.index for s in only.subproblems] == [2]
    with pytest.raises(InputError):
        route(p, router="dijkstra")
    with pytest.raises(InputError):
        route(p, router="astar", subproblems=[9])
    with pytest.raises(InputError):
        route(p, router="astar", no_such_parameter=1)


@pytest.mark.skipif(importlib.util.find_spec("scheduler.ants") is None, reason="no ant router")
def test_iaca_router_plugs_into_the_scheduler():
    sub = Subproblem(1, (), (Net("a", ((0, 2),), (5, 2)), Net("b", ((2, 0),), (2, 5))))
    p = Problem("cross", 6, 6, (sub,), timing_constraint=20)
    sol = route(p, router="iaca", seed=1, time_limit=5)
    assert sol.routed and _illegal(p, sol) == []
