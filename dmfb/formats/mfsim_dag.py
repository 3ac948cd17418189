"""The plain-text DAG format of MFSim users: ``NODE (...)`` and ``EDGE (parent, child)`` lines.

Node lines by kind (``//`` starts a comment; other keywords such as ``DAGNAME``, ``TIME``,
``SIZE``, ``MOD`` are read or ignored):

* ``NODE (id, DISPENSE, fluid, volume, label)``
* ``NODE (id, MIX|SPLIT|DILUTE|DETECT, drops, seconds, label)``
* ``NODE (id, HEAT, seconds, label)``
* ``NODE (id, OUTPUT, sink, label)``

>>> text = '''DAGNAME (tiny)
... NODE (1, DISPENSE, kcl, 10, D1)
... NODE (2, DISPENSE, dna, 10, D2)
... NODE (3, MIX, 2, 3, M1) // two drops, 3 s
... NODE (4, OUTPUT, output, O1)
... EDGE (1, 3)
... EDGE (2, 3)
... EDGE (3, 4)'''
>>> a = read_mfsim_dag(text)
>>> a.name, a.op("3").duration, read_mfsim_dag(write_mfsim_dag(a)).counts() == a.counts()
('tiny', 3, True)
"""

from __future__ import annotations

import re

from dmfb.bioassay import (
    DETECT,
    DILUTE,
    DISPENSE,
    HEAT,
    MIX,
    OP_KINDS,
    OUTPUT,
    SPLIT,
    Assay,
    Operation,
)
from dmfb.errors import InputError

_LINE = re.compile(r"^\s*([A-Za-z_]+)\s*\((.*)\)\s*$")


def _int(value: str, what: str, file: str | None, line: int) -> int:
    try:
        return int(value)
    except ValueError:
        try:
            f = float(value)
        except ValueError:
            raise InputError(f"{what}: expected a number, got {value!r}", file=file,
                             line=line) from None
        if f != int(f):
            raise InputError(f"{what}: expected whole seconds, got {value!r}", file=file,
                             line=line) from None
        return int(f)


def read_mfsim_dag(text: str, *, name: str = "", file: str | None = None) -> Assay:
    """Parse an MFSim DAG; raises :class:`InputError` naming the line of a bad node or edge."""
    assay = Assay(name or "dag", source=file or "")
    edges: list[tuple[str, str, int]] = []
    seen = False
    for number, raw in enumerate(text.splitlines(), start=1):
        body = raw.split("//", 1)[0].strip()
        if not body:
            continue
        m = _LINE.match(body)
        if not m:
            raise InputError(f"expected 'KEYWORD (...)', got {body[:40]!r}", file=file,
                             line=number)
        key, args = m.group(1).upper(), [a.strip() for a in m.group(2).split(",")]
        if key == "DAGNAME":
            if not name:
                assay.name = m.group(2).strip() or assay.name
            continue
        if key == "EDGE":
            if len(args) != 2 or not all(args):
                raise InputError(f"expected 'EDGE (parent, child)', got {body!r}", file=file,
                                 line=number)
            edges.append((args[0], args[1], number))
            continue
        if key != "NODE":
            continue  # TIME, SIZE, MOD, ...: the architecture's business, not the graph's
        seen = True
        if len(args) < 2:
            raise InputError(f"expected 'NODE (id, TYPE, ...)', got {body!r}", file=file,
                             line=number)
        nid, kind = args[0], args[1].upper()
        if kind not in OP_KINDS:
            raise InputError(f"node {nid}: unknown operation {args[1]!r} (expected one of "
                             f"{', '.join(OP_KINDS)})", file=file, line=number)
        want = {DISPENSE: 5, OUTPUT: 4, HEAT: 4}.get(kind, 5)
        if len(args) != want:
            raise InputError(f"node {nid}: a {kind} node has {want} fields, got {len(args)}: "
                             f"{body!r}", file=file, line=number)
        if kind == DISPENSE:
            op = Operation(nid, kind, fluid=args[2], label=args[4])
        elif kind == OUTPUT:
            op = Operation(nid, kind, fluid=args[2], label=args[3])
        elif kind == HEAT:
            op = Operation(nid, kind, _int(args[2], f"node {nid}: seconds", file, number),
                           label=args[3])
        else:
            drops = _int(args[2], f"node {nid}: drops", file, number)
            if kind in (MIX, DILUTE) and drops != 2:
                raise InputError(f"node {nid}: a {kind} of {drops} droplets is not supported "
                                 "(exactly 2)", file=file, line=number)
            op = Operation(nid, kind, _int(args[3], f"node {nid}: seconds", file, number),
                           label=args[4])
        if nid in assay.graph:
            raise InputError(f"duplicate node id {nid!r}", file=file, line=number)
        assay.add(op)
    if not seen:
        raise InputError("no NODE lines: not an MFSim DAG", file=file, line=1)
    for u, v, number in edges:
        for end in (u, v):
            if end not in assay.graph:
                raise InputError(f"edge ({u}, {v}) names an unknown node {end!r} (dangling "
                                 "edge)", file=file, line=number)
        if assay.graph.has_edge(u, v):
            raise InputError(f"duplicate edge ({u}, {v})", file=file, line=number)
        assay.connect(u, v)
    assay.check()
    return assay


def write_mfsim_dag(assay: Assay) -> str:
    """The MFSim DAG text of ``assay``."""
    out = [f"DAGNAME ({assay.name})"]
    for op in assay.ops():
        label = op.label or f"{op.kind.lower()}{op.id}"
        if op.kind == DISPENSE:
            out.append(f"NODE ({op.id}, DISPENSE, {op.fluid}, 10, {label})")
        elif op.kind == OUTPUT:
            out.append(f"NODE ({op.id}, OUTPUT, {op.fluid or 'output'}, {label})")
        elif op.kind == HEAT:
            out.append(f"NODE ({op.id}, HEAT, {op.duration}, {label})")
        else:
            drops = 2 if op.kind in (MIX, DILUTE) else 1
            assert op.kind in (MIX, DILUTE, SPLIT, DETECT)
            out.append(f"NODE ({op.id}, {op.kind}, {drops}, {op.duration}, {label})")
    out += [f"EDGE ({u}, {v})" for u, v in assay.graph.edges]
    return "\n".join(out) + "\n"


__all__ = ["read_mfsim_dag", "write_mfsim_dag"]
