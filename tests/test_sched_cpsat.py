"""The CP-SAT router against an independent brute force (a joint BFS over all droplets'
positions) on tiny chips, and its solutions against the validator."""

from __future__ import annotations

import itertools
from collections import deque

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from rules_moves import rule_moves

from dmfb.model import DropletRoute, Net, Problem, Rect, Solution, Subproblem, SubproblemSolution
from dmfb.validate import validate, validate_subproblem
from scheduler.cpsat import CPSATSolver, lower_bound, repair_result, solve_subproblem
from scheduler.view import TimeExpandedView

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


# ---------------------------------------------------------------------------------------------
# The solver class and the exact repair of a neighbourhood.


def test_solver_params_and_determinism():
    """get_params rebuilds the same solver; the same seed gives the same routes (1 and 2
    workers); bad parameters are refused."""
    sub = Subproblem(
        1, (Rect(2, 1, 2, 2),), (Net("a", ((0, 0),), (4, 3)), Net("b", ((4, 0),), (0, 3)))
    )
    p = Problem("s", 5, 4, (sub,), 20)
    s = CPSATSolver(seed=3, time_limit=5, workers=2)
    assert CPSATSolver(**s.get_params()).get_params() == s.get_params()
    runs = [CPSATSolver(**s.get_params()).solve(p, sub) for _ in range(2)]
    assert [r.route for r in runs[0].droplets] == [r.route for r in runs[1].droplets]
    assert runs[0].work == runs[1].work > 0 and runs[0].status == "optimal"
    for bad in ({"objective": "x"}, {"strategy": "x"}, {"workers": 0}, {"hint": "iaca"}):
        with pytest.raises(ValueError):
            CPSATSolver(**bad)


def _fixed_ok(problem, sub, fixed: dict, d: int, cell, prev, t: int) -> bool:
    """May droplet ``d`` be at ``cell`` at ``t`` (at ``prev`` at t-1) beside the fixed routes?
    Written from the rules: static and dynamic between nets, the waste exemption."""
    drops = sub.droplets()
    me = drops[d]
    for j, r in fixed.items():
        o = drops[j]
        if o.net_index == me.net_index:
            continue
        cj, pj = r[min(t, len(r) - 1)], r[min(max(t - 1, 0), len(r) - 1)]
        pairs = [(cell, cj), (cell, pj), (prev, cj)]
        for a, b in pairs:
            if not _near(a, b):
                continue
            if me.net.to_waste and o.net.to_waste and me.sink == o.sink:
                if _near(a, me.sink) and _near(b, me.sink):
                    continue
            return False
    return True


def one_droplet_brute_force(problem, sub, fixed: dict, d: int, horizon: int) -> int | None:
    """Earliest arrival of droplet ``d`` (a 2-pin net) around the fixed routes, parked for good."""
    drop = sub.droplets()[d]
    home = next((b for b in sub.blocks if b.contains(drop.source)), None)
    last = max([horizon, *(len(r) for r in fixed.values())]) + 1

    def can_stay(t: int) -> bool:
        return all(
            _fixed_ok(problem, sub, fixed, d, drop.sink, drop.sink, s) for s in range(t, last + 1)
        )

    if not _fixed_ok(problem, sub, fixed, d, drop.source, drop.source, 0):
        return None
    frontier = {(drop.source, home is not None)}
    for t in range(horizon + 1):
        if any(c == drop.sink for c, _ in frontier) and can_stay(t):
            return t
        nxt = set()
        for c, inside in frontier:
            if c == drop.sink:
                continue  # at its sink it would have to stay
            for n, still in rule_moves(problem, sub, home, c, inside, stall=True):
                if _fixed_ok(problem, sub, fixed, d, n, c, t + 1):
                    nxt.add((n, still))
        frontier = nxt
    return None


