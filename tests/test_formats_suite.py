"""The Suite I/II reader/writer: hand-made good and bad files, round trips."""

from __future__ import annotations

import warnings

import pytest
from hypothesis import given, settings
from strategies_formats import problems

from dmfb.errors import InputError
from dmfb.formats import FormatWarning
from dmfb.formats.suite import read_suite, write_suite
from dmfb.model import Net, Problem, Subproblem

GOOD = """grid 12 10 500
blk target = 7.2
#0
block 1 7 3 9
#1
block 8 3 9 4
blk real = 8
nets 3
net 0 0 0 0 9 5 14
net 1 0 9 0 2 2 11

net 2 11 0 0 11 9 9
"""
# line numbers:            1 grid, 4 block, 6 block, 8 nets, 9 net 0, 10 net 1, 12 net 2


def test_reads_hand_made_file():
    p = read_suite(GOOD, name="s", file="s.in")
    assert (p.width, p.height, p.timing_constraint, len(p.subproblems)) == (12, 10, 500, 1)
    sub = p.subproblems[0]
    assert sub.index == 1 and [(b.x1, b.y1, b.x2, b.y2) for b in sub.blocks] == [
        (1, 7, 3, 9), (8, 3, 9, 4)]
    assert [n.name for n in sub.nets] == ["0", "1", "2"]
    assert sub.nets[1].sources == ((0, 9),) and sub.nets[1].sink == (2, 2)
    assert p.source == "s.in"


def _replace_line(text: str, number: int, new: str) -> str:
    lines = text.splitlines()
    lines[number - 1] = new
    return "\n".join(lines) + "\n"


BAD_LINES = [
    (4, "blok 1 7 3 9", "unknown keyword 'blok'"),
    (10, "nett 1 0 9 0 2 2 11", "unknown keyword"),
    (10, "net 1 0 9 0 2 2", "8 fields"),  # a pin missing
    (10, "net 1 0 9 0 2 2 11 4", "8 fields"),
    (10, "net 1 0 12 0 2 2 11", "off the 12x10 array"),  # source off the array
    (10, "net 1 0 9 0 2 10 11", "off the 12x10 array"),  # sink off the array
    (4, "block 1 7 3 10", "off the 12x10 array"),
    (10, "net 1 0 9 0 8 4 11", "inside block"),  # sink inside a blockage
    (4, "block 3 7 1 9", "inverted rectangle"),
    (6, "block 8 4 9 3", "inverted rectangle"),
    (10, "net 1 1 1 0 2 2 11", "static fluidic constraint"),  # next to net 0's source
    (12, "net 2 0 0 0 11 9 9", "static fluidic constraint"),  # same cell as net 0's source
    (1, "grid 12 10", "'grid W H T'"),
    (1, "grid 0 10 500", "positive grid size"),
    (1, "size 12 10 500", "unknown format"),
    (12, "net 1 11 0 0 11 9 9", "appears twice"),
    (8, "nets 4", "announces 4 nets, found 3"),
    (8, "nets 2", "more net lines"),
]


@pytest.mark.parametrize("number,new,words", BAD_LINES)
def test_bad_line_is_named(number, new, words):
    from dmfb.formats import read_problem_text

    text = _replace_line(GOOD, number, new)
    with pytest.raises(InputError) as err:
        read_problem_text(text, file="bad.in")
    expect = {"more net lines": 12}.get(words, number)
    assert (err.value.file, err.value.line) == ("bad.in", expect), str(err.value)
    assert words in str(err.value)


def test_waiting_droplet_counts_for_the_static_constraint():
    text = GOOD.replace("nets 3", "nets 4") + "net 3 5 5 0 5 5 0\nnet 4 6 6 0 0 9 0\n"
    text = text.replace("nets 4", "nets 5")
    with pytest.raises(InputError, match="nets 3 and 4") as err:
        read_suite(text, file="w.in")
    assert err.value.line == 14


def test_empty_file():
    with pytest.raises(InputError, match="empty file") as err:
        read_suite("#0\n\nblk x\n", file="e.in")
    assert (err.value.file, err.value.line) == ("e.in", 1)


def test_source_inside_block_is_accepted_with_a_warning():
    text = _replace_line(GOOD, 10, "net 1 2 8 0 2 2 11")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        p = read_suite(text, file="b.in")
    assert [str(w.message) for w in caught if w.category is FormatWarning] == [
        "b.in:10: net 1: source (2, 8) lies inside block 0; the droplet must leave it"]
    assert p.subproblems[0].nets[1].sources == ((2, 8),)


def test_writer_rejects_what_the_format_cannot_hold():
    three = Problem("x", 5, 5, (Subproblem(1, (), (Net("m", ((0, 0), (4, 0)), (2, 4)),)),), 9)
    with pytest.raises(InputError, match="3-pin"):
        write_suite(three)
    two = Problem("x", 5, 5, (Subproblem(1, (), ()), Subproblem(2, (), ())), 9)
    with pytest.raises(InputError, match="one subproblem"):
        write_suite(two)


def test_writer_distance_field_is_manhattan():
    text = write_suite(read_suite(GOOD))
    assert "net 0 0 0 0 9 5 14" in text and "net 1 0 9 0 2 2 9" in text
    assert read_suite(text) == read_suite(GOOD)


@settings(max_examples=150, deadline=None)
@given(problems(suite=True))
def test_round_trip(problem):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        assert read_suite(write_suite(problem), name=problem.name) == problem
