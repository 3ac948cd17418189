"""The solver seam: one factory from a name, seed, budget and parameters to a solver.

Every whole-subproblem solver implements :class:`~scheduler.base.SubproblemSolver`
(``solve(problem, sub) -> SubproblemSolution``, ``name``, ``get_params()``):

* ``"iaca"`` / ``"astar"``: the prioritised scheduler with the IACA ant colony or space-time
  A* as per-droplet router, improved by large-neighbourhood search (:mod:`scheduler.lns`);
  ``improve=False`` gives the prioritised scheduler alone;
* ``"cpsat"``: the exact CP-SAT router (:mod:`scheduler.cpsat`).

:func:`make_solver` is what the command line, :func:`scheduler.route` and the benchmarks
use. Each parameter goes to the one constructor that declares it (router, scheduler,
improvement stage or CP-SAT), is checked against that constructor's signature and type
hints, and a bad, unknown or colliding parameter is an :class:`~dmfb.errors.InputError` that
names it and lists the valid ones.

``time_limit`` is the budget per subproblem in *reference seconds of work* for every solver
(:mod:`scheduler.budget`; CP-SAT's deterministic time): the same seed and parameters give
the same solution on any machine and under any load.

>>> s = make_solver("astar", seed=1, params={"max_size": 4})
>>> s.name, s.get_params()["max_size"], s.scheduler.router.name
('astar+lns', 4, 'astar')
>>> make_solver("astar", params={"nonsense": 1})
Traceback (most recent call last):
...
dmfb.errors.InputError: unknown parameter 'nonsense' for solver 'astar' (valid: ...)
"""

from __future__ import annotations

import inspect
import math
import typing
from collections.abc import Mapping

from dmfb.errors import InputError
from dmfb.model import Problem, Subproblem
from scheduler.astar import AStarRouter
from scheduler.base import SubproblemSolver
from scheduler.budget import default_seconds
from scheduler.lns import LNSSolver
from scheduler.prioritized import PrioritizedScheduler

__all__ = ["DEFAULT_TIME_LIMIT", "SOLVERS", "default_time_limit", "make_solver", "solver_params"]

SOLVERS = ("iaca", "astar", "cpsat")
"""The solver names :func:`make_solver` accepts."""

DEFAULT_TIME_LIMIT = {"iaca": 4.5, "astar": 4.5, "cpsat": 10.0}
"""Reference seconds per subproblem for a chip of up to 48 x 48 cells with 48 droplets; the
default grows with the problem beyond that (:func:`default_time_limit`)."""

_SET_BY_FACTORY = ("seed", "time_limit", "router", "scheduler")


def default_time_limit(name: str, problem: Problem | None = None, sub: Subproblem | None = None,
                       ) -> float:
    """The default budget of solver ``name`` for ``sub`` (or the largest subproblem): its base
    figure, grown with cells x droplets past 48 x 48 x 48 for the routers."""
    base = DEFAULT_TIME_LIMIT[name]
    if problem is None or name == "cpsat":
        return base
    subs = [sub] if sub is not None else list(problem.subproblems)
    drops = max((len(s.droplets()) for s in subs), default=0)
    return default_seconds(problem.width, problem.height, drops, base)


def _router_class(name: str) -> type:
    if name == "astar":
        return AStarRouter
    from scheduler.ants import AntRouter  # numpy-heavy; only when asked for

    return AntRouter


def _cpsat_class() -> type:
    from scheduler.cpsat import CPSATSolver  # ortools; only when asked for

    return CPSATSolver


def _layers(name: str, improve: bool) -> list[tuple[str, type]]:
    if name == "cpsat":
        return [("cpsat", _cpsat_class())]
    layers = [("router", _router_class(name)), ("scheduler", PrioritizedScheduler)]
    if improve:
        layers.append(("improve", LNSSolver))
    return layers


def _signature(cls: type) -> dict[str, tuple[inspect.Parameter, object]]:
    hints = typing.get_type_hints(cls.__init__)
    sig = inspect.signature(cls.__init__)
    return {
        n: (p, hints.get(n, p.annotation))
        for n, p in sig.parameters.items()
        if n != "self" and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)
    }


