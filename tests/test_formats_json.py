"""The dmfb-problem/1 and dmfb-solution/1 JSON formats: schema checks, errors, round trips."""

from __future__ import annotations

import json
from importlib.resources import files

import pytest
from hypothesis import given, settings
from strategies_formats import problems, solutions

from dmfb.errors import InputError
from dmfb.formats.jsonfmt import (
    field_name,
    line_of,
    read_problem_json,
    read_solution_json,
    schema_errors,
    write_problem_json,
    write_solution_json,
)
from dmfb.io import load_problem
from dmfb.model import DropletRoute, Solution, SubproblemSolution
from dmfb.schema import load_schema

pytestmark = pytest.mark.filterwarnings("ignore::dmfb.formats.FormatWarning")

SOLUTION = """{
  "format": "dmfb-solution/1",
  "problem": "tiny",
  "router": "hand",
  "subproblems": [
    {
      "index": 1,
      "routed": true,
      "cpu_time": 0.5,
      "droplets": [
        {"net": "a", "source": [0, 0], "sink": [2, 0], "route": [[0, 0], [1, 0], [2, 0]]},
        {"net": "b", "source": [0, 4], "sink": [0, 4], "route": [[0, 4]]}
      ]
    }
  ]
}
"""


def test_issue_example_keys_are_read():
    sol = read_solution_json(SOLUTION)
    assert sol.problem == "tiny" and sol.router == "hand" and sol.seed is None
    (sub,) = sol.subproblems
    assert sub.index == 1 and sub.routed and sub.cpu_time == 0.5 and sub.status == ""
    assert sub.droplets[0] == DropletRoute("a", (0, 0), (2, 0), [(0, 0), (1, 0), (2, 0)])
    assert sub.droplets[1].arrival == 0


def test_written_solution_has_the_issue_keys():
    sol = Solution("p", [SubproblemSolution(3, False, [], cpu_time=1.25, reason="timeout",
                                            status="unknown")], router="r", seed=7)
    doc = json.loads(write_solution_json(sol))
    assert doc["format"] == "dmfb-solution/1" and doc["problem"] == "p"
    assert doc["router"] == "r" and doc["seed"] == 7
    sub = doc["subproblems"][0]
    assert {"index": 3, "routed": False, "cpu_time": 1.25, "status": "unknown",
            "reason": "timeout", "droplets": []}.items() <= sub.items()


