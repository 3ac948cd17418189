"""Bioassays as sequencing graphs, and the chip architectures that run them.

An :class:`Assay` is a DAG (a :class:`networkx.DiGraph`) of :class:`Operation` nodes:
DISPENSE, MIX, SPLIT, DILUTE, DETECT, HEAT and OUTPUT; each edge carries one droplet from
its producer to its consumer. An :class:`Architecture` is the chip: its electrode array,
the reservoirs on its edges (:class:`Reservoir`), its module sites (:class:`Site`: fixed
locations where mixes, splits, detections and heating run; some carry a detector or a
heater) and a module library. Coordinates are the routing model's: ``(x, y)``, origin at
the bottom-left cell (:mod:`dmfb.model`).

>>> a = Assay("tiny")
>>> a.add(Operation("d1", DISPENSE, fluid="kcl")); a.add(Operation("d2", DISPENSE, fluid="dna"))
>>> a.add(Operation("m", MIX, duration=3)); a.add(Operation("o", OUTPUT))
>>> for u, v in [("d1", "m"), ("d2", "m"), ("m", "o")]: a.connect(u, v)
>>> a.check(); [op.id for op in a.topological()]
['d1', 'd2', 'm', 'o']
>>> a.connect("o", "d1")
>>> a.check()
Traceback (most recent call last):
...
dmfb.errors.InputError: assay tiny: the sequencing graph has a cycle: d1 -> m -> o -> d1
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import networkx as nx

from dmfb.errors import InputError
from dmfb.model import Cell, Rect

DISPENSE = "DISPENSE"
MIX = "MIX"
SPLIT = "SPLIT"
DILUTE = "DILUTE"
DETECT = "DETECT"
HEAT = "HEAT"
OUTPUT = "OUTPUT"

OP_KINDS = (DISPENSE, MIX, SPLIT, DILUTE, DETECT, HEAT, OUTPUT)
"""Every operation kind of a sequencing graph."""

DEGREES: dict[str, tuple[int, int]] = {
    DISPENSE: (0, 1),
    MIX: (2, 1),
    SPLIT: (1, 2),
    DILUTE: (2, 2),
    DETECT: (1, 1),
    HEAT: (1, 1),
    OUTPUT: (1, 0),
}
"""``kind -> (droplets in, droplets out)``: the in- and out-degree each node must have."""

SITE_KINDS = (MIX, SPLIT, DILUTE, DETECT, HEAT)
"""Operations that run on a module site of the chip (the others use reservoirs)."""

SIDES = ("north", "south", "east", "west")


@dataclass(frozen=True)
class Operation:
    """One node: ``kind``, ``duration`` in seconds (site operations), ``fluid`` (DISPENSE)."""

    id: str
    kind: str
    duration: int = 0
    fluid: str = ""
    label: str = ""


class Assay:
    """A sequencing graph: operations on a :class:`networkx.DiGraph` (attribute ``op``)."""

    def __init__(self, name: str, graph: nx.DiGraph | None = None, source: str = "",
                 arch: str = ""):
        self.name = name
        self.arch = arch
        """The name of the architecture the assay is meant for ("" if none)."""
        self.graph = graph if graph is not None else nx.DiGraph()
        self.source = source

    def add(self, op: Operation) -> None:
        """Add operation ``op`` (its id must be new)."""
        if op.id in self.graph:
            raise InputError(f"assay {self.name}: duplicate node id {op.id!r}",
                             file=self.source or None)
        self.graph.add_node(op.id, op=op)

    def connect(self, parent: str, child: str) -> None:
        """Add the edge (one droplet) ``parent -> child``; both must exist."""
        for end in (parent, child):
            if end not in self.graph:
                raise InputError(f"assay {self.name}: edge ({parent}, {child}) names an unknown "
                                 f"node {end!r} (dangling edge)", file=self.source or None)
        if self.graph.has_edge(parent, child):
            raise InputError(f"assay {self.name}: duplicate edge ({parent}, {child})",
                             file=self.source or None)
        self.graph.add_edge(parent, child)

    def op(self, node: str) -> Operation:
        """The operation of node ``node``."""
        return self.graph.nodes[node]["op"]

    def ops(self) -> list[Operation]:
        """Every operation, in insertion order."""
        return [self.graph.nodes[n]["op"] for n in self.graph.nodes]

    def parents(self, node: str) -> list[str]:
        """The producers of the droplets ``node`` consumes."""
        return list(self.graph.predecessors(node))

    def children(self, node: str) -> list[str]:
        """The consumers of the droplets ``node`` produces."""
        return list(self.graph.successors(node))

    def topological(self) -> list[Operation]:
        """The operations in a deterministic topological order (ties by insertion order)."""
        order = {n: i for i, n in enumerate(self.graph.nodes)}
        return [self.op(n) for n in nx.lexicographical_topological_sort(
            self.graph, key=lambda n: order[n])]

    def counts(self) -> dict[str, int]:
        """The number of operations of each kind (kinds that occur)."""
        out: dict[str, int] = {}
        for op in self.ops():
            out[op.kind] = out.get(op.kind, 0) + 1
        return out

    def check(self, arch: Architecture | None = None) -> None:
        """Raise :class:`InputError` for a cycle, a wrong degree, a bad duration or fluid.

        With ``arch``: every DISPENSE fluid has an input reservoir, every DETECT/HEAT a
        detector/heater site, and an OUTPUT needs an output reservoir.
        """
        where = self.source or None
        try:
            cycle = nx.find_cycle(self.graph)
        except nx.NetworkXNoCycle:
            cycle = None
        if cycle:
            path = " -> ".join([str(u) for u, _ in cycle] + [str(cycle[0][0])])
            raise InputError(f"assay {self.name}: the sequencing graph has a cycle: {path}",
                             file=where)
        for op in self.ops():
            if op.kind not in DEGREES:
                raise InputError(f"assay {self.name}: node {op.id}: unknown operation "
                                 f"{op.kind!r} (expected one of {', '.join(OP_KINDS)})",
                                 file=where)
            want_in, want_out = DEGREES[op.kind]
            got_in, got_out = self.graph.in_degree(op.id), self.graph.out_degree(op.id)
            if (got_in, got_out) != (want_in, want_out):
                raise InputError(
                    f"assay {self.name}: node {op.id} ({op.kind}) has {got_in} input and "
                    f"{got_out} output droplet(s); a {op.kind} takes {want_in} and gives "
                    f"{want_out}", file=where)
            if op.kind in SITE_KINDS and op.duration <= 0:
                raise InputError(f"assay {self.name}: node {op.id} ({op.kind}): duration must "
                                 f"be a positive number of seconds, not {op.duration}",
                                 file=where)
            if op.kind == DISPENSE and not op.fluid:
                raise InputError(f"assay {self.name}: node {op.id} (DISPENSE) names no fluid",
                                 file=where)
        if arch is not None:
            self._check_arch(arch)

    def _check_arch(self, arch: Architecture) -> None:
        where = self.source or None
        fluids = arch.fluids()
        for op in self.ops():
            if op.kind == DISPENSE and op.fluid not in fluids:
                raise InputError(
                    f"assay {self.name}: node {op.id} dispenses unknown fluid {op.fluid!r}: "
                    f"architecture {arch.name} has inputs for {', '.join(sorted(fluids))}",
                    file=where)
            if op.kind == DETECT and not any(s.detector for s in arch.sites):
                raise InputError(f"assay {self.name}: node {op.id} needs a detector; "
                                 f"architecture {arch.name} has none", file=where)
            if op.kind == HEAT and not any(s.heater for s in arch.sites):
                raise InputError(f"assay {self.name}: node {op.id} needs a heater; "
                                 f"architecture {arch.name} has none", file=where)
            if op.kind == OUTPUT and not arch.outputs():
                raise InputError(f"assay {self.name}: node {op.id} needs an output reservoir; "
                                 f"architecture {arch.name} has none", file=where)
            fl = [self.op(p).fluid for p in self.parents(op.id) if self.op(p).kind == DISPENSE]
            for f in set(fl):
                if fl.count(f) > len(arch.inputs(f)):
                    raise InputError(
                        f"assay {self.name}: node {op.id} takes {fl.count(f)} freshly dispensed "
                        f"droplets of {f!r}, but architecture {arch.name} has "
                        f"{len(arch.inputs(f))} reservoir(s) of it (a droplet waits on its "
                        "reservoir's port)", file=where)
            if op.kind in SITE_KINDS and not arch.sites:
                raise InputError(f"assay {self.name}: architecture {arch.name} has no module "
                                 "sites", file=where)


@dataclass(frozen=True)
class Reservoir:
    """An input (``fluid``), output or waste reservoir at ``pos`` along ``side`` of the chip.

    ``pos`` is an x for the north/south sides and a y for east/west (model coordinates).
    """

    name: str
    kind: str
    side: str
    pos: int
    fluid: str = ""

    def cell(self, width: int, height: int) -> Cell:
        """The port cell on the array's edge where droplets enter or leave."""
        return {
            "north": (self.pos, height - 1),
            "south": (self.pos, 0),
            "west": (0, self.pos),
            "east": (width - 1, self.pos),
        }[self.side]