def _random_instance(seed: int, size: int = 8, nets: int = 4, waste: bool = False):
    rng = np.random.default_rng(seed)
    cells = [(int(x), int(y)) for x in range(size) for y in range(size)]
    pins: list = []  # pins two steps apart (droplets next to each other at cycle 0 are illegal)
    for i in rng.permutation(len(cells)).tolist():
        if all(not _near(cells[i], c) for c in pins):
            pins.append(cells[i])
        if len(pins) == 2 * nets + 1:
            break
    out = []
    for i in range(min(nets, (len(pins) - 1) // 2)):  # fewer if the chip holds fewer
        if waste and i < 2:
            out.append(Net(f"n{i}", (pins[2 * i],), pins[-1], sink_name="W"))
        else:
            out.append(Net(f"n{i}", (pins[2 * i],), pins[2 * i + 1]))
    blocks = ()
    free_cells = [c for c in cells if c not in pins]
    c = free_cells[int(rng.integers(len(free_cells)))]
    blocks = (Rect(*c, *c),)
    sub = Subproblem(1, blocks, tuple(out))
    return Problem(f"r{seed}", size, size, (sub,), 40), sub


def _start(problem, sub, slack: int = 5):
    """A legal, typically poor routing: any feasible solution with everyone parked by
    lower bound + ``slack`` (checked by the validator)."""
    from scheduler.cpsat import _Clock, _solve_at

    view = TimeExpandedView(problem, sub)
    out = _solve_at(view, lower_bound(problem, sub) + slack, _Clock(5, None), 1, 0, None)
    if out.routes is None:
        return None
    routes = [
        DropletRoute(d.net.name, d.source, d.sink, out.routes[i])
        for i, d in enumerate(view.droplets)
    ]
    assert validate_subproblem(problem, sub, routes) == []
    return out.routes


def _as_solution(problem, sub, routes):
    return [
        DropletRoute(d.net.name, d.source, d.sink, routes[i]) for i, d in enumerate(sub.droplets())
    ]


@pytest.mark.parametrize("seed", range(8))
def test_repair_is_legal_and_never_worse(seed):
    """Repairing random neighbourhoods of a legal routing: legal (validator), fixed routes
    unchanged, freed droplets' (latest, sum) never worse; freeing everyone gives the optimum."""
    for tries in range(100):  # the first instance of this seed with a legal routing
        problem, sub = _random_instance(100 * seed + tries, waste=seed % 3 == 0)
        routes = _start(problem, sub)
        if routes is not None:
            break
    assert routes is not None
    rng = np.random.default_rng(seed)
    n = len(routes)
    for k in (1, 2, 3):
        free = sorted(rng.permutation(n)[:k].tolist())
        new = repair_result(problem, sub, routes, free, seed=seed, time_limit=2).routes
        assert new is not None
        assert validate_subproblem(problem, sub, _as_solution(problem, sub, new)) == []
        assert all(new[d] == routes[d] for d in range(n) if d not in free)
        arr_new = [len(new[d]) - 1 for d in free]
        arr_old = [len(routes[d]) - 1 for d in free]
        assert (max(arr_new), sum(arr_new)) <= (max(arr_old), sum(arr_old))
        assert max(len(r) - 1 for r in new.values()) <= max(len(r) - 1 for r in routes.values())
        routes = new
    everyone = repair_result(problem, sub, routes, range(n), seed=seed, time_limit=5).routes
    best = solve_subproblem(problem, sub, time_limit=10)
    assert best.status == "optimal"
    assert max(len(r) - 1 for r in everyone.values()) == best.latest_arrival


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), who=st.integers(0, 2))
def test_repair_one_droplet_equals_brute_force(seed, who):
    """One freed droplet: its repaired arrival is the earliest a space-time BFS around the
    fixed routes finds (written from the rules, not from the model or the view)."""
    problem, sub = _random_instance(seed, size=7, nets=4, waste=seed % 2 == 0)
    routes = _start(problem, sub, slack=5)
    assume(routes is not None)
    horizon = max(len(r) - 1 for r in routes.values())
    fixed = {d: r for d, r in routes.items() if d != who}
    want = one_droplet_brute_force(problem, sub, fixed, who, horizon)
    got = repair_result(problem, sub, routes, [who], horizon, time_limit=5)
    assert want is not None  # the current route is one candidate
    assert got.status == "optimal" and len(got.routes[who]) - 1 == want == got.bound


def test_repair_frees_a_three_pin_net_whole():
    """Freeing one droplet of a 3-pin net re-routes both; the merge stays legal."""
    m = Net("m", ((0, 0), (0, 4)), (4, 2))
    o = Net("o", ((6, 0),), (6, 4))
    sub = Subproblem(1, (), (m, o))
    p = Problem("t", 7, 5, (sub,), 30)
    routes = _start(p, sub, slack=4)
    new = repair_result(p, sub, routes, [0], time_limit=5)
    assert new.status == "optimal" and new.routes[2] == routes[2]
    assert validate_subproblem(p, sub, _as_solution(p, sub, new.routes)) == []
    assert max(len(new.routes[d]) - 1 for d in (0, 1)) == 6


