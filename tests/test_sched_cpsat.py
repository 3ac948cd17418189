"""The CP-SAT router against an independent brute force (a joint BFS over all droplets'
positions) on tiny chips, and its solutions against the validator."""

from __future__ import annotations

import itertools
from collections import deque

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmfb.model import DropletRoute, Net, Problem, Rect, Solution, Subproblem, SubproblemSolution
from dmfb.validate import validate
from scheduler.cpsat import lower_bound, solve_subproblem

MOVES = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))


def _near(a, b) -> bool:
    return abs(a[0] - b[0]) <= 1 and abs(a[1] - b[1]) <= 1


def brute_force(problem: Problem, sub: Subproblem, horizon: int) -> int | None:
    """Fewest cycles until every droplet is parked at its sink (None if > ``horizon``).

    Written from the benchmark rules alone: orthogonal unit moves or stalls, no blockages
    (except the module a droplet starts in, until it leaves), static and dynamic rules between
    nets, same-net droplets move as one once they meet, waste-bound droplets exempt near their
    common reservoir, a droplet at its sink stays there.
    """
    drops = sub.droplets()
    n = len(drops)
    home = [next((b for b in sub.blocks if b.contains(d.source)), None) for d in drops]

    def exempt(i, j, ci, cj) -> bool:
        a, b = drops[i], drops[j]
        if a.net_index == b.net_index:
            return True
        if a.net.to_waste and b.net.to_waste and a.sink == b.sink:
            return _near(ci, a.sink) and _near(cj, a.sink)
        return False

    def conflict(i, j, ci, cj, pi, pj) -> bool:
        """Droplets i at ci, j at cj (at pi, pj one cycle before) break a rule."""
        if drops[i].net_index == drops[j].net_index:
            return (pi == pj) != (ci == cj) and pi == pj  # merged droplets move as one
        return any(
            not exempt(i, j, a, b) and _near(a, b) for a, b in ((ci, cj), (ci, pj), (pi, cj))
        )

    start = (tuple(d.source for d in drops), tuple(h is not None for h in home))
    if any(
        conflict(i, j, start[0][i], start[0][j], start[0][i], start[0][j])
        for i, j in itertools.combinations(range(n), 2)
    ):
        return None
    seen = {start}
    queue = deque([(start, 0)])
    while queue:
        (cells, inside), t = queue.popleft()
        if all(c == d.sink for c, d in zip(cells, drops, strict=True)):
            return t
        if t == horizon:
            continue
        options = []
        for i, (c, d) in enumerate(zip(cells, drops, strict=True)):
            opts = []
            for dx, dy in MOVES if c != d.sink else ((0, 0),):
                nxt = (c[0] + dx, c[1] + dy)
                if not problem.in_array(nxt):
                    continue
                still = inside[i] and home[i].contains(nxt)
                if sub.is_blocked(nxt) and not still:
                    continue
                opts.append((nxt, still))
            options.append(opts)

        def extend(chosen, options=options, cells=cells):
            k = len(chosen)
            if k == n:
                yield tuple(chosen)
                return
            for opt in options[k]:
                if not any(
                    conflict(k, j, opt[0], chosen[j][0], cells[k], cells[j]) for j in range(k)
                ):
                    yield from extend([*chosen, opt])

        for combo in extend([]):
            state = (tuple(c for c, _ in combo), tuple(s for _, s in combo))
            if state not in seen:
                seen.add(state)
                queue.append((state, t + 1))
    return None


def _check(problem: Problem, sub: Subproblem, horizon: int, **kw) -> SubproblemSolution:
    """CP-SAT's verdict equals the brute force's and its solution is valid."""
    want = brute_force(problem, sub, horizon)
    sol = solve_subproblem(problem, sub, time_limit=20, horizon=horizon, **kw)
    if want is None:
        assert sol.status == "infeasible" and not sol.routed, (sol.status, sol.reason)
    else:
        assert sol.status == "optimal" and sol.routed, (sol.status, sol.reason)
        assert sol.latest_arrival == want and sol.bound == want
        assert validate(problem, Solution(problem.name, [sol])) == []
    return sol


