"""Large-neighbourhood search: the stage that makes the droplets cooperate.

Prioritised routing fixes one droplet at a time, so on a dense chip an early droplet parks in
the way of a later one and nothing can move it. This stage starts from the prioritised
scheduler's solution and, while its work budget lasts, repeatedly *destroys* a neighbourhood
(frees a few nets) and *repairs* it (re-inserts them around the fixed ones), as in MAPF-LNS
and ALNS (Li et al.). A repaired solution is kept when it is not worse in the objective

    (late droplets, latest arrival, droplets at the latest arrival, sum of arrivals, used cells)

compared lexicographically (once the latest arrival meets the lower bound, used cells come
right after it: only they can still improve); equal solutions are kept too, so
the search walks plateaus.

Neighbourhoods (the choice adapts to what has paid off, ALNS-style roulette):

* ``latest``: a droplet with the latest arrival and the droplets whose routes pass closest to
  it in space-time;
* ``blockers``: a latest droplet and the droplets in the way of its route *alone on the chip*
  (its ideal route), the ones that must move for it to arrive earlier;
* ``window``: the droplets near a random space-time point of a latest droplet's route;
* ``random``: a random subset.

Repairs: a per-droplet router (space-time A* by default, or the scheduler's own, e.g. the IACA
colony: ``repair_router``; through the scheduler's net routing, 3-pin merges included)
re-inserts the freed nets in a new order (a latest one first, the rest shuffled); or,
optionally (``exact_size``), the exact CP-SAT model of the freed droplets with the others
fixed as space-time obstacles (:func:`scheduler.cpsat.repair_result`). On a small chip (cells
x droplets at most ``exact_cells``) the whole subproblem is handed to CP-SAT once, with most
of the budget where that is enough (:data:`EXACT_MIN`; the first solution, from the
scheduler or from feasibility first, is only its fallback): that is the exact repair of the
largest neighbourhood, and it proves the optimum of every 12 x 12 and 16 x 16 Suite I chip
within the default budget.

Squeeze: a move beside the neighbourhoods (:mod:`scheduler.squeeze`, after MAPF-LNS2):
re-route the droplets that arrive last to arrive a cycle earlier *through* the others'
zones, then repair the collisions by freeing and re-routing a colliding droplet and those
near it until none is left (a legal routing, one cycle faster) or its rounds run out.

Feasibility first: when the prioritised pass finds no solution by the deadline within
:data:`GIVE_UP` of the budget (:data:`SMALL_GIVE_UP` on a small chip), the squeeze builds
one from none (every droplet waiting at its source, then all routed through each other by
the deadline and the collisions repaired, as MAPF-LNS2 starts); where the squeeze does not
apply or fails, the repairs' router routes a relaxed horizon and the same search minimises
the number of late droplets first. Every answer carries the lower bound and the search stops
as soon as the latest arrival meets it, after a *cell polish* (:mod:`scheduler.polish`):
each net, then a net and the nets whose routes come close, 3-pin nets included, re-routed by
space-time A* where a cycle on a cell no other route uses costs extra, by the latest
arrival, kept when the objective is not worse.

>>> from dmfb.model import Net, Problem, Subproblem
>>> from scheduler.astar import AStarRouter
>>> from scheduler.prioritized import PrioritizedScheduler
>>> sub = Subproblem(1, (), (Net("a", ((0, 2),), (4, 2)), Net("b", ((2, 0),), (2, 4))))
>>> p = Problem("cross", 5, 5, (sub,), 20)
>>> sol = LNSSolver(PrioritizedScheduler(AStarRouter())).solve(p, sub)
>>> sol.routed, sol.latest_arrival, sol.bound, sol.status
(True, 8, 8, 'optimal')
"""

from __future__ import annotations

import numpy as np

from dmfb.model import Cell, DropletRoute, Problem, Subproblem, SubproblemSolution
from scheduler.astar import AStarRouter
from scheduler.bounds import lower_bound
from scheduler.budget import WORK_PER_SECOND, Budget, OutOfBudget, default_seconds
from scheduler.polish import pins_of, polish_cells
from scheduler.prioritized import (
    PrioritizedScheduler,
    Unit,
    routes_conflict,
    units_of,
)
from scheduler.squeeze import PATIENCE, squeeze
from scheduler.squeeze import applies as squeeze_applies
from scheduler.view import Reservations, TimeExpandedView, cells_array, positions

__all__ = ["NEIGHBOURHOODS", "POLISH_FLOOR", "REPAIR_ROUTERS", "LNSSolver"]

NEIGHBOURHOODS = ("latest", "blockers", "window", "random")

REPAIR_ROUTERS = ("astar", "same")
"""The per-droplet router of the repairs: space-time A*, or the scheduler's own."""

