"""The project's versioned JSON formats: ``dmfb-problem/1`` and ``dmfb-solution/1``.

Cells are ``[x, y]``, origin bottom-left, as in the benchmark files. Documents are checked
against the JSON Schema files in :mod:`dmfb.schema` by a small built-in checker (a subset
of JSON Schema: type, const, required, properties, items, min/maxItems, minimum, $ref), so
an error names the field (``subproblems[0].droplets[2].route[5]``) and its line.

>>> from dmfb.model import DropletRoute, Solution, SubproblemSolution
>>> sol = Solution("tiny", [SubproblemSolution(1, True, [
...     DropletRoute("a", (0, 0), (1, 0), [(0, 0), (1, 0)])])], router="demo")
>>> read_solution_json(write_solution_json(sol)) == sol
True
"""

from __future__ import annotations

import bisect
import json
import math
import re
from typing import Any

from dmfb.errors import InputError
from dmfb.formats._common import SubLines, check_size, check_subproblem
from dmfb.model import DropletRoute, Net, Problem, Rect, Solution, Subproblem, SubproblemSolution
from dmfb.schema import load_schema

PROBLEM_FORMAT = "dmfb-problem/1"
SOLUTION_FORMAT = "dmfb-solution/1"

Path = tuple[str | int, ...]

MAX_INT = 2**53 - 1
"""The largest integer a document may hold (JSON's safe range; numpy's int64 holds it)."""


def field_name(path: Path) -> str:
    """``("subproblems", 0, "index")`` -> ``"subproblems[0].index"`` (``"document"`` if empty)."""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out or "document"


_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool)
    and math.isfinite(v),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
}


def schema_errors(value: Any, schema: dict, root: dict | None = None,
                  path: Path = ()) -> list[tuple[Path, str]]:
    """Every violation of ``schema`` by ``value``, as ``(path, message)``, first one first."""
    root = root if root is not None else schema
    if "$ref" in schema:
        ref = schema["$ref"]
        node: Any = root
        for part in ref.removeprefix("#/").split("/"):
            node = node[part]
        return schema_errors(value, node, root, path)
    if "const" in schema and value != schema["const"]:
        return [(path, f"expected {json.dumps(schema['const'])}, got {json.dumps(value)}")]
    kinds = schema.get("type")
    if kinds is not None:
        kinds = [kinds] if isinstance(kinds, str) else kinds
        if not any(_TYPES[k](value) for k in kinds):
            return [(path, f"expected {' or '.join(kinds)}, got {json.dumps(value)[:40]}")]
    errors: list[tuple[Path, str]] = []
    if _TYPES["integer"](value) and abs(value) > MAX_INT:
        return [(path, f"integer too large: {str(value)[:24]}... (at most 2^53 - 1 in size)")]
    if "minimum" in schema and _TYPES["number"](value) and value < schema["minimum"]:
        errors.append((path, f"expected >= {schema['minimum']}, got {value}"))
    if isinstance(value, dict):
        for key in schema.get("required", ()):
            if key not in value:
                errors.append((path, f"missing required field {key!r}"))
        for key, sub in schema.get("properties", {}).items():
            if key in value:
                errors += schema_errors(value[key], sub, root, (*path, key))
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            errors.append((path, f"expected at least {schema['minItems']} item(s), "
                           f"got {len(value)}"))
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            errors.append((path, f"expected at most {schema['maxItems']} item(s), "
                           f"got {len(value)}"))
        if "items" in schema:
            for i, item in enumerate(value):
                errors += schema_errors(item, schema["items"], root, (*path, i))
    return errors


_TOKEN = re.compile(r'\s*("(?:[^"\\]|\\.)*"|[{}\[\]:,]|[^\s{}\[\]:,"]+)')


def line_map(text: str) -> dict[Path, int]:
    """The line where each value starts in the JSON ``text``, by path (one pass)."""
    tokens = [(m.group(1), m.start(1)) for m in _TOKEN.finditer(text)]
    out: dict[Path, int] = {}
    newlines = [m.start() for m in re.finditer("\n", text)]
    pos = 0

    def line(offset: int) -> int:
        return bisect.bisect_left(newlines, offset) + 1

    def value(path: Path) -> None:
        nonlocal pos
        tok, offset = tokens[pos]
        out[path] = line(offset)
        pos += 1
        if tok == "{":
            while tokens[pos][0] != "}":
                key = json.loads(tokens[pos][0])
                pos += 2  # the key and its colon
                value((*path, key))
                if tokens[pos][0] == ",":
                    pos += 1
            pos += 1
        elif tok == "[":
            i = 0
            while tokens[pos][0] != "]":
                value((*path, i))
                i += 1
                if tokens[pos][0] == ",":
                    pos += 1
            pos += 1

    try:
        value(())
    except (ValueError, IndexError):
        pass  # invalid JSON: keep what was mapped
    return out