cells_4x4 = st.tuples(st.integers(0, 3), st.integers(0, 3))


@settings(max_examples=15, deadline=None)
@given(
    pins=st.lists(cells_4x4, min_size=4, max_size=4, unique=True),
    block=st.one_of(st.none(), cells_4x4),
    waste=st.booleans(),
)
def test_two_nets_optimum_equals_brute_force(pins, block, waste):
    """Two 2-pin nets on a 4x4 chip: the proven optimum (or infeasibility) is the BFS's."""
    a, b = Net("a", (pins[0],), pins[1]), Net("b", (pins[2],), pins[3])
    if waste:  # both to one waste reservoir
        a = Net("a", (pins[0],), pins[1], sink_name="W")
        b = Net("b", (pins[2],), pins[1], sink_name="W")
    blocks = () if block is None or block in pins else (Rect(*block, *block),)
    sub = Subproblem(1, blocks, (a, b))
    _check(Problem("t", 4, 4, (sub,), 20), sub, horizon=9)


@settings(max_examples=6, deadline=None)
@given(
    pins=st.lists(
        st.tuples(st.integers(0, 4), st.integers(0, 2)), min_size=5, max_size=5, unique=True
    )
)
def test_three_pin_net_merges_as_brute_force(pins):
    """A 3-pin net and a 2-pin net on a 5x3 chip: merge, then move as one."""
    m = Net("m", (pins[0], pins[1]), pins[2])
    o = Net("o", (pins[3],), pins[4])
    sub = Subproblem(1, (), (m, o))
    _check(Problem("t", 5, 3, (sub,), 20), sub, horizon=9)


def test_known_optimum_swap_needs_detour():
    """Two droplets swapping ends of a 5x3 corridor: one must wait in a side pocket."""
    blocks = (Rect(0, 0, 1, 0), Rect(3, 0, 4, 0), Rect(0, 2, 4, 2))
    a = Net("a", ((0, 1),), (4, 1))
    b = Net("b", ((4, 1),), (0, 1))
    sub = Subproblem(1, blocks, (a, b))
    p = Problem("swap", 5, 3, (sub,), 20)
    # A 1-cell pocket at (2, 0) is too close to the corridor: no swap is possible at all.
    assert _check(p, sub, horizon=12).status == "infeasible"
    wide = Subproblem(
        1, (Rect(0, 4, 6, 4),), (Net("a", ((0, 0),), (6, 0)), Net("b", ((6, 0),), (0, 0)))
    )
    sol = _check(Problem("wide", 7, 5, (wide,), 20), wide, horizon=14)
    assert sol.latest_arrival > lower_bound(Problem("wide", 7, 5, (wide,), 20), wide)


def test_waste_exemption_is_used():
    """Two droplets bound for one waste reservoir may park on it together; other sinks not."""
    a = Net("a", ((0, 0),), (2, 2), sink_name="W")
    b = Net("b", ((4, 4),), (2, 2), sink_name="W")
    sub = Subproblem(1, (), (a, b))
    sol = _check(Problem("w", 5, 5, (sub,), 20), sub, horizon=8)
    assert sol.latest_arrival == 4
    c = Net("c", ((4, 4),), (2, 3))  # not waste: must keep away from (2, 2)
    sub2 = Subproblem(1, (), (a, c))
    sol2 = solve_subproblem(Problem("w", 5, 5, (sub2,), 20), sub2, horizon=8)
    assert sol2.status == "infeasible"


def test_droplet_leaves_its_module():
    """A droplet that starts inside a block may move out of it, never back in."""
    sub = Subproblem(
        1, (Rect(0, 0, 1, 1),), (Net("a", ((0, 0),), (3, 0)), Net("b", ((3, 3),), (0, 3)))
    )
    sol = _check(Problem("m", 4, 4, (sub,), 20), sub, horizon=8)
    assert sol.droplets[0].route[1] in {(1, 0), (0, 1), (0, 0)}


