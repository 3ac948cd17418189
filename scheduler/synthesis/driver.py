"""``synthesize(assay, arch)``: schedule, bind and place, route every step, actuate, check.

>>> from dmfb.formats.bioassay_json import load_assay, load_architecture
>>> r = synthesize(load_assay("pcr"), load_architecture("pcr"), router="astar")
>>> r.schedule.makespan, r.schedule.lower_bound, r.violations
(11, 11, [])
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

from dmfb.actuation import Actuation
from dmfb.bioassay import Architecture, Assay, Schedule
from dmfb.errors import InputError
from dmfb.model import DropletRoute, Problem, Rect, Solution, Subproblem, SubproblemSolution
from scheduler.synthesis.flow import build_actuation, routing_steps
from scheduler.synthesis.schedule import cpsat_schedule, list_schedule

__all__ = ["CROWD", "DEADLINES", "SCHEDULERS", "Synthesis", "synthesize"]

SCHEDULERS = ("cpsat", "list")
CROWD = 4
"""The binding's distance penalty for each busy site next to a candidate site (cells)."""
DEADLINES = (20, 50, 100)
"""Timing constraints tried in turn for a step's routing (100 = one schedule second)."""


@dataclass
class Synthesis:
    """Everything one synthesis produced, and what the flow validator said of it."""

    assay: Assay
    arch: Architecture
    schedule: Schedule
    problem: Problem
    solution: Solution
    times: list[int]
    """The schedule time (s) of each routing subproblem, in subproblem order."""
    deadlines: list[int]
    actuation: Actuation | None
    violations: list[str]
    cpu: dict[str, float] = field(default_factory=dict)
    router: str = ""
    seed: int = 0

    @property
    def routing_cycles(self) -> int:
        """The summed latest arrivals of all routing subproblems."""
        return sum(s.latest_arrival for s in self.solution.subproblems if s.routed)

    @property
    def used_cells(self) -> int:
        """The summed used cells (cells some route visits) of all subproblems."""
        from dmfb.metrics import subproblem_metrics

        return sum(subproblem_metrics(s, self.problem.subproblem(s.index)).used_cells or 0
                   for s in self.solution.subproblems if s.routed)

    @property
    def over_limit(self) -> int:
        """How many subproblems needed more than the classic 20 cycles."""
        return sum(1 for s in self.solution.subproblems if s.routed and s.latest_arrival > 20)

    @property
    def over_limit_unproven(self) -> int:
        """How many of those lack a proof (a bound over 20) that their step forces it."""
        return sum(1 for s in self.solution.subproblems if s.routed and s.latest_arrival > 20
                   and (s.bound is None or s.bound <= 20))


def _attempt(q: Problem, p: Problem, who: str, seed: int, work: float,
             stays: list[DropletRoute], **opts) -> tuple[SubproblemSolution, bool]:
    """``who``'s routes for ``q`` with ``stays`` added back, and whether they are routed and
    break none of ``p``'s rules."""
    from dmfb.validate import ILLEGAL_RULES, validate
    from scheduler import route

    ss = route(q, router=who, seed=seed, time_limit=work, **opts).subproblems[0]
    if not ss.routed:
        return ss, False
    ss.droplets = ss.droplets + stays
    sol = Solution(p.name, [ss], router=who, seed=seed)
    return ss, not any(v.rule in ILLEGAL_RULES for v in validate(p, sol))


def _within_limit(q: Problem, p: Problem, stays: list[DropletRoute],
                  first: SubproblemSolution, seed: int, work: float) -> SubproblemSolution:
    """``first`` (over the classic limit) or the exact router's routes within the limit;
    where the exact router proves there are none, its bound (> the limit) is kept."""
    ss, ok = _attempt(replace(q, timing_constraint=DEADLINES[0]),
                      replace(p, timing_constraint=DEADLINES[0]), "cpsat", seed, work, stays)
    if ok:
        ss.reason = "routed by cpsat (within the limit)"
        return ss
    if ss.bound is not None and (first.bound is None or ss.bound > first.bound):
        first.bound = ss.bound
    return first


def _routable(sub: Subproblem, w: int, h: int) -> tuple[Subproblem, list[DropletRoute]]:
    """``sub`` for the router: a droplet that stays put becomes a 3 x 3 blockage around it
    (what the fluidic rules ask of the others), and its route of one cell is set aside."""
    keep, stays, blocks = [], [], list(sub.blocks)
    for net in sub.nets:
        if len(net.sources) == 1 and net.sources[0] == net.sink:
            (x, y) = net.sink
            stays.append(DropletRoute(net.name, net.sink, net.sink, [net.sink]))
            blocks.append(Rect(max(0, x - 1), max(0, y - 1), min(w - 1, x + 1),
                               min(h - 1, y + 1), f"stay_{net.name}"))
        else:
            keep.append(net)
    return replace(sub, index=1, nets=tuple(keep), blocks=tuple(blocks)), stays