def solver_params(name: str, improve: bool = True) -> dict[str, list[str]]:
    """Every parameter solver ``name`` accepts, mapped to the layers that take it (a safety
    net such as ``wall_cap`` goes to each)."""
    if name not in SOLVERS:
        raise InputError(f"unknown solver {name!r} (choose from {', '.join(SOLVERS)})")
    out: dict[str, list[str]] = {}
    for layer, cls in _layers(name, improve):
        for p in _signature(cls):
            if p not in _SET_BY_FACTORY:
                out.setdefault(p, []).append(layer)
    return out


def _check_type(solver: str, key: str, value: object, hint: object) -> object:
    """``value`` converted to ``hint`` where that is lossless, else an InputError."""
    args = typing.get_args(hint)
    types = [a for a in args if a is not type(None)] if args else [hint]
    if value is None:
        if type(None) in args or hint is inspect.Parameter.empty:
            return value
        raise InputError(f"parameter {key!r} of solver {solver!r} cannot be None")
    for t in types:
        if t is bool and isinstance(value, bool):
            return value
        if t is int and isinstance(value, int) and not isinstance(value, bool):
            return value
        if t is int and isinstance(value, float) and value.is_integer():
            return int(value)
        if t is float and isinstance(value, int | float) and not isinstance(value, bool):
            if not math.isfinite(value):
                raise InputError(f"parameter {key!r} of solver {solver!r} must be finite")
            return float(value)
        if t is str and isinstance(value, str):
            return value
    if hint is inspect.Parameter.empty:
        return value
    want = " or ".join(getattr(t, "__name__", str(t)) for t in types)
    raise InputError(f"parameter {key!r} of solver {solver!r} must be {want}, not {value!r}")


def make_solver(
    name: str = "iaca",
    *,
    seed: int = 0,
    time_limit: float | None = None,
    improve: bool = True,
    params: Mapping[str, object] | None = None,
) -> SubproblemSolver:
    """The solver ``name`` with ``seed``, budget ``time_limit`` (reference seconds; None: the
    default, grown with the problem) and ``params`` for its router, scheduler, improvement
    stage or CP-SAT model (module doc)."""
    if name not in SOLVERS:
        raise InputError(f"unknown solver {name!r} (choose from {', '.join(SOLVERS)})")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31:
        # CP-SAT takes a 32-bit seed; one range for every solver keeps seeds interchangeable.
        raise InputError(f"seed must be an integer in 0..{2**31 - 1}, not {seed!r}")
    if time_limit is not None:
        if isinstance(time_limit, bool) or not isinstance(time_limit, int | float) or not (
            math.isfinite(time_limit) and time_limit > 0
        ):
            raise InputError(f"time limit must be a positive finite number, not {time_limit!r}")
    params = dict(params or {})
    valid = solver_params(name, improve)
    for key in params:
        if key in _SET_BY_FACTORY:
            raise InputError(
                f"parameter {key!r} is not a solver parameter here: set it with "
                f"--{key.replace('_', '-')} (or {key}= in the Python API)"
            )
        if key not in valid:
            raise InputError(
                f"unknown parameter {key!r} for solver {name!r} (valid: {', '.join(sorted(valid))})"
            )
    kwargs: dict[str, dict[str, object]] = {}
    for layer, cls in _layers(name, improve):
        sig = _signature(cls)
        kw = {k: _check_type(name, k, v, sig[k][1]) for k, v in params.items()
              if layer in valid[k]}
        if "seed" in sig:
            kw["seed"] = seed
        if "time_limit" in sig:
            kw["time_limit"] = time_limit
        kwargs[layer] = kw
    try:
        if name == "cpsat":
            kw = kwargs["cpsat"]
            if kw.get("time_limit") is None:
                kw["time_limit"] = DEFAULT_TIME_LIMIT["cpsat"]
            return _cpsat_class()(**kw)
        router = _router_class(name)(**kwargs["router"])
        sched = PrioritizedScheduler(router, **kwargs["scheduler"])
        if not improve:
            sched.name = f"{router.name}"
            return sched
        return LNSSolver(sched, **kwargs["improve"])
    except (TypeError, ValueError) as exc:
        raise InputError(f"bad parameter for solver {name!r}: {exc}") from None
