"""Versioned JSON for sequencing graphs (``dmfb-bioassay/1``) and chips (``dmfb-architecture/1``).

Like the problem and solution formats (:mod:`dmfb.formats.jsonfmt`), a document carries its
``format`` and an error names the field and its line. An architecture may give its
coordinates with ``"origin": "top-left"`` (y pointing down, as in MFSim's files); they are
turned into the model's bottom-left origin on reading. The bundled assays (``pcr``,
``ivd_2x2`` ... ``ivd_4x4``, ``protein``) and their architectures load by name.

>>> a = load_assay("pcr")
>>> a.counts()["MIX"], a.graph.number_of_edges(), a.arch
(7, 15, 'pcr')
>>> arch = load_architecture("ivd")
>>> arch.width, arch.height, sum(s.detector for s in arch.sites)
(15, 19, 8)
>>> read_assay_json(write_assay_json(a)).counts() == a.counts()
True
"""

from __future__ import annotations

import json
import os
from importlib.resources import files
from pathlib import Path
from typing import Any

from dmfb.bioassay import (
    OP_KINDS,
    Architecture,
    Assay,
    ModuleType,
    Operation,
    Reservoir,
    Site,
)
from dmfb.errors import InputError
from dmfb.formats.jsonfmt import field_name, line_of
from dmfb.model import Rect

ASSAY_FORMAT = "dmfb-bioassay/1"
ARCH_FORMAT = "dmfb-architecture/1"


class _Doc:
    """A parsed JSON document and the text it came from, for errors with lines."""

    def __init__(self, text: str, file: str | None, fmt: str):
        self.text, self.file = text, file
        if not text.strip():
            raise InputError("empty file, expected a JSON document", file=file, line=1)
        try:
            self.doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"invalid JSON: {exc.msg} (column {exc.colno})", file=file,
                             line=exc.lineno) from None
        if not isinstance(self.doc, dict):
            raise InputError(f"expected a JSON object with \"format\": {fmt!r}", file=file,
                             line=1)
        if self.doc.get("format") != fmt:
            self.fail(("format",), f"expected {fmt!r}, got {self.doc.get('format')!r}")

    def fail(self, path: tuple, message: str) -> None:
        raise InputError(f"{field_name(path)}: {message}", file=self.file,
                         line=line_of(self.text, path))

    def get(self, path: tuple, kind: type | tuple, default: Any = ...) -> Any:
        node: Any = self.doc
        for p in path:
            try:
                node = node[p]
            except (KeyError, IndexError, TypeError):
                if default is not ...:
                    return default
                self.fail(path[:-1], f"missing required field {path[-1]!r}")
        ok = isinstance(node, kind) and not (isinstance(node, bool) and kind in (int, (int,)))
        if not ok:
            names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            self.fail(path, f"expected {names}, got {json.dumps(node)[:40]}")
        return node

    def cell(self, path: tuple) -> tuple[int, int]:
        v = self.get(path, list)
        if len(v) != 2 or not all(isinstance(c, int) and not isinstance(c, bool) for c in v):
            self.fail(path, f"expected [x, y] integers, got {json.dumps(v)}")
        return (v[0], v[1])


def read_assay_json(text: str, *, file: str | None = None) -> Assay:
    """Parse a ``dmfb-bioassay/1`` document and check its graph (cycles, degrees, ...)."""
    d = _Doc(text, file, ASSAY_FORMAT)
    name = d.get(("name",), str)
    assay = Assay(name, source=file or "")
    assay.arch = d.get(("architecture",), str, "")
    nodes = d.get(("nodes",), list)
    for i, _ in enumerate(nodes):
        nid = d.get(("nodes", i, "id"), (str, int))
        kind = d.get(("nodes", i, "kind"), str)
        if kind not in OP_KINDS:
            d.fail(("nodes", i, "kind"), f"unknown operation {kind!r} "
                   f"(expected one of {', '.join(OP_KINDS)})")
        dur = d.get(("nodes", i, "duration"), int, 0)
        fluid = d.get(("nodes", i, "fluid"), str, "")
        label = d.get(("nodes", i, "label"), str, "")
        if str(nid) in assay.graph:
            d.fail(("nodes", i, "id"), f"duplicate node id {nid!r}")
        assay.add(Operation(str(nid), kind, dur, fluid, label))
    edges = d.get(("edges",), list)
    for i, _ in enumerate(edges):
        e = d.get(("edges", i), list)
        if len(e) != 2:
            d.fail(("edges", i), f"expected [parent, child], got {json.dumps(e)}")
        u, v = str(e[0]), str(e[1])
        for end in (u, v):
            if end not in assay.graph:
                d.fail(("edges", i), f"edge ({u}, {v}) names an unknown node {end!r} "
                       "(dangling edge)")
        if assay.graph.has_edge(u, v):
            d.fail(("edges", i), f"duplicate edge ({u}, {v})")
        assay.connect(u, v)
    assay.check()
    return assay


