"""An independent judge of routing solutions: every rule of the benchmarks, every violation.

It knows only the model (:mod:`dmfb.model`), never a router, so it can reject any router's
output. ``validate`` returns all violations found (an empty list means the solution is legal);
see ``docs/validation.md`` for the rules, precisely.

>>> from dmfb.model import DropletRoute, Net, Problem, Solution, Subproblem, SubproblemSolution
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (2, 0)), Net("b", ((0, 3),), (2, 3))))
>>> p = Problem("tiny", 4, 4, (sub,), timing_constraint=5)
>>> ok = Solution("tiny", [SubproblemSolution(1, True, [
...     DropletRoute("a", (0, 0), (2, 0), [(0, 0), (1, 0), (2, 0)]),
...     DropletRoute("b", (0, 3), (2, 3), [(0, 3), (1, 3), (2, 3)])])])
>>> validate(p, ok)
[]
>>> ok.subproblems[0].droplets[1].route = [(0, 3), (1, 2), (2, 3)]
>>> [v.rule for v in validate(p, ok)]
['move', 'move']
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from dmfb.model import Cell, Droplet, DropletRoute, Problem, Solution, Subproblem

RULES: dict[str, str] = {
    "unrouted": "the subproblem is marked not routed, or the solution lacks it",
    "unknown-subproblem": "the solution has a subproblem the problem does not",
    "duplicate-subproblem": "the solution has the same subproblem twice",
    "missing-droplet": "a droplet of the problem has no route",
    "duplicate-droplet": "a droplet has more than one route",
    "unknown-droplet": "a route names no droplet of the subproblem (net name + source)",
    "sink-mismatch": "a route declares a sink other than its net's",
    "empty-route": "a route has no cells",
    "start": "the route does not start at the droplet's source at cycle 0",
    "end": "the route does not end at the net's sink",
    "left-sink": "the droplet reached its sink and moved on (it must stay there)",
    "move": "a step is neither a stall nor an orthogonal unit move (diagonal or jump)",
    "off-array": "the droplet is outside the electrode array",
    "blockage": "the droplet is inside a blockage",
    "static": "droplets of different nets are adjacent at the same cycle",
    "dynamic": "a droplet at t+1 is adjacent to a droplet of another net at t",
    "merge": "the droplets of a 3-pin net met and then parted",
    "timing": "the droplet arrives after the subproblem's timing constraint",
}
"""Every rule kind a :class:`Violation` may carry, with what it means."""

ILLEGAL_RULES = frozenset(RULES) - {"unrouted"}
"""The rule kinds that make a routed solution illegal (``unrouted`` only means 'not done')."""


@dataclass(frozen=True)
class Violation:
    """One broken rule: where (subproblem, cycle), who (droplets), which cells, and why."""

    rule: str
    subproblem: int
    cycle: int | None
    droplets: tuple[str, ...]
    cells: tuple[Cell, ...]
    message: str

    def __str__(self) -> str:
        when = f" cycle {self.cycle}" if self.cycle is not None else ""
        return f"subproblem {self.subproblem}{when}: {self.rule}: {self.message}"

    def as_dict(self) -> dict:
        """A JSON-ready dict (cells as ``[x, y]`` lists)."""
        return {
            "rule": self.rule,
            "subproblem": self.subproblem,
            "cycle": self.cycle,
            "droplets": list(self.droplets),
            "cells": [list(c) for c in self.cells],
            "message": self.message,
        }


def droplet_label(net: str, source: Cell) -> str:
    """How a droplet is named in messages: its net and source, e.g. ``a@(0,3)``."""
    return f"{net}@({source[0]},{source[1]})"


def _fmt(cell: Sequence[int]) -> str:
    return f"({int(cell[0])},{int(cell[1])})"


def validate(
    problem: Problem, solution: Solution, subproblems: Iterable[int] | None = None
) -> list[Violation]:
    """Every rule violation of ``solution`` against ``problem``; empty if it is legal.

    ``subproblems`` limits the check to those 1-based indices (default: all of the
    problem's); a subproblem the solution lacks or marks not routed is one ``unrouted``
    violation.
    """
    wanted = None if subproblems is None else set(subproblems)
    known = {s.index: s for s in problem.subproblems}
    found: dict[int, object] = {}
    out: list[Violation] = []
    for ss in solution.subproblems:
        if ss.index not in known:
            out.append(
                Violation(
                    "unknown-subproblem",
                    ss.index,
                    None,
                    (),
                    (),
                    f"{problem.name} has no subproblem {ss.index} (1..{len(known)})",
                )
            )
            continue
        if ss.index in found:
            out.append(
                Violation(
                    "duplicate-subproblem",
                    ss.index,
                    None,
                    (),
                    (),
                    f"subproblem {ss.index} appears more than once in the solution",
                )
            )
            continue
        found[ss.index] = ss
    for sub in problem.subproblems:
        if wanted is not None and sub.index not in wanted:
            continue
        ss = found.get(sub.index)
        if ss is None:
            out.append(Violation("unrouted", sub.index, None, (), (), "missing from the solution"))
        elif not ss.routed:
            why = f" ({ss.reason})" if ss.reason else ""
            out.append(Violation("unrouted", sub.index, None, (), (), "not routed" + why))
        else:
            out.extend(validate_subproblem(problem, sub, ss.droplets))
    return out


def is_valid(problem: Problem, solution: Solution) -> bool:
    """True if the solution routes every subproblem and breaks no rule."""
    return not validate(problem, solution)


def validate_subproblem(
    problem: Problem, sub: Subproblem, routes: Sequence[DropletRoute]
) -> list[Violation]:
    """Every violation of one routed subproblem's droplet routes."""
    k = sub.index
    out: list[Violation] = []
    matched = _match(sub, routes, out)
    if not matched:
        return out
    drops = [d for d, _ in matched]
    rts = [r for _, r in matched]
    labels = [droplet_label(d.net.name, d.source) for d in drops]

    for d, r, lab in zip(drops, rts, labels, strict=True):
        out.extend(_check_route(problem, sub, d, r, lab))
    rts_ok = [(d, r, lab) for d, r, lab in zip(drops, rts, labels, strict=True) if r.route]
    if not rts_ok:
        return out
    drops = [d for d, _, _ in rts_ok]
    labels = [lab for _, _, lab in rts_ok]
    cells = [r.route for _, r, _ in rts_ok]
    horizon = max(len(c) for c in cells)  # last cycle checked = latest arrival + 1
    pos = np.empty((len(cells), horizon + 1, 2), dtype=np.int64)
    for i, c in enumerate(cells):
        arr = np.asarray(c, dtype=np.int64).reshape(-1, 2)
        pos[i, : len(c)] = arr
        pos[i, len(c) :] = arr[-1]

    absorbed = np.full(len(drops), horizon + 1, dtype=np.int64)
    out.extend(_check_merges(k, drops, labels, pos, absorbed))
    out.extend(_check_fluidic(k, drops, labels, pos, absorbed))

    deadline = problem.deadline(sub)
    if deadline is not None:
        for _, r, lab in rts_ok:
            if r.arrival > deadline:
                out.append(
                    Violation(
                        "timing",
                        k,
                        r.arrival,
                        (lab,),
                        (tuple(r.route[-1]),),
                        f"{lab} arrives at cycle {r.arrival}, after the timing constraint "
                        f"{deadline}",
                    )
                )
    return out


def _match(
    sub: Subproblem, routes: Sequence[DropletRoute], out: list[Violation]
) -> list[tuple[Droplet, DropletRoute]]:
    """Pair each route with its droplet by (net name, source); record the mismatches."""
    k = sub.index
    by_key: dict[tuple[str, Cell], Droplet] = {}
    for d in sub.droplets():
        by_key.setdefault((d.net.name, tuple(d.source)), d)
    seen: dict[tuple[str, Cell], DropletRoute] = {}
    pairs: list[tuple[Droplet, DropletRoute]] = []
    for r in routes:
        key = (r.net, tuple(r.source))
        lab = droplet_label(r.net, r.source)
        if key not in by_key:
            out.append(
                Violation(
                    "unknown-droplet",
                    k,
                    None,
                    (lab,),
                    (tuple(r.source),),
                    f"no droplet of net {r.net!r} starts at {_fmt(r.source)}",
                )
            )
        elif key in seen:
            out.append(
                Violation(
                    "duplicate-droplet", k, None, (lab,), (), f"{lab} has more than one route"
                )
            )
        else:
            seen[key] = r
            pairs.append((by_key[key], r))
    for key, d in by_key.items():
        if key not in seen:
            lab = droplet_label(*key)
            out.append(
                Violation("missing-droplet", k, None, (lab,), (d.source,), f"{lab} has no route")
            )
    # Keep the problem's droplet order so that reports are stable.
    order = {id(d): i for i, d in enumerate(by_key.values())}
    pairs.sort(key=lambda p: order[id(p[0])])
    return pairs


def _check_route(
    problem: Problem, sub: Subproblem, d: Droplet, r: DropletRoute, lab: str
) -> list[Violation]:
    """The rules about one droplet alone: start, end, steps, array, blockages, sink."""
    k = sub.index
    out: list[Violation] = []
    if tuple(r.sink) != tuple(d.sink):
        out.append(
            Violation(
                "sink-mismatch",
                k,
                None,
                (lab,),
                (tuple(r.sink), d.sink),
                f"{lab} declares sink {_fmt(r.sink)}, its net's sink is {_fmt(d.sink)}",
            )
        )
    route = [tuple(c) for c in r.route]
    if not route:
        return [*out, Violation("empty-route", k, None, (lab,), (), f"{lab} has no cells")]
    if route[0] != d.source:
        out.append(
            Violation(
                "start",
                k,
                0,
                (lab,),
                (route[0], d.source),
                f"{lab} is at {_fmt(route[0])} at cycle 0, not at its source {_fmt(d.source)}",
            )
        )
    if route[-1] != d.sink:
        out.append(
            Violation(
                "end",
                k,
                len(route) - 1,
                (lab,),
                (route[-1], d.sink),
                f"{lab} ends at {_fmt(route[-1])}, not at its sink {_fmt(d.sink)}",
            )
        )
    else:
        # The arrival is the first visit: leaving the sink afterwards breaks rule 10.
        first = route.index(d.sink)
        if first < len(route) - 1:
            for t in range(first, len(route) - 1):
                if route[t] == d.sink and route[t + 1] != d.sink:
                    out.append(
                        Violation(
                            "left-sink",
                            k,
                            t + 1,
                            (lab,),
                            (route[t], route[t + 1]),
                            f"{lab} reached its sink {_fmt(d.sink)} and moved on to "
                            f"{_fmt(route[t + 1])}",
                        )
                    )
    for t in range(len(route) - 1):
        (x0, y0), (x1, y1) = route[t], route[t + 1]
        dist = abs(x1 - x0) + abs(y1 - y0)
        if dist > 1:
            kind = "a diagonal step" if abs(x1 - x0) == 1 and abs(y1 - y0) == 1 else "a jump"
            out.append(
                Violation(
                    "move",
                    k,
                    t + 1,
                    (lab,),
                    (route[t], route[t + 1]),
                    f"{lab} makes {kind} from {_fmt(route[t])} to {_fmt(route[t + 1])}",
                )
            )
    home = [b for b in sub.blocks if b.contains(d.source)]
    inside_home = True  # a droplet leaving a module may move in it until it first leaves
    for t, c in enumerate(route):
        if not problem.in_array(c):
            out.append(
                Violation(
                    "off-array",
                    k,
                    t,
                    (lab,),
                    (c,),
                    f"{lab} is at {_fmt(c)}, outside the {problem.width}x{problem.height} array",
                )
            )
            inside_home = False
            continue
        if inside_home and home and any(b.contains(c) for b in home):
            continue
        inside_home = False
        hit = next((b for b in sub.blocks if b.contains(c)), None)
        if hit is not None:
            name = f" {hit.name}" if hit.name else ""
            out.append(
                Violation(
                    "blockage",
                    k,
                    t,
                    (lab,),
                    (c,),
                    f"{lab} is at {_fmt(c)}, inside block{name} "
                    f"({hit.x1},{hit.y1})..({hit.x2},{hit.y2})",
                )
            )
    return out


def _check_merges(
    k: int, drops: list[Droplet], labels: list[str], pos: np.ndarray, absorbed: np.ndarray
) -> list[Violation]:
    """Droplets of one 3-pin net move as one from their first meeting on.

    A correct merge marks the second droplet ``absorbed`` from the merge cycle, so that the
    merged droplet's conflicts are reported once, not twice.
    """
    out: list[Violation] = []
    by_net: dict[int, list[int]] = {}
    for i, d in enumerate(drops):
        by_net.setdefault(d.net_index, []).append(i)
    for members in by_net.values():
        if len(members) != 2:
            continue
        i, j = members
        same = np.all(pos[i] == pos[j], axis=1)
        if not same.any():
            continue  # never met: their routes end elsewhere than the sink, reported already
        m = int(np.argmax(same))
        parted = np.flatnonzero(~same[m:]) + m
        if parted.size == 0:
            absorbed[j] = m
            continue
        for t in parted:
            out.append(
                Violation(
                    "merge",
                    k,
                    int(t),
                    (labels[i], labels[j]),
                    (tuple(int(v) for v in pos[i, t]), tuple(int(v) for v in pos[j, t])),
                    f"{labels[i]} and {labels[j]} merged at cycle {m} but are at "
                    f"{_fmt(pos[i, t])} and {_fmt(pos[j, t])}",
                )
            )
    return out


def _waste_box(d: Droplet) -> tuple[int, int] | None:
    return tuple(d.sink) if d.net.to_waste else None


def _check_fluidic(
    k: int, drops: list[Droplet], labels: list[str], pos: np.ndarray, absorbed: np.ndarray
) -> list[Violation]:
    """The static and dynamic fluidic constraints between droplets of different nets."""
    n, steps, _ = pos.shape
    if n < 2:
        return []
    net = np.array([d.net_index for d in drops])
    other_net = net[:, None] != net[None, :]
    waste = [_waste_box(d) for d in drops]
    shared_waste = np.array(
        [[waste[a] is not None and waste[a] == waste[b] for b in range(n)] for a in range(n)]
    )
    tt = np.arange(steps)
    alive = tt[None, :] < absorbed[:, None]  # (n, steps): False once merged into its partner
    sinks = np.array([d.sink for d in drops], dtype=np.int64)

    def near_sink(p: np.ndarray) -> np.ndarray:
        # p: (n, T, 2); True where droplet a is in the 3x3 box around its own sink.
        return np.all(np.abs(p - sinks[:, None, :]) <= 1, axis=2)

    out: list[Violation] = []
    # Static: a < b, same cycle.
    diff = np.abs(pos[:, None, :, :] - pos[None, :, :, :])  # (n, n, steps, 2)
    close = (diff[..., 0] < 2) & (diff[..., 1] < 2)
    close &= other_net[:, :, None] & np.triu(np.ones((n, n), bool), 1)[:, :, None]
    close &= alive[:, None, :] & alive[None, :, :]
    box = near_sink(pos)
    exempt = shared_waste[:, :, None] & box[:, None, :] & box[None, :, :]
    static = close & ~exempt
    for a, b, t in zip(*np.nonzero(static), strict=True):
        ca, cb = pos[a, t], pos[b, t]
        out.append(
            Violation(
                "static",
                k,
                int(t),
                (labels[a], labels[b]),
                (tuple(int(v) for v in ca), tuple(int(v) for v in cb)),
                f"{labels[a]} at {_fmt(ca)} and {labels[b]} at {_fmt(cb)} are too close "
                f"(|dx|={abs(int(ca[0] - cb[0]))}, |dy|={abs(int(ca[1] - cb[1]))})",
            )
        )
    if steps < 2:
        return out
    # Dynamic: droplet a at t+1 against droplet b at t, every ordered pair a != b.
    nxt, cur = pos[:, 1:, :], pos[:, :-1, :]
    diff = np.abs(nxt[:, None, :, :] - cur[None, :, :, :])  # (n, n, steps-1, 2)
    close = (diff[..., 0] < 2) & (diff[..., 1] < 2)
    close &= other_net[:, :, None]
    close &= alive[:, None, 1:] & alive[None, :, :-1]
    exempt = shared_waste[:, :, None] & near_sink(nxt)[:, None, :] & near_sink(cur)[None, :, :]
    # The same two cells as a static conflict (one of the droplets stalls) are reported once,
    # as static.
    stalls = np.all(nxt == cur, axis=2)  # (n, steps-1)
    either = static | static.transpose(1, 0, 2)
    repeat = stalls[:, None, :] & either[:, :, :-1]
    repeat |= stalls[None, :, :] & either[:, :, 1:]
    dynamic = close & ~exempt & ~repeat
    for a, b, t in zip(*np.nonzero(dynamic), strict=True):
        ca, cb = pos[a, t + 1], pos[b, t]
        out.append(
            Violation(
                "dynamic",
                k,
                int(t + 1),
                (labels[a], labels[b]),
                (tuple(int(v) for v in ca), tuple(int(v) for v in cb)),
                f"{labels[a]} at {_fmt(ca)} (cycle {t + 1}) is too close to {labels[b]} at "
                f"{_fmt(cb)} (cycle {t})",
            )
        )
    out.sort(key=lambda v: (v.cycle, v.rule != "static"))
    return out


MISMATCH_RULES = frozenset({
    "unknown-subproblem", "duplicate-subproblem", "unknown-droplet", "duplicate-droplet",
    "missing-droplet", "sink-mismatch", "off-array",
})
"""Rule kinds that say the solution belongs to another problem (other nets or chip size)."""


def check_solution_for(
    problem: Problem,
    solution: Solution,
    *,
    file: str | None = None,
    subproblems: Iterable[int] | None = None,
) -> list[Violation]:
    """Refuse a solution of another problem; return the illegal moves of a matching one.

    Raises :class:`~dmfb.errors.InputError` (naming ``file``, the solution) when the
    solution names another problem, routes droplets the problem does not have (or lacks
    some), or leaves the problem's array (another chip size): drawing or exporting it would
    be meaningless. Otherwise returns the violations of :data:`ILLEGAL_RULES` in
    ``subproblems`` (default all), for the caller to warn about (:func:`warn_illegal`).

    >>> from dmfb.model import DropletRoute, Net, Problem, Solution, Subproblem
    >>> from dmfb.model import SubproblemSolution as SS
    >>> p = Problem("p", 4, 4, (Subproblem(1, (), (Net("a", ((0, 0),), (2, 0)),)),))
    >>> jump = Solution("p", [SS(1, True, [DropletRoute("a", (0, 0), (2, 0), [(0, 0), (2, 0)])])])
    >>> [v.rule for v in check_solution_for(p, jump)]
    ['move']
    >>> check_solution_for(p, Solution("q", []), file="s.json")
    Traceback (most recent call last):
    dmfb.errors.InputError: s.json: the solution is for problem 'q', not 'p'
    """
    from dmfb.errors import InputError

    if solution.problem and problem.name and solution.problem != problem.name:
        raise InputError(f"the solution is for problem {solution.problem!r}, not "
                         f"{problem.name!r}", file=file)
    wanted = None if subproblems is None else set(subproblems)
    found = validate(problem, solution, wanted)
    for v in found:
        if v.rule in MISMATCH_RULES:
            what = "chip size" if v.rule == "off-array" else "nets"
            raise InputError(f"does not fit {problem.name} ({problem.width}x{problem.height}, "
                             f"{what} differ): {v}", file=file)
    return [v for v in found if v.rule in ILLEGAL_RULES]


def warn_illegal(violations: Sequence[Violation]) -> None:
    """One warning per subproblem with illegal routes: how many, and the first one."""
    import warnings

    by_sub: dict[int, list[Violation]] = {}
    for v in violations:
        by_sub.setdefault(v.subproblem, []).append(v)
    for k, vs in sorted(by_sub.items()):
        first = vs[0]
        when = f" at cycle {first.cycle}" if first.cycle is not None else ""
        warnings.warn(f"subproblem {k}: the routes break {len(vs)} rule(s), first "
                      f"{first.rule}{when}: {first.message} ('dmfb validate' lists them)",
                      stacklevel=2)