POLISH_FLOOR = 3.0
"""Reference seconds of work the search at the bound may always take (see ``polish_work``)."""

ROUND_WORK, ROUND_WORK_DROPLET = 40, 17
"""Work units charged per LNS round besides its repairs and reservation updates, a part per
round and a part per droplet: choosing the neighbourhood (the routes' positions, the
blockers' conflict checks) and comparing objectives (0.25 ms a round on
suite2/benchmark_6_minsik's 12 droplets, 0.5-0.6 ms on Suite I's 24 and 32; measured as the
time of a round outside its repairs and squeezes)."""

SQUEEZE_STALE = 5
"""LNS rounds without a gain before a new latest arrival is squeezed: while the rounds
still gain (on a 48 x 48 chip far above its bound they gain cheaply) they go on."""

SQUEEZE_GROW = 32
"""A squeeze that fails doubles the rounds (and patience) of the next, up to this factor; one
that succeeds resets them: on a dense chip the last cycles need long squeezes, the early ones
short ones. With :data:`SQUEEZE_SHARE` 0.9 and a first share of 0.25 (Suite I's twelve 24/32
files and 48_48_2/6, IACA seeds 0-3, summed latest arrival per seed): 666.25, against 668.0
with any one or two of the three at their former values (4, 0.5, 0.45); 32_32_4 45-44 -> 43-45."""

SQUEEZE_SHARE = 0.9
"""The most of the budget left that one call's squeezes may take (their reservation
updates, charged after the call, come on top): the long squeezes of the last cycles need
most of it (see :data:`SQUEEZE_GROW`)."""

GIVE_UP = 0.8
"""The share of the budget after which the first solution is given up (the scheduler's
forward and reversed searches and its last forward retry all stop there): the rest goes
to feasibility first (:data:`SMALL_GIVE_UP` on a small chip)."""

FEASIBLE_ROUNDS = 3000
"""The squeeze rounds of feasibility first (:meth:`LNSSolver._feasible`): on 12_12_3, where
the IACA and A* prioritised passes often find nothing in seconds, it needs 0.03-0.11 s."""

FEASIBLE_UNTIL = 0.95
"""The share of the budget by which feasibility first's squeeze must have found a routing
(the relaxed horizon then has until 98 %, the LNS the rest). Anytime runs at 0.5-2 s: 0.9
left 24_24_6 (2 s), 48_48_1 (1 s, IACA) and 12_12_3 (1 s, A*) unrouted, 0.95 routes them."""

SMALL_SHARE = 0.15
"""On a small chip (cells x droplets at most ``exact_cells``) the scheduler's post-pass stops
at this share of the budget (``initial_share`` if less), so that the exact stage gets
``exact_share`` of more (IACA seeds 0-7 on Suite I's ten 12/16 files, with SMALL_GIVE_UP:
at the optimum 69 -> 80 of 80; 0.25 before: 16_16_1's CP-SAT needed 2.9-3.2 deterministic s
and got 2.7; it needs 1.11 since ``cpsat.SOLVER_PARAMETERS`` turned off the SAT inprocessing)."""

SMALL_GIVE_UP = 0.3
"""On a small chip (cells x droplets at most ``exact_cells``) that the squeeze applies to, the
share of the budget after which the first solution is given up (:data:`GIVE_UP` elsewhere):
feasibility first's squeeze is fast there and the exact stage and the LNS need the rest
(12_12_3 with IACA seeds 1, 3, 4, 5: 23, 25, 27, 27 -> 21 each)."""

EXACT_MIN = 1.0
"""The least deterministic seconds the whole-chip exact stage must be able to get (``exact_share``
of what SMALL_SHARE leaves) for it to run: Suite I's ten small files needed 0.5-3.2 s (0.26-1.22
without the SAT inprocessing, ``cpsat.SOLVER_PARAMETERS``; not re-chosen since), and with
less it rarely finishes and only takes the budget from the LNS (IACA seed 0, summed T of the
ten files at 0.5 / 1 s of budget: 327 / 309 with the stage, 259 / 257 without it, the first
solution given up at SMALL_GIVE_UP in both)."""

EXACT_STATE_COST = 20
"""Work units charged per occupancy variable of an exact repair (model building)."""

Routes = dict[int, list[Cell]]


