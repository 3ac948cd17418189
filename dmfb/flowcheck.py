"""An independent judge of a whole synthesis: schedule, binding, routing and actuation.

It knows the domain (:mod:`dmfb.bioassay`, :mod:`dmfb.model`), the routing validator
(:mod:`dmfb.validate`) and the replay (:mod:`dmfb.actuation`), never the synthesizer, and
returns every broken rule as one line (an empty list means the flow is accepted):

* **schedule**: durations, dependencies, each operation on a resource that can run it
  (its fluid's reservoir, a detector site, an output port), no two operations holding a
  reservoir or site at once (held from an operation's start until its last droplet
  leaves; an output port absorbs any number of droplets), active sites a segregation
  ring apart;
* **routing**: one subproblem per boundary where droplets move; each consumer's net ends at
  its site port (or output port) and starts where its producers left the droplets;
  waiting droplets stay put; running modules plus ring are blockages; the routes pass
  :func:`dmfb.validate.validate` within each step's timing constraint (a droplet that
  reaches an output port, the classic format's shared sink ``W``, leaves the chip the
  cycle after);
* **actuation**: the replay has no errors and, cycle by cycle, moves the droplets exactly
  along the routes; between routing phases droplets stay on sites that hold them or on
  ports; the only droplets that touch are two that a net merges; all leave by the end.

>>> check_flow.__name__
'check_flow'
"""

from __future__ import annotations

from dmfb.actuation import Actuation, replay
from dmfb.bioassay import DETECT, DISPENSE, HEAT, OUTPUT, Architecture, Assay, Schedule
from dmfb.model import Cell, Problem, Rect, Solution

__all__ = ["check_flow"]


def _cheb(a: Rect, b: Rect) -> int:
    return max(max(0, b.x1 - a.x2, a.x1 - b.x2), max(0, b.y1 - a.y2, a.y1 - b.y2))


def check_flow(assay: Assay, arch: Architecture, schedule: Schedule, problem: Problem,
               solution: Solution, times: list[int], actuation: Actuation | None,
               deadlines: list[int] | None = None) -> list[str]:
    """Every violation of the flow rules (see the module docstring), as text."""
    out: list[str] = []
    out += _check_schedule(assay, arch, schedule)
    if out:
        return out
    out += _check_routing(assay, arch, schedule, problem, solution, times, deadlines)
    if actuation is not None and not out:
        out += _check_actuation(assay, arch, schedule, problem, solution, times, actuation)
    elif actuation is None:
        out.append("actuation: none was produced")
    return out


def _hold(assay: Assay, schedule: Schedule, n: str) -> int:
    v = schedule.slots[n]
    if assay.op(n).kind == OUTPUT:
        return v.start  # a port absorbs droplets (any number, as a waste reservoir does)
    return max([v.end] + [schedule.slots[c].start for c in assay.children(n)])


def _check_schedule(assay: Assay, arch: Architecture, schedule: Schedule) -> list[str]:
    out = []
    sl = schedule.slots
    res = {r.name: r for r in arch.reservoirs}
    sites = {s.name: s for s in arch.sites}
    for op in assay.ops():
        if op.id not in sl:
            out.append(f"schedule: node {op.id} is not scheduled")
            continue
        v = sl[op.id]
        want = {DISPENSE: arch.dispense_s, OUTPUT: 0}.get(op.kind, op.duration)
        if v.end - v.start != want or v.start < 0:
            out.append(f"schedule: node {op.id} runs {v.start}..{v.end}, expected {want} s")
        r = v.resource
        if op.kind == DISPENSE:
            ok = r in res and res[r].kind == "input" and res[r].fluid == op.fluid
        elif op.kind == OUTPUT:
            ok = r in res and res[r].kind in ("output", "waste")
        elif op.kind == DETECT:
            ok = r in sites and sites[r].detector
        elif op.kind == HEAT:
            ok = r in sites and sites[r].heater
        else:
            ok = r in sites
        if not ok:
            out.append(f"schedule: node {op.id} ({op.kind}) cannot run on {r!r}")
    if out:
        return out
    for p, c in assay.graph.edges:
        if sl[c].start < sl[p].end:
            out.append(f"schedule: node {c} starts at {sl[c].start} before its input from "
                       f"{p} is ready at {sl[p].end}")
    held: dict[str, list[tuple[int, int, str]]] = {}
    for n, v in sl.items():
        if assay.op(n).kind != OUTPUT:
            held.setdefault(v.resource, []).append((v.start, _hold(assay, schedule, n), n))
    for r, ivs in held.items():
        ivs.sort()
        for (a1, b1, n1), (a2, b2, n2) in zip(ivs, ivs[1:], strict=False):
            if a2 < b1:
                out.append(f"schedule: {n1} ({a1}..{b1}) and {n2} ({a2}..{b2}) hold {r} at "
                           "the same time")
    site_ivs = [(iv, sites[r]) for r, ivs in held.items() if r in sites for iv in ivs]
    for i, ((a1, b1, n1), s1) in enumerate(site_ivs):
        for (a2, b2, n2), s2 in site_ivs[i + 1:]:
            if s1.name != s2.name and a1 < b2 and a2 < b1 and _cheb(s1.rect, s2.rect) < 2:
                out.append(f"schedule: {n1} on {s1.name} and {n2} on {s2.name} overlap with "
                           "their segregation rings")
    if schedule.makespan != max((v.end for v in sl.values()), default=0):
        out.append("schedule: the makespan is not the latest end")
    return out


