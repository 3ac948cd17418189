"""``scheduler.route``: route every subproblem of a problem with one solver.

``route(problem, solver)`` takes a built solver (:func:`scheduler.solvers.make_solver`, or any
:class:`~scheduler.base.SubproblemSolver`); ``route(problem, router="iaca", seed=0, **params)``
is the convenience that builds one by name: ``"iaca"`` and ``"astar"`` (the prioritised
scheduler with that per-droplet router, improved by large-neighbourhood search unless
``improve=False``) or ``"cpsat"`` (exact).

>>> from dmfb.model import Net, Problem, Subproblem
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (4, 0)), Net("b", ((0, 4),), (4, 4))))
>>> sol = route(Problem("p", 5, 5, (sub,), 20), router="astar")
>>> sol.routed, sol.subproblems[0].latest_arrival, sol.subproblems[0].gap, sol.router
(True, 4, 0.0, 'astar')
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from dmfb.errors import InputError
from dmfb.model import Problem, Solution, Subproblem, SubproblemSolution
from scheduler.base import SubproblemSolver
from scheduler.solvers import DEFAULT_TIME_LIMIT, SOLVERS, make_solver

__all__ = ["DEFAULT_TIME_LIMIT", "ROUTERS", "route", "route_subproblem"]

ROUTERS = SOLVERS
"""The solver names :func:`route` accepts."""


def route_subproblem(
    problem: Problem, sub: Subproblem, solver: SubproblemSolver
) -> SubproblemSolution:
    """Route one subproblem with ``solver``; ``cpu_time`` is the process CPU time it took."""
    cpu0 = time.process_time()
    out = solver.solve(problem, sub)
    out.cpu_time = time.process_time() - cpu0
    if not out.routed and not out.reason:
        out.reason = out.status or "not routed"
    return out


def route(
    problem: Problem,
    solver: SubproblemSolver | str | None = None,
    *,
    router: str | None = None,
    seed: int = 0,
    time_limit: float | None = None,
    improve: bool = True,
    subproblems: Iterable[int] | None = None,
    progress: Callable[[int, int, SubproblemSolution], None] | None = None,
    **params,
) -> Solution:
    """Route ``problem`` (all subproblems, or the 1-based indices in ``subproblems``).

    * ``solver``: a built solver, or a name (as ``router``);
    * ``router``: ``"iaca"`` (default), ``"astar"`` or ``"cpsat"``, built with ``seed``,
      ``time_limit`` (reference seconds of work per subproblem; None: the default, grown with
      the problem), ``improve`` and ``params`` by :func:`~scheduler.solvers.make_solver`;
    * ``progress(done, total, sub_solution)``: called after each subproblem.

    A subproblem that cannot be routed within its timing constraint comes back with
    ``routed=False`` and the ``reason``; nothing is raised for it.
    """
    if isinstance(solver, str):
        if router is not None and router != solver:
            raise InputError(f"two solver names given: {solver!r} and {router!r}")
        router, solver = solver, None
    if solver is None:
        name = router or "iaca"
        solver = make_solver(name, seed=seed, time_limit=time_limit, improve=improve,
                             params=params)
    else:
        if router is not None or params or time_limit is not None:
            raise InputError("a built solver takes no router name, time limit or parameters")
        name = solver.name
    if subproblems is None:
        subs = list(problem.subproblems)
    else:
        try:
            subs = [problem.subproblem(int(k)) for k in subproblems]
        except KeyError as exc:
            raise InputError(str(exc.args[0])) from None
    out: list[SubproblemSolution] = []
    for k, sub in enumerate(subs):
        sol = route_subproblem(problem, sub, solver)
        out.append(sol)
        if progress is not None:
            progress(k + 1, len(subs), sol)
    return Solution(problem.name, out, router=name, seed=seed)