def line_of(text: str, path: Path) -> int | None:
    """The line where the value at ``path`` starts in the JSON ``text`` (None if not found)."""
    return line_map(text).get(tuple(path))


def _parse(text: str, kind: str, file: str | None) -> Any:
    """Parse JSON ``text`` and check it against schema ``kind``, raising :class:`InputError`."""
    if not text.strip():
        raise InputError("empty file, expected a JSON document", file=file, line=1)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg} (column {exc.colno})", file=file,
                         line=exc.lineno) from None
    if isinstance(doc, dict) and doc.get("format") not in (None, load_schema(kind)["title"]):
        raise InputError(f"format: expected {load_schema(kind)['title']!r}, got "
                         f"{doc.get('format')!r}", file=file, line=line_of(text, ("format",)))
    errors = schema_errors(doc, load_schema(kind))
    if errors:
        path, message = errors[0]
        more = f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""
        raise InputError(f"{field_name(path)}: {message}{more}", file=file,
                         line=line_of(text, path))
    return doc


def _cell(value: list[int]) -> tuple[int, int]:
    return (value[0], value[1])


def problem_to_dict(problem: Problem) -> dict:
    """The ``dmfb-problem/1`` document of ``problem``."""
    return {
        "format": PROBLEM_FORMAT,
        "name": problem.name,
        "width": problem.width,
        "height": problem.height,
        "timing_constraint": problem.timing_constraint,
        "subproblems": [
            {
                "index": sub.index,
                "timing_constraint": sub.timing_constraint,
                "blocks": [{"name": b.name, "x1": b.x1, "y1": b.y1, "x2": b.x2, "y2": b.y2}
                           for b in sub.blocks],
                "nets": [
                    {"name": n.name, "sources": [list(s) for s in n.sources],
                     "sink": list(n.sink), "source_names": list(n.source_names),
                     "sink_name": n.sink_name}
                    for n in sub.nets
                ],
            }
            for sub in problem.subproblems
        ],
    }


def problem_from_dict(doc: dict, *, file: str | None = None, text: str | None = None
                      ) -> Problem:
    """Build and check a :class:`Problem` from a schema-valid ``dmfb-problem/1`` document.

    ``text`` (the JSON source) lets errors name their line.
    """

    lines = line_map(text) if text is not None else {}

    def where(path: Path) -> int | None:
        return lines.get(path)

    check_size(doc["width"], doc["height"], [], file, where(("width",)))
    check_size(doc["width"], doc["height"], [doc.get("timing_constraint")], file,
               where(("timing_constraint",)))
    for si, s in enumerate(doc["subproblems"]):
        check_size(doc["width"], doc["height"], [s.get("timing_constraint")], file,
                   where(("subproblems", si, "timing_constraint")),
                   what=f"array (subproblems[{si}])")
    subs = []
    seen: set[int] = set()
    for si, s in enumerate(doc["subproblems"]):
        base: Path = ("subproblems", si)
        if s["index"] in seen:
            raise InputError(f"{field_name((*base, 'index'))}: subproblem index {s['index']} "
                             "appears twice", file=file, line=where((*base, "index")))
        seen.add(s["index"])
        blocks = tuple(Rect(b["x1"], b["y1"], b["x2"], b["y2"], b.get("name", ""))
                       for b in s.get("blocks", []))
        nets = []
        for ni, n in enumerate(s["nets"]):
            names = tuple(n.get("source_names", []))
            if names and len(names) != len(n["sources"]):
                raise InputError(f"{field_name((*base, 'nets', ni, 'source_names'))}: expected "
                                 f"{len(n['sources'])} name(s), got {len(names)}", file=file,
                                 line=where((*base, "nets", ni, "source_names")))
            nets.append(Net(n["name"], tuple(_cell(c) for c in n["sources"]), _cell(n["sink"]),
                            names, n.get("sink_name", "")))
        lines_here = SubLines(
            header=where(base),
            blocks=[where((*base, "blocks", i)) for i in range(len(blocks))],
            sources=[[where((*base, "nets", i, "sources", k)) for k in range(len(n.sources))]
                     for i, n in enumerate(nets)],
            sinks=[where((*base, "nets", i, "sink")) for i in range(len(nets))],
        )
        check_subproblem(doc["width"], doc["height"], blocks, nets, lines_here, file,
                         f"subproblems[{si}] (index {s['index']}): ")
        subs.append(Subproblem(s["index"], blocks, tuple(nets), s.get("timing_constraint")))
    return Problem(doc["name"], doc["width"], doc["height"], tuple(subs),
                   doc.get("timing_constraint"), source=file or "")


