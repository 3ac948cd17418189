"""One test per validator rule on small hand-made cases: a legal variant and a broken one."""

from __future__ import annotations

from dmfb.model import (
    DropletRoute,
    Net,
    Problem,
    Rect,
    Solution,
    Subproblem,
    SubproblemSolution,
)
from dmfb.validate import ILLEGAL_RULES, RULES, Violation, validate


def make(nets, blocks=(), size=(8, 8), deadline=20, sub_deadline=None):
    """A one-subproblem problem."""
    sub = Subproblem(1, tuple(blocks), tuple(nets), timing_constraint=sub_deadline)
    return Problem("t", size[0], size[1], (sub,), timing_constraint=deadline)


def sol(*routes, routed=True, index=1):
    """A one-subproblem solution from (net, route) pairs; sink = last cell, source = first."""
    drs = [
        DropletRoute(name, tuple(r[0]) if r else (0, 0), tuple(r[-1]) if r else (0, 0), list(r))
        for name, r in routes
    ]
    return Solution("t", [SubproblemSolution(index, routed, drs)])


def rules(problem, solution):
    return sorted({v.rule for v in validate(problem, solution)})


def line(x0, y, x1):
    """Cells from (x0, y) to (x1, y), one step a cycle."""
    step = 1 if x1 >= x0 else -1
    return [(x, y) for x in range(x0, x1 + step, step)]


A = Net("a", ((0, 0),), (4, 0))
B = Net("b", ((0, 4),), (4, 4))
OK_A = ("a", line(0, 0, 4))
OK_B = ("b", line(0, 4, 4))


def test_legal_two_droplets():
    assert validate(make([A, B]), sol(OK_A, OK_B)) == []


def test_every_rule_documented_and_unrouted_distinct():
    assert "unrouted" in RULES and "unrouted" not in ILLEGAL_RULES
    assert {"static", "dynamic", "move", "blockage", "timing"} <= ILLEGAL_RULES


def test_unrouted_reported_as_its_own_kind():
    p = make([A, B])
    vs = validate(p, sol(routed=False))
    assert [v.rule for v in vs] == ["unrouted"]
    assert [v.rule for v in validate(p, Solution("t", []))] == ["unrouted"]
    # Restricting to other subproblems skips it.
    assert validate(p, Solution("t", []), subproblems=[]) == []


def test_unknown_and_duplicate_subproblem():
    p = make([A, B])
    s = sol(OK_A, OK_B)
    s.subproblems.append(SubproblemSolution(1, True, s.subproblems[0].droplets))
    s.subproblems.append(SubproblemSolution(7, True, []))
    assert rules(p, s) == ["duplicate-subproblem", "unknown-subproblem"]


def test_missing_duplicate_unknown_droplet():
    p = make([A, B])
    assert rules(p, sol(OK_A)) == ["missing-droplet"]
    assert rules(p, sol(OK_A, OK_B, OK_A)) == ["duplicate-droplet"]
    assert rules(p, sol(OK_A, OK_B, ("zz", line(0, 2, 1)))) == ["unknown-droplet"]


def test_empty_route_and_sink_mismatch():
    p = make([A, B])
    s = sol(OK_A, OK_B)
    s.subproblems[0].droplets[1] = DropletRoute("b", (0, 4), (4, 4), [])
    assert rules(p, s) == ["empty-route"]
    s = sol(OK_A, OK_B)
    s.subproblems[0].droplets[1].sink = (5, 5)
    assert rules(p, s) == ["sink-mismatch"]


def test_start():
    p = make([A, B])
    s = sol(OK_A, OK_B)
    s.subproblems[0].droplets[0].route[0] = (0, 1)
    vs = [v for v in validate(p, s) if v.rule == "start"]
    assert len(vs) == 1 and vs[0].cycle == 0 and vs[0].droplets == ("a@(0,0)",)


def test_end():
    p = make([A, B])
    s = sol(("a", line(0, 0, 3)), OK_B)
    s.subproblems[0].droplets[0].sink = (4, 0)
    vs = validate(p, s)
    assert [(v.rule, v.cycle) for v in vs] == [("end", 3)]


def test_left_sink():
    p = make([A, B])
    assert rules(p, sol(("a", [*line(0, 0, 4), (4, 1), (4, 0)]), OK_B)) == ["left-sink"]


def test_move_diagonal_and_jump():
    p = make([A, B])
    diag = ("a", [(0, 0), (1, 1), (2, 1), (3, 1), (4, 1), (4, 0)])
    vs = validate(p, sol(diag, OK_B))
    assert [(v.rule, v.cycle) for v in vs] == [("move", 1)] and "diagonal" in vs[0].message
    jump = ("a", [(0, 0), (2, 0), (3, 0), (4, 0)])
    vs = validate(p, sol(jump, OK_B))
    assert [(v.rule, v.cycle) for v in vs] == [("move", 1)] and "jump" in vs[0].message
    stall = ("a", [(0, 0), (0, 0), *line(1, 0, 4)])
    assert validate(p, sol(stall, OK_B)) == []


