"""``scheduler.route``: route every subproblem of a problem with one of the routers.

Routers: ``"astar"`` (prioritised space-time A*), ``"iaca"`` (the same prioritised scheduler
with the ant colony of :mod:`scheduler.ants` as per-droplet router) and ``"cpsat"`` (the
exact model of :mod:`scheduler.cpsat`). The last two are imported only when asked for.

>>> from dmfb.model import Net, Problem, Subproblem
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (4, 0)), Net("b", ((0, 4),), (4, 4))))
>>> sol = route(Problem("p", 5, 5, (sub,), 20), router="astar")
>>> sol.routed, sol.subproblems[0].latest_arrival, sol.router
(True, 4, 'astar')
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable, Iterable

from dmfb.errors import InputError, RoutingError
from dmfb.model import Problem, Solution, Subproblem, SubproblemSolution

__all__ = ["ROUTERS", "SCHEDULER_PARAMS", "route", "route_subproblem"]

ROUTERS = ("iaca", "astar", "cpsat")
"""The router names :func:`route` accepts."""

SCHEDULER_PARAMS = (
    "improve",
    "improve_tries",
    "max_rips",
    "max_restarts",
    "max_start_stalls",
    "reverse",
    "forward_share",
)
"""Keyword arguments that go to :class:`~scheduler.prioritized.PrioritizedScheduler`; the
other ``router_params`` go to the per-droplet router (or to CP-SAT's ``solve_subproblem``)."""

DEFAULT_TIME_LIMIT = {"astar": 4.5, "iaca": 4.5, "cpsat": 10.0}
"""Seconds per subproblem when ``time_limit`` is None."""


def _module(name: str, router: str):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
        msg = f"router {router!r} is not available: module {name} is missing"
        raise RoutingError(msg) from None


def _droplet_router(router: str, seed: int, params: dict):
    if router == "astar":
        from scheduler.astar import AStarRouter

        try:
            return AStarRouter(**params)
        except TypeError as exc:
            raise InputError(f"bad parameter for router 'astar': {exc}") from None
    ants = _module("scheduler.ants", router)
    cls = getattr(ants, "AntRouter", None)
    if cls is None:
        raise RoutingError("router 'iaca' is not available: scheduler.ants has no AntRouter")
    params = dict(params)
    params.setdefault("seed", seed)
    try:
        return cls(**params)
    except TypeError as exc:
        raise InputError(f"bad parameter for router 'iaca': {exc}") from None


def route_subproblem(
    problem: Problem,
    sub: Subproblem,
    router: str = "iaca",
    seed: int = 0,
    time_limit: float | None = None,
    **router_params,
) -> SubproblemSolution:
    """Route one subproblem; ``cpu_time`` is the process CPU time it took."""
    if router not in ROUTERS:
        raise InputError(f"unknown router {router!r} (choose from {', '.join(ROUTERS)})")
    limit = DEFAULT_TIME_LIMIT[router] if time_limit is None else float(time_limit)
    if limit <= 0:
        raise InputError(f"time limit must be positive, not {time_limit}")
    cpu0 = time.process_time()
    if router == "cpsat":
        cpsat = _module("scheduler.cpsat", router)
        params = dict(router_params)
        params.setdefault("seed", seed)
        try:
            out = cpsat.solve_subproblem(problem, sub, time_limit=limit, **params)
        except TypeError as exc:
            raise InputError(f"bad parameter for router 'cpsat': {exc}") from None
    else:
        from scheduler.prioritized import PrioritizedScheduler

        sched_kw = {k: router_params.pop(k) for k in SCHEDULER_PARAMS if k in router_params}
        droplet_router = _droplet_router(router, seed, router_params)
        sched = PrioritizedScheduler(droplet_router, time_limit=limit, seed=seed, **sched_kw)
        out = sched.solve(problem, sub)
    out.cpu_time = time.process_time() - cpu0
    if not out.routed and not out.reason:
        out.reason = out.status or "not routed"
    return out


def route(
    problem: Problem,
    router: str = "iaca",
    seed: int = 0,
    time_limit: float | None = None,
    subproblems: Iterable[int] | None = None,
    progress: Callable[[int, int, SubproblemSolution], None] | None = None,
    **router_params,
) -> Solution:
    """Route ``problem`` (all subproblems, or the 1-based indices in ``subproblems``).

    * ``router``: ``"iaca"``, ``"astar"`` or ``"cpsat"``;
    * ``seed``: for every random choice (the scheduler's repair orders, the ants, CP-SAT);
    * ``time_limit``: seconds per subproblem (None: :data:`DEFAULT_TIME_LIMIT`);
    * ``progress(done, total, sub_solution)``: called after each subproblem;
    * ``router_params``: :data:`SCHEDULER_PARAMS` for the scheduler, the rest for the router
      (``AStarRouter(max_expansions=...)``, ``AntRouter(ants=..., ...)``,
      ``cpsat.solve_subproblem(objective=..., workers=...)``).

    A subproblem that cannot be routed within its timing constraint comes back with
    ``routed=False`` and the ``reason``; nothing is raised for it.
    """
    if router not in ROUTERS:
        raise InputError(f"unknown router {router!r} (choose from {', '.join(ROUTERS)})")
    if subproblems is None:
        subs = list(problem.subproblems)
    else:
        try:
            subs = [problem.subproblem(int(k)) for k in subproblems]
        except KeyError as exc:
            raise InputError(str(exc.args[0])) from None
    out: list[SubproblemSolution] = []
    for k, sub in enumerate(subs):
        sol = route_subproblem(problem, sub, router, seed, time_limit, **dict(router_params))
        out.append(sol)
        if progress is not None:
            progress(k + 1, len(subs), sol)
    return Solution(problem.name, out, router=router, seed=seed)