def _where(arch: Architecture, schedule: Schedule, n: str) -> Rect:
    """The cells where the droplets of operation ``n`` may be (site rect or port cell)."""
    r = schedule.slots[n].resource
    for s in arch.sites:
        if s.name == r:
            return s.rect
    port = next(arch.port(x) for x in arch.reservoirs if x.name == r)
    return Rect(port[0], port[1], port[0], port[1])


def _port_in(arch: Architecture, schedule: Schedule, n: str) -> Cell:
    r = schedule.slots[n].resource
    for s in arch.sites:
        if s.name == r:
            return s.io
    return next(arch.port(x) for x in arch.reservoirs if x.name == r)


def _check_routing(assay: Assay, arch: Architecture, schedule: Schedule, problem: Problem,
                   solution: Solution, times: list[int], deadlines: list[int] | None
                   ) -> list[str]:
    from dmfb.validate import ILLEGAL_RULES, validate

    out = []
    sl = schedule.slots
    kind = {op.id: op.kind for op in assay.ops()}
    need = sorted({sl[c].start for _, c in assay.graph.edges})
    if sorted(times) != need or len(times) != len(problem.subproblems):
        out.append(f"routing: steps at {times}, but droplets move at {need}")
        return out
    for sub, t in zip(problem.subproblems, times, strict=True):
        what = f"routing step t={t} (subproblem {sub.index})"
        consumers = [c for c in kind if kind[c] != DISPENSE and sl[c].start == t]
        waiting = [(p, c) for p, c in assay.graph.edges if sl[p].end <= t < sl[c].start]
        claimed: set[int] = set()
        for c in consumers:
            sink = _port_in(arch, schedule, c)
            parents = assay.parents(c)
            match = [i for i, n in enumerate(sub.nets) if n.sink == sink and i not in claimed
                     and len(n.sources) == len(parents)]
            if not match:
                out.append(f"{what}: no net brings {c}'s {len(parents)} droplet(s) to {sink}")
                continue
            i = match[0]
            claimed.add(i)
            net = sub.nets[i]
            rects = [_where(arch, schedule, p) for p in parents]
            for src in net.sources:
                if not any(r.contains(src) for r in rects):
                    out.append(f"{what}: net {net.name} starts at {src}, where none of {c}'s "
                               "producers left a droplet")
        rest = [n for i, n in enumerate(sub.nets) if i not in claimed]
        stays = [n for n in rest if len(n.sources) == 1 and n.sources[0] == n.sink]
        if len(stays) != len(rest):
            out.append(f"{what}: {len(rest) - len(stays)} net(s) move droplets no consumer "
                       "asked for")
        homes = [_where(arch, schedule, p) for p, _ in waiting]
        if len(stays) != len(waiting) or any(not any(h.contains(n.sink) for h in homes)
                                             for n in stays):
            out.append(f"{what}: {len(stays)} droplets stay put, but {len(waiting)} wait")
        for n, v in sl.items():
            if kind[n] in (DISPENSE, OUTPUT) or not v.start < t < v.end:
                continue
            site = next(s for s in arch.sites if s.name == v.resource)
            ring = site.ring(arch.width, arch.height)
            if any(not sub.is_blocked(cell) for cell in ring.cells()):
                out.append(f"{what}: running {n} on {site.name} (with its ring) is not a "
                           "blockage")
    for v in validate(problem, solution):
        if v.rule in ILLEGAL_RULES or v.rule == "unrouted":
            out.append(f"routing: {v}")
    for k, ss in enumerate(solution.subproblems):
        limit = deadlines[k] if deadlines else problem.timing_constraint
        if ss.routed and limit is not None and ss.latest_arrival > limit:
            out.append(f"routing: subproblem {ss.index} arrives at {ss.latest_arrival}, after "
                       f"its timing constraint {limit}")
    return out


