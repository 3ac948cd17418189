"""Exact routing of one subproblem with OR-Tools CP-SAT: minimal latest arrival, then cells.

The model is a boolean occupancy ``x[d, t, c]`` per droplet, cycle and cell, pruned to the
cells a droplet can reach by ``t`` and still leave in time for its sink. Flow conservation
links consecutive cycles, a droplet that touches its sink stays there, and the fluidic rules
become one at-most-one per 2x2 window and cycle pair (two cells within one step of each
other always share a 2x2 window, and two cells of a 2x2 window are always within one step).
``docs/cpsat.md`` derives the encoding and shows the measured times.

>>> from dmfb.model import Net, Problem, Subproblem
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (3, 0)), Net("b", ((3, 3),), (0, 3))))
>>> sol = solve_subproblem(Problem("p", 4, 4, (sub,), 20), sub, time_limit=5)
>>> sol.status, sol.latest_arrival, sol.bound
('optimal', 3, 3)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from ortools.sat.python import cp_model

from dmfb.model import Cell, DropletRoute, Problem, Subproblem, SubproblemSolution
from dmfb.validate import validate_subproblem
from scheduler.bounds import UNREACHABLE, droplet_distances, lower_bound
from scheduler.view import STEPS, TimeExpandedView

STATUS_NAMES = {
    cp_model.OPTIMAL: "optimal",
    cp_model.FEASIBLE: "feasible",
    cp_model.INFEASIBLE: "infeasible",
    cp_model.UNKNOWN: "unknown",
    cp_model.MODEL_INVALID: "unknown",
}


def _can_step(view: TimeExpandedView, start_block: np.ndarray | None, a: Cell, b: Cell) -> bool:
    """May a droplet move (or stall) from ``a`` to ``b``? Only its own start block is open,
    and only from inside it (the view's passable rule for a droplet leaving its module)."""
    if not view.blocked[b]:
        return True
    return start_block is not None and bool(start_block[b]) and bool(start_block[a])


# ---------------------------------------------------------------------------------------------
# The model for one horizon.


@dataclass
class _Model:
    """A CP-SAT model of one subproblem whose droplets all arrive by ``horizon``."""

    view: TimeExpandedView
    horizon: int
    model: cp_model.CpModel = field(default_factory=cp_model.CpModel)
    x: list[list[dict[Cell, cp_model.IntVar]]] = field(default_factory=list)
    """``x[d][t][c]``: droplet d occupies cell c at cycle t (only reachable states exist)."""
    arrived: list[cp_model.IntVar] = field(default_factory=list)
    """``arrived[t - first]``: every droplet is at its sink by cycle t (monotone)."""
    first: int = 0
    used: dict[Cell, cp_model.IntVar] = field(default_factory=dict)
    empty: str = ""
    """Why the model is trivially infeasible (some droplet has no path), or ''."""
    stats: dict[str, int] = field(default_factory=dict)


def _window_corners(n: int) -> range:
    return range(max(n - 1, 1))


class OutOfTime(Exception):
    """The time limit passed while a model was being built."""


def _check_time(deadline_at: float | None) -> None:
    if deadline_at is not None and time.perf_counter() >= deadline_at:
        raise OutOfTime


def build_model(
    view: TimeExpandedView,
    horizon: int,
    *,
    latest_objective: bool = False,
    cells_objective: bool = False,
    deadline_at: float | None = None,
) -> _Model:
    """Build the occupancy model in which every droplet is parked at its sink by ``horizon``.

    Raises :class:`OutOfTime` once ``time.perf_counter()`` passes ``deadline_at``.
    """
    m = _Model(view, horizon)
    model = m.model
    drops = view.droplets
    w, h = view.width, view.height
    n_x = 0
    dists = [droplet_distances(view, d) for d in range(len(drops))]
    lb = 0
    for d, drop in enumerate(drops):
        fwd, _ = dists[d]
        if not view.in_array(drop.sink) or fwd[drop.sink] > horizon:
            m.empty = (
                f"droplet {d} of net {drop.net.name} cannot reach its sink {drop.sink} "
                f"by cycle {horizon}"
            )
            return m
        lb = max(lb, int(fwd[drop.sink]))

    # Occupancy variables, pruned by earliest arrival and latest departure.
    for d, drop in enumerate(drops):
        _check_time(deadline_at)
        fwd, bwd = dists[d]
        ok = (fwd < UNREACHABLE) & (bwd < UNREACHABLE) & (fwd + bwd <= horizon)
        cells = [(int(cx), int(cy)) for cx, cy in zip(*np.nonzero(ok), strict=True)]
        layers: list[dict[Cell, cp_model.IntVar]] = []
        for t in range(horizon + 1):
            layer = {}
            for c in cells:
                if fwd[c] <= t <= horizon - bwd[c]:
                    layer[c] = model.new_bool_var(f"x{d}_{t}_{c[0]}_{c[1]}")
            layers.append(layer)
            n_x += len(layer)
        m.x.append(layers)

        block = view.start_block(d)
        model.add(layers[0][drop.source] == 1)
        for t in range(horizon + 1):
            layer = layers[t]
            model.add_exactly_one(layer.values())
            if t == 0:
                continue
            prev = layers[t - 1]
            for c, v in layer.items():
                preds = []
                for dx, dy in STEPS:
                    a = (c[0] - dx, c[1] - dy)
                    if a in prev and _can_step(view, block, a, c):
                        preds.append(prev[a])
                model.add_bool_or([v.negated(), *preds])
            for a, v in prev.items():
                succs = []
                for dx, dy in STEPS:
                    c = (a[0] + dx, a[1] + dy)
                    if c in layer and _can_step(view, block, a, c):
                        succs.append(layer[c])
                model.add_bool_or([v.negated(), *succs])
        # Rule 10: a droplet that reaches its sink stays there (also before the others arrive).
        sink = drop.sink
        for t in range(horizon):
            if sink in layers[t]:
                model.add_implication(layers[t][sink], layers[t + 1][sink])

    # 3-pin nets: the two droplets may share cells; once they meet they move as one.
    for n in range(len(view.sub.nets)):
        ds = [d for d, drop in enumerate(drops) if drop.net_index == n]
        if len(ds) != 2:
            continue
        a, b = (m.x[d] for d in ds)
        merged_prev = None
        for t in range(horizon + 1):
            merged = model.new_bool_var(f"merged{n}_{t}")
            if merged_prev is not None:
                model.add_implication(merged_prev, merged)
            merged_prev = merged
            for c in set(a[t]) | set(b[t]):
                va, vb = a[t].get(c), b[t].get(c)
                if va is not None and vb is not None:
                    model.add_bool_or([va.negated(), vb.negated(), merged])
                    model.add_implication(va, vb).only_enforce_if(merged)
                    model.add_implication(vb, va).only_enforce_if(merged)
                else:
                    model.add_implication(merged, (va if va is not None else vb).negated())
        model.add(merged_prev == 1)

    n_win = _add_fluidic(m, deadline_at)

    if latest_objective:
        m.first = lb
        m.arrived = [model.new_bool_var(f"arrived{t}") for t in range(lb, horizon + 1)]
        for i, t in enumerate(range(lb, horizon + 1)):
            if i + 1 < len(m.arrived):
                model.add_implication(m.arrived[i], m.arrived[i + 1])
            for d, drop in enumerate(drops):
                v = m.x[d][t].get(drop.sink)
                model.add_implication(m.arrived[i], v if v is not None else model.new_constant(0))
        model.add(m.arrived[-1] == 1)
        # latest arrival T = horizon - sum(arrived[t] for t < horizon)
        model.maximize(sum(m.arrived))
    if cells_objective:
        _add_cells_objective(m, dists)
    m.stats = {"x": n_x, "windows": n_win, "cells": w * h}
    return m


def _add_cells_objective(m: _Model, dists: list[tuple[np.ndarray, np.ndarray]]) -> None:
    """Minimise the used cells (sources and sinks of the subproblem's nets not counted).

    ``visit[d, c]``: droplet d occupies c at some cycle; ``used[c]``: some droplet does. A
    route must cross every BFS distance level between its source and its sink, so each level
    holds a visited cell: these cuts give the LP relaxation a usable lower bound.
    """
    model, view = m.model, m.view
    pins = {c for net in view.sub.nets for c in (*net.sources, net.sink)}
    for d, drop in enumerate(view.droplets):
        visit: dict[Cell, cp_model.IntVar] = {}
        for layer in m.x[d]:
            for c, v in layer.items():
                if c in pins:
                    continue
                vis = visit.get(c)
                if vis is None:
                    vis = visit[c] = model.new_bool_var(f"visit{d}_{c[0]}_{c[1]}")
                    u = m.used.get(c)
                    if u is None:
                        u = m.used[c] = model.new_bool_var(f"used{c[0]}_{c[1]}")
                    model.add_implication(vis, u)
                model.add_implication(v, vis)
        fwd, bwd = dists[d]
        total = int(fwd[drop.sink])
        for dist in (fwd, bwd):
            levels: dict[int, list] = {}
            for c in set(visit) | {c for layer in m.x[d] for c in layer if c in pins}:
                k = int(dist[c])
                if 0 < k < total:
                    levels.setdefault(k, []).append(c)
            for cells in levels.values():
                if any(c in pins for c in cells):
                    continue  # a pin may serve as the crossing, free of charge
                model.add(sum(visit[c] for c in cells) >= 1)
    model.minimize(sum(m.used.values()))


def _or_lit(model: cp_model.CpModel, lits: list, name: str):
    """A literal implied by each of ``lits`` (the literal itself when there is one)."""
    if len(lits) == 1:
        return lits[0]
    p = model.new_bool_var(name)
    for v in lits:
        model.add_implication(v, p)
    return p


def _add_fluidic(m: _Model, deadline_at: float | None = None) -> int:
    """Static and dynamic fluidic rules as one at-most-one per 2x2 window and cycle pair.

    For window W and cycles (t, t+1), each net (or waste group) present in W at t or t+1 is one
    entity; at most one entity may be present. Droplets bound for the same waste reservoir are
    exempt from each other while both are in the 3x3 box around it, so within a group only
    presences outside that box exclude each other. Returns the number of constraints added.
    """
    view, model, horizon = m.view, m.model, m.horizon
    drops = view.droplets
    nets = view.sub.nets
    wx_range, wy_range = _window_corners(view.width), _window_corners(view.height)

    # Waste groups: nets bound for the same waste reservoir.
    group_of: dict[int, Cell] = {}
    for n, net in enumerate(nets):
        if net.to_waste:
            group_of[n] = net.sink

    def windows_of(c: Cell) -> list[tuple[int, int]]:
        out = []
        for wx in (c[0] - 1, c[0]):
            if wx not in wx_range:
                continue
            for wy in (c[1] - 1, c[1]):
                if wy in wy_range:
                    out.append((wx, wy))
        return out

    # pres[(W, t)][(n, inside)] = list of x literals of net n in W at t; ``inside``: in the box
    # of the net's waste reservoir.
    pres: dict[tuple[tuple[int, int], int], dict[tuple[int, bool], list]] = {}
    for d, drop in enumerate(drops):
        n = drop.net_index
        box = group_of.get(n)
        for t in range(horizon + 1):
            for c, v in m.x[d][t].items():
                inside = box is not None and max(abs(c[0] - box[0]), abs(c[1] - box[1])) <= 1
                for win in windows_of(c):
                    pres.setdefault((win, t), {}).setdefault((n, inside), []).append(v)

    p_cache: dict[tuple, object] = {}

    def p_lit(win, t, key):
        k = (win, t, key)
        if k not in p_cache:
            lits = pres.get((win, t), {}).get(key)
            p_cache[k] = None if not lits else _or_lit(model, lits, f"p{key}_{win}_{t}")
        return p_cache[k]

    count = 0
    pairs = [(t, t + 1) for t in range(horizon)] if horizon > 0 else [(0, 0)]
    wins = {win for win, _ in pres}
    for i, win in enumerate(wins):
        if i % 64 == 0:
            _check_time(deadline_at)
        for t0, t1 in pairs:
            keys = set(pres.get((win, t0), {})) | set(pres.get((win, t1), {}))
            if len({n for n, _ in keys}) < 2:
                continue
            # q[key]: net n present in W (inside / outside its box) at t0 or t1.
            q = {}
            for key in keys:
                lits = [p for p in (p_lit(win, t0, key), p_lit(win, t1, key)) if p is not None]
                if t0 == t1:
                    lits = lits[:1]
                q[key] = _or_lit(model, lits, f"q{key}_{win}_{t0}")
            entities = []
            by_group: dict[Cell, list[tuple[int, bool]]] = {}
            for key in keys:
                g = group_of.get(key[0])
                if g is None:
                    entities.append(q[key])
                else:
                    by_group.setdefault(g, []).append(key)
            for g, gkeys in by_group.items():
                members = {n for n, _ in gkeys}
                if len(members) == 1:
                    entities.append(_or_lit(model, [q[k] for k in gkeys], f"g{g}_{win}_{t0}"))
                    continue
                entities.append(_or_lit(model, [q[k] for k in gkeys], f"g{g}_{win}_{t0}"))
                # Within a group, only a presence outside the box conflicts with another net.
                for ka in gkeys:
                    if ka[1]:
                        continue
                    for kb in gkeys:
                        if kb[0] != ka[0] and (kb[1] or kb[0] > ka[0]):
                            model.add_bool_or([q[ka].negated(), q[kb].negated()])
                            count += 1
            if len(entities) >= 2:
                model.add_at_most_one(entities)
                count += 1
    return count


# ---------------------------------------------------------------------------------------------
# Solving.


def _hint(m: _Model, hint: SubproblemSolution | None) -> None:
    """Add a solution hint from another router's routes (matched by net name and source)."""
    if hint is None or not hint.routed:
        return
    routes = {(r.net, tuple(r.source)): r for r in hint.droplets}
    for d, drop in enumerate(m.view.droplets):
        r = routes.get((drop.net.name, drop.source))
        if r is None:
            continue
        for t, layer in enumerate(m.x[d]):
            pos = tuple(r.at(t))
            for c, v in layer.items():
                m.model.add_hint(v, c == pos)


def _extract(m: _Model, solver: cp_model.CpSolver) -> list[DropletRoute]:
    routes = []
    for d, drop in enumerate(m.view.droplets):
        cells: list[Cell] = []
        for layer in m.x[d]:
            cell = next(c for c, v in layer.items() if solver.boolean_value(v))
            cells.append(cell)
            if cell == drop.sink:
                break
        routes.append(DropletRoute(drop.net.name, drop.source, drop.sink, cells))
    return routes


SOLVER_PARAMETERS: dict[str, object] = {"cp_model_presolve": False, "linearization_level": 0}
"""CP-SAT parameters of the feasibility solves (per latest arrival T). Measured
(``benchmarks/cpsat_optimum.py``): the presolve's probing costs seconds on these small, tightly
pruned models and finds little, and an LP relaxation does not help a pure feasibility model."""

CELLS_PARAMETERS: dict[str, object] = {"cp_model_presolve": True, "linearization_level": 2}
"""CP-SAT parameters of the used-cells minimisation: here the LP (with the level cuts of
:func:`_add_cells_objective`) gives the lower bound; the full-problem worker is ``max_lp``
(the ``default_lp`` worker of a 2-worker portfolio would not linearise the implications)."""


def _solver(time_limit: float, workers: int, seed: int, cells: bool = False) -> cp_model.CpSolver:
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = max(time_limit, 0.01)
    solver.parameters.num_workers = workers
    solver.parameters.random_seed = seed
    for key, value in (CELLS_PARAMETERS if cells else SOLVER_PARAMETERS).items():
        setattr(solver.parameters, key, value)
    if cells and workers > 1:
        solver.parameters.subsolvers.append("max_lp")
    return solver


@dataclass
class _Outcome:
    status: str
    routes: list[DropletRoute] | None
    bound: int | None
    cells: int | None = None
    cells_bound: int | None = None
    log: list[str] = field(default_factory=list)


def _solve_feasible(view, horizon, deadline_at, workers, seed, hint, cells=False) -> _Outcome:
    """Is there a routing with every droplet parked by ``horizon``? (optionally fewest cells)"""
    try:
        m = build_model(view, horizon, cells_objective=cells, deadline_at=deadline_at)
    except OutOfTime:
        return _Outcome("unknown", None, None, log=[f"T={horizon}: out of time building"])
    if m.empty:
        return _Outcome("infeasible", None, None, log=[m.empty])
    _hint(m, hint)
    solver = _solver(deadline_at - time.perf_counter(), workers, seed, cells)
    st = STATUS_NAMES[solver.solve(m.model)]
    out = _Outcome(st, _extract(m, solver) if st in ("optimal", "feasible") else None, None)
    if cells and out.routes is not None:
        out.cells = round(solver.objective_value)
        out.cells_bound = round(solver.best_objective_bound)
    out.log.append(f"T={horizon}: {st} ({solver.wall_time:.2f}s, {m.stats['x']} x-vars)")
    return out


def _deepening(view, lb, ub, deadline_at, workers, seed, hint, known=None) -> _Outcome:
    """Feasibility per latest arrival T = lb, lb+1, ..., ub; the first feasible T is optimal.

    ``known``: legal routes (checked by the validator) with latest arrival ``ub``, e.g. the
    hint; once every T below ``ub`` is proven infeasible they are optimal, with no solve at ub.
    """
    log: list[str] = []
    for t in range(lb, ub + 1):
        if t == ub and known is not None:
            log.append(f"T={t}: the hint (legal, checked by the validator)")
            return _Outcome("optimal", list(known), t, log=log)
        if time.perf_counter() >= deadline_at:
            log.append(f"T={t}: out of time")
            return _Outcome("unknown", None, t, log=log)
        out = _solve_feasible(view, t, deadline_at, workers, seed, hint)
        log += out.log
        if out.status == "infeasible":
            continue
        if out.routes is not None:
            return _Outcome("optimal", out.routes, t, log=log)
        return _Outcome("unknown", None, t, log=log)
    return _Outcome("infeasible", None, ub + 1, log=log)


def _direct(view, lb, ub, deadline_at, workers, seed, hint, known=None) -> _Outcome:
    """One model with horizon ``ub`` that minimises the latest arrival."""
    try:
        m = build_model(view, ub, latest_objective=True, deadline_at=deadline_at)
    except OutOfTime:
        return _Outcome("unknown", None, lb, log=[f"T<={ub}: out of time building"])
    if m.empty:
        return _Outcome("infeasible", None, ub + 1, log=[m.empty])
    _hint(m, hint)
    solver = _solver(deadline_at - time.perf_counter(), workers, seed)
    st = STATUS_NAMES[solver.solve(m.model)]
    log = [f"direct T<={ub}: {st} ({solver.wall_time:.2f}s, {m.stats['x']} x-vars)"]
    if st in ("optimal", "feasible"):
        bound = ub - round(solver.best_objective_bound) + 1
        return _Outcome(st, _extract(m, solver), max(bound, lb), log=log)
    if st == "infeasible":
        return _Outcome(st, None, ub + 1, log=log)
    obj_bound = solver.best_objective_bound
    bound = ub - round(obj_bound) + 1 if math.isfinite(obj_bound) else lb
    return _Outcome(st, None, max(lb, min(bound, ub)), log=log)


def solve_subproblem(
    problem: Problem,
    sub: Subproblem,
    *,
    time_limit: float = 10.0,
    horizon: int | None = None,
    objective: str = "latest",
    latest: int | None = None,
    workers: int = 2,
    seed: int = 0,
    hint: SubproblemSolution | None = None,
    strategy: str = "deepening",
) -> SubproblemSolution:
    """Route ``sub`` exactly: minimal latest arrival, then (``objective="cells"``) fewest cells.

    * ``horizon``: the last cycle considered (default: the view's, i.e. the timing constraint,
      or ``4 * (width + height)`` when it is loose); no solution beyond it is sought.
    * ``objective="latest"`` minimises the latest arrival T; ``"cells"`` then minimises the
      used cells (sources and sinks excluded, as the benchmarks count) with T fixed.
    * ``latest``: skip the first stage and take T <= ``latest`` as given (e.g. a known optimum).
    * ``time_limit``: seconds of wall time over all solves; ``workers``/``seed``: CP-SAT's.
    * ``hint``: a routed solution (e.g. from A*) used as a solution hint and an upper bound.
    * ``strategy``: ``"deepening"`` (feasibility per T from the lower bound up; measured faster)
      or ``"direct"`` (one model that minimises T).

    ``status`` is "optimal" (T, and with ``"cells"`` also the cells, proven minimal),
    "feasible" (a solution, not proven), "infeasible" (none within the horizon) or "unknown"
    (out of time without a solution). ``bound`` is the proven lower bound on T.
    """
    if objective not in ("latest", "cells"):
        raise ValueError(f"objective must be 'latest' or 'cells', not {objective!r}")
    if strategy not in ("deepening", "direct"):
        raise ValueError(f"strategy must be 'deepening' or 'direct', not {strategy!r}")
    start = time.perf_counter()
    cpu0 = time.process_time()
    deadline_at = start + time_limit
    view = TimeExpandedView(problem, sub, horizon)
    cap = view.horizon
    lb = lower_bound(problem, sub)

    def result(status, routes, bound, reason="") -> SubproblemSolution:
        sol = SubproblemSolution(
            index=sub.index,
            routed=routes is not None,
            droplets=routes or [],
            cpu_time=time.process_time() - cpu0,
            reason=reason,
            status=status,
            bound=bound,
        )
        return sol

    if lb is None:
        return result("infeasible", None, None, "some droplet cannot reach its sink at all")
    if latest is not None:
        cap = min(cap, latest)
    if lb > cap:
        return result("infeasible", None, lb, f"a droplet needs {lb} cycles; the horizon is {cap}")
    ub = cap
    hint_fits = hint is not None and hint.routed and lb <= hint.latest_arrival <= cap
    known = None
    if hint_fits:
        ub = hint.latest_arrival
        if not validate_subproblem(problem, sub, hint.droplets):
            known = hint.droplets

    if latest is not None and objective == "cells":
        out = _Outcome("optimal", None, None)
        t_opt, t_status, t_bound = latest, "given", None
    else:
        run = _deepening if strategy == "deepening" else _direct
        out = run(view, lb, ub, deadline_at, workers, seed, hint, known)
        if out.routes is None and ub < cap and out.status == "infeasible":
            # Nothing up to the hint's latest arrival: the hint breaks a rule. Search on.
            more = run(view, ub + 1, cap, deadline_at, workers, seed, None)
            more.log = [*out.log, "the hint is not a legal routing", *more.log]
            out = more
        reason = "; ".join(out.log)
        if out.routes is None and out.status == "unknown" and known is not None:
            # Out of time, but the hint is a legal routing: better than nothing, and honest.
            log = [*out.log, "out of time: returned the hint (checked by the validator)"]
            out = _Outcome("feasible", list(known), out.bound, log=log)
            reason = "; ".join(out.log)
        if out.routes is None:
            if out.status == "infeasible":
                reason = f"no routing with latest arrival <= {cap}: " + reason
            return result(out.status, None, out.bound, reason)
        if objective == "latest":
            return result(out.status, out.routes, out.bound, reason)
        t_opt = max(r.arrival for r in out.routes)
        t_status, t_bound = out.status, out.bound
        hint = SubproblemSolution(sub.index, True, out.routes)

    cells_out = _solve_feasible(view, t_opt, deadline_at, workers, seed, hint, cells=True)
    log = [*out.log, *(f"cells {s}" for s in cells_out.log)]
    if cells_out.routes is None:
        if t_status == "given":
            return result(cells_out.status, None, None, "; ".join(log))
        return result("feasible", out.routes, t_bound, "; ".join(log))
    proven = cells_out.status == "optimal" and t_status in ("optimal", "given")
    status = "optimal" if proven else "feasible"
    log.append(f"cells {cells_out.cells} (bound {cells_out.cells_bound})")
    return result(status, cells_out.routes, t_bound, "; ".join(log))