def read_problem_json(text: str, *, file: str | None = None) -> Problem:
    """Parse a ``dmfb-problem/1`` document; raises :class:`InputError` naming field and line."""
    return problem_from_dict(_parse(text, "problem", file), file=file, text=text)


def write_problem_json(problem: Problem) -> str:
    """The ``dmfb-problem/1`` text of ``problem`` (one net per line)."""
    return _dump(problem_to_dict(problem))


def solution_to_dict(solution: Solution, timings: bool = True) -> dict:
    """The ``dmfb-solution/1`` document of ``solution``.

    ``work`` (deterministic) is always written; the machine-dependent ``cpu_time`` only with
    ``timings`` (``dmfb route -o`` leaves it out, so the same route gives byte-identical
    files on any machine).
    """
    doc = {
        "format": SOLUTION_FORMAT,
        "problem": solution.problem,
        "router": solution.router,
        "seed": solution.seed,
        "subproblems": [
            {
                "index": s.index,
                "routed": s.routed,
                "work": round(s.work, 6),
                "status": s.status,
                "reason": s.reason,
                "bound": s.bound,
                "droplets": [
                    {"net": d.net, "source": list(d.source), "sink": list(d.sink),
                     "route": [list(c) for c in d.route]}
                    for d in s.droplets
                ],
            }
            for s in solution.subproblems
        ],
    }
    if timings:
        for entry, s in zip(doc["subproblems"], solution.subproblems, strict=True):
            entry["cpu_time"] = s.cpu_time
    return doc


def solution_from_dict(doc: dict) -> Solution:
    """Build a :class:`Solution` from a schema-valid ``dmfb-solution/1`` document."""
    return Solution(
        problem=doc["problem"],
        router=doc.get("router", ""),
        seed=doc.get("seed"),
        subproblems=[
            SubproblemSolution(
                index=s["index"],
                routed=s["routed"],
                cpu_time=float(s.get("cpu_time", 0.0)),
                status=s.get("status", ""),
                reason=s.get("reason", ""),
                droplets=[DropletRoute(d["net"], _cell(d["source"]), _cell(d["sink"]),
                                       [_cell(c) for c in d["route"]]) for d in s["droplets"]],
                **_optional(s),
            )
            for s in doc["subproblems"]
        ],
    )


def _optional(s: dict) -> dict:
    """Fields newer than the model in use are passed only where the model has them."""
    known = SubproblemSolution.__dataclass_fields__
    return {k: s[k] for k in ("bound", "work") if k in known and s.get(k) is not None}


def read_solution_json(text: str, *, file: str | None = None) -> Solution:
    """Parse a ``dmfb-solution/1`` document; raises :class:`InputError` naming field and line.

    Only the structure is checked here; :mod:`dmfb.validate` judges the routes.
    """
    return solution_from_dict(_parse(text, "solution", file))


def write_solution_json(solution: Solution, timings: bool = True) -> str:
    """The ``dmfb-solution/1`` text of ``solution`` (one droplet route per line)."""
    return _dump(solution_to_dict(solution, timings))


def _dump(doc: dict) -> str:
    """JSON with each net, block and droplet route on one line, for readable diffs."""

    def compact(value: Any, indent: int) -> str:
        pad = "  " * indent
        if isinstance(value, dict) and not all(_leafy(v) for v in value.values()):
            items = [f"{pad}  {json.dumps(k)}: {compact(v, indent + 1)}" for k, v in value.items()]
            return "{\n" + ",\n".join(items) + f"\n{pad}}}"
        if isinstance(value, list) and not _leafy(value):
            items = [f"{pad}  {compact(v, indent + 1)}" for v in value]
            return "[\n" + ",\n".join(items) + f"\n{pad}]"
        return json.dumps(value, allow_nan=False)

    return compact(doc, 0) + "\n"


def _leafy(v: Any) -> bool:
    """A scalar or a list of scalars/cells (printed on one line)."""
    if isinstance(v, list):
        return all(not isinstance(x, dict) and (not isinstance(x, list) or all(
            not isinstance(y, list | dict) for y in x)) for x in v)
    return not isinstance(v, dict)


__all__ = [
    "PROBLEM_FORMAT",
    "SOLUTION_FORMAT",
    "field_name",
    "line_map",
    "line_of",
    "problem_from_dict",
    "problem_to_dict",
    "read_problem_json",
    "read_solution_json",
    "schema_errors",
    "solution_from_dict",
    "solution_to_dict",
    "write_problem_json",
    "write_solution_json",
]