@pytest.mark.parametrize("seed", range(4))
def test_relaxation_keeps_the_optimum(seed):
    """With ``max_states`` small, the least-slack droplets alone are tried first at each T;
    the proven optimum is the same as without, and the routes are legal."""
    from scheduler.cpsat import _relaxation, _space

    problem, sub = _random_instance(seed, size=7, nets=5)
    view = TimeExpandedView(problem, sub)
    space = _space(view, range(len(view.droplets)), lower_bound(problem, sub))
    sizes = sorted(space.live.reshape(len(view.droplets), -1).sum(axis=1).tolist())
    cap = sum(sizes[:3])
    part = _relaxation(space, cap)
    assert part is not None and 2 <= len(part.drops) < len(view.droplets) and part.size <= cap
    plain = solve_subproblem(problem, sub, time_limit=10, max_states=None)
    relaxed = solve_subproblem(problem, sub, time_limit=10, max_states=2 * cap)
    assert plain.status == relaxed.status
    if plain.routed:
        assert relaxed.latest_arrival == plain.latest_arrival == relaxed.bound
        assert validate_subproblem(problem, sub, relaxed.droplets) == []
        assert "droplets:" in relaxed.reason


def test_text_items_are_the_api_items():
    """The builder's text-format items (:class:`scheduler.cpsat._Text`) are the protos the
    Python API makes for the same variables and constraints."""
    from ortools.sat.python import cp_model

    from scheduler.cpsat import _Text

    api = cp_model.CpModel()
    a, b, c = (api.new_bool_var("") for _ in range(3))
    named = api.new_bool_var("merged3_0")
    api.add_bool_or([a, b.negated(), c])
    api.add_implication(a, c).only_enforce_if(named)
    api.add_bool_and([a.negated(), b]).only_enforce_if(c.negated())
    api.add_at_most_one([a, b, named])
    api.add_exactly_one([c])
    api.add(named == 1)

    text_model = cp_model.CpModel()
    text = _Text(text_model)
    first = text.new_vars(3)
    m = text.new_named("merged3_0")
    text.add("bool_or", [first, -(first + 1) - 1, first + 2])
    text.add("bool_and", [first + 2], first, m)
    text.add_groups("bool_and", np.array([-first - 1, first + 1]), [0, 2], [-(first + 2) - 1])
    text.add_groups("at_most_one", np.array([first, first + 1, m]), [0, 3])
    text.add("exactly_one", [first + 2])
    text.add_true(m)
    text.flush()
    assert (first, m) == (0, 3)
    assert str(text_model.proto) == str(api.proto)
    assert str(text_model.proto).count("constraints {") == 6


def test_full_hint_of_a_legal_routing_is_a_solution():
    """A legal routing hinted on every state and window variable, and fixed so, is a solution
    of the model (3-pin net, waste group, plain net), and the extraction gives it back."""
    from ortools.sat.python import cp_model

    from scheduler.cpsat import _build, _extract, _hint, _routes_by_index, _space

    nets = (
        Net("m", ((0, 0), (0, 4)), (3, 2)),
        Net("a", ((6, 0),), (6, 3), sink_name="W"),
        Net("b", ((6, 5),), (6, 3), sink_name="W"),
        Net("c", ((3, 5),), (0, 2)),
    )
    sub = Subproblem(1, (), nets)
    p = Problem("hint", 7, 6, (sub,), 20)
    sol = solve_subproblem(p, sub, time_limit=20)
    assert sol.status == "optimal" and validate(p, Solution(p.name, [sol])) == []
    view = TimeExpandedView(p, sub)
    routes = _routes_by_index(view, sol)
    m = _build(_space(view, list(range(len(view.droplets))), sol.latest_arrival))
    assert _hint(m, routes) == len(view.droplets)
    solver = cp_model.CpSolver()
    solver.parameters.fix_variables_to_their_hinted_value = True
    solver.parameters.num_workers = 1
    assert solver.solve(m.model) in (cp_model.OPTIMAL, cp_model.FEASIBLE)
    assert _extract(m, solver) == {d: [tuple(c) for c in r] for d, r in routes.items()}