@dataclass(frozen=True)
class Site:
    """A module location: electrodes ``rect``, the port cell ``io`` and its equipment.

    Droplets enter and leave a site at ``io`` (on its boundary); a SPLIT's second droplet
    leaves at :attr:`io2`, two cells further in along the site's middle row.
    """

    name: str
    rect: Rect
    io: Cell
    detector: bool = False
    heater: bool = False

    @property
    def inward(self) -> int:
        """+1 if the site extends to the right of ``io``, else -1."""
        return 1 if self.io[0] == self.rect.x1 else -1

    @property
    def io2(self) -> Cell:
        """Where the second droplet of a split waits."""
        return (self.io[0] + 2 * self.inward, self.io[1])

    def ring(self, width: int, height: int) -> Rect:
        """The site plus its one-cell segregation ring, clipped to the array."""
        r = self.rect
        return Rect(max(0, r.x1 - 1), max(0, r.y1 - 1), min(width - 1, r.x2 + 1),
                    min(height - 1, r.y2 + 1), r.name or self.name)


@dataclass(frozen=True)
class ModuleType:
    """A library module (e.g. a 2x4 mixer): its footprint and nominal operation time."""

    name: str
    width: int
    height: int
    time_s: int = 0


@dataclass(frozen=True)
class Architecture:
    """A chip: array size, reservoirs, module sites, library and clock.

    ``dispense_s`` is the time a reservoir takes to dispense one droplet; ``clock_hz`` the
    electrode clock (cycles per second of the schedule).
    """

    name: str
    width: int
    height: int
    reservoirs: tuple[Reservoir, ...]
    sites: tuple[Site, ...]
    library: tuple[ModuleType, ...] = ()
    clock_hz: int = 100
    dispense_s: int = 2
    source: str = field(default="", compare=False)
    notes: tuple[str, ...] = field(default=(), compare=False)

    def fluids(self) -> set[str]:
        """The fluids some input reservoir dispenses."""
        return {r.fluid for r in self.reservoirs if r.kind == "input"}

    def inputs(self, fluid: str) -> list[Reservoir]:
        """The input reservoirs of ``fluid``."""
        return [r for r in self.reservoirs if r.kind == "input" and r.fluid == fluid]

    def outputs(self) -> list[Reservoir]:
        """The output reservoirs (output first, then waste)."""
        return ([r for r in self.reservoirs if r.kind == "output"]
                + [r for r in self.reservoirs if r.kind == "waste"])

    def port(self, reservoir: Reservoir) -> Cell:
        """The port cell of ``reservoir`` on this chip."""
        return reservoir.cell(self.width, self.height)

    def sites_for(self, kind: str) -> list[Site]:
        """The sites that can run an operation of ``kind``."""
        if kind == DETECT:
            return [s for s in self.sites if s.detector]
        if kind == HEAT:
            return [s for s in self.sites if s.heater]
        return list(self.sites)

    def check(self) -> None:
        """Raise :class:`InputError` for reservoirs or sites that do not fit the chip."""
        where = self.source or None
        if self.width < 3 or self.height < 3:
            raise InputError(f"architecture {self.name}: array {self.width}x{self.height} is "
                             "too small (at least 3x3)", file=where)
        names: set[str] = set()
        for r in self.reservoirs:
            if r.name in names:
                raise InputError(f"architecture {self.name}: duplicate reservoir {r.name!r}",
                                 file=where)
            names.add(r.name)
            if r.kind not in ("input", "output", "waste"):
                raise InputError(f"architecture {self.name}: reservoir {r.name}: kind must be "
                                 f"input, output or waste, not {r.kind!r}", file=where)
            if r.side not in SIDES:
                raise InputError(f"architecture {self.name}: reservoir {r.name}: side must be "
                                 f"one of {', '.join(SIDES)}, not {r.side!r}", file=where)
            limit = self.width if r.side in ("north", "south") else self.height
            if not 0 <= r.pos < limit:
                raise InputError(f"architecture {self.name}: reservoir {r.name}: position "
                                 f"{r.pos} is off the {r.side} side (0..{limit - 1})", file=where)
            if r.kind == "input" and not r.fluid:
                raise InputError(f"architecture {self.name}: input reservoir {r.name} names "
                                 "no fluid", file=where)
        ports = [self.port(r) for r in self.reservoirs]
        if len(set(ports)) != len(ports):
            raise InputError(f"architecture {self.name}: two reservoirs share a port cell",
                             file=where)
        for i, s in enumerate(self.sites):
            r = s.rect
            if not (0 <= r.x1 <= r.x2 < self.width and 0 <= r.y1 <= r.y2 < self.height):
                raise InputError(f"architecture {self.name}: site {s.name} ({r.x1}, {r.y1})..("
                                 f"{r.x2}, {r.y2}) is off the {self.width}x{self.height} array",
                                 file=where)
            if r.x2 - r.x1 < 2:
                raise InputError(f"architecture {self.name}: site {s.name} must be at least 3 "
                                 "cells wide (a split needs a 1x3 strip)", file=where)
            if s.io[0] not in (r.x1, r.x2) or not r.contains(s.io):
                raise InputError(f"architecture {self.name}: site {s.name}: io {s.io} must be "
                                 "a cell on the site's left or right edge", file=where)
            for t in self.sites[:i]:
                if _chebyshev(r, t.rect) < 2:
                    raise InputError(f"architecture {self.name}: sites {t.name} and {s.name} "
                                     "need at least one free cell between them", file=where)
            for p in ports:
                if s.ring(self.width, self.height).contains(p):
                    raise InputError(f"architecture {self.name}: a port cell {p} lies in site "
                                     f"{s.name} or its segregation ring", file=where)


