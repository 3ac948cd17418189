"""Hypothesis strategies for problems and solutions, shared by the format tests."""

from __future__ import annotations

from hypothesis import strategies as st

from dmfb.model import (
    WASTE,
    DropletRoute,
    Net,
    Problem,
    Rect,
    Solution,
    Subproblem,
    SubproblemSolution,
)

TOKEN = st.text("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVXYZ0123456789_-", min_size=1,
                max_size=8)


def _near(a, b) -> bool:
    return abs(a[0] - b[0]) <= 1 and abs(a[1] - b[1]) <= 1


def _regions(free: list) -> dict:
    """Each free cell's connected region (unit moves): a sink must share its sources'."""
    left = set(free)
    out: dict = {}
    for start in free:
        if start not in left:
            continue
        left.discard(start)
        stack = [start]
        while stack:
            x, y = stack.pop()
            out[(x, y)] = start
            for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                if n in left:
                    left.discard(n)
                    stack.append(n)
    return out


@st.composite
def subproblems(draw, index: int, width: int, height: int, *, assay: bool = False,
                suite: bool = False, json: bool = False) -> Subproblem:
    """A legal subproblem: sinks outside blocks, different nets' sources 2 apart at t = 0."""
    blocks = []
    for _ in range(draw(st.integers(0, 3))):
        x1 = draw(st.integers(0, width - 1))
        y1 = draw(st.integers(0, height - 1))
        x2 = draw(st.integers(x1, min(width - 1, x1 + 3)))
        y2 = draw(st.integers(y1, min(height - 1, y1 + 3)))
        name = "" if suite else draw(TOKEN) if assay else draw(st.text(max_size=5))
        blocks.append(Rect(x1, y1, x2, y2, name))
    free = [(x, y) for x in range(width) for y in range(height)
            if not any(b.contains((x, y)) for b in blocks)]
    region = _regions(free)
    nets: list[Net] = []
    placed: list = []
    kept_sinks: list = []  # sinks of nets not to waste: never shared or adjacent
    for j in range(draw(st.integers(0, 4)) if free else 0):
        nsrc = 1 if suite else draw(st.integers(1, 2))
        srcs = [draw(st.sampled_from(free)) for _ in range(nsrc)]
        if any(_near(s, p) for s in srcs for p in placed):
            continue
        if len({region[s] for s in srcs}) > 1:
            continue  # no sink reachable from both
        sink = draw(st.sampled_from([c for c in free if region[c] == region[srcs[0]]]))
        waste = not suite and draw(st.booleans())
        if not waste and any(_near(sink, k) for k in kept_sinks):
            continue
        placed += srcs
        if not waste:
            kept_sinks.append(sink)
        if suite:
            nets.append(Net(str(j), tuple(srcs), sink))
        else:
            names_for = TOKEN if assay else st.text(max_size=5)
            sink_name = WASTE if waste else draw(names_for.filter(lambda n: n != WASTE))
            nets.append(Net(draw(TOKEN if assay else st.text(max_size=6)), tuple(srcs), sink,
                            tuple(draw(names_for) for _ in srcs), sink_name))
    deadline = draw(st.none() | st.integers(1, 50)) if json else None
    return Subproblem(index, tuple(blocks), tuple(nets), deadline)


@st.composite
def problems(draw, *, assay: bool = False, suite: bool = False, json: bool = False) -> Problem:
    """A legal problem for the given format's expressiveness."""
    width = draw(st.integers(1, 10))
    height = draw(st.integers(1, 10))
    count = 1 if suite else draw(st.integers(1 if assay else 0, 3))
    subs = tuple(draw(subproblems(k, width, height, assay=assay, suite=suite, json=json))
                 for k in range(1, count + 1))
    deadline = draw(st.none() | st.integers(1, 500)) if json else draw(st.integers(1, 500))
    name = draw(st.text(max_size=10)) if json else "p"
    return Problem(name, width, height, subs, timing_constraint=deadline)


CELL = st.tuples(st.integers(-3, 60), st.integers(-3, 60))


@st.composite
def solutions(draw) -> Solution:
    """Any structurally valid solution (routes need not be legal)."""
    subs = []
    has_bound = "bound" in SubproblemSolution.__dataclass_fields__
    for k in range(1, draw(st.integers(0, 3)) + 1):
        drops = [DropletRoute(draw(st.text(max_size=6)), draw(CELL), draw(CELL),
                              draw(st.lists(CELL, min_size=1, max_size=12)))
                 for _ in range(draw(st.integers(0, 3)))]
        extra = {"bound": draw(st.none() | st.integers(0, 99))} if has_bound else {}
        subs.append(SubproblemSolution(
            k, draw(st.booleans()), drops,
            cpu_time=draw(st.floats(0, 1e6, allow_nan=False, allow_infinity=False)),
            reason=draw(st.text(max_size=12)), status=draw(st.sampled_from(
                ["", "optimal", "feasible", "infeasible", "unknown"])), **extra))
    return Solution(draw(st.text(max_size=12)), subs, router=draw(st.text(max_size=8)),
                    seed=draw(st.none() | st.integers(0, 2**31)))
