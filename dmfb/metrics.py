"""The literature's figures of merit for a routing solution, per subproblem and per benchmark.

Definitions (see ``docs/validation.md``): a droplet's arrival is the cycle its route reaches
its sink; used cells are the distinct cells any droplet visits, not counting the nets' sources
and sinks (benchmark rule 8); a stall is a cycle a droplet stays put before its arrival; a move
is a step to a neighbouring cell (one electrode actuation). After two droplets of a 3-pin net
merge, the merged droplet's steps count once.

>>> from dmfb.model import DropletRoute, Solution, SubproblemSolution
>>> ss = SubproblemSolution(1, True, [
...     DropletRoute("a", (0, 0), (2, 0), [(0, 0), (0, 0), (1, 0), (2, 0)]),
...     DropletRoute("b", (0, 3), (1, 3), [(0, 3), (1, 3)])])
>>> m = subproblem_metrics(ss)
>>> (m.latest_arrival, m.average_arrival, m.used_cells, m.stalls, m.moves)
(3, 2.0, 1, 1, 3)
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field

from dmfb.model import Cell, Problem, Solution, Subproblem, SubproblemSolution


@dataclass
class SubproblemMetrics:
    """The figures of one subproblem (``None`` where it was not routed)."""

    index: int
    routed: bool
    droplets: int
    latest_arrival: int | None
    average_arrival: float | None
    used_cells: int | None
    cells_with_pins: int | None
    """Distinct visited cells including sources and sinks (how DMFB_tool counts)."""
    stalls: int | None
    moves: int | None
    cpu_time: float
    cells: frozenset[Cell] = field(default=frozenset(), repr=False)
    """The used cells themselves (not in :meth:`as_dict`)."""
    visited: frozenset[Cell] = field(default=frozenset(), repr=False)
    """Every cell a droplet occupies, pins included (not in :meth:`as_dict`)."""

    def as_dict(self) -> dict:
        """A JSON-ready dict of the figures."""
        d = asdict(self)
        d.pop("cells")
        d.pop("visited")
        return d


@dataclass
class BenchmarkMetrics:
    """The figures of a whole benchmark (an assay or one Suite file) over its subproblems."""

    problem: str
    router: str
    subproblems: int
    routed: int
    all_routed: bool
    latest_arrival_max: int | None
    latest_arrival_sum: int
    latest_arrival_mean: float | None
    """Mean over routed subproblems of their latest arrival (peers' "avg T" of an assay)."""
    average_arrival_mean: float | None
    """Mean over routed subproblems of their average droplet arrival."""
    used_cells_distinct: int
    """Distinct cells used over the whole assay (each subproblem's own pins not counted)."""
    used_cells_sum: int
    cells_with_pins_distinct: int
    """Distinct cells visited over the whole assay, sources and sinks included."""
    cells_with_pins_sum: int
    """Sum over subproblems of their distinct visited cells, pins included."""
    stalls: int
    moves: int
    cpu_time: float
    per_subproblem: list[SubproblemMetrics] = field(default_factory=list)

    def as_dict(self) -> dict:
        """A JSON-ready dict: the totals and a ``per_subproblem`` list."""
        d = {k: v for k, v in asdict(self).items() if k != "per_subproblem"}
        d["per_subproblem"] = [m.as_dict() for m in self.per_subproblem]
        return d


def _pins(ss: SubproblemSolution, sub: Subproblem | None) -> set[Cell]:
    if sub is not None:
        return {tuple(c) for n in sub.nets for c in (*n.sources, n.sink)}
    return {tuple(c) for d in ss.droplets for c in (d.source, d.sink)}


def subproblem_metrics(ss: SubproblemSolution, sub: Subproblem | None = None) -> SubproblemMetrics:
    """The figures of one subproblem's solution; ``sub`` supplies the pins not to count.

    Without ``sub`` the pins are the routes' own sources and sinks.
    """
    n = len(ss.droplets)
    if not ss.routed:
        return SubproblemMetrics(
            ss.index, False, n, None, None, None, None, None, None, ss.cpu_time
        )
    routes = [[tuple(c) for c in d.route] for d in ss.droplets]
    arrivals = [max(len(r) - 1, 0) for r in routes]
    visited = {c for r in routes for c in r}
    used = frozenset(visited - _pins(ss, sub))
    stalls = moves = 0
    for i, r in enumerate(routes):
        end = len(r) - 1
        partner = _partner(ss, i)
        if partner is not None and partner < i:
            # The later droplet of a merged pair: its steps from the merge on are the pair's.
            end = min(end, _merge_cycle(routes[partner], r, end))
        for t in range(end):
            if r[t] == r[t + 1]:
                stalls += 1
            else:
                moves += 1
    return SubproblemMetrics(
        index=ss.index,
        routed=True,
        droplets=n,
        latest_arrival=max(arrivals, default=0),
        average_arrival=sum(arrivals) / n if n else 0.0,
        used_cells=len(used),
        cells_with_pins=len(visited),
        stalls=stalls,
        moves=moves,
        cpu_time=ss.cpu_time,
        cells=used,
        visited=frozenset(visited),
    )


def _partner(ss: SubproblemSolution, i: int) -> int | None:
    """The index of the other droplet of droplet ``i``'s net, if it is a 3-pin net."""
    me = ss.droplets[i]
    for j, d in enumerate(ss.droplets):
        if j != i and d.net == me.net and tuple(d.sink) == tuple(me.sink):
            return j
    return None


def _merge_cycle(a: Sequence[Cell], b: Sequence[Cell], end: int) -> int:
    """The first cycle from which routes ``a`` and ``b`` share every cell (``end`` if none)."""
    last = max(len(a), len(b))

    def at(r: Sequence[Cell], t: int) -> Cell:
        return r[min(t, len(r) - 1)]

    m = last
    for t in range(last - 1, -1, -1):
        if at(a, t) != at(b, t):
            break
        m = t
    return min(m, end)


def benchmark_metrics(solution: Solution, problem: Problem | None = None) -> BenchmarkMetrics:
    """Per-subproblem figures and the benchmark's totals; ``problem`` supplies the pins."""
    per: list[SubproblemMetrics] = []
    for ss in solution.subproblems:
        sub = None
        if problem is not None:
            try:
                sub = problem.subproblem(ss.index)
            except KeyError:
                sub = None
        per.append(subproblem_metrics(ss, sub))
    return summarize(
        per,
        problem=solution.problem,
        router=solution.router,
        total=len(problem.subproblems) if problem is not None else None,
    )


def summarize(
    per: Iterable[SubproblemMetrics],
    *,
    problem: str = "",
    router: str = "",
    total: int | None = None,
) -> BenchmarkMetrics:
    """The benchmark totals of some subproblems' figures (``total``: subproblems in all)."""
    per = list(per)
    done = [m for m in per if m.routed]
    latest = [m.latest_arrival for m in done if m.latest_arrival is not None]
    avg = [m.average_arrival for m in done if m.average_arrival is not None]
    union: set[Cell] = set()
    union_all: set[Cell] = set()
    for m in done:
        union |= m.cells
        union_all |= m.visited
    count = total if total is not None else len(per)
    return BenchmarkMetrics(
        problem=problem,
        router=router,
        subproblems=count,
        routed=len(done),
        all_routed=len(done) == count,
        latest_arrival_max=max(latest) if latest else None,
        latest_arrival_sum=sum(latest),
        latest_arrival_mean=sum(latest) / len(latest) if latest else None,
        average_arrival_mean=sum(avg) / len(avg) if avg else None,
        used_cells_distinct=len(union),
        used_cells_sum=sum(m.used_cells or 0 for m in done),
        cells_with_pins_distinct=len(union_all),
        cells_with_pins_sum=sum(m.cells_with_pins or 0 for m in done),
        stalls=sum(m.stalls or 0 for m in done),
        moves=sum(m.moves or 0 for m in done),
        cpu_time=sum(m.cpu_time for m in per),
        per_subproblem=per,
    )


SUBPROBLEM_COLUMNS = (
    ("index", "sub"),
    ("routed", "routed"),
    ("droplets", "droplets"),
    ("latest_arrival", "latest T"),
    ("average_arrival", "avg T"),
    ("used_cells", "cells"),
    ("stalls", "stalls"),
    ("moves", "moves"),
    ("cpu_time", "CPU s"),
)
TOTAL_COLUMNS = (
    ("problem", "problem"),
    ("routed", "routed"),
    ("subproblems", "of"),
    ("latest_arrival_max", "max latest T"),
    ("latest_arrival_sum", "sum latest T"),
    ("latest_arrival_mean", "mean latest T"),
    ("average_arrival_mean", "mean avg T"),
    ("used_cells_distinct", "distinct cells"),
    ("cells_with_pins_distinct", "distinct cells+pins"),
    ("used_cells_sum", "sum cells"),
    ("stalls", "stalls"),
    ("moves", "moves"),
    ("cpu_time", "CPU s"),
)


def _cell(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.2f}"
    return str(v)


def format_table(
    rows: Sequence[object],
    columns: Sequence[tuple[str, str]] | None = None,
    style: str = "markdown",
) -> str:
    """Rows (metrics objects or dicts) as a ``markdown`` or ``plain`` text table."""
    if columns is None:
        first = rows[0] if rows else None
        columns = TOTAL_COLUMNS if isinstance(first, BenchmarkMetrics) else SUBPROBLEM_COLUMNS
    table = [[head for _, head in columns]]
    for r in rows:
        get = r.get if isinstance(r, dict) else lambda k, r=r: getattr(r, k, None)
        table.append([_cell(get(key)) for key, _ in columns])
    if style == "markdown":
        lines = ["| " + " | ".join(table[0]) + " |", "|" + "---|" * len(columns)]
        lines += ["| " + " | ".join(row) + " |" for row in table[1:]]
        return "\n".join(lines)
    if style != "plain":
        raise ValueError(f"unknown table style {style!r} (markdown, plain)")
    widths = [max(len(row[i]) for row in table) for i in range(len(columns))]
    return "\n".join(
        "  ".join(c.rjust(wd) for c, wd in zip(row, widths, strict=True)).rstrip() for row in table
    )
