"""Refused up front: arrays too large for memory, non-positive timing constraints, sinks that
are shared, adjacent or walled off. Checked against an independent flood fill."""

from __future__ import annotations

import json
from collections import deque

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmfb.errors import InputError
from dmfb.formats import read_problem_text
from dmfb.formats.assay import EXAMPLE


def suite(grid: str, body: str = "nets 1\nnet 0 0 0 0 5 5 1\n") -> str:
    return f"grid {grid}\n{body}"


@pytest.mark.parametrize(("text", "message"), [
    (suite("10000 10000 50"), "f.in:1: the 10000x10000 grid has 100,000,000 cells, more than"),
    (suite("1001 1000 5"), "f.in:1: the 1001x1000 grid has 1,001,000 cells"),
    (suite("1000 1000 500"), "f.in:1: the 1000x1000 grid with timing constraint 500 spans "
     "502,000,000 cell-cycles"),
    (suite("8 8 0"), "f.in:1: timing constraint 0: expected a positive number of cycles"),
    (suite("8 8 -3"), "f.in:1: timing constraint -3: expected a positive"),
    (EXAMPLE.replace("ARRAY: 8 8", "ARRAY: 2000 1000"), "f.in:1: the 2000x1000 array has"),
    (EXAMPLE.replace("TIMECONSTRAINT: 20", "TIMECONSTRAINT: 0"), "f.in:3: timing constraint 0"),
])
def test_refused_up_front_with_the_size(text, message):
    with pytest.raises(InputError) as err:
        read_problem_text(text, file="f.in")
    assert str(err.value).startswith(message)


def test_json_limits_name_the_line():
    doc = {"format": "dmfb-problem/1", "name": "x", "width": 5000, "height": 5000,
           "timing_constraint": 10, "subproblems": []}
    with pytest.raises(InputError, match=r"f.json:4: the 5000x5000 array has 25,000,000"):
        read_problem_text(json.dumps(doc, indent=1), file="f.json")
    doc.update(width=4, height=4, subproblems=[{"index": 1, "timing_constraint": 0, "nets": []}])
    with pytest.raises(InputError, match=r"timing constraint 0: expected a positive"):
        read_problem_text(json.dumps(doc, indent=1), file="f.json")


def test_sinks_shared_or_adjacent_name_both_nets():
    body = "nets 2\nnet 0 0 0 0 5 5 1\nnet 1 7 0 0 5 5 1\n"
    with pytest.raises(InputError, match=r"f.in:4: nets 0 and 1: sinks \(5, 5\) and \(5, 5\) "
                       "are the same cell"):
        read_problem_text(suite("8 8 50", body), file="f.in")
    body = "nets 2\nnet 0 0 0 0 5 5 1\nnet 1 7 0 0 6 6 1\n"
    with pytest.raises(InputError, match="are adjacent"):
        read_problem_text(suite("8 8 50", body), file="f.in")
    body = "nets 2\nnet 0 0 0 0 5 5 1\nnet 1 7 0 0 7 5 1\n"
    read_problem_text(suite("8 8 50", body), file="f.in")  # two cells apart: fine


def test_waste_nets_may_share_their_sink():
    text = EXAMPLE.replace("NUMNETS: 1", "NUMNETS: 2") + ""
    two = text.replace("END SUBPROBLEM 1", "NET S2_W\nNUMPINS: 2\nPIN S2\n0 5\nPIN W\n7 7\n"
                       "END SUBPROBLEM 1")
    p = read_problem_text(two, name="ex")
    assert [n.sink for n in p.subproblems[0].nets] == [(7, 7), (7, 7)]


def test_walled_off_sink_names_the_net():
    body = "block 4 0 4 7\nnets 1\nnet 0 0 0 0 7 7 1\n"
    with pytest.raises(InputError, match=r"f.in:4: net 0: its sink \(7, 7\) cannot be reached "
                       r"from its source \(0, 0\): blockages wall it off"):
        read_problem_text(suite("8 8 50", body), file="f.in")


def _reachable(width, height, blocked, a, b) -> bool:
    seen, todo = {a}, deque([a])
    while todo:
        x, y = todo.popleft()
        if (x, y) == b:
            return True
        for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if 0 <= n[0] < width and 0 <= n[1] < height and n not in blocked and n not in seen:
                seen.add(n)
                todo.append(n)
    return False


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 7), st.integers(2, 7), st.data())
def test_reachability_agrees_with_a_flood_fill(width, height, data):
    cell = st.tuples(st.integers(0, width - 1), st.integers(0, height - 1))
    rects = data.draw(st.lists(st.tuples(cell, st.integers(0, 2), st.integers(0, 2)),
                               max_size=4))
    blocks, blocked = [], set()
    for (x, y), dx, dy in rects:
        x2, y2 = min(x + dx, width - 1), min(y + dy, height - 1)
        blocks.append(f"block {x} {y} {x2} {y2}")
        blocked |= {(i, j) for i in range(x, x2 + 1) for j in range(y, y2 + 1)}
    free = [(x, y) for x in range(width) for y in range(height) if (x, y) not in blocked]
    if not free:
        return
    src, sink = data.draw(st.sampled_from(free)), data.draw(st.sampled_from(free))
    text = "\n".join([f"grid {width} {height} 99", *blocks, "nets 1",
                      f"net 0 {src[0]} {src[1]} 0 {sink[0]} {sink[1]} 1"]) + "\n"
    if _reachable(width, height, blocked, src, sink):
        read_problem_text(text)
    else:
        with pytest.raises(InputError, match="cannot be reached"):
            read_problem_text(text)
