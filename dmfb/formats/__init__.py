"""Readers and writers of the benchmark formats and the project's JSON formats.

:func:`detect_format` tells the format from the text itself; :func:`read_problem_text`
parses any of them. Quirks that are accepted emit a :class:`FormatWarning`.

>>> detect_format("grid 12 12 500\\n"), detect_format("ARRAY: 16 16\\n"), detect_format("{}")
('suite', 'assay', 'json')
"""

from __future__ import annotations

from dmfb.errors import InputError
from dmfb.formats._common import FormatWarning
from dmfb.formats.assay import read_assay, write_assay
from dmfb.formats.jsonfmt import (
    read_problem_json,
    read_solution_json,
    write_problem_json,
    write_solution_json,
)
from dmfb.formats.suite import read_suite, write_suite
from dmfb.model import Problem

FORMATS = ("json", "assay", "suite")
"""The problem formats :func:`write_problem_text` can write."""


def detect_format(text: str, file: str | None = None) -> str:
    """``"assay"``, ``"suite"`` or ``"json"`` from the first meaningful line of ``text``."""
    for number, raw in enumerate(text.splitlines(), start=1):
        words = raw.split()
        if not words or words[0].startswith("#") or words[0] == "blk":
            continue
        if words[0].startswith("{"):
            return "json"
        if words[0] == "ARRAY:":
            return "assay"
        if words[0] == "grid":
            return "suite"
        raise InputError(f"unknown format: expected 'ARRAY: W H' (assay), 'grid W H T' (suite) "
                         f"or a JSON object, got {raw.strip()[:40]!r}", file=file, line=number)
    raise InputError("empty file, expected a problem (assay, suite or JSON)", file=file, line=1)


def read_problem_text(text: str, *, name: str = "", file: str | None = None) -> Problem:
    """Parse a problem in any supported format (detected from ``text``)."""
    kind = detect_format(text, file)
    if kind == "json":
        problem = read_problem_json(text, file=file)
        return problem if not name or problem.name else _renamed(problem, name)
    if kind == "assay":
        return read_assay(text, name=name, file=file)
    return read_suite(text, name=name, file=file)


def write_problem_text(problem: Problem, format: str = "json") -> str:
    """The text of ``problem`` in ``format`` (one of :data:`FORMATS`)."""
    writers = {"json": write_problem_json, "assay": write_assay, "suite": write_suite}
    if format not in writers:
        raise InputError(f"unknown problem format {format!r}, expected one of {', '.join(FORMATS)}")
    return writers[format](problem)


def _renamed(problem: Problem, name: str) -> Problem:
    from dataclasses import replace

    return replace(problem, name=name)


__all__ = [
    "FORMATS",
    "FormatWarning",
    "detect_format",
    "read_assay",
    "read_problem_json",
    "read_problem_text",
    "read_solution_json",
    "read_suite",
    "write_assay",
    "write_problem_json",
    "write_problem_text",
    "write_solution_json",
    "write_suite",
]