def _chebyshev(a: Rect, b: Rect) -> int:
    """The Chebyshev distance between the nearest cells of two rectangles."""
    dx = max(0, b.x1 - a.x2, a.x1 - b.x2)
    dy = max(0, b.y1 - a.y2, a.y1 - b.y2)
    return max(dx, dy)


@dataclass
class Slot:
    """One scheduled operation: it runs ``[start, end)`` on ``resource`` and holds it until
    ``hold`` (when the last droplet it produced has left; an OUTPUT holds its port 1 s)."""

    op: str
    start: int
    end: int
    hold: int
    resource: str


@dataclass
class Schedule:
    """Start times and resource bindings of every operation, with the bounds beside them."""

    assay: str
    arch: str
    slots: dict[str, Slot]
    method: str = ""
    status: str = ""
    """``optimal`` (proven), ``feasible`` or ``heuristic`` (list scheduler)."""
    lower_bound: int = 0
    bounds: dict[str, int] = field(default_factory=dict)
    cpu_time: float = 0.0

    @property
    def makespan(self) -> int:
        """The time the last operation ends (an OUTPUT ends when its droplet arrives)."""
        return max((s.end for s in self.slots.values()), default=0)

    def to_dict(self) -> dict:
        """A JSON-ready dict (``dmfb-schedule/1``)."""
        return {
            "format": "dmfb-schedule/1", "assay": self.assay, "arch": self.arch,
            "method": self.method, "status": self.status, "makespan_s": self.makespan,
            "lower_bound_s": self.lower_bound, "bounds": dict(self.bounds),
            "cpu_time": round(self.cpu_time, 4),
            "operations": [{"id": s.op, "start": s.start, "end": s.end, "hold": s.hold,
                            "resource": s.resource} for s in self.slots.values()],
        }


def build_assay(name: str, nodes: Iterable[Operation], edges: Iterable[tuple[str, str]],
                source: str = "") -> Assay:
    """An assay from its nodes and edges (not yet checked; call :meth:`Assay.check`)."""
    a = Assay(name, source=source)
    for op in nodes:
        a.add(op)
    for u, v in edges:
        a.connect(u, v)
    return a


__all__ = [
    "DEGREES",
    "DETECT",
    "DILUTE",
    "DISPENSE",
    "HEAT",
    "MIX",
    "OP_KINDS",
    "OUTPUT",
    "SITE_KINDS",
    "SPLIT",
    "Architecture",
    "Assay",
    "ModuleType",
    "Operation",
    "Reservoir",
    "Schedule",
    "Site",
    "Slot",
    "build_assay",
]