class LNSSolver:
    """The prioritised ``scheduler``'s solution, improved by large-neighbourhood search.

    * ``time_limit``: the work budget per subproblem in reference seconds (None: the
      scheduler's ``time_limit``); the first solution may take all of it, but the scheduler's
      post-pass stops at ``initial_share`` of it (:data:`SMALL_SHARE` on a small chip where
      the exact stage runs; 0.25: the squeezes do more with the rest than the post-pass,
      see :data:`SQUEEZE_GROW`; Suite I's twelve 24/32 files and 48_48_2/6, seeds 0-3,
      summed latest arrival 666.25 with IACA against 668.0 at 0.45; 666.25 with A*,
      669.5 with the former charges and policy);
    * ``wall_cap``: a wall-clock safety net in seconds (None: off), reported when it fires;
    * ``seed``: for the neighbourhood choices and the re-insertion orders;
    * ``max_size``: the most nets freed at once (the size adapts between 2 and this);
    * ``exact_size``: neighbourhoods of at most this many nets may be repaired by CP-SAT
      (0, the default: never; on Suite I's 24 x 24 and 32 x 32 chips a repair costs as much
      as ~40 router repairs and the summed latest arrival came out 7% worse with
      ``exact_size=6``); ``exact_time``: CP-SAT's deterministic seconds per repair;
    * ``exact_share``: the share of the budget left after the first solution that goes to
      the exact repair of the *whole* subproblem (CP-SAT, from the lower bound up, not
      hinted): on small dense chips it proves the optimum outright, and
      where it runs out it still proves a better lower bound (0: skip it); only where
      cells x droplets is at most ``exact_cells`` (larger models rarely finish in a share)
      and the share is at least :data:`EXACT_MIN` deterministic seconds;
    * ``polish``: at the bound, the cell polish gives up after ``polish`` x nets moves
      without a gain, and this many LNS rounds without one follow (0: stop at once);
    * ``polish_work``: the work at the bound (the polish and the rounds after it) is at most
      this many times the work spent reaching the bound, or :data:`POLISH_FLOOR` seconds if
      that is more: on a big chip only the cells can still improve there, and they must not
      cost the whole budget a large problem is given (with a budget of 4.5 s it never binds:
      2 x work above 3 s means work above 1.5 s, and then the cap outlasts the budget; on the
      dense fresh 96-192 chips of ``benchmarks/scale.py`` 2 gave 1739 / 3054 / 5889 used
      cells in 7.3 / 11.0 / 43.6 s, 1 gave 1829 / 3181 / 6224 in 4.9 / 8.1 / 31.7 s);
    * ``reaction``: the ALNS weight update rate;
    * ``repair_router``: the per-droplet router that re-inserts the freed nets (and finds a
      latest net's route alone for ``blockers``): ``"astar"`` (the default), space-time A*
      whatever the scheduler's router, or ``"same"``, the scheduler's own (the IACA colony
      for ``iaca``). On the twelve 24 x 24 and 32 x 32 Suite I chips the IACA solver's summed
      latest arrival over seeds 0-2 was 564 / 560 / 559 with A* repairs against 597 / 588 /
      571 with the colony's (the optimum: 509; before the squeeze);
    * ``squeeze_rounds``: the rounds of one squeeze (:mod:`scheduler.squeeze`: the routing
      one cycle below the latest arrival, through collisions that are then repaired; 0:
      never), tried once a new latest arrival has stood :data:`SQUEEZE_STALE` rounds, and
      again every ``squeeze_every`` rounds; one call's squeezes take at most
      :data:`SQUEEZE_SHARE` of the budget left; after a failed squeeze the next one has
      twice the rounds and patience, up to :data:`SQUEEZE_GROW` times. Subproblems with a
      3-pin net or a net bound for a waste reservoir are not squeezed. 0 also turns off
      feasibility first's squeeze (:meth:`_feasible`).
    """

    def __init__(
        self,
        scheduler: PrioritizedScheduler,
        *,
        time_limit: float | None = None,
        wall_cap: float | None = None,
        seed: int = 0,
        initial_share: float = 0.25,
        max_size: int = 8,
        exact_size: int = 0,
        exact_time: float = 0.5,
        exact_share: float = 0.8,
        exact_cells: int = 5000,
        polish: int = 2,
        polish_work: float = 2.0,
        reaction: float = 0.2,
        repair_router: str = "astar",
        squeeze_rounds: int = 150,
        squeeze_every: int = 100,
    ):
        if time_limit is not None and not time_limit > 0:
            raise ValueError(f"time_limit must be positive, not {time_limit}")
        if not 0 < initial_share <= 1:
            raise ValueError(f"initial_share must be in (0, 1], not {initial_share}")
        if max_size < 1:
            raise ValueError(f"max_size must be >= 1, not {max_size}")
        if exact_size < 0 or polish < 0:
            raise ValueError("exact_size and polish must be >= 0")
        if not exact_time > 0:
            raise ValueError(f"exact_time must be positive, not {exact_time}")
        if not 0 <= exact_share < 1:
            raise ValueError(f"exact_share must be in [0, 1), not {exact_share}")
        if not polish_work >= 0:
            raise ValueError(f"polish_work must be >= 0, not {polish_work}")
        if squeeze_rounds < 0 or squeeze_every < 1:
            raise ValueError("squeeze_rounds must be >= 0 and squeeze_every >= 1, not "
                             f"{squeeze_rounds} and {squeeze_every}")
        if not 0 < reaction <= 1:
            raise ValueError(f"reaction must be in (0, 1], not {reaction}")
        if repair_router not in REPAIR_ROUTERS:
            raise ValueError(
                f"repair_router must be one of {', '.join(REPAIR_ROUTERS)}, not {repair_router!r}")
        self.scheduler = scheduler
        self.time_limit = scheduler.time_limit if time_limit is None else float(time_limit)
        """None: the default for the subproblem's size (``budget.default_seconds``)."""
        self.wall_cap = wall_cap
        self.seed = seed
        self.initial_share = initial_share
        self.max_size = max_size
        self.exact_size = exact_size
        self.exact_time = exact_time
        self.exact_share = exact_share
        self.exact_cells = exact_cells
        self.polish = polish
        self.polish_work = polish_work
        self.reaction = reaction
        self.repair_router = repair_router
        self.squeeze_rounds = squeeze_rounds
        self.squeeze_every = squeeze_every
        self._repairer = scheduler
        if repair_router == "astar" and scheduler.router.name != "astar":
            params = scheduler.get_params()
            params["router"] = AStarRouter()
            self._repairer = PrioritizedScheduler(**params)
        self.name = f"{scheduler.router.name}+lns"
        self.stats: dict[str, int | str] = {}
        self.first: SubproblemSolution | None = None
        """The scheduler's solution the last ``solve`` started from."""
        self._used: _UsedCells | None = None  # the used-cell count of the search running

    def get_params(self) -> dict:
        """The constructor parameters (scikit-learn style)."""
        names = ("scheduler time_limit wall_cap seed initial_share max_size exact_size "
                 "exact_time exact_share exact_cells polish polish_work reaction "
                 "repair_router squeeze_rounds squeeze_every").split()
        return {n: getattr(self, n) for n in names}

    # -- the whole subproblem ---------------------------------------------------------------

    def solve(
        self, problem: Problem, sub: Subproblem, budget: Budget | None = None
    ) -> SubproblemSolution:
        """Route ``sub``: the prioritised solution, then LNS until the budget or the bound."""
        view = TimeExpandedView(problem, sub)
        if budget is None:
            seconds = self.time_limit
            if seconds is None:
                seconds = default_seconds(view.width, view.height, len(view.droplets))
            budget = Budget(seconds, self.wall_cap)
        self.stats = {}
        small = view.width * view.height * len(view.droplets) <= self.exact_cells
        fast = self._squeezable(view)  # feasibility first's squeeze can build a routing
        exact = (small and self.exact_share > 0
                 and self.exact_share * (1 - SMALL_SHARE) * budget.seconds >= EXACT_MIN)
        # On a small chip the exact stage is the better use of the budget where it gets enough
        # (EXACT_MIN): the first solution is only its fallback (SMALL_SHARE, SMALL_GIVE_UP).
        share = min(self.initial_share, SMALL_SHARE) if exact else self.initial_share
        # The first solution may take most of the budget (feasibility first); the scheduler's
        # post-pass stops at ``share`` of it, and the rest goes to the stages below. Should it
        # find none by GIVE_UP, the squeeze builds one from none, else a relaxed horizon is
        # routed (12_12_3 with IACA seed 1: the colony's searches spent all 4.5 s and found
        # nothing; now routed, at the optimum 21 by the exact stage).
        first = self.scheduler.solve(problem, sub, budget=budget, post_until=share,
                                     give_up=SMALL_GIVE_UP if small and fast else GIVE_UP)
        self.first = first
        if first.status == "infeasible":
            return first
        deadline = view.horizon
        bound = max(first.bound or 0, lower_bound(problem, sub, view) or 0)
        routes = None
        if first.routed:
            routes = {d: list(r.route) for d, r in enumerate(first.droplets)}
        elif fast:
            routes = self._feasible(view, budget)
        if exact and routes is not None and _latest(routes) > bound:
            routes, bound, proven = self._exact_whole(view, routes, bound, budget)
            if proven and self.polish == 0:
                return self._result(view, sub, routes, deadline, bound, budget)
        if routes is None:
            # Feasibility first: a relaxed horizon routed by the repairs' router (A* by
            # default; the first router has just failed), then LNS brings the late droplets in.
            relaxed = max(2 * view.horizon, 4 * (view.width + view.height))
            view = TimeExpandedView(problem, sub, horizon=relaxed)
            again = self._repairer.solve(problem, sub, budget=budget.until(0.98), horizon=relaxed)
            if not again.routed:
                first.work = budget.spent / WORK_PER_SECOND
                first.bound = bound
                first.reason = (f"{first.reason}; then no routing from none or on a relaxed "
                                "horizon either")
                return first
            routes = {d: list(r.route) for d, r in enumerate(again.droplets)}
        routes = self._search(view, routes, deadline, bound, budget)
        return self._result(view, sub, routes, deadline, bound, budget)

    def _squeezable(self, view: TimeExpandedView) -> bool:
        """May the squeeze run on ``view`` (rounds on, no 3-pin net or waste reservoir)?"""
        return self.squeeze_rounds > 0 and squeeze_applies(view)

    def _feasible(self, view: TimeExpandedView, budget: Budget) -> Routes | None:
        """A legal routing by the deadline from none (MAPF-LNS2's start): every droplet waits
        at its source, then the squeeze routes them all through the others' zones by the
        deadline and repairs the collisions; None if it cannot by FEASIBLE_UNTIL of the budget."""
        wait = {d: [drop.source] * (view.horizon + 2) for d, drop in enumerate(view.droplets)}
        res = _holding(view, wait)
        rng = np.random.default_rng(self.seed)
        try:
            budget.charge(res.work)  # the waits' reserves; the squeeze charges its own updates
            got = squeeze(view, res, wait, view.horizon, budget.until(FEASIBLE_UNTIL), rng,
                          FEASIBLE_ROUNDS, FEASIBLE_ROUNDS // 5)
        except OutOfBudget:
            got = None
        self.stats["feasible"] = int(got is not None)
        return got

    def _exact_whole(self, view, routes, bound, budget):
        """CP-SAT on the whole subproblem with a share of the budget: (routes, bound, proven).

        Its routes replace ``routes`` where they are not worse in the objective (the first
        solution's post-pass may have used fewer cells at the same latest arrival). Not
        hinted with ``routes``: on Suite I's ten
        12/16 files the first solutions of IACA seeds 0-3 as hints saved no deterministic
        time and sometimes cost much (12_12_1 with seed 7's 28: 2.72 s against 1.52 s)."""
        from scheduler.cpsat import CPSATSolver

        share = self.exact_share * budget.left / WORK_PER_SECOND
        if share < EXACT_MIN:
            return routes, bound, False
        cp = CPSATSolver(seed=self.seed, time_limit=share, wall_cap=self.wall_cap)
        got = cp.solve(view.problem, view.sub)
        self.stats["exact_whole"] = got.status
        try:
            budget.charge(got.work * WORK_PER_SECOND)
        except OutOfBudget:
            pass
        if got.bound is not None:
            bound = max(bound, got.bound)
        if got.routed:
            exact = {d: list(r.route) for d, r in enumerate(got.droplets)}
            if (_objective(view, exact, view.horizon, bound)
                    <= _objective(view, routes, view.horizon, bound)):
                routes = exact
        proven = got.routed and got.status == "optimal"
        return routes, bound, proven

    def _result(self, view, sub, routes, deadline, bound, budget) -> SubproblemSolution:
        """The solution of ``routes`` with its bound and work."""
        out = SubproblemSolution(index=sub.index, routed=False, bound=bound)
        out.work = budget.spent / WORK_PER_SECOND
        late = [d for d, r in routes.items() if len(r) - 1 > deadline]
        if late:
            names = sorted({view.droplets[d].net.name for d in late})
            out.status = "failed"
            out.reason = (
                f"{len(late)} droplet(s) of nets {', '.join(map(repr, names[:5]))} arrive after "
                f"cycle {deadline} (best found within the budget)"
            )
            return out
        out.routed, out.status = True, "feasible"
        if _latest(routes) == bound:
            out.status = "optimal"
        for d, drop in enumerate(view.droplets):
            out.droplets.append(DropletRoute(drop.net.name, drop.source, drop.sink, routes[d]))
        return out

    # -- the search -------------------------------------------------------------------------

    def _search(
        self, view: TimeExpandedView, routes: Routes, deadline: int, bound: int, budget: Budget
    ) -> Routes:
        """Destroy and repair while the budget lasts; returns the best routes."""
        rng = np.random.default_rng(self.seed)
        units = units_of(view)
        unit_of = {d: u for u in units for d in u.droplets}
        res = _holding(view, routes)
        self._used = _UsedCells(view)
        key = _objective(view, routes, deadline, bound, self._used)
        weights = np.ones(len(NEIGHBOURHOODS))
        ops = np.ones(2)  # repair by the router, by CP-SAT
        size = min(4, self.max_size, len(units))
        stale = 0
        polished = False
        seen = 0  # the reservation work charged so far (the first reserves included)
        squeezable = self._squeezable(view)
        since, tried = 0, None  # rounds since the last squeeze, the latest arrival it tried
        effort = 1  # the next squeeze's rounds, in squeeze_rounds (SQUEEZE_GROW)
        while len(units) > 1:
            if (squeezable and key[0] == 0 and key[1] > bound
                    and (key[1] != tried and stale >= SQUEEZE_STALE
                         or since >= self.squeeze_every)):
                # A new latest arrival, or enough rounds since the last try moved the routes.
                since, before = 0, key[1]
                used, seen = res.work - seen, res.work  # the squeeze charges its own updates
                try:
                    budget.charge(used)
                except OutOfBudget:
                    break
                routes, key, out, effort = self._squeeze(view, res, routes, key, deadline,
                                                         bound, budget, rng, effort)
                seen = res.work
                # A call that gained is followed by another as soon as the rounds stall, with
                # a new share of what is left; one that did not, only after squeeze_every
                # rounds or at a new latest arrival. (Resetting ``stale`` after a gain made
                # the next try wait: Suite I's twelve 24/32 files 528 -> 538 with IACA.)
                tried = None if key[1] < before else key[1]
                if key[1] < before:
                    self.stats["improved"] = self.stats.get("improved", 0) + 1
                    if key[1] <= bound:
                        stale = 0  # the rounds after the cell polish still run at the bound
                if out:
                    break
            since += 1
            if key[1] <= bound and key[0] == 0:
                if not polished and self.polish:
                    # At the bound only the cells can still improve: droplets, then close
                    # pairs, re-routed over as few cells of their own as they can.
                    polished = True
                    cap = max(self.polish_work * budget.spent, POLISH_FLOOR * WORK_PER_SECOND)
                    if budget.left:
                        budget = budget.share(min(1.0, cap / budget.left))
                    before = res.work
                    routes, key, spent = self._polish_cells(view, res, routes, units, key,
                                                            deadline, bound, budget, rng)
                    seen += res.work - before  # the polish charged its own updates
                    if spent:  # the budget ended inside the polish: keep what it gained
                        break
                if stale >= self.polish:
                    break
            try:
                budget.check()
                k = int(rng.choice(len(NEIGHBOURHOODS), p=weights / weights.sum()))
                free = self._neighbourhood(NEIGHBOURHOODS[k], view, routes, units, unit_of,
                                           size, rng, budget)
                # Polishing at the bound (cells, sum of arrivals) uses the cheap repair only.
                exact = len(free) <= self.exact_size and key[0] == 0 and key[1] > bound
                op = int(rng.choice(2, p=ops / ops.sum())) if exact else 0
                if op == 1:
                    new = self._exact(view, res, routes, free, key, rng, budget)
                else:
                    new = self._repair(view, res, routes, free, key, deadline, rng, budget)
            except OutOfBudget:
                break
            self.stats["rounds"] = self.stats.get("rounds", 0) + 1
            score = 0.0
            if new is not None:
                new_key = _objective(view, new, deadline, bound, self._used)
                if new_key <= key:
                    if new_key < key:
                        score, stale = 3.0, 0
                        self.stats["improved"] = self.stats.get("improved", 0) + 1
                    else:
                        score, stale = 1.0, stale + 1
                    routes, key = new, new_key
                else:  # worse: put the old routes back
                    for d in (d for d in new if new[d] is not routes[d]):
                        res.release(d)
                        res.reserve(d, routes[d])
                    score, stale = 0.5, stale + 1
            else:
                stale += 1
            weights[k] = (1 - self.reaction) * weights[k] + self.reaction * max(score, 0.1)
            ops[op] = (1 - self.reaction) * ops[op] + self.reaction * max(score, 0.1)
            # Grow the neighbourhood while repairs fail to improve; shrink after a success.
            if score >= 3.0:
                size = max(2, size - 1)
            elif stale and stale % 4 == 0:
                size = min(self.max_size, len(units), size + 1)
            # The round's own bookkeeping: its reservation updates and the choice of the
            # neighbourhood and the objectives (routes and ``res`` agree here).
            used, seen = res.work - seen, res.work
            try:
                budget.charge(used + ROUND_WORK + ROUND_WORK_DROPLET * len(view.droplets))
            except OutOfBudget:
                break
        return routes

    def _squeeze(self, view, res, routes, key, deadline, bound, budget, rng, effort):
        """Squeezes (:mod:`scheduler.squeeze`) to one cycle below the latest arrival, again
        after each success, of ``effort`` x ``squeeze_rounds`` rounds: (routes, key, whether
        the whole budget is spent, the next effort); ``res`` holds the routes returned."""
        # At most a share of what is left, so that the rounds between get their turn too.
        mine = budget.share(SQUEEZE_SHARE)
        while key[1] > bound and not mine.exhausted:  # a squeeze may end its share exactly
            self.stats["squeeze"] = self.stats.get("squeeze", 0) + 1
            try:
                got = squeeze(view, res, routes, key[1] - 1, mine, rng,
                              self.squeeze_rounds * effort, PATIENCE * effort)
            except OutOfBudget:
                return routes, key, budget.exhausted, effort
            if got is None:
                effort = min(2 * effort, SQUEEZE_GROW)
                break
            effort = 1
            self.stats["squeezed"] = self.stats.get("squeezed", 0) + 1
            routes, key = got, _objective(view, got, deadline, bound, self._used)
        return routes, key, budget.exhausted, effort

    def _repair(
        self,
        view: TimeExpandedView,
        res: Reservations,
        routes: Routes,
        free: list[Unit],
        key: tuple,
        deadline: int,
        rng: np.random.Generator,
        budget: Budget,
    ) -> Routes | None:
        """Re-insert the ``free`` nets (in ``res``, in place); the new routes or None (then
        ``res`` is as before)."""
        latest = key[1]
        cap = min(view.horizon, latest) if key[0] == 0 else view.horizon
        freed = [d for u in free for d in u.droplets]
        for d in freed:
            res.release(d)
            res.hold(d, view.droplets[d].source)
        # A latest net first (it gets the best way through), the others in a random order.
        late = [u for u in free if max(len(routes[d]) - 1 for d in u.droplets) == latest]
        rest = [u for u in free if u not in late]
        order = late[:1] + [rest[i] for i in rng.permutation(len(rest))] + late[1:]
        got: Routes = {}
        ok = True
        for u in order:
            # The round charges ``res``'s updates itself, so only the router's work counts
            # (with the scheduler's bookkeeping as well, the repairs' CPU was 0.53-0.57 of
            # their charge on 24_24_1, 24_24_5, 32_32_4 and 32_32_6).
            placed = self._repairer.route_unit(view, res, u, cap, budget, bookkeeping=False)
            if placed is None:
                ok = False
                break
            got.update(placed)
        if ok:
            new = dict(routes)
            new.update(got)
            return new
        for d in freed:
            if d in res.routes:
                res.release(d)
            res.reserve(d, routes[d])
        return None

    def _polish_cells(
        self,
        view: TimeExpandedView,
        res: Reservations,
        routes: Routes,
        units: list[Unit],
        key: tuple,
        deadline: int,
        bound: int,
        budget: Budget,
        rng: np.random.Generator,
    ) -> tuple[Routes, tuple, bool]:
        """Fewer cells at the latest arrival (:func:`scheduler.polish.polish_cells`): the best
        routes, their objective and whether the budget ran out (``res`` holds the routes
        returned; the polish charges its own reservation updates)."""
        return polish_cells(view, res, routes, units,
                            lambda r: _objective(view, r, deadline, bound, self._used),
                            budget, rng,
                            patience=self.polish, stats=self.stats)

    def _exact(
        self,
        view: TimeExpandedView,
        res: Reservations,
        routes: Routes,
        free: list[Unit],
        key: tuple,
        rng: np.random.Generator,
        budget: Budget,
    ) -> Routes | None:
        """Re-route the ``free`` nets with CP-SAT around the fixed others (``res`` updated)."""
        from scheduler.cpsat import repair_result

        freed = [d for u in free for d in u.droplets]
        got = repair_result(
            view.problem, view.sub, routes, freed, min(view.horizon, key[1]),
            seed=int(rng.integers(1 << 30)), time_limit=self.exact_time, view=view,
        )
        self.stats["exact"] = self.stats.get("exact", 0) + 1
        # CP-SAT's deterministic time leaves out most of the model building in Python: charge
        # it per modelled state too (about 20 microseconds each, measured on 32 x 32 chips).
        budget.charge(got.work * WORK_PER_SECOND + EXACT_STATE_COST * got.states)
        if got.routes is None:
            return None
        for d in freed:
            res.release(d)
            res.reserve(d, got.routes[d])
        return got.routes

    # -- neighbourhoods ---------------------------------------------------------------------

    def _neighbourhood(
        self,
        kind: str,
        view: TimeExpandedView,
        routes: Routes,
        units: list[Unit],
        unit_of: dict[int, Unit],
        size: int,
        rng: np.random.Generator,
        budget: Budget,
    ) -> list[Unit]:
        """``size`` nets to free, chosen by the neighbourhood ``kind``."""
        arrivals = {d: len(r) - 1 for d, r in routes.items()}
        latest = max(arrivals.values())
        lates = [d for d, a in arrivals.items() if a == latest]
        anchor = lates[int(rng.integers(len(lates)))]
        if kind == "random":
            picked = [units[i] for i in rng.permutation(len(units))[:size]]
            if unit_of[anchor] not in picked:
                picked[-1:] = [unit_of[anchor]]
            return picked
        pos = positions(routes, latest + 1)
        if kind == "blockers":
            ideal = self._ideal(view, unit_of[anchor], budget)
            blockers = [
                v for v in units
                if v is not unit_of[anchor]
                and ideal is not None
                and any(routes_conflict(view, i, ideal[i], j, routes[j])
                        for i in ideal for j in v.droplets)
            ]
            rng.shuffle(blockers)
            picked = [unit_of[anchor]] + blockers[: size - 1]
            if len(picked) >= size:
                return picked
            kind = "latest"  # fill up with the nearest
        if kind == "window":
            t = int(rng.integers(latest + 1))
            centre = pos[anchor, t]
            lo, hi = max(0, t - 3), t + 4
            near = np.abs(pos[:, lo:hi] - centre).max(axis=2).min(axis=1)
        else:
            near = np.abs(pos - pos[anchor][None]).max(axis=2).min(axis=1)
        near = near + rng.random(len(near)) * 0.5  # ties broken at random
        picked: list[Unit] = []
        for d in np.argsort(near, kind="stable"):
            u = unit_of[int(d)]
            if u not in picked:
                picked.append(u)
            if len(picked) >= size:
                break
        if unit_of[anchor] not in picked:
            picked[-1:] = [unit_of[anchor]]
        return picked

    def _ideal(self, view: TimeExpandedView, u: Unit, budget: Budget) -> Routes | None:
        """Net ``u``'s route alone on the chip (the others only at their sources at cycle 0)."""
        alone = Reservations(view)
        for d, drop in enumerate(view.droplets):
            if d not in u.droplets:
                alone.hold(d, drop.source)
        return self._repairer.route_unit(view, alone, u, view.horizon, budget)



def _holding(view: TimeExpandedView, routes: Routes) -> Reservations:
    """Reservations of ``view`` holding every route of ``routes``."""
    res = Reservations(view)
    for d, r in routes.items():
        res.reserve(d, r)
    return res


def _latest(routes: Routes) -> int:
    """The latest arrival of ``routes``."""
    return max(len(r) - 1 for r in routes.values())


class _UsedCells:
    """Counts a routing's used cells (pins aside), each route's cells kept by the list's
    identity: a move replaces the lists of the routes it changes, so only those are read
    anew (a set of every route's cells took 3 ms a count on a dense 192 x 192 chip)."""

    def __init__(self, view: TimeExpandedView):
        self.h = view.height
        self.pins = view.pin_mask().reshape(-1)  # flat index x * height + y
        self.mask = np.zeros_like(self.pins)
        self.ids: dict[int, tuple[list[Cell], np.ndarray]] = {}

    def __call__(self, routes: Routes) -> int:
        """How many cells other than the pins the routes visit."""
        if len(self.ids) > 8 * len(routes):
            self.ids.clear()
        # An entry holds its list, so while it is kept no other list can have its id.
        flat = []
        for r in routes.values():
            hit = self.ids.get(id(r))
            if hit is None or hit[0] is not r:
                xy = cells_array(r)
                hit = self.ids[id(r)] = (r, xy[:, 0] * self.h + xy[:, 1])
            flat.append(hit[1])
        mask = self.mask
        mask[:] = False
        mask[np.concatenate(flat)] = True
        return int(np.count_nonzero(mask & ~self.pins))


def _objective(
    view: TimeExpandedView, routes: Routes, deadline: int, bound: int | None = None,
    used: _UsedCells | None = None,
) -> tuple[int, ...]:
    """(late droplets, latest arrival, droplets at it, sum of arrivals, used cells); at the
    ``bound`` with no late droplet, used cells right after the latest arrival (``used``
    counts them faster where many routes stay)."""
    arrivals = [len(r) - 1 for r in routes.values()]
    latest = max(arrivals)
    if used is None:
        cells = len({c for r in routes.values() for c in r} - pins_of(view))
    else:
        cells = used(routes)
    late = sum(a > deadline for a in arrivals)
    if bound is not None and latest <= bound and not late:
        return (late, latest, cells, arrivals.count(latest), sum(arrivals))
    return (late, latest, arrivals.count(latest), sum(arrivals), cells)