def _edit(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


BAD_SOLUTIONS = [
    ('"dmfb-solution/1"', '"dmfb-solution/2"', 2, "format: expected 'dmfb-solution/1'"),
    ('"index": 1', '"index": 0', 7, "subproblems[0].index: expected >= 1"),
    ('"index": 1', '"index": "1"', 7, "subproblems[0].index: expected integer"),
    ('"routed": true', '"routed": 1', 8, "subproblems[0].routed: expected boolean"),
    ('"cpu_time": 0.5,', '', 11, "subproblems[0].droplets"),  # still valid: optional
    ('"route": [[0, 4]]', '"route": []', 12,
     "subproblems[0].droplets[1].route: expected at least 1 item"),
    ('[1, 0]', '[1, 0, 3]', 11, "subproblems[0].droplets[0].route[1]: expected at most 2"),
    ('[2, 0]]', '[2.5, 0]]', 11, "subproblems[0].droplets[0].route[2][0]: expected integer"),
    ('"sink": [0, 4], ', '', 12, "subproblems[0].droplets[1]: missing required field 'sink'"),
    ('"problem": "tiny",', '', 1, "document: missing required field 'problem'"),
    ('"net": "a"', '"net": null', 11, "subproblems[0].droplets[0].net: expected string"),
]


@pytest.mark.parametrize("old,new,line,words", BAD_SOLUTIONS)
def test_bad_solution_names_field_and_line(old, new, line, words):
    text = _edit(SOLUTION, old, new)
    if new == "" and "cpu_time" in old:
        assert read_solution_json(text).subproblems[0].cpu_time == 0.0
        return
    with pytest.raises(InputError) as err:
        read_solution_json(text, file="s.json")
    assert (err.value.file, err.value.line) == ("s.json", line), str(err.value)
    assert words in str(err.value)


def test_invalid_json_and_empty():
    with pytest.raises(InputError, match="invalid JSON") as err:
        read_solution_json(SOLUTION.replace('"hand",', '"hand"'), file="j.json")
    assert err.value.line == 5
    with pytest.raises(InputError, match="empty file") as err:
        read_solution_json("  \n", file="e.json")
    assert err.value.line == 1
    with pytest.raises(InputError, match="document: expected object"):
        read_solution_json("[1, 2]", file="l.json")


def test_problem_json_checks_like_the_benchmark_readers():
    text = write_problem_json(load_problem("in-vitro_1"))
    lines = text.splitlines()
    # move the sink of the first net of subproblem 2 into block M1 (6 4 9 7)
    k = next(i for i, ln in enumerate(lines) if '"name": "S2_R2_M2"' in ln)
    bad = "\n".join(lines[:k] + [lines[k].replace('"sink": [5, 12]', '"sink": [7, 5]')]
                    + lines[k + 1:])
    assert bad != text
    with pytest.raises(InputError, match="sink \\(7, 5\\) lies inside block M1") as err:
        read_problem_json(bad, file="p.json")
    assert err.value.line == k + 1
    off = text.replace('"width": 16', '"width": 15', 1)
    with pytest.raises(InputError, match="off the 15x16 array"):
        read_problem_json(off, file="p.json")
    inverted = text.replace('"x1": 6, "y1": 4, "x2": 9', '"x1": 10, "y1": 4, "x2": 9', 1)
    with pytest.raises(InputError, match="inverted rectangle") as err:
        read_problem_json(inverted, file="p.json")
    assert '"x1": 10' in inverted.splitlines()[err.value.line - 1]
    three = text.replace('"sources": [[15, 11], [0, 11]]', '"sources": [[15, 11], [0, 11], '
                         '[3, 3]]', 1)
    with pytest.raises(InputError, match="sources: expected at most 2 item"):
        read_problem_json(three, file="p.json")


def test_schema_files_are_valid_json_schema_documents():
    for kind in ("problem", "solution"):
        raw = files("dmfb.schema").joinpath(f"{kind}.schema.json").read_text("utf-8")
        schema = json.loads(raw)
        assert schema["$schema"].startswith("https://json-schema.org/")
        assert schema["title"] == f"dmfb-{kind}/1"
        assert schema["properties"]["format"] == {"const": f"dmfb-{kind}/1"}
        for ref in _refs(schema):
            assert ref.removeprefix("#/$defs/") in schema["$defs"]
    assert load_schema("solution")["$defs"]["droplet"]["required"] == [
        "net", "source", "sink", "route"]


def _refs(node):
    if isinstance(node, dict):
        if "$ref" in node:
            yield node["$ref"]
        for v in node.values():
            yield from _refs(v)
    elif isinstance(node, list):
        for v in node:
            yield from _refs(v)


def test_schema_checker_reports_every_violation():
    doc = {"format": "dmfb-solution/1", "subproblems": [{"index": -1, "routed": "no",
                                                         "droplets": []}]}
    errs = [(field_name(p), m) for p, m in schema_errors(doc, load_schema("solution"))]
    assert errs == [("document", "missing required field 'problem'"),
                    ("subproblems[0].index", "expected >= 1, got -1"),
                    ("subproblems[0].routed", 'expected boolean, got "no"')]


def test_line_of_finds_nested_values():
    text = '{\n "a": [\n  1,\n  {"b": [5,\n 6]}\n ],\n "c": "x"\n}'
    assert line_of(text, ("a",)) == 2 and line_of(text, ("a", 1, "b", 1)) == 5
    assert line_of(text, ("c",)) == 7 and line_of(text, ("zz",)) is None


@settings(max_examples=150, deadline=None)
@given(problems(json=True))
def test_problem_round_trip(problem):
    assert read_problem_json(write_problem_json(problem)) == problem


@settings(max_examples=150, deadline=None)
@given(solutions())
def test_solution_round_trip(solution):
    assert read_solution_json(write_solution_json(solution)) == solution


def test_bundled_problems_round_trip_through_json():
    for name in ("in-vitro_1", "protein_2", "suite2/benchmark_7_minsik"):
        p = load_problem(name)
        assert read_problem_json(write_problem_json(p), file=p.source) == p


def test_problem_json_warning_names_its_line():
    import warnings

    from dmfb.formats import FormatWarning

    text = write_problem_json(load_problem("suite2/benchmark_8_minsik"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        read_problem_json(text, file="b8.json")
    (msg,) = [str(w.message) for w in caught if w.category is FormatWarning]
    line = int(msg.split(":")[1])
    assert msg.startswith("b8.json:") and "source (10, 17) lies inside block" in msg
    assert '"name": "5", "sources": [[10, 17]]' in text.splitlines()[line - 1]