def _check_actuation(assay: Assay, arch: Architecture, schedule: Schedule, problem: Problem,
                     solution: Solution, times: list[int], act: Actuation) -> list[str]:
    out = []
    rep = replay(act)
    out += [f"actuation: {e}" for e in rep.errors[:20]]
    if len(rep.errors) > 20:
        out.append(f"actuation: ... and {len(rep.errors) - 20} more replay errors")
    sl = schedule.slots
    kind = {op.id: op.kind for op in assay.ops()}
    n_disp = sum(1 for k in kind.values() if k == DISPENSE)
    n_out = sum(1 for k in kind.values() if k == OUTPUT)
    if len(act.dispenses) != n_disp or len(act.outputs) != n_out:
        out.append(f"actuation: {len(act.dispenses)} dispenses and {len(act.outputs)} outputs, "
                   f"the assay has {n_disp} and {n_out}")
    sols = {s.index: s for s in solution.subproblems}
    subs = {s.index: s for s in problem.subproblems}
    allowed: set[tuple[int, Cell, Cell]] = set()
    routing_rows: set[int] = set()
    step_of = dict(zip(times, [s.index for s in problem.subproblems], strict=True))
    for first, length, label in act.phases:
        words = dict(w.split("=") for w in label.split()[1:] if "=" in w)
        if not label.startswith("route"):
            continue
        t, k = int(words["t"]), int(words["subproblem"])
        if step_of.get(t) != k:
            out.append(f"actuation: phase {label!r} does not match the routing steps")
            continue
        ss, sub = sols[k], subs[k]
        running = [_where(arch, schedule, n) for n, v in sl.items()
                   if kind[n] not in (DISPENSE, OUTPUT) and v.start < t < v.end]
        pairs = []
        for net in sub.nets:
            if net.is_three_pin:
                rs = [d for d in ss.droplets if d.net == net.name]
                if len(rs) == 2:
                    pairs.append(rs)
        drains = {net.name for net in sub.nets if net.to_waste}
        want_len = max((d.arrival for d in ss.droplets), default=0)
        if length != want_len:
            out.append(f"actuation: {label}: {length} cycles, the routes take {want_len}")
        for r in range(1, length + 1):
            g = first + r - 1
            routing_rows.add(g)
            # A droplet bound for an output port (sink W) has left the cycle after arriving.
            want = {d.at(r) for d in ss.droplets if not (d.net in drains and d.arrival < r)}
            got = set(rep.positions[g])
            stray = [c for c in got - want if not any(b.contains(c) for b in running)]
            if not want <= got or stray:
                out.append(f"actuation: cycle {g} ({label}, route cycle {r}): droplets at "
                           f"{sorted(got)[:8]}, the routes say {sorted(want)[:8]}")
                break
            for a, b in pairs:
                pa, pb = a.at(r), b.at(r)
                allowed.add((g, min(pa, pb), max(pa, pb)))
            # Droplets bound for one output port may touch in the 3 x 3 box around it (the
            # routing validator's shared-sink rule): they end in one reservoir.
            near = [d.at(r) for d in ss.droplets if d.net in drains and d.arrival >= r
                    and max(abs(d.at(r)[0] - d.sink[0]), abs(d.at(r)[1] - d.sink[1])) <= 1]
            for i, pa in enumerate(near):
                for pb in near[i + 1:]:
                    allowed.add((g, min(pa, pb), max(pa, pb)))
    for g, a, b in rep.contacts:
        if (g, min(a, b), max(a, b)) not in allowed:
            out.append(f"actuation: cycle {g}: droplets at {a} and {b} touch (accidental merge)")
            if len(out) > 40:
                break
    ports = {arch.port(r) for r in arch.reservoirs}
    for first, length, label in act.phases:
        if not label.startswith("operate"):
            continue
        t = int(label.split("t=")[1].split()[0])
        holders = [_where(arch, schedule, n) for n, v in sl.items()
                   if v.start <= t < _hold(assay, schedule, n) and kind[n] != OUTPUT]
        for g in range(first, first + length):
            bad = [c for c in rep.positions[g]
                   if c not in ports and not any(h.contains(c) for h in holders)]
            if bad:
                out.append(f"actuation: cycle {g} ({label}): droplets at {bad} are on no "
                           "site or port that holds a droplet")
                break
    if rep.positions and rep.positions[-1]:
        out.append(f"actuation: {len(rep.positions[-1])} droplet(s) are left on the chip at "
                   "the end")
    return out
