"""Scheduling and binding of a sequencing graph: lower bounds, list scheduler, CP-SAT.

Time is in whole seconds. An operation runs ``[start, end)`` on one resource: a reservoir
of its fluid (DISPENSE, ``arch.dispense_s``), a module site (MIX, SPLIT, DILUTE, DETECT,
HEAT: the node's duration) or an output port (OUTPUT: it ends when its droplet arrives;
a port absorbs any number of droplets, as a waste reservoir does, so an output holds
nothing). A droplet
waits where it was made, so every operation *holds* its resource until its last droplet
has left (``hold`` = the latest start of its consumers); a consumer may run on the site
its producer holds (the droplet stays).

>>> from dmfb.formats.bioassay_json import load_assay, load_architecture
>>> a, arch = load_assay("pcr"), load_architecture("pcr")
>>> lower_bounds(a, arch)["critical_path"], list_schedule(a, arch).makespan
(11, 11)
>>> s = cpsat_schedule(a, arch)
>>> s.makespan, s.status, s.lower_bound
(11, 'optimal', 11)
"""

from __future__ import annotations

import math
import time

from dmfb.bioassay import (
    DISPENSE,
    OUTPUT,
    SITE_KINDS,
    Architecture,
    Assay,
    Schedule,
    Slot,
)
from dmfb.errors import InputError
from dmfb.model import Cell

__all__ = ["bind", "candidates", "cpsat_schedule", "durations", "list_schedule", "lower_bounds"]


def durations(assay: Assay, arch: Architecture) -> dict[str, int]:
    """The run time of each operation on ``arch`` (seconds)."""
    out = {}
    for op in assay.ops():
        if op.kind == DISPENSE:
            out[op.id] = arch.dispense_s
        elif op.kind == OUTPUT:
            out[op.id] = 0
        else:
            out[op.id] = op.duration
    return out


def candidates(assay: Assay, arch: Architecture) -> dict[str, list[str]]:
    """The resources (reservoir or site names) each operation may be bound to."""
    out = {}
    for op in assay.ops():
        if op.kind == DISPENSE:
            out[op.id] = [r.name for r in arch.inputs(op.fluid)]
        elif op.kind == OUTPUT:
            out[op.id] = [r.name for r in arch.outputs()]
        else:
            out[op.id] = [s.name for s in arch.sites_for(op.kind)]
        if not out[op.id]:
            raise InputError(f"assay {assay.name}: node {op.id} ({op.kind}) has no resource "
                             f"on architecture {arch.name}")
    return out


def _heads_tails(assay: Assay, d: dict[str, int]) -> tuple[dict[str, int], dict[str, int]]:
    order = [op.id for op in assay.topological()]
    head: dict[str, int] = {}
    for n in order:
        head[n] = max((head[p] + d[p] for p in assay.parents(n)), default=0)
    tail: dict[str, int] = {}
    for n in reversed(order):
        tail[n] = max((d[c] + tail[c] for c in assay.children(n)), default=0)
    return head, tail


def lower_bounds(assay: Assay, arch: Architecture) -> dict[str, int]:
    """Lower bounds on the makespan: ``critical_path``, ``reservoirs``, ``sites`` and their
    maximum ``best``."""
    d = durations(assay, arch)
    head, tail = _heads_tails(assay, d)
    ops = assay.ops()
    cp = max((head[o.id] + d[o.id] + tail[o.id] for o in ops), default=0)
    res = 0
    for fluid in sorted({o.fluid for o in ops if o.kind == DISPENSE}):
        tails = sorted((tail[o.id] for o in ops if o.kind == DISPENSE and o.fluid == fluid),
                       reverse=True)
        m = max(1, len(arch.inputs(fluid)))
        # The j-th dispense to finish ends no earlier than ceil(j/m) dispense times.
        res = max(res, max(math.ceil(j / m) * arch.dispense_s + t
                           for j, t in enumerate(tails, start=1)))
    site_bound = 0
    groups = {"all": [o for o in ops if o.kind in SITE_KINDS]}
    groups["detect"] = [o for o in ops if o.kind == "DETECT"]
    groups["heat"] = [o for o in ops if o.kind == "HEAT"]
    sizes = {"all": len(arch.sites), "detect": len(arch.sites_for("DETECT")),
             "heat": len(arch.sites_for("HEAT"))}
    for g, members in groups.items():
        if members and sizes[g]:
            work = sum(d[o.id] for o in members)
            site_bound = max(site_bound, min(head[o.id] for o in members)
                             + math.ceil(work / sizes[g]) + min(tail[o.id] for o in members))
    bounds = {"critical_path": cp, "reservoirs": res, "sites": site_bound}
    bounds["best"] = max(bounds.values())
    return bounds


