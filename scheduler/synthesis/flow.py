"""From a schedule to routes and electrode signals: placement, routing steps, actuation.

* :func:`place`: the cell each droplet leaves from and arrives at (site ports, reservoirs);
* :func:`routing_steps`: one routing subproblem per schedule boundary where droplets move:
  a consumer's inputs become one net (3-pin when two droplets merge), a waiting droplet a
  net that stays put (so others keep clear of it), running modules with their segregation
  ring become blockages;
* :func:`build_actuation`: the whole run, cycle by cycle: each boundary's routing phase,
  then each second's operation phase (a mixer's droplet circles its site's 2 x w loop, a
  split pulls the droplet apart along the middle row, detection holds it still).

>>> from dmfb.formats.bioassay_json import load_assay, load_architecture
>>> from scheduler.synthesis.schedule import list_schedule
>>> a, arch = load_assay("pcr"), load_architecture("pcr")
>>> steps = routing_steps(a, arch, list_schedule(a, arch))
>>> [t for t, _ in steps], [len(sub.nets) for _, sub in steps]
([2, 5, 8, 11], [4, 2, 1, 1])
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from dmfb.actuation import Actuation
from dmfb.bioassay import (
    DETECT,
    DILUTE,
    DISPENSE,
    HEAT,
    MIX,
    OUTPUT,
    SPLIT,
    Architecture,
    Assay,
    Schedule,
    Site,
)
from dmfb.model import WASTE, Cell, Net, Rect, Solution, Subproblem

__all__ = ["build_actuation", "motion", "place", "routing_steps"]

Edge = tuple[str, str]


def place(assay: Assay, arch: Architecture, schedule: Schedule
          ) -> tuple[dict[Edge, Cell], dict[str, Cell]]:
    """``(out_cell per edge, in_cell per operation)`` for the bound resources.

    A site takes droplets in at its ``io`` cell; of a split's two droplets the one that
    leaves the site first is at ``io``, the other at ``io2`` (two cells further in).
    """
    sites = {s.name: s for s in arch.sites}
    ports = {r.name: arch.port(r) for r in arch.reservoirs}
    topo = {op.id: i for i, op in enumerate(assay.topological())}
    out: dict[Edge, Cell] = {}
    inn: dict[str, Cell] = {}
    sl = schedule.slots
    for op in assay.ops():
        res = sl[op.id].resource
        # A split's droplet that leaves the site takes the port, the first to leave first;
        # one whose consumer runs on this site waits further in (else it would block the
        # way out).
        kids = sorted(assay.children(op.id), key=lambda c: (sl[c].resource == res,
                                                            sl[c].start, topo[c]))
        if op.kind in (DISPENSE, OUTPUT):
            inn[op.id] = ports[res]
            for c in kids:
                out[op.id, c] = ports[res]
        else:
            site = sites[res]
            inn[op.id] = site.io
            for k, c in enumerate(kids):
                out[op.id, c] = site.io if k == 0 else site.io2
    return out, inn


def _name(op: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "_-." else "_" for ch in op)


def routing_steps(assay: Assay, arch: Architecture, schedule: Schedule
                  ) -> list[tuple[int, Subproblem]]:
    """``(time, subproblem)`` for every boundary at which some droplet moves, in order."""
    out_cell, in_cell = place(assay, arch, schedule)
    sl = schedule.slots
    sites = {s.name: s for s in arch.sites}
    kind = {op.id: op.kind for op in assay.ops()}
    times = sorted({v.start for v in sl.values()} | {v.end for v in sl.values()})
    steps = []
    for t in times:
        moving: dict[str, list[Edge]] = {}
        waiting: list[Edge] = []
        for p, c in assay.graph.edges:
            if sl[p].end <= t <= sl[c].start:
                if sl[c].start == t:
                    moving.setdefault(c, []).append((p, c))
                else:
                    waiting.append((p, c))
        if not moving:
            continue
        nets = []
        for c in sorted(moving, key=lambda c: list(kind).index(c)):
            edges = moving[c]
            # An output port absorbs droplets like a waste reservoir: the classic format's
            # shared sink W, which several droplets of one step may reach.
            sink_name = WASTE if kind[c] == OUTPUT else f"in_{_name(c)}"
            nets.append(Net(f"to_{_name(c)}", tuple(out_cell[e] for e in edges), in_cell[c],
                            tuple(f"from_{_name(e[0])}" for e in edges), sink_name))
        for p, c in waiting:
            cell = out_cell[p, c]
            nets.append(Net(f"wait_{_name(p)}_{_name(c)}", (cell,), cell,
                            (f"at_{_name(p)}",), f"at_{_name(p)}"))
        blocks = []
        for n, v in sl.items():
            if kind[n] not in (DISPENSE, OUTPUT) and v.start < t < v.end:
                r = sites[v.resource].ring(arch.width, arch.height)
                blocks.append(Rect(r.x1, r.y1, r.x2, r.y2, f"{v.resource}_{_name(n)}"))
        steps.append((t, Subproblem(len(steps) + 1, tuple(blocks), tuple(nets))))
    return steps


def motion(kind: str, site: Site, rows: int) -> list[list[Cell]]:
    """The droplet cells after each of ``rows`` cycles of an operation on ``site``."""
    io, io2 = site.io, site.io2
    step = site.inward
    mid = (io[0] + step, io[1])
    r = site.rect
    w = r.x2 - r.x1 + 1
    yb = io[1] + 1 if io[1] + 1 <= r.y2 else io[1] - 1
    xs = [io[0] + step * k for k in range(w)]
    loop = ([(x, io[1]) for x in xs[1:]] + [(x, yb) for x in reversed(xs)] + [io])

    def mixing(n: int) -> list[list[Cell]]:
        laps = n // len(loop)
        return [[c] for c in loop * laps] + [[io]] * (n - laps * len(loop))

    if kind == MIX:
        return mixing(rows)
    if kind == DILUTE:
        return mixing(rows - 2) + [[mid], [io, io2]]
    if kind == SPLIT:
        return [[mid], [io, io2]] + [[io, io2]] * (rows - 2)
    if kind in (DETECT, HEAT):
        return [[io]] * rows
    raise ValueError(f"no motion for {kind}")


def build_actuation(assay: Assay, arch: Architecture, schedule: Schedule,
                    steps: Iterable[tuple[int, Subproblem]], solution: Solution) -> Actuation:
    """The actuation of the whole run: routing phases and operation phases, in time order."""
    out_cell, _ = place(assay, arch, schedule)
    sl = schedule.slots
    sites = {s.name: s for s in arch.sites}
    kind = {op.id: op.kind for op in assay.ops()}
    clock = arch.clock_hz
    routed = {s.index: s for s in solution.subproblems}
    by_time = {t: sub for t, sub in steps}
    moves = {n: motion(kind[n], sites[v.resource], (v.end - v.start) * clock)
             for n, v in sl.items() if kind[n] not in (DISPENSE, OUTPUT)}
    rows: list[list[Cell]] = []
    dispenses: list[tuple[int, Cell]] = []
    outputs: list[tuple[int, Cell]] = []
    phases: list[tuple[int, int, str]] = []
    makespan = schedule.makespan

    def running_at(t: int) -> list[Cell]:
        cells: list[Cell] = []
        for n, mv in moves.items():
            v = sl[n]
            if v.start < t < v.end:
                cells += mv[(t - v.start) * clock - 1]
        return cells

    for t in range(makespan + 1):
        for n, v in sl.items():
            if kind[n] == DISPENSE and v.end == t:
                dispenses.append((len(rows), out_cell[n, assay.children(n)[0]]))
        if t in by_time:
            sub = by_time[t]
            sol = routed[sub.index]
            length = max((d.arrival for d in sol.droplets), default=0)
            held = running_at(t)
            first = len(rows)
            # A droplet leaves through its output port the cycle after it reaches it.
            drains = {n.name for n in sub.nets if n.to_waste}
            gone = [d for d in sol.droplets if d.net in drains]
            for k in range(1, length + 1):
                rows.append(sorted({d.at(k) for d in sol.droplets
                                    if not (d.net in drains and d.arrival < k)} | set(held)))
            phases.append((first, length, f"route t={t} subproblem={sub.index}"))
            outputs += sorted((first + d.arrival, d.sink) for d in gone)
        if t == makespan:
            break
        first = len(rows)
        waiting = [out_cell[p, c] for p, c in assay.graph.edges
                   if sl[p].end <= t < sl[c].start]
        for k in range(clock):
            cells = set(waiting)
            for n, mv in moves.items():
                v = sl[n]
                if v.start <= t < v.end:
                    cells.update(mv[(t - v.start) * clock + k])
            rows.append(sorted(cells))
        phases.append((first, clock, f"operate t={t}"))
    rows.append([])  # the outputs of the last boundary leave before this empty cycle
    on = np.zeros((len(rows), arch.height, arch.width), dtype=np.uint8)
    for k, cells in enumerate(rows):
        for x, y in cells:
            on[k, y, x] = 1
    return Actuation(arch.width, arch.height, on, dispenses, outputs, phases, clock)