def test_cells_objective_and_hint():
    """Fewest used cells at the optimal T: a direct 3-step route uses its 2 inner cells."""
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (3, 0)), Net("b", ((0, 3),), (3, 3))))
    p = Problem("c", 4, 4, (sub,), 20)
    first = solve_subproblem(p, sub, objective="latest")
    sol = solve_subproblem(p, sub, objective="cells", hint=first)
    assert sol.status == "optimal" and sol.latest_arrival == 3
    used = {c for r in sol.droplets for c in r.route} - {(0, 0), (3, 0), (0, 3), (3, 3)}
    assert len(used) == 4
    given_t = solve_subproblem(p, sub, objective="cells", latest=5)
    assert given_t.status == "optimal" and given_t.latest_arrival <= 5


def test_honest_status_without_time():
    """No time at all: 'unknown', not routed, with the reason and the bound so far; with a
    legal hint, that hint as 'feasible'."""
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (3, 0)), Net("b", ((0, 3),), (3, 3))))
    p = Problem("u", 4, 4, (sub,), 20)
    sol = solve_subproblem(p, sub, time_limit=0.0)
    assert sol.status == "unknown" and not sol.routed and sol.reason and sol.bound == 3
    slow = SubproblemSolution(
        1,
        True,
        [
            DropletRoute("a", (0, 0), (3, 0), [(0, 0), (0, 0), (1, 0), (2, 0), (3, 0)]),
            DropletRoute("b", (0, 3), (3, 3), [(0, 3), (1, 3), (2, 3), (3, 3)]),
        ],
    )
    with_hint = solve_subproblem(p, sub, time_limit=0.0, hint=slow)
    assert with_hint.status == "feasible" and with_hint.routed and with_hint.bound == 3
    assert with_hint.latest_arrival == 4 and "hint" in with_hint.reason


def test_strategies_agree():
    """Iterative deepening and the direct minimisation prove the same optimum."""
    sub = Subproblem(
        1, (Rect(2, 1, 2, 2),), (Net("a", ((0, 0),), (4, 3)), Net("b", ((4, 0),), (0, 3)))
    )
    p = Problem("s", 5, 4, (sub,), 20)
    a = solve_subproblem(p, sub, strategy="deepening", horizon=12)
    b = solve_subproblem(p, sub, strategy="direct", horizon=12)
    assert a.status == b.status == "optimal" and a.latest_arrival == b.latest_arrival


def test_illegal_hint_does_not_mislead():
    """A hint that breaks the rules (droplets collide) only costs time, never the optimum."""
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (4, 4)), Net("b", ((4, 0),), (0, 4))))
    p = Problem("h", 5, 5, (sub,), 20)
    bad = SubproblemSolution(
        1,
        True,
        [
            DropletRoute(
                "a",
                (0, 0),
                (4, 4),
                [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (3, 2), (4, 2), (4, 3), (4, 4)],
            ),
            DropletRoute(
                "b",
                (4, 0),
                (0, 4),
                [(4, 0), (3, 0), (3, 1), (2, 1), (2, 2), (1, 2), (0, 2), (0, 3), (0, 4)],
            ),
        ],
    )
    want = brute_force(p, sub, 12)
    sol = solve_subproblem(p, sub, horizon=12, hint=bad, objective="cells")
    assert sol.status == "optimal" and sol.latest_arrival == want == sol.bound
    assert validate(p, Solution("h", [sol])) == []


@pytest.mark.parametrize(
    ("pins", "want"),
    [
        ([(1, 1), (2, 0), (4, 0), (4, 3), (4, 2), (2, 2)], 5),
        ([(4, 1), (1, 3), (0, 2), (0, 1), (4, 3), (3, 3)], 6),
    ],
)
def test_three_nets_optimum_equals_brute_force(pins, want):
    """Three 2-pin nets on a 5x4 chip: windows where three nets meet (one at-most-one)."""
    nets = tuple(Net(k, (pins[2 * i],), pins[2 * i + 1]) for i, k in enumerate("abc"))
    sub = Subproblem(1, (), nets)
    sol = _check(Problem("t", 5, 4, (sub,), 20), sub, horizon=10)
    assert sol.latest_arrival == want
