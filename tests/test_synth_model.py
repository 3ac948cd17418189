"""Assay/architecture model and formats: bundled data, round trips, clear errors."""

from __future__ import annotations

import json

import pytest

from dmfb.bioassay import DEGREES, Assay, Operation
from dmfb.errors import InputError
from dmfb.formats.bioassay_json import (
    bundled_assays,
    load_architecture,
    load_assay,
    read_architecture_json,
    read_assay_json,
    write_architecture_json,
    write_assay_json,
)
from dmfb.formats.mfsim_dag import read_mfsim_dag, write_mfsim_dag

# Node/edge totals from ../shared/benchmarks/synthesis/README.md, counted by hand.
SIZES = {"pcr": (16, 15), "ivd_2x2": (20, 16), "ivd_2x3": (30, 24), "ivd_3x3": (45, 36),
         "ivd_3x4": (60, 48), "ivd_4x4": (80, 64), "protein": (118, 117)}


@pytest.mark.parametrize("name", sorted(SIZES))
def test_bundled_assays_match_the_description(name):
    a = load_assay(name)
    assert (a.graph.number_of_nodes(), a.graph.number_of_edges()) == SIZES[name]
    a.check(load_architecture(a.arch))
    for op in a.ops():
        assert (a.graph.in_degree(op.id), a.graph.out_degree(op.id)) == DEGREES[op.kind]


def test_protein_counts():
    c = load_assay("protein").counts()
    assert c == {"DISPENSE": 48, "MIX": 47, "SPLIT": 7, "DETECT": 8, "OUTPUT": 8}
    fluids = [op.fluid for op in load_assay("protein").ops() if op.kind == "DISPENSE"]
    assert (fluids.count("sample"), fluids.count("buffer"), fluids.count("reagent")) == (1, 39, 8)


def test_bundled_list():
    assert bundled_assays()[:2] == ["pcr", "ivd_2x2"] and "protein" in bundled_assays()


def test_architecture_flip_top_left():
    arch = load_architecture("ivd")
    ports = {r.name: arch.port(r) for r in arch.reservoirs}
    # peer (x, y-down): north x=2 -> top row; west y=2 -> model y 16; east y=8 -> 10
    assert ports["in_n2"] == (2, 18) and ports["in_w2"] == (0, 16)
    assert ports["output_e8"] == (14, 10)
    assert arch.sites[0].rect.y1 == 14 and arch.sites[0].rect.y2 == 16


@pytest.mark.parametrize("name", ["pcr", "ivd_3x3", "protein"])
def test_round_trips(name):
    a = load_assay(name)
    b = read_assay_json(write_assay_json(a))
    assert sorted(b.graph.edges) == sorted(a.graph.edges)
    assert [o for o in b.ops()] == [o for o in a.ops()]
    c = read_mfsim_dag(write_mfsim_dag(a))
    assert sorted(c.graph.edges) == sorted(a.graph.edges) and c.counts() == a.counts()
    arch = load_architecture(a.arch)
    assert read_architecture_json(write_architecture_json(arch)) == arch


def _tiny() -> Assay:
    a = Assay("tiny")
    for op in [Operation("1", "DISPENSE", fluid="kcl"), Operation("2", "DISPENSE", fluid="dna"),
               Operation("3", "MIX", 3), Operation("4", "OUTPUT")]:
        a.add(op)
    return a


def test_errors_cycle_degree_fluid_dangling():
    a = _tiny()
    for u, v in [("1", "3"), ("2", "3"), ("3", "4")]:
        a.connect(u, v)
    a.check()
    with pytest.raises(InputError, match="unknown fluid 'dna'"):
        a.check(load_architecture("pcr"))
    a.graph.remove_edge("2", "3")
    with pytest.raises(InputError, match="node 2 .* 0 input and 0 output"):
        a.check()
    with pytest.raises(InputError, match="dangling edge"):
        a.connect("3", "99")
    b = Assay("loop")
    for op in [Operation("a", "DETECT", 1), Operation("b", "DETECT", 1)]:
        b.add(op)
    b.connect("a", "b")
    b.connect("b", "a")
    with pytest.raises(InputError, match="cycle"):
        b.check()


DAG = """DAGNAME (t)
NODE (1, DISPENSE, kcl, 10, D1)
NODE (2, DISPENSE, kcl, 10, D2)
NODE (3, MIX, 2, 3, M)
NODE (4, OUTPUT, output, O)
EDGE (1, 3)
EDGE (2, 3)
EDGE (3, 4)
"""


@pytest.mark.parametrize("bad, msg, line", [
    (DAG.replace("EDGE (3, 4)", "EDGE (3, 5)"), "dangling", 8),
    (DAG.replace("NODE (3, MIX, 2, 3, M)", "NODE (3, STIR, 2, 3, M)"), "unknown operation", 4),
    (DAG.replace("NODE (3, MIX, 2, 3, M)", "NODE (3, MIX, 2, x, M)"), "expected a number", 4),
    (DAG.replace("EDGE (2, 3)\n", ""), "0 input and 0 output", None),
    (DAG + "EDGE (4, 1)\n", "cycle", None),
])
def test_mfsim_errors_name_the_line(bad, msg, line):
    with pytest.raises(InputError, match=msg) as exc:
        read_mfsim_dag(bad, file="x.dag")
    assert exc.value.file == "x.dag" and (line is None or exc.value.line == line)


def test_json_errors_name_the_field():
    doc = json.loads(write_assay_json(_tiny_connected()))
    doc["nodes"][2]["kind"] = "STIR"
    with pytest.raises(InputError, match=r"nodes\[2\].kind: unknown operation") as exc:
        read_assay_json(json.dumps(doc, indent=1), file="a.json")
    assert exc.value.line is not None
    doc = json.loads(write_assay_json(_tiny_connected()))
    doc["edges"].append(["3", "nope"])
    with pytest.raises(InputError, match="dangling"):
        read_assay_json(json.dumps(doc))
    with pytest.raises(InputError, match="format"):
        read_assay_json('{"format": "dmfb-problem/1"}')
    arch = json.loads(write_architecture_json(load_architecture("pcr")))
    arch["reservoirs"][0]["side"] = "up"
    with pytest.raises(InputError, match="side must be"):
        read_architecture_json(json.dumps(arch))


def _tiny_connected() -> Assay:
    a = _tiny()
    for u, v in [("1", "3"), ("2", "3"), ("3", "4")]:
        a.connect(u, v)
    return a