def _cells(arch: Architecture) -> dict[str, Cell]:
    out = {r.name: arch.port(r) for r in arch.reservoirs}
    out.update({s.name: s.io for s in arch.sites})
    return out


def _gap(a, b) -> int:
    """The Chebyshev distance between the nearest cells of two rectangles."""
    return max(max(0, b.x1 - a.x2, a.x1 - b.x2), max(0, b.y1 - a.y2, a.y1 - b.y2))


def _dist(a: Cell, b: Cell) -> int:
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


def list_schedule(assay: Assay, arch: Architecture) -> Schedule:
    """The resource-constrained list schedule (priority: longest path to the end).

    Dispenses run just in time for their consumer; a consumer prefers the site its
    producer holds, then the free site nearest to its producers.
    """
    cpu0 = time.process_time()
    assay.check(arch)
    d = durations(assay, arch)
    cand = candidates(assay, arch)
    head, tail = _heads_tails(assay, d)
    cells = _cells(arch)
    topo = {op.id: i for i, op in enumerate(assay.topological())}
    kind = {op.id: op.kind for op in assay.ops()}
    slots: dict[str, Slot] = {}
    holders: dict[str, set[str]] = {r: set() for r in cells}
    busy: dict[str, list[tuple[int, int]]] = {r.name: [] for r in arch.reservoirs}
    started_children: dict[str, int] = {n: 0 for n in kind}
    todo = sorted((n for n in kind if kind[n] != DISPENSE),
                  key=lambda n: (-(tail[n] + d[n]), topo[n]))
    limit = sum(d.values()) * 4 + 10 * len(kind) + 100
    t = 0
    while todo:
        if t > limit:
            raise InputError(f"assay {assay.name}: the list scheduler found no schedule on "
                             f"{arch.name} (resources deadlocked)")
        for n in list(todo):
            ps = assay.parents(n)
            inner = [p for p in ps if kind[p] != DISPENSE]
            if any(p not in slots or slots[p].end > t for p in inner):
                continue
            if len(inner) < len(ps) and t < arch.dispense_s:
                continue
            near = [cells[slots[p].resource] for p in inner]

            def usable(r: str, inner: list[str] = inner, t: int = t) -> bool:
                for h in holders[r]:
                    if h not in inner or slots[h].end > t:
                        return False
                    if started_children[h] != len(assay.children(h)) - 1:
                        return False
                return True

            opts = cand[n] if kind[n] == OUTPUT else [r for r in cand[n] if usable(r)]
            if not opts:
                continue
            res = min(opts, key=lambda r: (0 if holders[r] else 1,
                                           sum(_dist(c, cells[r]) for c in near),
                                           cand[n].index(r)))
            picks: dict[str, str] = {}
            ok = True
            for p in ps:
                if kind[p] != DISPENSE:
                    continue
                free = [r for r in cand[p] if r not in picks.values()
                        and not any(a < t and t - d[p] < b for a, b in busy[r])]
                if not free:
                    ok = False
                    break
                picks[p] = min(free, key=lambda r: (_dist(cells[r], cells[res]),
                                                    cand[p].index(r)))
            if not ok:
                continue
            for p, r in picks.items():
                slots[p] = Slot(p, t - d[p], t, t, r)
                busy[r].append((t - d[p], t))
            for p in inner:
                started_children[p] += 1
                if started_children[p] == len(assay.children(p)):
                    slots[p].hold = t
                    holders[slots[p].resource].discard(p)
            if kind[n] == OUTPUT:
                slots[n] = Slot(n, t, t, t, res)
            else:
                slots[n] = Slot(n, t, t + d[n], t + d[n], res)
                holders[res].add(n)
            todo.remove(n)
        t += 1
    bounds = lower_bounds(assay, arch)
    order = {op.id: i for i, op in enumerate(assay.ops())}
    slots = dict(sorted(slots.items(), key=lambda kv: order[kv[0]]))
    status = "optimal" if max(v.end for v in slots.values()) <= bounds["best"] else "heuristic"
    return Schedule(assay.name, arch.name, slots, method="list", status=status,
                    lower_bound=bounds["best"], bounds=bounds,
                    cpu_time=time.process_time() - cpu0)


