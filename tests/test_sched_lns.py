"""The improvement stage: never worse than the prioritised start, valid, bound-carrying."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmfb.model import Net, Problem, Solution, Subproblem
from dmfb.validate import validate
from scheduler.astar import AStarRouter
from scheduler.cpsat import CPSATSolver
from scheduler.lns import LNSSolver, _objective
from scheduler.prioritized import PrioritizedScheduler
from scheduler.view import TimeExpandedView

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from scale import hard_chip  # noqa: E402


def _random_problem(seed: int, n: int = 7, nets: int = 5) -> Problem:
    rng = np.random.default_rng(seed)
    cells = [(int(x), int(y)) for x in range(n) for y in range(n)]
    order = rng.permutation(len(cells))
    picked: list[tuple[int, int]] = []
    for k in order:
        c = cells[k]
        if all(max(abs(c[0] - o[0]), abs(c[1] - o[1])) >= 2 for o in picked):
            picked.append(c)
        if len(picked) == 2 * nets:
            break
    ns = tuple(Net(f"n{i}", (picked[2 * i],), picked[2 * i + 1])
               for i in range(len(picked) // 2))
    return Problem(f"rand{seed}", n, n, (Subproblem(1, (), ns),), 40)


@settings(max_examples=5, deadline=None)
@given(st.integers(0, 10_000))
def test_lns_is_valid_never_worse_and_above_the_exact_optimum(seed):
    p = _random_problem(seed)
    sub = p.subproblems[0]
    solver = LNSSolver(PrioritizedScheduler(AStarRouter()), time_limit=1.0, exact_share=0.0,
                       exact_size=3)
    lns = solver.solve(p, sub)
    first = solver.first
    exact = CPSATSolver(time_limit=5.0).solve(p, sub)
    # CP-SAT proves the optimum on these small chips; a routing exists iff it says so.
    assert exact.status in ("optimal", "infeasible")
    if exact.status == "infeasible":
        assert not lns.routed
        return
    assert lns.routed, lns.reason
    assert [v for v in validate(p, Solution(p.name, [lns])) if v.rule in ("static", "dynamic")
            ] == []
    assert exact.latest_arrival <= lns.latest_arrival
    assert lns.bound is not None and lns.bound <= exact.latest_arrival
    if first.routed:
        view = TimeExpandedView(p, sub)
        # At the bound the objective ranks cells before the sum of arrivals.
        key = _objective(view, {d: r.route for d, r in enumerate(lns.droplets)}, view.horizon,
                         lns.bound)
        old = _objective(view, {d: r.route for d, r in enumerate(first.droplets)}, view.horizon,
                         lns.bound)
        assert key <= old


def test_exact_stage_proves_a_dense_chip():
    from dmfb.io import load_problem

    p = load_problem("suite1/test_12_12_2")
    sub = p.subproblems[0]
    sol = LNSSolver(PrioritizedScheduler(AStarRouter()), time_limit=6.0).solve(p, sub)
    ref = CPSATSolver(time_limit=20.0).solve(p, sub)
    assert ref.status == "optimal"
    assert sol.routed and sol.latest_arrival == ref.latest_arrival == sol.bound
    assert sol.status == "optimal"


def test_cell_polish_keeps_the_latest_arrival_and_uses_fewer_cells():
    from dmfb.io import load_problem
    from dmfb.metrics import subproblem_metrics

    p = load_problem("in-vitro_2")
    cells = {}
    for polish in (0, 2):
        total = 0
        for sub in p.subproblems:
            sol = LNSSolver(PrioritizedScheduler(AStarRouter()), polish=polish).solve(p, sub)
            assert sol.routed and sol.latest_arrival == sol.bound
            assert [v for v in validate(p, Solution(p.name, [sol]))
                    if v.rule in ("static", "dynamic")] == []
            total += subproblem_metrics(sol, sub).used_cells
        cells[polish] = total
    assert cells[2] < cells[0]


def test_work_at_the_bound_is_capped(monkeypatch):
    """The polish and the rounds after it take at most ``polish_work`` x the work that
    reached the bound (POLISH_FLOOR set to 0 here), so a big chip is not polished for its
    whole budget; without the cap the same search polishes for longer."""
    import scheduler.lns as lns
    from dmfb.io import load_problem
    from dmfb.metrics import subproblem_metrics
    from dmfb.validate import ILLEGAL_RULES

    p = load_problem("suite2/benchmark_9_minsik")
    sub = p.subproblems[0]

    def run(**kw) -> tuple[float, int]:
        sol = LNSSolver(PrioritizedScheduler(AStarRouter()), **kw).solve(p, sub)
        assert sol.routed and sol.latest_arrival == sol.bound
        assert [v for v in validate(p, Solution(p.name, [sol])) if v.rule in ILLEGAL_RULES] == []
        return sol.work, subproblem_metrics(sol, sub).used_cells

    reach, cells = run(polish=0)  # stops as soon as the bound is met
    monkeypatch.setattr(lns, "POLISH_FLOOR", 0.0)
    capped, capped_cells = run(polish=2, polish_work=0.5)
    free, free_cells = run(polish=2, polish_work=100.0)
    assert reach < capped <= 1.5 * reach + 0.05  # the last A* call may overrun the cap
    assert free > capped
    # What the polish gained before the cap stopped it is kept.
    assert free_cells <= capped_cells < cells


def test_repairs_use_astar_by_default_or_the_schedulers_router():
    from scheduler.ants import AntRouter

    colony = PrioritizedScheduler(AntRouter(seed=0))
    by_default = LNSSolver(colony)
    assert by_default.get_params()["repair_router"] == "astar"
    assert by_default._repairer.router.name == "astar" and by_default.name == "iaca+lns"
    assert by_default._repairer.get_params()["seed"] == colony.seed
    same = LNSSolver(colony, repair_router="same")
    assert same._repairer is colony
    astar_sched = PrioritizedScheduler(AStarRouter())
    assert LNSSolver(astar_sched)._repairer is astar_sched  # already A*
    with pytest.raises(ValueError, match="repair_router"):
        LNSSolver(colony, repair_router="ants")
    # Both give a legal routing that is never worse than the first solution.
    p = _random_problem(3, n=8, nets=5)
    sub = p.subproblems[0]
    for solver in (by_default, same):
        out = solver.solve(p, sub)
        assert out.routed and validate(p, Solution(p.name, [out])) == []
        assert out.latest_arrival <= solver.first.latest_arrival


def test_each_reservation_update_is_charged_once(monkeypatch):
    """The cell polish charges its own reservation updates; the rounds after it must not
    charge them again (with updates made expensive, the work spent beyond the search's
    reservation work is only the searches' own)."""
    import scheduler.lns as lns
    import scheduler.view as view_mod
    from scheduler.budget import Budget

    big = 10**8  # one update costs more than everything else the search charges
    monkeypatch.setattr(view_mod, "UPDATE_WORK", big)
    monkeypatch.setattr(lns, "POLISH_FLOOR", 1e9)  # the polish is not cut short either
    made = []

    class Recorded(view_mod.Reservations):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(lns, "Reservations", Recorded)
    p = _random_problem(0, n=8, nets=4)
    solver = LNSSolver(PrioritizedScheduler(AStarRouter()), exact_share=0.0, exact_size=0)
    budget = Budget(1e9)
    out = solver.solve(p, p.subproblems[0], budget=budget)
    assert out.routed and solver.stats.get("rounds", 0) > 0  # rounds ran after the polish
    res = made[0]  # the search's reservations (the others are the blockers' routes alone)
    assert res.work >= 2 * big * solver.stats["rounds"]
    assert 0 <= budget.spent - res.work < big


class _Failing(PrioritizedScheduler):
    """A first router that finds nothing (as the IACA colony on 12_12_3 with seed 1)."""

    def solve(self, problem, sub, *args, budget=None, **kwargs):
        out = super().solve(problem, sub, *args, budget=budget, **kwargs)
        out.routed, out.status, out.droplets, out.reason = False, "failed", [], "no route"
        return out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_feasibility_first_routes_when_the_first_pass_finds_nothing(seed):
    problem = hard_chip(12, seed)
    sub = problem.subproblems[0]
    solver = LNSSolver(_Failing(AStarRouter()), time_limit=0.5, exact_share=0, seed=seed)
    sol = solver.solve(problem, sub)
    assert not solver.first.routed
    assert solver.stats.get("feasible") == 1
    assert sol.routed
    assert validate(problem, Solution(problem.name, [sol])) == []
    assert sol.latest_arrival <= TimeExpandedView(problem, sub).horizon


def test_feasibility_first_falls_back_to_a_relaxed_horizon_where_the_squeeze_does_not_apply():
    from scheduler.ants import AntRouter

    # A 3-pin net: the squeeze (and so its routing from none) does not apply.
    sub = Subproblem(1, (), (Net("m", ((0, 0), (0, 6)), (6, 3)), Net("b", ((6, 0),), (3, 6))))
    problem = Problem("m", 7, 7, (sub,), 40)
    solver = LNSSolver(_Failing(AntRouter()), time_limit=0.5, exact_share=0)
    sol = solver.solve(problem, sub)
    assert not solver.first.routed and "feasible" not in solver.stats
    assert sol.routed  # by the repairs' A*, not the failing first router
    assert validate(problem, Solution(problem.name, [sol])) == []


def test_give_up_stops_the_first_solution_at_its_share_of_the_budget():
    from dmfb.io import load_problem
    from scheduler.budget import Budget

    problem = load_problem("suite1/test_12_12_2")  # A* seed 2 finds nothing within 1 s
    sub = problem.subproblems[0]
    spent = {}
    for give_up in (None, 0.4):
        budget = Budget(1.0)
        sol = PrioritizedScheduler(AStarRouter(), seed=2).solve(problem, sub, budget=budget,
                                                                give_up=give_up)
        assert not sol.routed
        spent[give_up] = budget.spent / budget.limit
        if give_up:
            assert "given up at 40%" in sol.reason
    assert spent[None] >= 0.99
    assert spent[0.4] <= 0.45  # at most one call's charge past the share


def test_small_chip_exact_stage_runs_after_feasibility_first():
    # The first pass finds nothing; on a small chip the routing built from none is only the
    # fallback of the exact stage, which proves the optimum (checked by the validator, and
    # against the lower bound it carries).
    problem = hard_chip(12, 9101)
    sub = problem.subproblems[0]
    solver = LNSSolver(_Failing(AStarRouter()), time_limit=4.0)
    sol = solver.solve(problem, sub)
    assert not solver.first.routed and solver.stats.get("feasible") == 1
    assert solver.stats.get("exact_whole") == "optimal"
    assert sol.routed and sol.status == "optimal" and sol.latest_arrival == sol.bound
    assert validate(problem, Solution(problem.name, [sol])) == []


def test_small_chip_exact_stage_needs_enough_budget():
    # Below EXACT_MIN deterministic seconds for CP-SAT the LNS keeps the whole budget.
    from scheduler import lns

    problem = hard_chip(12, 9101)
    sub = problem.subproblems[0]
    share = LNSSolver(PrioritizedScheduler(AStarRouter())).exact_share
    seconds = lns.EXACT_MIN / (share * (1 - lns.SMALL_SHARE))
    for factor, runs in ((0.9, False), (1.1, True)):
        solver = LNSSolver(PrioritizedScheduler(AStarRouter()), time_limit=factor * seconds)
        sol = solver.solve(problem, sub)
        assert ("exact_whole" in solver.stats) == runs
        assert sol.routed and validate(problem, Solution(problem.name, [sol])) == []


def test_exact_stage_keeps_the_routes_it_does_not_beat():
    # CP-SAT's routes replace the current ones only where not worse in the LNS objective.
    from scheduler.budget import Budget

    problem = hard_chip(12, 9102)
    sub = problem.subproblems[0]
    view = TimeExpandedView(problem, sub)
    first = PrioritizedScheduler(AStarRouter()).solve(problem, sub)
    routes = {d: list(r.route) for d, r in enumerate(first.droplets)}
    solver = LNSSolver(PrioritizedScheduler(AStarRouter()))
    got, bound, _ = solver._exact_whole(view, routes, first.bound or 0, Budget(4.0))
    key = _objective(view, got, view.horizon, bound)
    assert key <= _objective(view, routes, view.horizon, bound)
    assert got is routes or key[1] <= first.latest_arrival