def test_off_array():
    p = make([Net("a", ((0, 0),), (0, 2)), B])
    out = ("a", [(0, 0), (-1, 0), (-1, 1), (0, 1), (0, 2)])
    vs = validate(p, sol(out, OK_B))
    assert [(v.rule, v.cycle) for v in vs] == [("off-array", 1), ("off-array", 2)]
    assert validate(p, sol(("a", [(0, 0), (0, 1), (0, 2)]), OK_B)) == []


def test_blockage():
    blk = Rect(2, 0, 2, 1, "M1")
    p = make([A, B], blocks=[blk])
    vs = validate(p, sol(OK_A, OK_B))
    assert [(v.rule, v.cycle, v.cells) for v in vs] == [("blockage", 2, ((2, 0),))]
    around = ("a", [(0, 0), (1, 0), (1, 1), (1, 2), (2, 2), (3, 2), (3, 1), (3, 0), (4, 0)])
    assert validate(p, sol(around, OK_B)) == []


def test_source_inside_block_may_leave_but_not_reenter():
    blk = Rect(0, 0, 1, 1, "M")
    p = make([A, B], blocks=[blk])
    assert validate(p, sol(OK_A, OK_B)) == []  # (0,0) -> (1,0) inside its block, then out
    back = ("a", [(0, 0), (1, 0), (2, 0), (1, 0), (2, 0), (3, 0), (4, 0)])
    vs = validate(p, sol(back, OK_B))
    assert [(v.rule, v.cycle) for v in vs] == [("blockage", 3)]
    # Another droplet may not enter that block.
    p2 = make([Net("c", ((3, 1),), (0, 2))], blocks=[blk])
    vs = validate(p2, sol(("c", [(3, 1), (2, 1), (1, 1), (1, 2), (0, 2)])))
    assert [(v.rule, v.cycle) for v in vs] == [("blockage", 2)]
    assert validate(p2, sol(("c", [(3, 1), (2, 1), (2, 2), (1, 2), (0, 2)]))) == []


def test_static():
    p = make([A, Net("b", ((0, 2),), (4, 2))])
    ok = ("b", line(0, 2, 4))
    assert validate(p, sol(OK_A, ok)) == []
    close = ("b", [(0, 2), (1, 2), (2, 2), (2, 1), (3, 1), (4, 1), (4, 2)])
    vs = validate(p, sol(OK_A, close))
    assert {v.rule for v in vs} == {"static", "dynamic"}
    assert vs[0].cycle == 3 and vs[0].droplets == ("a@(0,0)", "b@(0,2)")
    assert vs[0].cells == ((3, 0), (2, 1))


def test_static_at_cycle_zero_and_diagonal_neighbours():
    p = make([Net("a", ((0, 0),), (0, 0)), Net("b", ((1, 1),), (1, 1))])
    vs = validate(p, sol(("a", [(0, 0)]), ("b", [(1, 1)])))
    assert [(v.rule, v.cycle) for v in vs] == [("static", 0), ("static", 1)]


def test_parked_droplet_still_constrains():
    # b waits at its sink (2, 2); a passes next to it long after b arrived.
    wait = Net("b", ((2, 3),), (2, 3))
    p = make([Net("a", ((0, 1),), (4, 1)), wait])
    passing = ("a", line(0, 1, 4))
    vs = validate(p, sol(passing, ("b", [(2, 3)])))
    assert vs == []
    p = make([Net("a", ((0, 2),), (4, 2)), wait])
    vs = validate(p, sol(("a", line(0, 2, 4)), ("b", [(2, 3)])))
    assert {v.rule for v in vs} == {"static"} and {v.cycle for v in vs} == {1, 2, 3}


def test_dynamic():
    # a moves (0,0)->(1,0); b sits at (2,1) at t=0 and moves away to (3,1)->(3,2) at t=1.
    a = Net("a", ((0, 0),), (1, 0))
    b = Net("b", ((2, 1),), (3, 2))
    p = make([a, b])
    vs = validate(p, sol(("a", [(0, 0), (1, 0)]), ("b", [(2, 1), (3, 1), (3, 2)])))
    assert [(v.rule, v.cycle, v.droplets) for v in vs] == [("dynamic", 1, ("a@(0,0)", "b@(2,1)"))]
    # Waiting one cycle makes it legal.
    assert validate(p, sol(("a", [(0, 0), (0, 0), (1, 0)]), ("b", [(2, 1), (3, 1), (3, 2)]))) == []


