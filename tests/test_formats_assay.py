"""The whole-assay reader/writer: hand-made good and bad files, round trips."""

from __future__ import annotations

import warnings

import pytest
from hypothesis import given, settings
from strategies_formats import problems

from dmfb.errors import InputError
from dmfb.formats import FormatWarning
from dmfb.formats.assay import read_assay, write_assay

GOOD = """ARRAY: 10 8
TIME: 21
TIMECONSTRAINT: 20

NUMSUBPROBLEMS: 2

BEGIN SUBPROBLEM 1
NUMBLOCKS: 1
BLOCK M1
3 3 5 4
NUMNETS: 2
NET a
NUMPINS: 3
PIN S1
0 0
PIN S2
0 1
PIN M1_1
6 3
NET b
NUMPINS: 2
PIN S3
9 7
PIN W
9 0
END SUBPROBLEM 1

BEGIN SUBPROBLEM 2
NUMBLOCKS: 0
NUMNETS: 1
NET c
NUMPINS: 2
PIN Stor
2 2
PIN Stor
2 2
END SUBPROBLEM 2
"""


def test_reads_hand_made_file():
    p = read_assay(GOOD, name="g", file="g.txt")
    assert (p.name, p.width, p.height, p.timing_constraint) == ("g", 10, 8, 20)
    s1, s2 = p.subproblems
    assert s1.index == 1 and s2.index == 2
    assert s1.blocks[0].name == "M1" and (s1.blocks[0].x2, s1.blocks[0].y2) == (5, 4)
    a, b = s1.nets
    assert a.sources == ((0, 0), (0, 1)) and a.sink == (6, 3) and a.is_three_pin
    assert a.source_names == ("S1", "S2") and a.sink_name == "M1_1"
    assert b.to_waste and b.sink == (9, 0)
    assert s2.nets[0].sources == ((2, 2),) and s2.nets[0].sink == (2, 2)


def _replace_line(text: str, number: int, new: str) -> str:
    lines = text.splitlines()
    lines[number - 1] = new
    return "\n".join(lines) + "\n"


# (line number in GOOD, replacement, expected words in the message) -> error at that line
BAD_LINES = [
    (8, "NUMBLOKS: 1", "expected 'NUMBLOCKS:'"),  # unknown keyword
    (9, "BLK M1", "expected 'BLOCK name'"),  # unknown keyword
    (13, "NUMPINS: 4", "expected 2 or 3 pins"),  # wrong pin count
    (13, "NUMPINS: 1", "expected 2 or 3 pins"),
    (19, "6 9", "off the 10x8 array"),  # sink off the array
    (15, "-1 0", "off the 10x8 array"),  # source off the array
    (10, "3 3 11 4", "off the 10x8 array"),  # block off the array
    (19, "4 4", "inside block M1"),  # sink inside a blockage
    (10, "5 3 3 4", "inverted rectangle"),
    (10, "3 4 5 3", "inverted rectangle"),
    (23, "1 1", "static fluidic constraint"),  # b's source next to a's first source
    (23, "1 2", "static fluidic constraint"),  # ... next to a's second source
    (15, "x 0", "integers"),
    (7, "BEGIN SUBPROBLEM 3", "expected 'BEGIN SUBPROBLEM 1'"),
    (1, "ARRAY: 10", "'ARRAY:' followed by 2 integer(s)"),
    (1, "WIDTH: 10 8", "expected 'ARRAY:'"),
]


@pytest.mark.parametrize("number,new,words", BAD_LINES)
def test_bad_line_is_named(number, new, words):
    text = _replace_line(GOOD, number, new)
    with pytest.raises(InputError) as err:
        read_assay(text, file="bad.txt")
    assert err.value.file == "bad.txt" and err.value.line == number, str(err.value)
    assert words in str(err.value) and str(err.value).startswith(f"bad.txt:{number}: ")


def test_waiting_droplet_counts_for_the_static_constraint():
    # net c of subproblem 2 waits at (2, 2); a new net sourced next to it is illegal
    text = GOOD.replace("END SUBPROBLEM 2", "NET d\nNUMPINS: 2\nPIN X\n3 3\nPIN Y\n7 7\n"
                        "END SUBPROBLEM 2").replace("NUMNETS: 1", "NUMNETS: 2")
    with pytest.raises(InputError, match="static fluidic constraint") as err:
        read_assay(text, file="w.txt")
    assert err.value.line == 40


def test_three_pin_sources_may_be_adjacent():
    # the two droplets of net a start at (0, 0) and (0, 1): they merge, no violation
    assert read_assay(GOOD).subproblems[0].nets[0].sources == ((0, 0), (0, 1))


def test_empty_and_truncated_files():
    for text in ("", "\n\n  \n"):
        with pytest.raises(InputError, match="empty file") as err:
            read_assay(text, file="e.txt")
        assert (err.value.file, err.value.line) == ("e.txt", 1)
    cut = "\n".join(GOOD.splitlines()[:30]) + "\n"
    with pytest.raises(InputError, match="unexpected end of file") as err:
        read_assay(cut, file="c.txt")
    assert err.value.line == 30


def test_counts_must_match():
    more_nets = GOOD.replace("NUMNETS: 2", "NUMNETS: 1", 1)
    with pytest.raises(InputError, match="more entries than") as err:
        read_assay(more_nets, file="m.txt")
    assert err.value.line == 20
    trailing = GOOD + "BEGIN SUBPROBLEM 3\n"
    with pytest.raises(InputError, match="NUMSUBPROBLEMS: 2") as err:
        read_assay(trailing, file="t.txt")
    assert err.value.line == 38


def test_quirks_are_accepted_with_one_warning_each():
    text = GOOD.replace("BEGIN SUBPROBLEM 2", "BEGIN SIBPROBLEM 2").replace(
        "NUMPINS: 2", "NUMPIN: 2")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        p = read_assay(text, file="q.txt")
    messages = sorted(str(w.message) for w in caught if w.category is FormatWarning)
    assert messages == [
        "q.txt:21: 'NUMPIN:' read as 'NUMPINS:' (also line(s) 32)",
        "q.txt:28: 'BEGIN SIBPROBLEM' read as 'BEGIN SUBPROBLEM'",
    ]
    assert p == read_assay(GOOD, file="q.txt")


def test_writer_output_reads_back_and_is_stable():
    p = read_assay(GOOD, name="g")
    text = write_assay(p)
    assert read_assay(text, name="g") == p
    assert write_assay(read_assay(text, name="g")) == text


def test_writer_rejects_names_it_cannot_write():
    from dataclasses import replace

    p = read_assay(GOOD, name="g")
    sub = p.subproblems[0]
    spaced = replace(p, subproblems=(replace(sub, nets=(replace(sub.nets[0], name="a b"),)),))
    with pytest.raises(InputError, match="cannot write the name 'a b'"):
        write_assay(spaced)
    unnamed = replace(p, subproblems=(replace(sub, nets=(replace(sub.nets[0], name=""),)),))
    with pytest.raises(InputError, match="cannot write the name ''"):
        write_assay(unnamed)


@settings(max_examples=150, deadline=None)
@given(problems(assay=True))
def test_round_trip(problem):
    assert read_assay(write_assay(problem), name=problem.name) == problem
