"""Metrics on hand-computed cases: arrivals, used cells, stalls, moves, merges, totals."""

from __future__ import annotations

import json

import pytest

from dmfb.metrics import (
    BenchmarkMetrics,
    benchmark_metrics,
    format_table,
    subproblem_metrics,
)
from dmfb.model import (
    DropletRoute,
    Net,
    Problem,
    Solution,
    Subproblem,
    SubproblemSolution,
)


def two_droplets(cpu=0.5):
    # a: (0,0) stall, (1,0), (2,0), (2,1): arrival 4, 1 stall, 3 moves
    # b: (5,5) -> (5,4) -> (5,3): arrival 2, 0 stalls, 2 moves
    return SubproblemSolution(
        1,
        True,
        [
            DropletRoute("a", (0, 0), (2, 1), [(0, 0), (0, 0), (1, 0), (2, 0), (2, 1)]),
            DropletRoute("b", (5, 5), (5, 3), [(5, 5), (5, 4), (5, 3)]),
        ],
        cpu_time=cpu,
    )


def test_subproblem_hand_computed():
    m = subproblem_metrics(two_droplets())
    assert m.routed and m.droplets == 2
    assert m.latest_arrival == 4 and m.average_arrival == 3.0
    # visited: (0,0) (1,0) (2,0) (2,1) (5,5) (5,4) (5,3); pins (0,0) (2,1) (5,5) (5,3)
    assert m.used_cells == 3 and m.cells == {(1, 0), (2, 0), (5, 4)}
    assert m.cells_with_pins == 7
    assert m.stalls == 1 and m.moves == 5 and m.cpu_time == 0.5


def test_other_nets_pins_do_not_count_with_problem():
    # b passes over a third net's source (5, 4); with the problem that cell is a pin.
    sub = Subproblem(
        1,
        (),
        (
            Net("a", ((0, 0),), (2, 1)),
            Net("b", ((5, 5),), (5, 3)),
            Net("c", ((5, 4),), (7, 7)),
        ),
    )
    assert subproblem_metrics(two_droplets(), sub).used_cells == 2


def test_stalls_after_arrival_do_not_count_and_waiting_droplet():
    ss = SubproblemSolution(2, True, [DropletRoute("w", (3, 3), (3, 3), [(3, 3)])])
    m = subproblem_metrics(ss)
    assert (m.latest_arrival, m.average_arrival, m.used_cells, m.stalls, m.moves) == (
        0,
        0.0,
        0,
        0,
        0,
    )


def test_merged_droplets_count_once():
    # The droplets meet at (2, 0) at cycle 2 and go on to the sink as one.
    left = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]
    right = [(4, 0), (3, 0), (2, 0), (2, 1), (2, 2)]
    ss = SubproblemSolution(
        1,
        True,
        [
            DropletRoute("m", (0, 0), (2, 2), left),
            DropletRoute("m", (4, 0), (2, 2), right),
        ],
    )
    m = subproblem_metrics(ss)
    # left: 4 moves; right: 2 moves before the merge at t=2; the pair's 2 later steps once.
    assert m.moves == 6 and m.stalls == 0
    assert m.used_cells == 4  # (1,0) (2,0) (3,0) (2,1)
    assert m.latest_arrival == 4 and m.average_arrival == 4.0


def test_unrouted_subproblem():
    ss = SubproblemSolution(3, False, [], cpu_time=2.0, reason="timing constraint")
    m = subproblem_metrics(ss)
    assert not m.routed and m.latest_arrival is None and m.used_cells is None
    assert m.cpu_time == 2.0


def test_benchmark_totals():
    s1 = two_droplets(cpu=0.5)
    s2 = SubproblemSolution(
        2,
        True,
        [DropletRoute("c", (0, 2), (2, 0), [(0, 2), (1, 2), (1, 1), (1, 0), (2, 0)])],
        cpu_time=0.25,
    )
    s3 = SubproblemSolution(3, False, [], cpu_time=1.0)
    sol = Solution("toy", [s1, s2, s3], router="hand")
    b = benchmark_metrics(sol)
    assert isinstance(b, BenchmarkMetrics)
    assert (b.subproblems, b.routed, b.all_routed) == (3, 2, False)
    assert b.latest_arrival_max == 4 and b.latest_arrival_sum == 8
    assert b.latest_arrival_mean == 4.0
    assert b.average_arrival_mean == pytest.approx((3.0 + 4.0) / 2)
    # s1 cells {(1,0),(2,0),(5,4)}; s2 cells {(1,2),(1,1),(1,0)}: union 5, sum 6
    assert b.used_cells_distinct == 5 and b.used_cells_sum == 6
    assert b.cells_with_pins_sum == 7 + 5
    assert b.cells_with_pins_distinct == 10  # s2 adds (0,2) (1,2) (1,1)
    assert b.stalls == 1 and b.moves == 5 + 4
    assert b.cpu_time == pytest.approx(1.75)
    d = b.as_dict()
    json.dumps(d)
    assert d["per_subproblem"][2]["routed"] is False and "cells" not in d["per_subproblem"][0]


def test_benchmark_counts_problem_subproblems_missing_from_solution():
    subs = tuple(Subproblem(k, (), ()) for k in (1, 2, 3))
    problem = Problem("p", 8, 8, subs, timing_constraint=20)
    b = benchmark_metrics(Solution("p", [two_droplets()]), problem)
    assert (b.subproblems, b.routed, b.all_routed) == (3, 1, False)


def test_format_table_markdown_and_plain():
    b = benchmark_metrics(Solution("toy", [two_droplets()]))
    md = format_table(b.per_subproblem)
    lines = md.splitlines()
    assert lines[0].startswith("| sub | routed |") and lines[1].startswith("|---|")
    assert lines[2] == "| 1 | yes | 2 | 4 | 3.00 | 3 | 1 | 5 | 0.50 |"
    plain = format_table([b], style="plain")
    assert "distinct cells" in plain.splitlines()[0] and "|" not in plain
    assert format_table([b.as_dict()]).count("\n") == 2
    with pytest.raises(ValueError):
        format_table([b], style="html")