def test_dynamic_other_way_round():
    a = Net("a", ((2, 1),), (3, 2))
    b = Net("b", ((0, 0),), (1, 0))
    p = make([a, b])
    vs = validate(p, sol(("a", [(2, 1), (3, 1), (3, 2)]), ("b", [(0, 0), (1, 0)])))
    assert [(v.rule, v.cycle, v.droplets) for v in vs] == [("dynamic", 1, ("b@(0,0)", "a@(2,1)"))]


def test_three_pin_merge_allowed_and_must_move_as_one():
    m = Net("m", ((0, 0), (4, 0)), (2, 3))
    p = make([m])
    left = ("m", [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (2, 3)])
    right = ("m", [(4, 0), (3, 0), (2, 0), (2, 1), (2, 2), (2, 3)])
    assert validate(p, sol(left, right)) == []
    # Adjacent droplets of the same net: no fluidic constraint between them.
    right2 = ("m", [(4, 0), (3, 0), (3, 0), (2, 0), (2, 1), (2, 2), (2, 3)])
    left2 = ("m", [(0, 0), (1, 0), (2, 0), (2, 0), (2, 1), (2, 2), (2, 3)])
    assert validate(p, sol(left2, right2)) == []
    parted = ("m", [(4, 0), (3, 0), (2, 0), (3, 0), (3, 1), (3, 2), (2, 2), (2, 3)])
    vs = validate(p, sol(left, parted))
    assert {v.rule for v in vs} == {"merge"} and min(v.cycle for v in vs) == 3


def test_merged_droplet_conflicts_reported_once():
    m = Net("m", ((0, 0), (4, 0)), (2, 3))
    other = Net("o", ((3, 3),), (3, 3))
    p = make([m, other])
    left = ("m", [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (2, 3)])
    right = ("m", [(4, 0), (3, 0), (2, 0), (2, 1), (2, 2), (2, 3)])
    vs = validate(p, sol(left, right, ("o", [(3, 3)])))
    # o never moves, so every dynamic conflict repeats a static one: reported as static only.
    assert {v.rule for v in vs} == {"static"} and {v.cycle for v in vs} == {4, 5, 6}
    assert all("m@(4,0)" not in v.droplets for v in vs)


def test_waste_exemption():
    w = (4, 4)
    a = Net("a", ((4, 0),), w, sink_name="W")
    b = Net("b", ((0, 4),), w, sink_name="W")
    p = make([a, b])
    ra = ("a", [(4, 0), (4, 1), (4, 2), (4, 3), (4, 4)])
    rb = ("b", [(0, 4), (1, 4), (2, 4), (3, 4), (3, 4), (4, 4)])
    assert validate(p, sol(ra, rb)) == []
    # Not the waste reservoir: the same routes break the constraints.
    a2 = Net("a", ((4, 0),), w, sink_name="R")
    b2 = Net("b", ((0, 4),), w, sink_name="R")
    assert {"static", "dynamic"} & set(rules(make([a2, b2]), sol(ra, rb)))
    # Outside the 3x3 box the constraint holds even for waste droplets.
    rb3 = ("b", [(0, 4), (1, 4), (2, 4), (2, 3), (3, 3), (3, 4), (4, 4)])
    ra3 = ("a", [(4, 0), (4, 1), (3, 1), (2, 1), (2, 2), (3, 2), (4, 2), (4, 3), (4, 4)])
    vs = validate(p, sol(ra3, rb3))
    assert vs and all(v.rule in ("static", "dynamic") for v in vs)
    assert any(v.cycle == 4 and (2, 2) in v.cells for v in vs)


def test_timing():
    p = make([A, B], deadline=3)
    vs = validate(p, sol(OK_A, OK_B))
    assert [(v.rule, v.cycle) for v in vs] == [("timing", 4), ("timing", 4)]
    assert validate(make([A, B], deadline=4), sol(OK_A, OK_B)) == []
    assert rules(make([A, B], deadline=10, sub_deadline=3), sol(OK_A, OK_B)) == ["timing"]
    assert validate(make([A, B], deadline=None), sol(OK_A, OK_B)) == []


def test_reports_every_violation_not_just_first():
    p = make([A, B], deadline=3, blocks=[Rect(2, 4, 2, 4)])
    bad_a = ("a", [(0, 0), (1, 1), (3, 1), (4, 0)])
    vs = validate(p, sol(bad_a, OK_B))
    assert {"move", "blockage", "timing"} <= {v.rule for v in vs}
    assert len([v for v in vs if v.rule == "move"]) == 3


def test_violation_str_and_dict():
    v = Violation("static", 2, 5, ("a@(0,0)", "b@(1,1)"), ((3, 3), (4, 4)), "too close")
    assert str(v) == "subproblem 2 cycle 5: static: too close"
    assert "\n" not in str(v)
    assert v.as_dict()["cells"] == [[3, 3], [4, 4]]