def _groups(arch: Architecture, cand: dict[str, list[str]]) -> dict[str, tuple[str, ...]] | None:
    """Resource classes (identical resources) per operation, or None when an operation may
    use resources of different classes (then the model binds each operation explicitly)."""
    sig = {r.name: ("res", r.kind, r.fluid) if r.kind == "input" else ("out",)
           for r in arch.reservoirs}
    sig.update({t.name: ("site", t.detector, t.heater) for t in arch.sites})
    classes: dict[tuple, tuple[str, ...]] = {}
    for name, key in sig.items():
        classes[key] = (*classes.get(key, ()), name)
    out = {}
    for n, rs in cand.items():
        keys = {sig[r] for r in rs}
        if len(keys) != 1:
            return None
        cls = classes[keys.pop()]
        if set(cls) != set(rs):
            return None
        out[n] = cls
    return out


def bind(assay: Assay, arch: Architecture, start: dict[str, int], hold: dict[str, int],
         cand: dict[str, list[str]], crowd: int = 0) -> dict[str, str]:
    """Bind each operation to one of its resources, given start and hold times.

    Greedy interval colouring by start time (never fails when no more operations overlap
    than a class has resources): a site operation prefers the site its producer leaves
    as it starts, then one that no other operation's droplet leaves as it starts (the
    two transfers would cross at its port), then the free site nearest its producers; a
    dispense prefers the reservoir nearest its consumer's site; outputs share their port.
    ``crowd`` adds that many cells of distance for each busy site whose segregation ring
    touches the candidate's (keeps lanes open).
    """
    cells = _cells(arch)
    rects = {t.name: t.rect for t in arch.sites}

    def busy_near(r: str, a: int, b: int) -> int:
        if r not in rects or not crowd:
            return 0
        return sum(1 for q, ivs in last.items() if q != r and q in rects
                   and _gap(rects[q], rects[r]) <= 2
                   and any(a2 < b and a < b2 for a2, b2, _ in ivs))
    kind = {op.id: op.kind for op in assay.ops()}
    topo = {op.id: i for i, op in enumerate(assay.topological())}
    chosen: dict[str, str] = {}
    last: dict[str, list[tuple[int, int, str]]] = {r: [] for r in cells}

    def swap(r: str, n: str, a: int) -> int:
        if r not in rects:
            return 0
        return int(any(b2 == a and n not in assay.children(q) for _, b2, q in last[r]))

    def free(r: str, a: int, b: int) -> bool:
        return all(b2 <= a or b <= a2 for a2, b2, _ in last[r])

    phases = [[n for n in kind if kind[n] != DISPENSE], [n for n in kind if kind[n] == DISPENSE]]
    for group in phases:
        def chained(n: str) -> int:
            """0 if a producer of ``n`` leaves its site as ``n`` starts (it may stay)."""
            return 0 if any(kind[p] != DISPENSE and hold[p] == start[n]
                            and len(assay.children(p)) == 1 for p in assay.parents(n)) else 1

        for n in sorted(group, key=lambda n: (start[n], chained(n), topo[n])):
            a, b = start[n], max(hold[n], start[n] + 1)
            # An output port absorbs droplets: any number of outputs may share it.
            opts = [r for r in cand[n] if kind[n] == OUTPUT or free(r, a, b)]
            if not opts:
                raise InputError(f"assay {assay.name}: no free resource for node {n} at "
                                 f"{a} s (the schedule overbooks its resources)")
            if kind[n] == DISPENSE:
                near = [cells[chosen[c]] for c in assay.children(n)]
                held = set()
            else:
                inner = [p for p in assay.parents(n) if kind[p] != DISPENSE]
                near = [cells[chosen[p]] for p in inner]
                # A fresh droplet comes from its fluid's reservoir (the nearest, if several).
                near += [min((cells[r] for r in cand[p]), key=lambda c: _dist(c, cells[r0]))
                         for p in assay.parents(n) if kind[p] == DISPENSE
                         for r0 in [cand[n][0]]]
                held = {chosen[p] for p in inner if hold[p] == a}
            # A site whose droplet leaves for elsewhere as this operation starts makes the two
            # transfers cross at its port: taken only when no other site is free.
            r = min(opts, key=lambda r: (0 if r in held else 1,
                                         swap(r, n, a),
                                         sum(_dist(c, cells[r]) for c in near)
                                         + crowd * busy_near(r, a, b),
                                         cand[n].index(r)))
            chosen[n] = r
            if kind[n] != OUTPUT:
                last[r].append((a, b, n))
    return chosen