def write_assay_json(assay: Assay) -> str:
    """The ``dmfb-bioassay/1`` text of ``assay`` (one node or edge per line)."""
    lines = ["{", f'  "format": "{ASSAY_FORMAT}",', f'  "name": {json.dumps(assay.name)},']
    arch = getattr(assay, "arch", "")
    if arch:
        lines.append(f'  "architecture": {json.dumps(arch)},')
    nodes = []
    for op in assay.ops():
        item: dict[str, Any] = {"id": op.id, "kind": op.kind}
        if op.duration:
            item["duration"] = op.duration
        if op.fluid:
            item["fluid"] = op.fluid
        if op.label:
            item["label"] = op.label
        nodes.append("    " + json.dumps(item))
    lines.append('  "nodes": [\n' + ",\n".join(nodes) + "\n  ],")
    edges = ["    " + json.dumps([u, v]) for u, v in assay.graph.edges]
    lines.append('  "edges": [\n' + ",\n".join(edges) + "\n  ]")
    return "\n".join(lines) + "\n}\n"


def read_architecture_json(text: str, *, file: str | None = None) -> Architecture:
    """Parse a ``dmfb-architecture/1`` document into model coordinates and check it."""
    d = _Doc(text, file, ARCH_FORMAT)
    name = d.get(("name",), str)
    w, h = d.get(("width",), int), d.get(("height",), int)
    origin = d.get(("origin",), str, "bottom-left")
    if origin not in ("bottom-left", "top-left"):
        d.fail(("origin",), f"expected 'bottom-left' or 'top-left', got {origin!r}")
    flip = origin == "top-left"

    def y(v: int) -> int:
        return h - 1 - v if flip else v

    reservoirs = []
    for i, _ in enumerate(d.get(("reservoirs",), list)):
        side = d.get(("reservoirs", i, "side"), str)
        pos = d.get(("reservoirs", i, "pos"), int)
        if flip and side in ("east", "west"):
            pos = y(pos)
        if flip and side in ("north", "south"):
            pass  # x is not flipped; north stays the top side
        reservoirs.append(Reservoir(d.get(("reservoirs", i, "name"), str),
                                    d.get(("reservoirs", i, "kind"), str), side, pos,
                                    d.get(("reservoirs", i, "fluid"), str, "")))
    sites = []
    for i, _ in enumerate(d.get(("sites",), list)):
        r = d.get(("sites", i, "rect"), list)
        if len(r) != 4 or not all(isinstance(c, int) and not isinstance(c, bool) for c in r):
            d.fail(("sites", i, "rect"), f"expected [x1, y1, x2, y2] integers, got {r}")
        x1, y1, x2, y2 = r
        if x1 > x2 or y1 > y2:
            d.fail(("sites", i, "rect"), f"inverted rectangle {r}")
        sname = d.get(("sites", i, "name"), str)
        ya, yb = sorted((y(y1), y(y2)))
        io = d.cell(("sites", i, "io"))
        sites.append(Site(sname, Rect(x1, ya, x2, yb, sname), (io[0], y(io[1])),
                          d.get(("sites", i, "detector"), bool, False),
                          d.get(("sites", i, "heater"), bool, False)))
    library = []
    for i, _ in enumerate(d.get(("library",), list, [])):
        library.append(ModuleType(d.get(("library", i, "name"), str),
                                  d.get(("library", i, "width"), int),
                                  d.get(("library", i, "height"), int),
                                  d.get(("library", i, "time_s"), int, 0)))
    arch = Architecture(name, w, h, tuple(reservoirs), tuple(sites), tuple(library),
                        clock_hz=d.get(("clock_hz",), int, 100),
                        dispense_s=d.get(("dispense_s",), int, 2), source=file or "")
    if arch.clock_hz <= 0 or arch.dispense_s < 0:
        d.fail(("clock_hz",), "clock_hz must be positive and dispense_s not negative")
    arch.check()
    return arch


