"""The biochip routing domain: chips, blockages, nets, droplets, problems and solutions.

Coordinates are the chip's ``(x, y)``, origin at the bottom-left cell, as in the benchmark
files. A droplet moves one cell orthogonally or stalls each cycle. The model knows nothing
of routers; routers build on it and the validator judges their output against it.

>>> sub = Subproblem(index=1, blocks=(Rect(2, 2, 3, 3),),
...                  nets=(Net("a", sources=((0, 0),), sink=(5, 0)),))
>>> p = Problem("tiny", width=6, height=6, subproblems=(sub,), timing_constraint=20)
>>> [d.source for d in p.subproblems[0].droplets()], sub.is_blocked((2, 3))
([(0, 0)], True)
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

Cell = tuple[int, int]
"""A cell ``(x, y)`` of the electrode array, origin bottom-left."""

WASTE = "W"
"""The pin name of the waste reservoir in the assay benchmarks."""


@dataclass(frozen=True)
class Rect:
    """An inclusive cell rectangle ``x1..x2`` by ``y1..y2`` (a module or faulty electrodes)."""

    x1: int
    y1: int
    x2: int
    y2: int
    name: str = ""

    def contains(self, cell: Cell) -> bool:
        """True if ``cell`` lies inside the rectangle."""
        return self.x1 <= cell[0] <= self.x2 and self.y1 <= cell[1] <= self.y2

    def cells(self) -> Iterator[Cell]:
        """Every cell of the rectangle."""
        for x in range(self.x1, self.x2 + 1):
            for y in range(self.y1, self.y2 + 1):
                yield (x, y)


@dataclass(frozen=True)
class Net:
    """A 2-pin net (one source) or a 3-pin net (two sources whose droplets merge).

    ``source_names``/``sink_name`` keep the pin names of the assay files; a sink named
    ``"W"`` is the waste reservoir.
    """

    name: str
    sources: tuple[Cell, ...]
    sink: Cell
    source_names: tuple[str, ...] = ()
    sink_name: str = ""

    @property
    def is_three_pin(self) -> bool:
        """True for a net of two droplets that merge."""
        return len(self.sources) == 2

    @property
    def to_waste(self) -> bool:
        """True if the sink is the waste reservoir."""
        return self.sink_name == WASTE


@dataclass(frozen=True)
class Droplet:
    """One droplet: source ``source_index`` of net ``net_index`` of a subproblem."""

    net_index: int
    source_index: int
    net: Net

    @property
    def source(self) -> Cell:
        """The cell the droplet occupies at cycle 0."""
        return self.net.sources[self.source_index]

    @property
    def sink(self) -> Cell:
        """The cell the droplet must reach and stay at."""
        return self.net.sink


@dataclass(frozen=True)
class Subproblem:
    """One routing subproblem: blockages and nets, routed concurrently.

    ``index`` is the 1-based position in its file. ``timing_constraint`` overrides the
    problem's when set.
    """

    index: int
    blocks: tuple[Rect, ...]
    nets: tuple[Net, ...]
    timing_constraint: int | None = None

    def is_blocked(self, cell: Cell) -> bool:
        """True if ``cell`` lies inside any blockage."""
        return any(b.contains(cell) for b in self.blocks)

    def droplets(self) -> list[Droplet]:
        """All droplets, net by net, sources in file order."""
        return [
            Droplet(i, k, net) for i, net in enumerate(self.nets) for k in range(len(net.sources))
        ]


@dataclass(frozen=True)
class Problem:
    """A chip (``width`` x ``height`` electrodes) and its ordered subproblems.

    A Suite I/II file is a problem with one subproblem; an assay benchmark has many.
    ``timing_constraint`` is the latest cycle by which every droplet must have arrived.
    """

    name: str
    width: int
    height: int
    subproblems: tuple[Subproblem, ...]
    timing_constraint: int | None = None
    source: str = ""

    def in_array(self, cell: Cell) -> bool:
        """True if ``cell`` lies on the electrode array."""
        return 0 <= cell[0] < self.width and 0 <= cell[1] < self.height

    def deadline(self, sub: Subproblem) -> int | None:
        """The timing constraint that applies to ``sub``."""
        return (
            sub.timing_constraint if sub.timing_constraint is not None else self.timing_constraint
        )

    def subproblem(self, index: int) -> Subproblem:
        """The subproblem with 1-based ``index``."""
        for sub in self.subproblems:
            if sub.index == index:
                return sub
        raise KeyError(f"no subproblem {index} in {self.name} (1..{len(self.subproblems)})")


@dataclass
class DropletRoute:
    """The route of one droplet: its cell at cycles 0, 1, ... until it reaches its sink.

    After the last entry the droplet stays at its sink.
    """

    net: str
    source: Cell
    sink: Cell
    route: list[Cell]

    @property
    def arrival(self) -> int:
        """The cycle at which the droplet reaches its sink."""
        return len(self.route) - 1

    def at(self, t: int) -> Cell:
        """The droplet's cell at cycle ``t`` (its sink once it has arrived)."""
        return self.route[min(t, len(self.route) - 1)]


@dataclass
class SubproblemSolution:
    """The routes of one subproblem, or ``routed=False`` with the reason."""

    index: int
    routed: bool
    droplets: list[DropletRoute] = field(default_factory=list)
    cpu_time: float = 0.0
    reason: str = ""
    status: str = ""
    """Router verdict, e.g. CP-SAT's optimal / feasible / infeasible / unknown."""
    bound: int | None = None
    """A proven lower bound on the latest arrival (the BFS bound, or CP-SAT's where it ran;
    None if not known)."""
    work: float = 0.0
    """The solver's work in reference seconds (deterministic; see ``scheduler.budget``)."""

    @property
    def gap(self) -> float | None:
        """``(latest_arrival - bound) / bound`` for a routed subproblem with a bound, else None."""
        if not self.routed or self.bound is None:
            return None
        if self.bound <= 0:
            return 0.0 if self.latest_arrival <= self.bound else None
        return (self.latest_arrival - self.bound) / self.bound

    @property
    def latest_arrival(self) -> int:
        """The latest arrival cycle over the droplets (0 if none)."""
        return max((d.arrival for d in self.droplets), default=0)


@dataclass
class Solution:
    """A routed problem: one entry per subproblem that was routed or attempted."""

    problem: str
    subproblems: list[SubproblemSolution]
    router: str = ""
    seed: int | None = None

    @property
    def routed(self) -> bool:
        """True if every subproblem was routed."""
        return all(s.routed for s in self.subproblems)