def _route_one(name: str, arch: Architecture, sub: Subproblem, router: str, seed: int,
               improve: bool, work: float) -> tuple[SubproblemSolution, int]:
    core, stays = _routable(sub, arch.width, arch.height)
    if not core.nets:
        return SubproblemSolution(sub.index, True, stays, status="optimal", bound=0), \
            DEADLINES[0]
    # The asked router under 20 cycles, then 50; then, under 100, the exact router (it
    # routes crowded steps that defeat the prioritised ones) and the other prioritised
    # router. Routes that break a rule send the other prioritised router at once.
    other = next(r for r in ("astar", "iaca") if r != router)
    plan = [(router, DEADLINES[0]), (router, DEADLINES[1])]
    plan += [(r, DEADLINES[-1]) for r in ("cpsat", other) if r != router]
    last = None
    k = 0
    while k < len(plan):
        who, deadline = plan[k]
        k += 1
        p = Problem(name, arch.width, arch.height, (replace(sub, index=1),), deadline)
        q = Problem(name, arch.width, arch.height, (core,), deadline)
        opts = {} if improve or who == "cpsat" else {"improve": False}
        ss, ok = _attempt(q, p, who, seed, work, stays, **opts)
        if ok:
            if who != router:
                ss.reason = f"routed by {who} (fallback)"
            if (ss.latest_arrival > DEADLINES[0]
                    and (ss.bound is None or ss.bound <= DEADLINES[0])):
                # Over the classic limit though the step's own bound is within it: the
                # exact router finds routes within the limit or proves there are none.
                ss = _within_limit(q, p, stays, ss, seed, work)
            ss.index = sub.index
            return ss, next(d for d in DEADLINES if d >= ss.latest_arrival)
        if ss.routed and who == router and (other, deadline) not in plan:
            plan.insert(k, (other, deadline))
        last = ss
    assert last is not None
    last.index = sub.index
    last.routed = False
    return last, DEADLINES[-1]


def synthesize(assay: Assay, arch: Architecture, *, scheduler: str = "cpsat",
               router: str = "iaca", seed: int = 0, max_time: float = 3.0,
               improve: bool = False, route_work: float = 1.5) -> Synthesis:
    """Synthesise ``assay`` on ``arch`` end to end and check the whole flow.

    ``scheduler``: ``"cpsat"`` (exact, deterministic budget ``max_time``) or ``"list"``;
    ``router``: any :func:`scheduler.route` router (``improve``: let it run its
    improvement search after the first routes; slower, fewer cycles; ``route_work``: its
    work budget per attempt, in reference seconds). Routing failures
    and broken rules come back in ``violations``; nothing is raised for them.
    """
    from dmfb.flowcheck import check_flow

    if scheduler not in SCHEDULERS:
        raise InputError(f"unknown scheduler {scheduler!r} (choose from "
                         f"{', '.join(SCHEDULERS)})")
    assay.check(arch)
    cpu: dict[str, float] = {"schedule": 0.0, "place": 0.0, "route": 0.0}
    # Aligning transfers on fewer boundaries saves routing cycles but crowds some steps;
    # when a step cannot be routed, the list schedule is taken if it is as short, then the
    # CP-SAT schedule without the alignment, then the list schedule in any case.
    # The binding first keeps sites next to busy ones free (``crowd``: lanes stay open).
    tries: list[tuple[int, int] | None] = [(10, CROWD), (10, 0), (0, 0), None]
    first: Schedule | None = None
    k = 0
    while k < len(tries):
        what = tries[k]
        k += 1
        c0 = time.process_time()
        if scheduler == "cpsat" and what is not None:
            sched = cpsat_schedule(assay, arch, max_time=max_time, seed=seed,
                                   step_weight=what[0], crowd=what[1])
        else:
            sched = list_schedule(assay, arch)
        c1 = time.process_time()
        cpu["schedule"] += c1 - c0
        steps = routing_steps(assay, arch, sched)
        c2 = time.process_time()
        cpu["place"] += c2 - c1
        name = f"{assay.name}_on_{arch.name}"
        subs, sols, deadlines = [], [], []
        for _, sub in steps:
            ss, deadline = _route_one(name, arch, sub, router, seed, improve, route_work)
            subs.append(sub)
            sols.append(ss)
            deadlines.append(deadline)
            if not ss.routed:
                break
        c3 = time.process_time()
        cpu["route"] += c3 - c2
        if all(ss.routed for ss in sols) or scheduler != "cpsat":
            break
        if first is None:
            first = sched
            if list_schedule(assay, arch).makespan <= sched.makespan:
                tries = [tries[0], None, *tries[1:-1]]
    if scheduler == "cpsat":
        sched.method += (f" (step weight {what[0]}, crowd {what[1]})" if what is not None
                         else " (fallback)")
    problem = Problem(name, arch.width, arch.height, tuple(subs),
                      timing_constraint=max(deadlines, default=DEADLINES[0]),
                      source=f"synthesis:{assay.name}")
    solution = Solution(name, sols, router=router, seed=seed)
    violations = [f"step t={t} (subproblem {ss.index}): not routed within "
                  f"{DEADLINES[-1]} cycles: {ss.reason}"
                  for (t, _), ss in zip(steps, sols, strict=False) if not ss.routed]
    if len(sols) < len(steps):
        violations.append(f"{len(steps) - len(sols)} later step(s) not attempted")
        steps = steps[:len(sols)]
    act = None
    if not violations:
        act = build_actuation(assay, arch, sched, steps, solution)
    c4 = time.process_time()
    cpu["actuate"] = c4 - c3
    times = [t for t, _ in steps]
    violations += check_flow(assay, arch, sched, problem, solution, times, act,
                             deadlines=deadlines)
    cpu["check"] = time.process_time() - c4
    return Synthesis(assay, arch, sched, problem, solution, times, deadlines, act,
                     violations, cpu, router, seed)