def write_architecture_json(arch: Architecture) -> str:
    """The ``dmfb-architecture/1`` text of ``arch`` (model coordinates, bottom-left)."""
    doc = {
        "format": ARCH_FORMAT, "name": arch.name, "width": arch.width, "height": arch.height,
        "origin": "bottom-left", "clock_hz": arch.clock_hz, "dispense_s": arch.dispense_s,
    }
    res = [json.dumps({"name": r.name, "kind": r.kind, "side": r.side, "pos": r.pos,
                       **({"fluid": r.fluid} if r.fluid else {})}) for r in arch.reservoirs]
    sites = [json.dumps({"name": s.name, "rect": [s.rect.x1, s.rect.y1, s.rect.x2, s.rect.y2],
                         "io": list(s.io), "detector": s.detector, "heater": s.heater})
             for s in arch.sites]
    lib = [json.dumps({"name": m.name, "width": m.width, "height": m.height,
                       "time_s": m.time_s}) for m in arch.library]
    head = json.dumps(doc, indent=2)[:-2]

    def block(key: str, items: list[str]) -> str:
        return f'  "{key}": [\n' + ",\n".join("    " + x for x in items) + "\n  ]"

    return head + ",\n" + ",\n".join([block("reservoirs", res), block("sites", sites),
                                      block("library", lib)]) + "\n}\n"


def _data(kind: str):
    return files("dmfb").joinpath("data", "assays", kind)


def bundled_assays() -> list[str]:
    """The names of the bundled assays."""
    order = ["pcr", "ivd_2x2", "ivd_2x3", "ivd_3x3", "ivd_3x4", "ivd_4x4", "protein"]
    have = sorted(e.name.removesuffix(".json") for e in _data("graphs").iterdir()
                  if e.name.endswith(".json"))
    return [n for n in order if n in have] + [n for n in have if n not in order]


def bundled_architectures() -> list[str]:
    """The names of the bundled architectures."""
    return sorted(e.name.removesuffix(".json") for e in _data("architectures").iterdir()
                  if e.name.endswith(".json"))


def _load(spec: str | os.PathLike, kind: str, reader, names):
    path = os.fspath(spec)
    if os.path.exists(path):
        from dmfb.io import read_text

        text = read_text(path)
        if kind == "graphs" and not text.lstrip().startswith("{"):
            from dmfb.formats.mfsim_dag import read_mfsim_dag

            return read_mfsim_dag(text, name=Path(path).stem, file=path)
        return reader(text, file=path)
    res = _data(kind).joinpath(f"{path}.json")
    if not res.is_file():
        what = "assay" if kind == "graphs" else "architecture"
        raise InputError(f"no such file or bundled {what} (bundled: {', '.join(names())})",
                         file=path)
    return reader(res.read_text("utf-8"), file=f"bundled:{path}")


def load_assay(spec: str | os.PathLike) -> Assay:
    """An assay from a file (``dmfb-bioassay/1`` JSON or MFSim DAG text) or a bundled name."""
    return _load(spec, "graphs", read_assay_json, bundled_assays)


def load_architecture(spec: str | os.PathLike) -> Architecture:
    """An architecture from a ``dmfb-architecture/1`` file or a bundled name."""
    return _load(spec, "architectures", read_architecture_json, bundled_architectures)


__all__ = [
    "ARCH_FORMAT",
    "ASSAY_FORMAT",
    "bundled_architectures",
    "bundled_assays",
    "load_architecture",
    "load_assay",
    "read_architecture_json",
    "read_assay_json",
    "write_architecture_json",
    "write_assay_json",
]