def cpsat_schedule(assay: Assay, arch: Architecture, *, max_time: float = 3.0,
                   workers: int = 1, seed: int = 0, wait_pass: bool = True,
                   step_weight: int = 10, crowd: int = 0) -> Schedule:
    """The CP-SAT schedule of minimum makespan (``optimal`` when proven), then bound.

    Identical resources (the sites of one kind, the reservoirs of one fluid) form one
    cumulative resource, which removes their symmetry; :func:`bind`
    colours the result. ``max_time`` is CP-SAT's *deterministic* time budget (work units,
    not seconds), so the result depends only on the inputs and ``seed``. A second pass
    with the makespan fixed minimises the total time droplets wait before their consumers
    start (less parking) plus ``step_weight`` per boundary at which droplets move (fewer
    routing steps). The list schedule is the hint and the fallback.
    """
    cpu0 = time.process_time()
    base = list_schedule(assay, arch)
    bounds = dict(base.bounds)
    proven = base.makespan <= bounds["best"]
    if proven and not wait_pass:
        base.method, base.status = "cpsat", "optimal"
        base.cpu_time = time.process_time() - cpu0
        return base
    from ortools.sat.python import cp_model

    d = durations(assay, arch)
    cand = candidates(assay, arch)
    groups = _groups(arch, cand)
    head, tail = _heads_tails(assay, d)
    horizon = base.makespan
    kind = {op.id: op.kind for op in assay.ops()}
    m = cp_model.CpModel()
    s, h, x = {}, {}, {}
    per_res: dict[object, list] = {}
    for n in kind:
        s[n] = m.NewIntVar(head[n], horizon - d[n] - tail[n], f"s{n}")
    mk = m.NewIntVar(bounds["best"], horizon, "makespan")
    for n in kind:
        for c in assay.children(n):
            m.Add(s[c] >= s[n] + d[n])
        m.Add(mk >= s[n] + d[n])
        if kind[n] == OUTPUT:
            h[n] = s[n]  # a port absorbs any number of droplets: no resource to hold
            for r in cand[n]:
                x[n, r] = m.NewConstant(1 if r == base.slots[n].resource else 0)
            continue
        h[n] = m.NewIntVar(head[n] + d[n], horizon, f"h{n}")
        m.AddMaxEquality(h[n], [s[c] for c in assay.children(n)])
        size = m.NewIntVar(max(1, d[n]), horizon + 1, f"z{n}")
        m.Add(size == h[n] - s[n])
        if groups is not None:
            iv = m.NewIntervalVar(s[n], size, h[n], f"i{n}")
            per_res.setdefault(groups[n], []).append(iv)
            continue
        lits = []
        for r in cand[n]:
            lit = m.NewConstant(1) if len(cand[n]) == 1 else m.NewBoolVar(f"x{n}_{r}")
            x[n, r] = lit
            lits.append(lit)
            per_res.setdefault(r, []).append(m.NewOptionalIntervalVar(s[n], size, h[n], lit,
                                                                      f"i{n}_{r}"))
        if len(lits) > 1:
            m.AddExactlyOne(lits)
            for r in cand[n]:
                m.AddHint(x[n, r], 1 if r == base.slots[n].resource else 0)
    for key, ivs in per_res.items():
        cap = len(key) if isinstance(key, tuple) else 1
        if cap == 1:
            m.AddNoOverlap(ivs)
        elif len(ivs) > cap:
            m.AddCumulative(ivs, [1] * len(ivs), cap)
    for n, sl in base.slots.items():
        m.AddHint(s[n], sl.start)
    m.Minimize(mk)

    def solver_for(budget: float, prove: bool = False):
        solver = cp_model.CpSolver()
        solver.parameters.max_deterministic_time = budget
        solver.parameters.num_workers = workers
        solver.parameters.random_seed = seed
        solver.parameters.max_memory_in_mb = 2000
        if prove:
            # Measured on the bundled assays: timetable edge finding, the overload checker
            # and the LP relaxation of the cumulatives prove IVD(4,4) (22 s) and Protein
            # (83 s) optimal within budget 3 for seeds 0-7 (without the overload checker
            # Protein's proof took 0.6-6 s by seed and failed for seed 4; with the
            # defaults neither is proven). The second pass keeps the defaults: with these
            # its aligned schedules routed worse.
            solver.parameters.use_timetable_edge_finding_in_cumulative = True
            solver.parameters.use_overload_checker_in_cumulative = True
            solver.parameters.linearization_level = 2
        return solver

    if proven:
        status, best, lb = "optimal", base.makespan, base.makespan
        values = {n: v.start for n, v in base.slots.items()}
        chosen = ({n: v.resource for n, v in base.slots.items()} if groups is None else None)
    else:
        solver = solver_for(max_time, prove=True)
        code = solver.Solve(m)
        if code not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
            base.method, base.status = "cpsat", "unknown"
            base.cpu_time = time.process_time() - cpu0
            return base
        status = "optimal" if code == cp_model.OPTIMAL else "feasible"
        best = int(solver.Value(mk))
        lb = max(bounds["best"], int(solver.BestObjectiveBound()))
        values = {n: int(solver.Value(s[n])) for n in kind}
        chosen = ({n: next(r for r in cand[n] if solver.BooleanValue(x[n, r])) for n in kind}
                  if groups is None else None)
    if wait_pass:
        m.Add(mk <= best)
        m.ClearHints()
        for n in kind:
            m.AddHint(s[n], values[n])
        # Droplets move only at boundaries where some operation starts: fewer such
        # boundaries, fewer routing steps (a step costs its *latest* arrival).
        step = {t: m.NewBoolVar(f"b{t}") for t in range(horizon + 1)}
        for n in kind:
            if kind[n] == DISPENSE:
                continue
            lo, hi = head[n], horizon - d[n] - tail[n]
            at = {t: m.NewBoolVar(f"a{n}_{t}") for t in range(lo, hi + 1)}
            m.AddExactlyOne(at.values())
            m.Add(s[n] == sum(t * v for t, v in at.items()))
            for t, v in at.items():
                m.AddImplication(v, step[t])
                m.AddHint(v, 1 if t == values[n] else 0)
        m.Minimize(step_weight * sum(step.values())
                   + sum(h[n] - s[n] - d[n] for n in kind if kind[n] != OUTPUT))
        solver2 = solver_for(max_time / 2)
        if solver2.Solve(m) in (cp_model.OPTIMAL, cp_model.FEASIBLE):
            values = {n: int(solver2.Value(s[n])) for n in kind}
            if groups is None:
                chosen = {n: next(r for r in cand[n] if solver2.BooleanValue(x[n, r]))
                          for n in kind}
    holds = {n: values[n] if kind[n] == OUTPUT else max(values[c] for c in
                                                             assay.children(n)) for n in kind}
    if chosen is None:
        chosen = bind(assay, arch, values, holds, cand, crowd)
    slots = {n: Slot(n, values[n], values[n] + d[n], holds[n], chosen[n]) for n in kind}
    bounds["cpsat"] = lb
    return Schedule(assay.name, arch.name, slots, method="cpsat", status=status,
                    lower_bound=best if status == "optimal" else lb, bounds=bounds,
                    cpu_time=time.process_time() - cpu0)
